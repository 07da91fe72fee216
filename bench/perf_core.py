"""Speed and memory of the core pipeline, against a floor measured in the same run.

    .venv/bin/python bench/perf_core.py [--sizes 10000 50000 100000 1000000] [--repeat 5] [--shuffled] [--threads 1]

For a torus and a genus-2 surface at each size it prints the warm time of each
stage (field, skeleton, pruning, features; best of ``--repeat``), the total,
the peak memory of one run (tracemalloc, numpy's allocations included), and
the ratio of the total to the *floor*: one numpy pass over the vertices and
the triangle edges plus one ``scipy.sparse.csgraph.connected_components``
over the whole mesh, which any method that finds connected parts of level
bands must at least do. The last two columns give the same floor with the
pipeline's own components call (``weak_components``, twice as fast as the
public one) and the ratio to that.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from sized_meshes import genus2_of, torus_of  # noqa: E402
from reeb_addon.core import analyse  # noqa: E402
from reeb_addon.core.mesh.kernels import weak_components  # noqa: E402
from reeb_addon.core.mesh.threads import set_threads  # noqa: E402

TARGETS = {1_000_000: 0.25, 50_000: 0.020}


def _public_components(m, u, w):
    g = sp.csr_matrix((np.ones(len(u), np.int8), (u, w)), shape=(m, m))
    connected_components(g, directed=True, connection="weak")


def _own_components(m, u, w):
    # On a closed, consistently oriented mesh every half-edge lies on its triangle's cycle.
    weak_components(m, u, w, returns=True)


def floor_time(v, tri, repeat, components=_public_components):
    """Best time of one pass over the vertices and the half-edges plus one components call.

    ``components=_own_components`` times the same floor done with the pipeline's
    components call (``weak_components``) instead of scipy's public one.
    """
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = np.einsum("ij,ij->i", v, v)                   # one pass over the vertices
        u = tri.ravel()
        w = np.stack([tri[:, 1], tri[:, 2], tri[:, 0]], 1).ravel()  # and over the edges
        components(len(v), u, w)
        best = min(best, time.perf_counter() - t0)
        del r
    return best


def run(name, v, tri, repeat):
    tri = tri.astype(np.int32)
    analyse(v, tri, channels=False)  # warm-up
    best = None
    for _ in range(repeat):
        t = analyse(v, tri, channels=False).timings
        if best is None or t["total"] < best["total"]:
            best = t
    tracemalloc.start()
    a = analyse(v, tri, channels=False)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    fl = floor_time(v, tri, repeat)
    own = floor_time(v, tri, repeat, _own_components)
    ms = {k: 1000 * x for k, x in best.items()}
    # The generated meshes land near the requested sizes (1,013,512 for "1M"): match within 5 %.
    target = next((t for n, t in TARGETS.items() if abs(len(v) - n) <= 0.05 * n), None)
    verdict = ""
    if target is not None:
        verdict = "ok" if best["total"] <= target else f"over {1000 * target:.0f} ms"
    print(f"| {name:8s} | {len(v):>9,d} | {ms['field']:7.1f} | {ms['skeleton']:8.1f} | {ms['pruning']:6.2f} | "
          f"{ms['features']:6.2f} | {ms['total']:8.1f} | {1000 * fl:7.1f} | {best['total'] / fl:5.2f} | "
          f"{peak / 2**20:7.0f} | {a.skeleton.n_loops} | {verdict} | {1000 * own:7.1f} | {best['total'] / own:5.2f} |")
    sys.stdout.flush()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 50_000, 100_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, choices=(1, 2), default=2,
                    help="1 keeps the pipeline on one thread (default: field and mesh arrays side by side)")
    ap.add_argument("--shuffled", action="store_true",
                    help="add a torus whose triangles are listed in random order, as in many real files")
    args = ap.parse_args()
    set_threads(args.threads)
    print(f"numpy {np.__version__}, {os.cpu_count()} cpus, {args.threads} thread(s); times in ms (best of {args.repeat}), peak memory in MiB")
    print("| shape    |  vertices | field   | skeleton | prune  | feats  | total    | floor   | ratio | peak MiB | loops | target "
          "| floor, own CC | ratio |")
    print("|----------|----------:|--------:|---------:|-------:|-------:|---------:|--------:|------:|--------:|------:|--------"
          "|--------:|------:|")
    for n in args.sizes:
        run("torus", *torus_of(n), args.repeat)
        run("genus-2", *genus2_of(n), args.repeat)
        if args.shuffled:
            v, t = torus_of(n)
            run("shuffled", v, t[np.random.default_rng(0).permutation(len(t))], args.repeat)


if __name__ == "__main__":
    main()
