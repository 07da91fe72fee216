"""How many threads the package runs: its own second core, and the threads of numpy's and scipy's BLAS.

**Our own second core.** numpy's element-wise loops, gathers and sorts and
scipy's sparse tools release the GIL on large arrays, so two such stages run
side by side in threads. The core uses it for two things: the mesh arrays
beside the field and the first steps of the slicing
(:func:`.mesh_build.build_beside`), and the two CSR indices of the band graph
(:func:`.kernels.weak_components`); each has a size below which it stays on
one thread. Python code on a worker would stall the caller (it must wait for the
GIL on every return from numpy), so only numpy-heavy work goes there.
``in_background(fn, *args)`` runs ``fn`` on a shared pool of two worker
threads and returns a :class:`concurrent.futures.Future`; ``.result()`` gives
its value or raises its exception. With ``REEB_ADDON_THREADS=1`` in the
environment (or :func:`set_threads(1)`) everything runs in the calling thread.

**BLAS threads.** OpenBLAS (numpy's and scipy's each load their own copy)
starts one thread per core and splits every product above a small size among
them. The package's dense products are small (ARPACK's Krylov basis of a
~4,000-vertex proxy: ``(p, ~40)`` against ``(~40, k)``): split, they gain
nothing, and when the other core is busy - with our own second thread, another
worker process or another program - each product waits for a thread that is
not running. Measured on 2 cores under load (SH and D2 then on our second thread): ARPACK's last step (the
eigenvectors from the Krylov basis) 160 ms with two BLAS threads against 3 ms
with one, the whole spectrum about twice as slow (docs/BENCHMARKS.md, "Cost of
the fused descriptor"). Environment variables (``OPENBLAS_NUM_THREADS``) are
read when the library loads, which inside Blender has happened before any
add-on runs, so the pools are resized from inside the running process with
``threadpoolctl``:

* :func:`blas_threads_at_most` ``(n)``: a ``with`` block in which every loaded
  BLAS runs at most ``n`` threads; the sizes before are restored when the last
  block open in the process ends (blocks may overlap across threads: the size
  is process-wide, so the smallest asked of the open blocks holds).
* :func:`limit_blas_threads` ``(n)``: the same from now on, for a process
  that is ours alone (a worker of the index's pool).
* :func:`share_of_cores` ``(workers)``: the cores of this machine each of
  ``workers`` processes may use (at least 1): a worker's BLAS and own threads.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
import logging
import os
import threading

__all__ = ["in_background", "set_threads", "own_threads", "blas_threads_at_most", "limit_blas_threads", "share_of_cores",
           "blas_limit_unavailable"]

_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None
_threads = 2 if os.environ.get("REEB_ADDON_THREADS", "").strip() != "1" else 1


def set_threads(n: int) -> None:
    """1 runs every stage in the calling thread; 2 (the default) shares work with worker threads."""
    global _threads
    if n not in (1, 2):
        raise ValueError(f"threads must be 1 or 2, got {n}")
    _threads = n


def own_threads() -> int:
    """The threads the core's stages use now: 1 or 2 (:func:`set_threads`)."""
    return _threads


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


def share_of_cores(workers: int) -> int:
    """The cores each of ``workers`` processes on this machine may use: ``cores // workers``, at least 1."""
    return max(1, (os.cpu_count() or 1) // max(1, workers))


# -- BLAS threads ---------------------------------------------------------------------------------

_blas_lock = threading.Lock()
_blas_controller = None          # threadpoolctl's view of the loaded BLAS libraries, made on first use
_blas_asked: list[int] = []      # the limits of the blocks open now, in any thread
_blas_restore = None             # what ends the limit when the last block closes


def _controller():
    """The BLAS libraries of this process (numpy's and scipy's), found once: a search costs ~10 ms,
    a resize through it 0.1 ms. scipy's BLAS loads with ``scipy.linalg``, imported first so it is seen."""
    global _blas_controller
    if _blas_controller is None:
        import scipy.linalg  # noqa: F401  - loads scipy's own BLAS, so the search finds it
        from threadpoolctl import ThreadpoolController

        _blas_controller = ThreadpoolController().select(user_api="blas")
    return _blas_controller


_blas_unavailable = ""           # why BLAS threads cannot be limited here ("" while they can)


def blas_limit_unavailable() -> str:
    """Why this process cannot limit its BLAS threads ("" when it can): the limits are then no-ops."""
    return _blas_unavailable


def _apply_blas_limit() -> None:
    """Resize every BLAS pool to the smallest open limit, or back to its size before (with the lock held).

    The limit only saves time: where threadpoolctl cannot load or drive this process's BLAS (another
    version on the path, a BLAS it does not know), everything runs on as it is, and
    :func:`blas_limit_unavailable` says why."""
    global _blas_unavailable
    if _blas_unavailable:
        return
    try:
        _resize_blas()
    except Exception as exc:  # noqa: BLE001 - any failure of the optional limit leaves BLAS as it was
        _blas_unavailable = f"{type(exc).__name__}: {exc}"
        logging.getLogger(__name__).warning("BLAS threads are left as they are: %s", _blas_unavailable)


def _resize_blas() -> None:
    global _blas_restore
    controller = _controller()
    from threadpoolctl import OpenBLASController

    # threadpoolctl lets one Python thread at a time resize OpenBLAS's process-wide pool (the first to
    # try, until its own block ends); the blocks here open and close in any thread and hold our lock
    # instead, so none keeps that role past its own resize.
    OpenBLASController.clear_controlling_thread(force=True)
    try:
        if _blas_restore is not None:
            _blas_restore.restore_original_limits()
            _blas_restore = None
        if _blas_asked:
            _blas_restore = controller.limit(limits=min(_blas_asked))
    finally:
        OpenBLASController.clear_controlling_thread(force=True)


@contextmanager
def blas_threads_at_most(n: int):
    """Every loaded BLAS runs at most ``n`` threads inside the block (see the module docstring)."""
    if n < 1:
        raise ValueError(f"BLAS threads must be at least 1, got {n}")
    with _blas_lock:
        _blas_asked.append(int(n))
        _apply_blas_limit()
    try:
        yield
    finally:
        with _blas_lock:
            _blas_asked.remove(int(n))
            _apply_blas_limit()


def limit_blas_threads(n: int) -> None:
    """Every loaded BLAS runs at most ``n`` threads from now on in this process (a worker of ours)."""
    if n < 1:
        raise ValueError(f"BLAS threads must be at least 1, got {n}")
    with _blas_lock:
        _blas_asked.append(int(n))
        _apply_blas_limit()
