"""First index of a library, serial against worker processes against a local Dask cluster, same run.

    .venv/bin/python bench/perf_index.py [--files 240] [--blend 24]

Makes a library of ``--files`` mesh files (OBJ, PLY, STL and OFF, generated
shapes of 5-12k vertices) plus ``--blend`` .blend files of one marked asset
each, then times a first index of a fresh copy three ways: serially,
``--jobs 2`` (two worker processes), and on a ``dask.distributed``
LocalCluster of 2 single-threaded worker processes on 127.0.0.1 that the bench
starts itself (its start-up is not timed; a cluster is already running when
the CLI is given ``--dask``). It checks the three indexes hold the same
descriptor bytes, then times re-indexing the unchanged library with each.
Targets: ``--jobs 2`` >= 1.6x serial and Dask >= 1.4x serial on 2 cores;
re-indexing <= 1 s per 1,000 files.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sqlite3
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from reeb_addon import shapes  # noqa: E402
from reeb_addon.library import describers, indexer  # noqa: E402


def _mesh_files(root, n, rng):
    import trimesh

    kinds = ("obj", "ply", "stl", "off")
    for i in range(n):
        pick = i % 6
        if pick < 4:
            v, t = shapes.figure(2 + i % 5, rng.uniform(0, 0.8), spacing=0.065, seed=i, articulation=0.8)
        elif pick == 4:
            v, t = shapes.genus_surface(1 + i % 3, spacing=0.07)
        else:
            v, t = shapes.hand(5, 0.3, rng.uniform(0, 0.5), spacing=0.045, seed=i)
        kind = kinds[i % 4]
        trimesh.Trimesh(v, t, process=False).export(os.path.join(root, f"shape{i:04d}.{kind}"))


def _blend_files(root, n, rng):
    import bpy

    from reeb_addon.blender.mesh_io import new_mesh_object

    for i in range(n):
        bpy.ops.wm.read_homefile(use_empty=True)
        v, t = shapes.figure(3 + i % 4, rng.uniform(0, 0.8), spacing=0.065, seed=1000 + i)
        ob = new_mesh_object(f"asset{i}", v, t)
        ob.asset_mark()
        bpy.data.libraries.write(os.path.join(root, f"asset{i:03d}.blend"), {ob}, fake_user=True)


def _rows(db, root):
    with sqlite3.connect(db) as conn:
        return sorted((os.path.relpath(p, root), n, d) for p, n, d in
                      conn.execute("SELECT path, name, descriptor FROM shapes"))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--files", type=int, default=240)
    ap.add_argument("--blend", type=int, default=24)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as work:
        source = os.path.join(work, "library")
        os.makedirs(source)
        t0 = time.perf_counter()
        _mesh_files(source, args.files, rng)
        if args.blend:
            _blend_files(source, args.blend, rng)
        n_files = len(os.listdir(source))
        print(f"{n_files} files made in {time.perf_counter() - t0:.0f} s; {os.cpu_count()} cpus")

        import dask
        from distributed import Client, LocalCluster

        dask.config.set({"distributed.scheduler.allowed-failures": 1})
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
        client = Client(cluster)
        ways = {"serial": describers.SerialDescriber(), "--jobs 2": describers.ProcessDescriber(2),
                "Dask, 2 workers": describers.DaskDescriber(client=client)}
        times, again, rows = {}, {}, {}
        for name, describer in ways.items():
            root = os.path.join(work, name.replace(" ", "_").replace(",", ""))
            shutil.copytree(source, root)
            t0 = time.perf_counter()
            report = indexer.index_library(root, describer=describer)
            times[name] = time.perf_counter() - t0
            assert len(report.indexed) == n_files and not report.failed, report.failed
            t0 = time.perf_counter()
            second = indexer.index_library(root, describer=describer)
            again[name] = time.perf_counter() - t0
            assert second.unchanged == n_files
            rows[name] = _rows(report.db_path, root)
        client.close()
        cluster.close()
    same = rows["serial"] == rows["--jobs 2"] == rows["Dask, 2 workers"]
    print(f"same descriptor bytes in all three indexes: {same}")
    print("| describer | first index s | files/s | speed-up | target | re-index ms | per 1,000 files | target |")
    print("|---|--:|--:|--:|---|--:|--:|---|")
    targets = {"serial": None, "--jobs 2": 1.6, "Dask, 2 workers": 1.4}
    for name in ways:
        speedup = times["serial"] / times[name]
        target = targets[name]
        verdict = "" if target is None else ("ok" if speedup >= target else f"under {target}x")
        per_1000 = again[name] * 1000 / n_files
        print(f"| {name} | {times[name]:.1f} | {n_files / times[name]:.1f} | {speedup:.2f} | {verdict} | "
              f"{1000 * again[name]:.1f} | {per_1000:.2f} s | {'ok' if per_1000 <= 1.0 else 'over 1 s'} |")


if __name__ == "__main__":
    main()
