"""Where library files are described: in this process, in a pool of worker processes, or on a
Dask cluster. The index has one writer, the process that asked (:class:`~.indexer.IndexRun`).

A describer's ``run(paths, parameters)`` is a generator of :class:`FileResult`,
one per path, in the order they complete; closing it early cancels what has
not started. Every worker runs :func:`describe_file`: it reads one file and
returns its descriptors as bytes (:meth:`ShapeDescriptor.to_bytes`), which
the writer parses and checks like any untrusted input; a file that cannot be
read comes back as its one-line reason, never as an exception that stops the
run, with whether that reason is a property of the file (``recorded``: its bytes,
a ``ValueError`` of the readers) or not: a missing module, no permission, the file
gone (:class:`~.file_problems.EnvironmentProblem`), an exception in this package's
own code, a dead worker, a lost cluster - reported, logged with its traceback
(``detail``), never recorded, so the next run reads the file again. Descriptors do not depend on where they were made (fixed sampling
seeds and solver start vectors): the same file gives the same bytes serially, on a pool
and on a cluster (tested).

**Threads.** A worker uses its share of the cores and no more: its own second thread
(:mod:`..core.mesh.threads`) only with two cores to itself, and at most as many BLAS threads
as it has cores (numpy's and scipy's BLAS would otherwise start one per core in every worker:
two workers on two cores then ran four threads, and ``--jobs 2`` was slower than one process).
Serially, this process describes with both of its threads, the spectrum with one BLAS thread.

* :class:`SerialDescriber` - this process, one file at a time.
* :class:`ProcessDescriber` ``(jobs)`` - a pool of at most ``jobs`` processes,
  never more than the work needs, each with ``cores // workers`` cores
  (:func:`~..core.mesh.threads.share_of_cores`). Workers are forked from a
  server process that has imported the package once (:mod:`.worker_processes`;
  spawned where the platform has no fork server): a worker starts in
  milliseconds instead of a second of imports. bpy is imported only when a .blend file
  comes a worker's way. The largest files go first, so the run does not end
  waiting on one big file while the other workers are idle. Closing the run, or an
  exception (Ctrl-C, a SIGTERM the command line turns into one), terminates
  the workers and waits for them, so none outlives the run. A worker that dies (killed, out of memory, a
  crash in a reader) breaks the pool; a new one is started and the files that
  were in flight are tried again, each alone, so a file is not blamed for its neighbour's crash;
  a file in flight at a second death, alone, is reported failed (not recorded).
* :class:`DaskDescriber` ``(address)`` - the tasks of a running
  ``dask.distributed`` scheduler (``pip install "dask[distributed]"``; not part
  of the extension). Each task describes on one core (one BLAS thread for the
  task, our own second thread off in that worker): Dask runs one task per worker
  thread, and a cluster has a worker thread per core. Workers read the files from the paths they are given
  (shared storage) and need ``reeb_addon`` importable. When a worker dies
  mid-file, the scheduler runs the file again elsewhere; a file whose task
  kills workers more often than the scheduler's ``allowed-failures`` allows
  (set it to 1 for "retried once") is reported failed (not recorded). The run completes
  either way, and a rerun picks up only what is missing.
"""

from __future__ import annotations

from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback

from ..core.mesh import threads
from ..core.parameters import DescriptorParameters
from .file_problems import EnvironmentProblem, shown_name
from .reading import file_shapes
from .worker_processes import default_jobs, worker_context

__all__ = ["FileResult", "describe_file", "describe_on_one_core", "outside_the_file", "SerialDescriber",
           "ProcessDescriber", "DaskDescriber", "default_jobs"]

# Files handed to each worker ahead of time: enough to keep it busy, few enough to stop quickly.
_AHEAD = 4


@dataclass
class FileResult:
    path: str
    shapes: list | None          # [(name, descriptor bytes)], or None when the file could not be read
    error: str | None = None
    recorded: bool = True        # False: the reason is outside the file (never recorded)
    detail: str | None = None    # the traceback of a reason outside the file, for the log


def describe_file(path: str, parameters: tuple) -> FileResult:
    """Read and describe one library file (the work of a worker); never raises for a bad file."""
    _without_blender_script_folders()
    try:
        shapes = file_shapes(path, DescriptorParameters(*parameters))
    except EnvironmentProblem as exc:
        return FileResult(path, None, str(exc), recorded=False, detail=traceback.format_exc())
    except ValueError as exc:              # what the readers say of a file's bytes: the file's own fault
        return FileResult(path, None, str(exc))
    except Exception as exc:  # noqa: BLE001 - our code, a module, this process's limits: never the file's fault
        return outside_the_file(path, exc)
    return FileResult(path, [(name, d.to_bytes()) for name, d in shapes])


def describe_on_one_core(path: str, parameters: tuple) -> FileResult:
    """:func:`describe_file` with one BLAS thread and none of our own beside it (a Dask task's share)."""
    threads.set_threads(1)
    with threads.blas_threads_at_most(1):
        return describe_file(path, parameters)


def outside_the_file(path: str, exc: BaseException | None, reason: str | None = None) -> FileResult:
    """The result of a file that failed for a reason outside it (``exc``, being handled; or ``reason``)."""
    if reason is None:
        reason = (f"cannot be read here ({type(exc).__name__}: {exc})"
                  if isinstance(exc, (ImportError, OSError, MemoryError)) else
                  f"failed in reeb_addon's own code ({type(exc).__name__}: {exc}); see the log")
    detail = traceback.format_exc() if exc is not None else None
    return FileResult(path, None, f"{shown_name(path)}: {reason}", recorded=False, detail=detail)


def _worker_start(cores: int) -> None:
    """Worker start-up: its share of the machine (``cores``: our own second thread with two, at
    most ``cores`` BLAS threads); Ctrl-C reaches the whole process group, and the parent stops the
    workers itself; a parent that dies without stopping them (SIGKILL, a crash) is noticed within a
    second, and the worker leaves rather than living on with its pipes (a caller reading them would wait)."""
    threads.set_threads(2 if cores >= 2 else 1)
    threads.limit_blas_threads(cores)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # The process that asked for the worker, not the fork server that forked it (which lives as long
    # as any of its workers does, so its pid would never change).
    parent = multiprocessing.parent_process()

    def leave_with_the_parent():
        while parent is None or parent.is_alive():
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=leave_with_the_parent, name="reeb-parent-watch", daemon=True).start()


def _without_blender_script_folders() -> None:
    """A process started by one that had imported bpy inherits its path, Blender's script folders
    included; ``import bpy`` there finds Blender's own ``bpy`` package first, which needs a running
    Blender (``No module named '_bpy'``). A worker that has not imported bpy drops those folders."""
    if "bpy" in sys.modules:
        return
    marker = os.sep + "bpy" + os.sep
    sys.path[:] = [p for p in sys.path if not (marker in p and os.sep + "scripts" in p)]


def _fields(parameters: DescriptorParameters) -> tuple:
    p = parameters
    return (p.resolution, p.prune_threshold, p.lam, p.paper)


class SerialDescriber:
    """Every file in this process, one at a time (and between two of them a run can stop)."""

    workers = 1
    workers_used = 1

    def run(self, paths, parameters: DescriptorParameters):
        fields = _fields(parameters)
        for path in paths:
            yield describe_file(path, fields)


class ProcessDescriber:
    """A pool of at most ``jobs`` worker processes; see the module docstring."""

    work = staticmethod(describe_file)     # what a worker runs on one file (a test gives one that dies)

    def __init__(self, jobs: int):
        if jobs < 1:
            raise ValueError(f"jobs must be at least 1, got {jobs}")
        self.workers = self.workers_used = jobs

    def _pool(self, size: int):
        return ProcessPoolExecutor(size, mp_context=worker_context(), initializer=_worker_start,
                                   initargs=(threads.share_of_cores(size),))

    def run(self, paths, parameters: DescriptorParameters):
        paths = sorted(paths, key=_size, reverse=True)     # the largest first: no long file at the end
        # A pool costs about a second of imports (its fork server's): each worker gets two files at least,
        # or none starts.
        self.workers_used = min(self.workers, len(paths) // 2)
        if self.workers_used < 2:
            self.workers_used = 1
            yield from SerialDescriber().run(paths, parameters)
            return
        yield from self._results(paths, _fields(parameters))

    def _results(self, paths, fields):
        """Each file's result as it completes; a pool that dies is replaced (:meth:`_charged` says which of
        its files are tried again), and the pool in use is stopped however the run ends (closed, interrupted)."""
        waiting = paths[::-1]                  # popped from the end: the largest first
        suspects: list[str] = []               # in flight when a pool died: each runs alone until cleared
        deaths: dict[str, int] = {}
        running: dict = {}
        pool = self._pool(self.workers_used)
        try:
            while waiting or suspects or running:
                refused = not self._submitted(pool, waiting, suspects, running, fields)
                lost = []
                for future in _completed(running, refused):
                    path = running.pop(future)
                    try:
                        yield future.result()
                    except BrokenProcessPool:
                        lost.append(path)
                if lost or refused:
                    lost += list(running.values())     # every file still in the dead pool
                    running.clear()
                    _stop(pool)
                    pool = self._pool(self.workers_used)
                    yield from self._charged(lost, deaths, suspects)
        finally:
            _stop(pool)

    def _submitted(self, pool, waiting, suspects, running, fields) -> bool:
        """Fill the pool: a suspect alone (nothing else in flight), else up to ``_AHEAD`` files a worker.
        False where the pool refused a file (a worker died since the last look, perhaps while the caller
        held a result): the file goes back to its queue."""
        if suspects:
            queue, room = suspects, 0 if running else 1
        else:
            queue, room = waiting, _AHEAD * self.workers_used - len(running)
        for _ in range(min(room, len(queue))):
            path = queue.pop()
            try:
                running[pool.submit(self.work, path, fields)] = path
            except BrokenProcessPool:
                queue.append(path)
                return False
        return True

    @staticmethod
    def _charged(lost, deaths, suspects):
        """The files ``lost`` in a dead pool: each is tried again alone, so a file in flight beside the one
        that killed its worker is not blamed for it; a file in flight at two deaths, the last alone, killed
        the worker itself and is reported failed (not recorded)."""
        alone = len(lost) == 1
        for path in lost:
            deaths[path] = deaths.get(path, 0) + 1
            if alone and deaths[path] > 1:
                yield outside_the_file(path, None, "a worker died twice while describing it")
            else:
                suspects.append(path)


def _completed(running: dict, refused: bool):
    """The futures of ``running`` that are done. Once a submit was refused the pool is broken and waiting
    on it could hang (on Python 3.11 a future submitted as the pool broke may never complete): then only
    those already done; the others are lost with the pool."""
    if refused or not running:
        return [future for future in running if future.done()]
    return wait(list(running), return_when=FIRST_COMPLETED)[0]


def _size(path: str) -> int:
    try:
        return os.stat(path).st_size
    except OSError:
        return 0                           # the worker says why it cannot be read


def _stop(pool) -> None:
    """End the pool now: workers still describing are terminated, then every process is waited for
    (so no worker outlives the run and the pool's semaphores are released, not leaked)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(5)
        if process.is_alive():
            process.kill()
            process.join()
    pool.shutdown(wait=True)


class DaskDescriber:
    """The workers of a Dask distributed scheduler at ``address`` (or an existing ``client``)."""

    def __init__(self, address: str | None = None, client=None):
        try:
            from distributed import Client
        except ImportError:
            raise ValueError('indexing on a Dask cluster needs dask.distributed: pip install "dask[distributed]"') \
                from None
        if client is None:
            try:
                client = Client(address, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise ValueError(f"no Dask scheduler answers at {address} ({exc})") from None
            self._own = True
        else:
            self._own = False
        self.client = client
        self.workers = self.workers_used = max(1, len(client.scheduler_info().get("workers", {})))

    def run(self, paths, parameters: DescriptorParameters):
        from distributed import as_completed

        fields = _fields(parameters)
        paths = list(paths)
        futures = {self.client.submit(describe_on_one_core, path, fields, pure=False): path for path in paths}
        pending = set(futures)
        try:
            for future in as_completed(list(futures)):
                pending.discard(future)
                path = futures[future]
                try:
                    yield future.result()
                except Exception as exc:  # KilledWorker, a lost connection: not the file's fault, the run goes on
                    yield outside_the_file(path, exc, f"failed on the cluster ({type(exc).__name__}: {exc})")
        finally:
            if pending:
                self.client.cancel(list(pending))

    def close(self):
        if self._own:
            self.client.close()
