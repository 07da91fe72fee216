"""First index of a library, serial against worker processes against a local Dask cluster, same run.

    .venv/bin/python bench/perf_index.py [--real 60 | --files 240 --blend 24] [--rounds 2]

The library: ``--real N`` (the default, N = 60) OBJ files of the CGAL demo meshes
(bench/real_meshes.py: every mesh of 1,000 vertices or more, 54 of them, from
1k to 44k vertices, taken in name order and again from the start), or with
``--files``/``--blend`` generated shapes of 5-12k vertices as OBJ/PLY/STL/OFF
plus .blend files of one marked asset each. It times a first index of a fresh
copy with ``reeb-addon index LIB --jobs 1`` and ``--jobs 2``, each a new
process as a user runs it (imports and worker start-up included), ``--rounds``
times alternating, best of each; then in this process serially, with
``ProcessDescriber(2)`` and on a ``dask.distributed`` LocalCluster of 2
single-threaded worker processes on 127.0.0.1 that the bench starts itself
(its start-up is not timed). It checks the indexes hold the same descriptor
bytes, then times re-indexing the unchanged library with each. BLAS threads
are the machine's defaults (set nothing in the environment). Targets on 2
cores: ``--jobs 2`` >= 1.6x ``--jobs 1`` (the command) and >= 1.6x serial
(in-process), Dask >= 1.4x serial; re-indexing <= 1 s per 1,000 files.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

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


def _real_mesh_files(root, n):
    """``n`` OBJ files of the CGAL demo meshes of 1,000 vertices or more, in name order, cycled."""
    import glob

    import trimesh

    import real_meshes
    from reeb_addon.library.mesh_files import read_mesh_file

    meshes = []
    for path in sorted(glob.glob(os.path.join(real_meshes._fetch(), "*.off"))):
        try:
            v, t = read_mesh_file(path)
        except ValueError:
            continue
        if len(v) >= 1000:
            meshes.append((os.path.basename(path)[:-4], v, t))
    for i in range(n):
        name, v, t = meshes[i % len(meshes)]
        trimesh.Trimesh(v, t, process=False).export(os.path.join(root, f"{i:03d}_{name}.obj"))
    return len(meshes)


def _command_seconds(source, work, jobs, k):
    """Wall seconds of ``reeb-addon index`` on a fresh copy of ``source`` with ``--jobs jobs``, a new process."""
    root = os.path.join(work, f"cli-{jobs}-{k}")
    shutil.copytree(source, root)
    env = {key: v for key, v in os.environ.items() if key != "PYTHONPATH"} | {"PYTHONPATH": ROOT}
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "reeb_addon", "index", root, "--jobs", str(jobs),
                    "--index", os.path.join(work, f"cli-{jobs}-{k}.reeb_index.sqlite")],
                   check=True, cwd=work, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seconds = time.perf_counter() - t0
    shutil.rmtree(root)
    return seconds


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
    ap.add_argument("--real", type=int, default=60, help="OBJ files of the CGAL meshes (0: generated shapes)")
    ap.add_argument("--files", type=int, default=240, help="generated mesh files, with --real 0")
    ap.add_argument("--blend", type=int, default=24, help="generated .blend files, with --real 0")
    ap.add_argument("--rounds", type=int, default=2, help="alternating runs of each command")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as work:
        source = os.path.join(work, "library")
        os.makedirs(source)
        t0 = time.perf_counter()
        if args.real:
            kinds = _real_mesh_files(source, args.real)
            what = f"OBJ files of {kinds} CGAL meshes"
        else:
            _mesh_files(source, args.files, rng)
            if args.blend:
                _blend_files(source, args.blend, rng)
            what = "generated files"
        n_files = len(os.listdir(source))
        print(f"{n_files} {what} made in {time.perf_counter() - t0:.0f} s; {os.cpu_count()} cpus; "
              f"load average at the start {os.getloadavg()[0]:.1f}")

        command = {1: [], 2: []}
        for k in range(args.rounds):
            for jobs in (1, 2):
                command[jobs].append(_command_seconds(source, work, jobs, k))
        print("| command | first index s (best) | all runs s | speed-up | target |")
        print("|---|--:|---|--:|---|")
        for jobs in (1, 2):
            speedup = min(command[1]) / min(command[jobs])
            verdict = "" if jobs == 1 else ("ok" if speedup >= 1.6 else "under 1.6x")
            print(f"| `reeb-addon index --jobs {jobs}` | {min(command[jobs]):.1f} | "
                  f"{', '.join(f'{x:.1f}' for x in command[jobs])} | {speedup:.2f} | {verdict} |")
        sys.stdout.flush()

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
    print(f"in this process, load average at the end {os.getloadavg()[0]:.1f}:")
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
