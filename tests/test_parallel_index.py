"""Indexing on worker processes and on a Dask cluster: the same bytes as serially, one writer,
a dead worker loses no completed file, a corrupt file is reported with its name."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from file_helpers import write_off
from reeb_addon import shapes
from reeb_addon.library import describers, indexer

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))




@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """Twelve mesh files of different shapes and one corrupt file."""
    root = tmp_path_factory.mktemp("parallel-lib")
    for i in range(12):
        make = (lambda i: shapes.figure(2 + i % 5, 0.1 * (i % 3), spacing=0.09, seed=i)) if i % 4 else \
            (lambda i: shapes.genus_surface(1 + i % 3, spacing=0.09))
        write_off(root / f"shape{i:02d}.off", *make(i))
    (root / "corrupt.off").write_bytes(b"OFF\n3 1 0\n0 0 0\n1 0 \x00\x00 garbage")
    return root


def _index_rows(db):
    with sqlite3.connect(db) as conn:
        return sorted(conn.execute("SELECT path, name, descriptor FROM shapes").fetchall())


def _fresh_copy(library, tmp_path, name):
    out = tmp_path / name
    out.mkdir()
    for f in library.iterdir():
        if not f.name.startswith("."):
            (out / f.name).write_bytes(f.read_bytes())
    return out


def _relative(rows, root):
    return [(os.path.relpath(p, root), n, d) for p, n, d in rows]


def test_process_pool_gives_the_serial_index(library, tmp_path):
    serial_root = _fresh_copy(library, tmp_path, "serial")
    pool_root = _fresh_copy(library, tmp_path, "pool")
    serial = indexer.index_library(str(serial_root))
    pooled = indexer.index_library(str(pool_root), describer=describers.ProcessDescriber(2))
    assert len(serial.indexed) == len(pooled.indexed) == 12
    for report, root in ((serial, serial_root), (pooled, pool_root)):
        assert list(report.failed) == [str(root / "corrupt.off")]
        assert next(iter(report.failed.values())).startswith("corrupt.off: ")
    assert _relative(_index_rows(serial.db_path), serial_root) == _relative(_index_rows(pooled.db_path), pool_root)
    again = indexer.index_library(str(pool_root), describer=describers.ProcessDescriber(2))
    assert again.indexed == [] and again.unchanged == 13          # the corrupt file too: read until it changes


@pytest.mark.parametrize("pause", [0.0, 2.0], ids=["resumed-at-once", "resumed-after-the-pool-broke"])
def test_a_killed_pool_worker_loses_no_completed_file(library, tmp_path, pause):
    # With a pause the pool has marked itself broken before the run asks it for more work (CI met
    # that order by chance: the next submit raised BrokenProcessPool out of the run).
    root = _fresh_copy(library, tmp_path, f"killed-{pause:g}")
    run = indexer.IndexRun(str(root), describer=describers.ProcessDescriber(2))
    steps = run.steps()
    while next(steps).phase != "describing":      # one file written; workers are busy with others
        pass
    import multiprocessing

    children = multiprocessing.active_children()
    assert children
    os.kill(children[-1].pid, signal.SIGKILL)
    time.sleep(pause)
    for _ in steps:
        pass
    report = run.report
    assert report.shapes == 12 and len(report.indexed) == 12, report.failed
    assert list(report.failed) == [str(root / "corrupt.off")]


def test_closing_the_run_after_a_worker_died_leaves_no_worker(library, tmp_path):
    # The pool that replaces a dead one is stopped when the run is closed, as the first one is.
    import multiprocessing

    root = _fresh_copy(library, tmp_path, "closed")
    run = indexer.IndexRun(str(root), describer=describers.ProcessDescriber(2))
    steps = run.steps()
    while next(steps).phase != "describing":
        pass
    first = {child.pid for child in multiprocessing.active_children()}
    os.kill(min(first), signal.SIGKILL)
    time.sleep(1.0)
    for _ in range(20):                          # until the replacing pool's workers are up
        next(steps)
        if {child.pid for child in multiprocessing.active_children()} - first:
            break
    assert {child.pid for child in multiprocessing.active_children()} - first
    steps.close()
    assert multiprocessing.active_children() == []


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("distributed", reason="dask.distributed is installed by tools/test.sh (stages 1, 4, 5)")
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        local = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                             dashboard_address=None)
        client = Client(local)
        yield local, client
        client.close()
        local.close()


def test_dask_cluster_gives_the_serial_index(library, tmp_path, cluster):
    _, client = cluster
    serial_root = _fresh_copy(library, tmp_path, "serial")
    dask_root = _fresh_copy(library, tmp_path, "dask")
    serial = indexer.index_library(str(serial_root))
    on_dask = indexer.index_library(str(dask_root), describer=describers.DaskDescriber(client=client))
    assert len(on_dask.indexed) == 12
    assert list(on_dask.failed) == [str(dask_root / "corrupt.off")]
    assert next(iter(on_dask.failed.values())).startswith("corrupt.off: ")
    assert _relative(_index_rows(serial.db_path), serial_root) == _relative(_index_rows(on_dask.db_path), dask_root)


def test_a_dead_dask_worker_loses_no_completed_file(library, tmp_path, cluster):
    local, client = cluster
    root = _fresh_copy(library, tmp_path, "dask-killed")
    run = indexer.IndexRun(str(root), describer=describers.DaskDescriber(client=client))
    steps = run.steps()
    while next(steps).phase != "describing":
        pass
    pids = client.run(os.getpid)                  # {worker address: pid}
    os.kill(next(iter(pids.values())), signal.SIGKILL)
    for _ in steps:
        pass
    report = run.report
    assert report.shapes == 12 and len(report.indexed) == 12, report.failed
    client.wait_for_workers(2, timeout=60)        # the nanny restarts the worker for the next test


def test_cli_jobs_and_dask_options(library, tmp_path, cluster):
    local, _ = cluster
    root = _fresh_copy(library, tmp_path, "cli")
    env = {**os.environ, "PYTHONPATH": ROOT}
    run = subprocess.run([sys.executable, "-m", "reeb_addon", "index", str(root), "--jobs", "2"], cwd=ROOT,
                         capture_output=True, text=True, timeout=600, env=env)
    assert run.returncode == 0, run.stderr
    assert "on 2 worker(s)" in run.stderr and "files/s" in run.stderr and "12 shapes" in run.stdout
    (root / "extra.off").write_bytes((root / "shape01.off").read_bytes())
    run = subprocess.run([sys.executable, "-m", "reeb_addon", "index", str(root), "--dask", local.scheduler_address],
                         cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)
    assert run.returncode == 0, run.stderr
    assert "13 shapes" in run.stdout and "1 file(s) indexed" in run.stdout
    bad = subprocess.run([sys.executable, "-m", "reeb_addon", "index", str(root), "--dask", "tcp://127.0.0.1:1"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120, env=env)
    assert bad.returncode == 1 and "no Dask scheduler answers" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.blender
def test_workers_of_a_process_that_imported_bpy_read_blend_files(tmp_path):
    """Spawned workers inherit the parent's path, Blender's script folders included: they still read .blend."""
    import bpy

    from reeb_addon.blender.mesh_io import new_mesh_object

    for i in range(4):
        bpy.ops.wm.read_homefile(use_empty=True)
        ob = new_mesh_object(f"asset{i}", *shapes.figure(3 + i, 0.2, spacing=0.1, seed=i))
        ob.asset_mark()
        bpy.data.libraries.write(str(tmp_path / f"a{i}.blend"), {ob}, fake_user=True)
    bpy.ops.wm.read_homefile(use_empty=True)
    report = indexer.index_library(str(tmp_path), describer=describers.ProcessDescriber(2))
    assert not report.failed and report.shapes == 4


def _blas_threads():
    from threadpoolctl import threadpool_info

    return sorted(pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas")


def describe_and_count_threads(path, fields):
    """A pool worker's work: the real describe, then the BLAS pools and own threads this worker runs."""
    from reeb_addon.core.mesh import threads

    result = describers.describe_file(path, fields)
    result.detail = json.dumps({"blas": _blas_threads(), "own": threads.own_threads(), "pid": os.getpid()})
    return result


class CountingPool(describers.ProcessDescriber):
    work = staticmethod(describe_and_count_threads)


def test_pool_workers_run_no_more_blas_threads_than_their_share(library):
    from reeb_addon.core.mesh import threads
    from reeb_addon.core.parameters import DescriptorParameters

    before = _blas_threads()
    paths = sorted(str(p) for p in library.iterdir() if p.name.startswith("shape"))[:6]
    results = list(CountingPool(2).run(paths, DescriptorParameters()))
    seen = [json.loads(r.detail) for r in results]
    assert all(r.error is None for r in results) and len({s["pid"] for s in seen}) == 2
    share = threads.share_of_cores(2)
    assert all(s["blas"] and max(s["blas"]) <= share for s in seen), seen
    assert all(s["own"] == (2 if share >= 2 else 1) for s in seen), seen
    assert _blas_threads() == before and threads.own_threads() == 2     # this process keeps its own


def describe_on_dask_and_count_threads(path, fields):
    """A Dask task: BLAS raised to two threads first (as a worker without Dask's own limit runs), then
    the real task, noting the BLAS pools while it describes and after it."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(2, user_api="blas")
    inside, real = [], describers.describe_file

    def noting(p, f):
        inside.extend(_blas_threads())
        return real(p, f)

    describers.describe_file = noting
    try:
        result = describers.describe_on_one_core(path, fields)
    finally:
        describers.describe_file = real
    return result.error, inside, _blas_threads()


def test_dask_tasks_describe_with_one_blas_thread_and_restore_the_worker(library, cluster):
    from reeb_addon.core.parameters import DescriptorParameters
    from reeb_addon.library.describers import _fields

    _, client = cluster
    path = str(library / "shape01.off")
    error, inside, after = client.submit(describe_on_dask_and_count_threads, path, _fields(DescriptorParameters()),
                                         pure=False).result()
    assert error is None and inside and max(inside) == 1 and min(after) == 2, (inside, after)


def test_blas_limit_blocks_nest_across_threads_and_restore():
    import threading

    from reeb_addon.core.mesh.threads import blas_threads_at_most

    from threadpoolctl import threadpool_limits

    with threadpool_limits(2, user_api="blas"):
        entered, leave = threading.Event(), threading.Event()

        def other_thread():
            with blas_threads_at_most(1):
                entered.set()
                leave.wait(10)

        worker = threading.Thread(target=other_thread)
        with blas_threads_at_most(2):
            assert max(_blas_threads()) == 2
            worker.start()
            entered.wait(10)
            assert max(_blas_threads()) == 1          # the smallest open limit holds
        assert max(_blas_threads()) == 1              # the other thread's block is still open
        leave.set()
        worker.join()
        assert min(_blas_threads()) == 2              # the last block closed: as before
    with pytest.raises(ValueError, match="at least 1"):
        with blas_threads_at_most(0):
            pass


def test_a_blas_limit_that_cannot_be_set_leaves_describing_as_it_was(monkeypatch):
    # Another threadpoolctl on the path, or a BLAS it does not know: the limit is skipped, with the reason.
    from reeb_addon.core import describe
    from reeb_addon.core.mesh import threads

    def cannot():
        raise ImportError("no threadpoolctl here")

    monkeypatch.setattr(threads, "_controller", cannot)
    monkeypatch.setattr(threads, "_blas_unavailable", "")
    with threads.blas_threads_at_most(1):
        pass
    assert "no threadpoolctl here" in threads.blas_limit_unavailable()
    d = describe(*shapes.figure(3, 0.0, spacing=0.1, seed=1))
    assert d.channels is not None and np.isfinite(d.channels.spectrum).any()
