"""Robustness of the skeleton on real meshes (Debian's libcgal-demo data) and generated ones.

    .venv-bench/bin/python bench/robustness.py

Per mesh: its genus (V - E + F, closed meshes), the skeleton's loops and
endpoints, and the share of perturbed copies whose skeleton keeps the
endpoint count within +-1 *and* the loop count: 10 random rotations with
scales 1e-2..1e2, noise (Section 5.1: σ = 0.05, 0.1, 0.2, 0.35 mean edge
lengths, 3 seeds each), decimation with Blender's Decimate modifier to 1/2,
1/4 and 1/16 of the faces; and the rank of the original when a rotated,
scaled, noisy copy queries all meshes (1 = found first), for both methods.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import real_meshes  # noqa: E402
from reeb_addon import shapes  # noqa: E402
from reeb_addon.core import analyse, describe, rank  # noqa: E402


def genus(v, t):
    e = np.unique(np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1), axis=0,
                  return_counts=True)
    closed = (e[1] == 2).all()
    chi = len(np.unique(t)) - len(e[0]) + len(t)
    return (2 - chi) // 2 if closed else None


def decimated(v, t, ratio):
    import bpy

    from reeb_addon.blender.mesh_io import read_object

    me = bpy.data.meshes.new("m")
    me.from_pydata(v.tolist(), [], t.tolist())
    ob = bpy.data.objects.new("m", me)
    bpy.context.scene.collection.objects.link(ob)
    mod = ob.modifiers.new("d", "DECIMATE")
    mod.ratio = ratio
    data = read_object(ob, use_modifiers=True)
    bpy.data.objects.remove(ob)
    bpy.data.meshes.remove(me)
    return data.vertices, data.triangles


def keeps(a, ref):
    return abs(a.descriptor.n_endpoints - ref.descriptor.n_endpoints) <= 1 and a.skeleton.n_loops == ref.skeleton.n_loops


def main():
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    meshes = dict(real_meshes.load())
    for name, (v, t) in {"gen: figure-5": shapes.figure(5, 0.4, spacing=0.05),
                         "gen: hand": shapes.hand(5, 0.3, 0.2, spacing=0.03),
                         "gen: double torus": shapes.genus_surface(2, spacing=0.04)}.items():
        meshes[name] = (v, t)
    rng = np.random.default_rng(0)
    print("| mesh | vertices | genus | loops | endpoints | rotation+scale | noise | decimation | self-rank paper | self-rank optimal |")
    print("|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
    library = {name: describe(v, t) for name, (v, t) in meshes.items()}
    names = list(library)
    totals = np.zeros(3)
    n_tests = np.zeros(3)
    for name, (v, t) in meshes.items():
        ref = analyse(v, t, channels=False)
        rot = [keeps(analyse(shapes.random_similarity(v, rng, (1e-2, 1e2)), t, channels=False), ref) for _ in range(10)]
        noise = [keeps(analyse(shapes.add_noise(v, t, s, rng), t, channels=False), ref) for s in (0.05, 0.1, 0.2, 0.35)
                 for _ in range(3)]
        dec = []
        for r in (0.5, 0.25, 0.0625):
            dv, dt = decimated(v, t, r)
            try:
                dec.append(keeps(analyse(dv, dt, channels=False), ref))
            except ValueError:
                dec.append(False)
        q = describe(shapes.add_noise(shapes.random_similarity(v, rng, (0.1, 10)), t, 0.1, rng), t)
        ranks = []
        for method in ("paper", "optimal"):
            order = [names[p] for p, *_ in rank(q, [library[n] for n in names], method, top_k=len(names))]
            ranks.append(order.index(name) + 1)
        g = genus(v, t)
        for k, res in enumerate((rot, noise, dec)):
            totals[k] += sum(res)
            n_tests[k] += len(res)
        print(f"| {name} | {len(v):,} | {'open' if g is None else g} | {ref.skeleton.n_loops} | "
              f"{ref.descriptor.n_endpoints} | {np.mean(rot):.0%} | {np.mean(noise):.0%} | {np.mean(dec):.0%} | "
              f"{ranks[0]} | {ranks[1]} |")
        sys.stdout.flush()
    print(f"| **all** | | | | | {totals[0] / n_tests[0]:.0%} | {totals[1] / n_tests[1]:.0%} | "
          f"{totals[2] / n_tests[2]:.0%} | | |")


if __name__ == "__main__":
    main()
