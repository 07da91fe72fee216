"""A second core for the stages that do not depend on each other.

numpy's element-wise loops, gathers and sorts and scipy's sparse tools release
the GIL on large arrays, so two such stages run side by side in threads. The
core uses it for two things: the mesh arrays beside the field and the first
steps of the slicing (:func:`.mesh_build.build_beside`), and the two
CSR indices of the band graph (:func:`.kernels.weak_components`); each has a
size below which it stays on one thread. Python code on a worker would stall
the caller (it must wait for the GIL on every return from numpy), so only
numpy-heavy work goes there.

``in_background(fn, *args)`` runs ``fn`` on a shared pool of two worker
threads (one can finish the triangle areas while the other sorts half of a
band graph) and returns a :class:`concurrent.futures.Future`; ``.result()``
gives its value or raises its exception. With ``REEB_ADDON_THREADS=1`` in the
environment (or :func:`set_threads(1)`) everything runs in the calling thread.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
import os
import threading

__all__ = ["in_background", "set_threads"]

_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None
_threads = 2 if os.environ.get("REEB_ADDON_THREADS", "").strip() != "1" else 1


def set_threads(n: int) -> None:
    """1 runs every stage in the calling thread; 2 (the default) shares work with worker threads."""
    global _threads
    if n not in (1, 2):
        raise ValueError(f"threads must be 1 or 2, got {n}")
    _threads = n


def in_background(fn, *args) -> Future:
    """``fn(*args)`` on the worker thread (or right here with one thread), as a Future."""
    if _threads == 1:
        done = Future()
        try:
            done.set_result(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller by .result()
            done.set_exception(exc)
        return done
    global _pool
    with _lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=2, thread_name_prefix="reeb_addon")
    return _pool.submit(fn, *args)
