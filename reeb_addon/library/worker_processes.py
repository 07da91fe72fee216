"""Where the index's worker processes come from (:class:`~.describers.ProcessDescriber`).

Workers are forked from a server process (multiprocessing's "forkserver") that
imports :mod:`.describers`, and with it the core, once: a worker then starts
in milliseconds, where a spawned one spends about a second importing numpy,
scipy and the package (measured: ``--jobs 2`` paid two such imports before its
first file). The server itself is started fresh by this process, never
forked from it, so no worker inherits this process's threads (BLAS pools, our
own second thread) or Blender's state. A platform without a fork server
(Windows), or one where the server cannot start, spawns each worker. The server lives as long as this process (idle
between runs, so the next pool starts at once) and leaves with it; a worker
watches the process that asked for it, not the server, and leaves when that
one is gone.

This module imports no numpy, so the command line can start the server before
it imports the core itself (:func:`start_fork_server`): the two imports then
run side by side on two cores.
"""

from __future__ import annotations

import multiprocessing
import os

__all__ = ["default_jobs", "worker_context", "start_fork_server"]

_WORKER_MODULE = __package__ + ".describers"      # what the server imports before it forks a worker


def default_jobs() -> int:
    """One worker per core, or 1 on a machine with one."""
    return max(1, os.cpu_count() or 1)


_fork_server_failed = ""      # why the fork server could not start here ("": it can, or it was not tried)


def worker_context():
    """The multiprocessing context of the workers: the fork server where the platform has one and it
    starts (it needs a Unix socket in the temporary folder), else spawn."""
    global _fork_server_failed
    if "forkserver" not in multiprocessing.get_all_start_methods() or _fork_server_failed:
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([_WORKER_MODULE])
    from multiprocessing import forkserver

    try:
        forkserver.ensure_running()        # at once when it runs already
    except OSError as exc:                 # no socket where the temporary folder is (a locked-down host)
        _fork_server_failed = str(exc) or type(exc).__name__
        return multiprocessing.get_context("spawn")
    return context


def start_fork_server() -> None:
    """Start the workers' server now (it imports the package beside this process); where there is none,
    or it cannot start, the workers will be spawned."""
    worker_context()
