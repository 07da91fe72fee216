"""The core of another commit against the working tree, in one process, alternating.

    .venv/bin/python bench/ab_core.py REV [--mesh torus|genus-2|shuffled] [--size 1000000] [--repeat 7] [--fused]

Checks REV out into a temporary git worktree, imports both versions of
``reeb_addon`` side by side and times ``analyse`` on the same mesh, one
version after the other, ``--repeat`` times; prints the best stage times of
each and the ratio. Alternating in one process keeps both under the same
machine load, which on a shared machine swings far more than most changes.
Both must give the same skeleton (checked). With ``--fused`` both describe with every
channel (``analyse(..., channels=True)``), the fused distance between the two
versions' descriptors is printed beside the ratio, and so are the best times of
the spectrum proxy's two costliest steps in each version's code: the triangle
order (``weld.geometric_order``) and QEM (``fast_simplification.simplify``) on
that order. The worktree is removed after.
"""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


def load(path):
    for name in [k for k in sys.modules if k == "reeb_addon" or k.startswith("reeb_addon.")]:
        del sys.modules[name]
    sys.path.insert(0, path)
    try:
        return importlib.import_module("reeb_addon.core"), importlib.import_module("reeb_addon.shapes")
    finally:
        sys.path.pop(0)


def mesh(shapes, kind, n):
    if kind == "genus-2":
        probe = 0.06
        v, _ = shapes.genus_surface(2, spacing=probe)
        return shapes.genus_surface(2, spacing=probe * np.sqrt(len(v) / n))
    k = int(round(np.sqrt(n)))
    v, t = shapes.torus(1.0, 0.35, k, k)
    if kind == "shuffled":
        t = t[np.random.default_rng(0).permutation(len(t))]
    return v, t


def qem_steps(core, v, t, repeat):
    """Best (order, QEM) seconds of the proxy's decimation of (v, t) in ``core``'s triangle order."""
    import fast_simplification

    lo = np.array([v[:, i].min() for i in range(3)])
    u = (v - lo) / float((np.array([v[:, i].max() for i in range(3)]) - lo).max())
    faces = int(round(len(t) * core.descriptors.spectrum.PROXY_VERTICES / len(v)))
    best = [np.inf, np.inf]
    for _ in range(repeat):
        t0 = time.perf_counter()
        ordered = core.mesh.weld.geometric_order(u, t)[0]
        t1 = time.perf_counter()
        fast_simplification.simplify(u, ordered, target_count=faces)
        t2 = time.perf_counter()
        best = [min(best[0], t1 - t0), min(best[1], t2 - t1)]
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("rev", help="the commit to compare with (e.g. HEAD~3)")
    ap.add_argument("--mesh", choices=("torus", "genus-2", "shuffled"), default="torus")
    ap.add_argument("--size", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--fused", action="store_true", help="time the fused descriptor (every channel)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tree = os.path.join(tmp, "tree")
        subprocess.run(["git", "-C", ROOT, "worktree", "add", "--detach", "-q", tree, args.rev], check=True)
        try:
            old, _ = load(tree)
            new, shapes = load(ROOT)
            v, t = mesh(shapes, args.mesh, args.size)
            t = t.astype(np.int32)
            best = {"old": None, "new": None}
            for _ in range(args.repeat):
                for name, core in (("old", old), ("new", new)):
                    timings = core.analyse(v, t, channels=args.fused).timings
                    if best[name] is None or timings["total"] < best[name]["total"]:
                        best[name] = timings
            a, b = old.analyse(v, t, channels=args.fused), new.analyse(v, t, channels=args.fused)
            same = (np.array_equal(a.skeleton.edges, b.skeleton.edges)
                    and np.allclose(a.descriptor.features, b.descriptor.features, rtol=1e-9, atol=1e-12))
            fused = new.dissimilarity(a.descriptor, b.descriptor, "fused") if args.fused else None
            steps = {}
            if args.fused:
                for _ in range(2):                   # alternating, as above
                    for name, core in (("old", old), ("new", new)):
                        steps[name] = qem_steps(core, v, t, (args.repeat + 1) // 2)
        finally:
            subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", tree], check=False)
    print(f"{args.mesh}, {len(v):,} vertices, best of {args.repeat} each (ms):")
    for name in ("old", "new"):
        print(f"  {name} ({args.rev if name == 'old' else 'working tree'}): "
              + ", ".join(f"{k} {1000 * x:.1f}" for k, x in best[name].items()))
    print(f"  new / old = {best['new']['total'] / best['old']['total']:.3f}; same skeleton: {same}"
          + (f"; fused D between the versions' descriptors: {fused:.4f}" if fused is not None else ""))
    for name, (order, qem) in steps.items():
        print(f"  {name}: QEM's triangle order {1000 * order:.1f}, QEM {1000 * qem:.1f}")
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
