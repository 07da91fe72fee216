"""Our skeleton against peers on the same meshes, in the bench's own environment (.venv-bench).

    .venv-bench/bin/python bench/peers.py [--sizes 10000 50000 100000 1000000] [--limit 120]

Peers: VTK's ``vtkPolyDataToReebGraphFilter`` (given our field as point
scalars, so both build a Reeb graph of the same function) and skeletor's
wavefront skeleton (``skeletor.skeletonize.by_wavefront``, waves=1). Each run
is a separate process with a time limit; a crash, a time-out or running out
of memory is printed as such. Times are wall-clock seconds of the
skeletonisation call alone (mesh already in memory), best of 3 for ours.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, ".."))

_WORKER = r"""
import json, sys, time, numpy as np
sys.path.insert(0, ROOT)
d = np.load(PATH)
v, t = d["v"], d["t"]
if WHO == "ours":
    from reeb_addon.core import analyse
    analyse(v, t, channels=False)
    best = min(analyse(v, t, channels=False).timings["total"] for _ in range(3))
    a = analyse(v, t, channels=False)
    print(json.dumps({"seconds": best, "nodes": int(a.skeleton.n_nodes), "loops": int(a.skeleton.n_loops)}))
elif WHO == "vtk":
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
    from reeb_addon.core import mixture_distance
    pts = vtk.vtkPoints(); pts.SetData(numpy_to_vtk(v.astype(np.float64), deep=True))
    cells = np.hstack([np.full((len(t), 1), 3), t]).astype(np.int64).ravel()
    ca = vtk.vtkCellArray(); ca.SetCells(len(t), numpy_to_vtkIdTypeArray(cells, deep=True))
    poly = vtk.vtkPolyData(); poly.SetPoints(pts); poly.SetPolys(ca)
    f = numpy_to_vtk(mixture_distance(v).values, deep=True); f.SetName("field")
    poly.GetPointData().SetScalars(f)
    flt = vtk.vtkPolyDataToReebGraphFilter(); flt.SetInputData(poly)
    t0 = time.perf_counter(); flt.Update(); dt = time.perf_counter() - t0
    g = flt.GetOutput()
    print(json.dumps({"seconds": dt, "nodes": int(g.GetNumberOfVertices()), "edges": int(g.GetNumberOfEdges())}))
elif WHO == "skeletor":
    import trimesh, skeletor as sk
    mesh = trimesh.Trimesh(v, t, process=False)
    t0 = time.perf_counter(); s = sk.skeletonize.by_wavefront(mesh, waves=1, step_size=1, progress=False)
    dt = time.perf_counter() - t0
    print(json.dumps({"seconds": dt, "nodes": int(len(s.vertices))}))
"""


def run(who, path, limit):
    code = _WORKER.replace("ROOT", repr(os.path.join(HERE, ".."))).replace("PATH", repr(path)).replace(
        "WHO", repr(who))
    t0 = time.perf_counter()
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=limit)
    except subprocess.TimeoutExpired:
        return f"time-out (> {limit} s)"
    if out.returncode != 0:
        if out.returncode in (-9, 137) or "MemoryError" in out.stderr:
            return "out of memory"
        last = (out.stderr.strip().splitlines() or ["?"])[-1][:60]
        return f"failed ({out.returncode}: {last})"
    try:
        return json.loads(out.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return f"no result ({time.perf_counter() - t0:.0f} s)"


def main():
    from reeb_addon import shapes
    from sized_meshes import genus2_of, torus_of

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 50_000, 100_000, 1_000_000])
    ap.add_argument("--limit", type=float, default=120.0, help="seconds allowed per peer run")
    args = ap.parse_args()
    print("| mesh | vertices | ours s | VTK Reeb graph s | ratio | skeletor wavefront s | ratio |")
    print("|---|--:|--:|--:|--:|--:|--:|")
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            for name, make in (("torus", torus_of), ("genus-2", genus2_of)):
                v, t = make(n)
                path = os.path.join(tmp, f"{name}-{n}.npz")
                np.savez(path, v=v, t=t.astype(np.int64))
                res = {who: run(who, path, args.limit) for who in ("ours", "vtk", "skeletor")}
                ours = res["ours"]["seconds"] if isinstance(res["ours"], dict) else None

                def cell(r):
                    if isinstance(r, dict):
                        ratio = f"{r['seconds'] / ours:.0f}x" if ours else ""
                        return f"{r['seconds']:.3f} | {ratio}"
                    return f"{r} | "

                o = res["ours"]
                ours_cell = f"{o['seconds']:.3f}" if isinstance(o, dict) else str(o)
                print(f"| {name} | {len(v):,} | {ours_cell} | {cell(res['vtk'])} | {cell(res['skeletor'])} |")
                sys.stdout.flush()
    del shapes


if __name__ == "__main__":
    main()
