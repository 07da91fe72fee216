"""How cleanly a rig's limbs bend: our rig's weights against Blender's own Automatic Weights, one run.

``.venv/bin/python bench/rig_bend.py [--meshes man camel ...] [--figures 3 4 6] [--sized 50000 200000]
[--size 2] [--limbs]``

Each mesh (the bench's ten real meshes, Debian's libcgal-demo, and generated figures
``reeb_addon.shapes.figure``, and figure 4 at ``--sized`` vertex counts, where our heat runs on a proxy) is scaled to 2 units (its largest extent) and rigged by
``api.build_armature(weights="AUTO")``. A second copy of the mesh gets Blender's own *Ctrl+P ▸ With
Automatic Weights* (``parent_set(type="ARMATURE_AUTO")``) on a copy of the same bones. Then each limb
chain in turn is turned 60° at its first bone (about the bone's own x axis, the same in both), and on
both meshes every edge's length (and on a third copy rigged with ``weights="HEAT"``, our own bone heat,
``core/rig/heat.py``, the "own" columns) is compared with its rest length: an edge *stretched* past 2× or below
0.5× is counted, and the worst stretch max(r, 1/r) kept. Printed per mesh: the sums over its limbs, the
worst over them, and on how many limbs ours is at most Blender's on both counts, with each weighting's
time (ours: the whole build, bones and weights; Blender's: its operator alone) and their ratio; the
own heat's counts, on how many limbs it is at most Blender's on both, and its whole build's time.
``--size`` scales every mesh to that many units instead of 2; ``--limbs`` prints a row per limb too;
``--own-no-limit`` runs our heat without Blender's weight limit.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, ".."))

REAL = ("man", "armadillo", "camel", "cow", "elephant", "dino", "hand", "bear", "pig", "elk")
TURN = 60.0
SIZE = 2.0


def scaled(v):
    v = np.asarray(v, np.float64)
    return (v - 0.5 * (v.min(0) + v.max(0))) * (SIZE / np.ptp(v, axis=0).max())


def edges_of(triangles):
    e = np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0)


def stretch(rest, bent, edges):
    """(E,) max(r, 1/r) of each edge's length ratio r (bent / rest)."""
    a = np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1)
    b = np.linalg.norm(bent[edges[:, 0]] - bent[edges[:, 1]], axis=1)
    keep = a > 0
    r = np.maximum(b[keep], 1e-12) / a[keep]
    return np.maximum(r, 1.0 / r)


def limb_chains(rig):
    """{chain: its bone names from the first} of the chains that end at an endpoint."""
    chains = {}
    for bone in rig.data.bones:
        if bone.name.startswith("limb."):
            parts = bone.name.split(".")
            chains.setdefault(".".join([parts[1]] + parts[3:]), []).append(bone)   # a pair's .L and .R apart
    return {k: [b.name for b in sorted(v, key=lambda b: int(b.name.split(".")[2]))] for k, v in chains.items()}


def blender_heat(ob, rig):
    """A copy of ``ob`` skinned by Blender's own Automatic Weights on a copy of ``rig``'s bones: (mesh, armature,
    seconds); the armature None when Blender weights nothing."""
    import bpy

    mesh = bpy.data.objects.new(ob.name + " heat", ob.data.copy())
    arm = bpy.data.objects.new(rig.name + " heat", rig.data.copy())
    for o in (mesh, arm):
        bpy.context.scene.collection.objects.link(o)
    mesh.matrix_world = ob.matrix_world
    arm.matrix_world = rig.matrix_world
    for g in list(mesh.vertex_groups):
        mesh.vertex_groups.remove(g)
    for m in list(mesh.modifiers):
        mesh.modifiers.remove(m)
    bpy.context.view_layer.update()
    t = time.perf_counter()
    with bpy.context.temp_override(active_object=arm, object=arm, selected_objects=[mesh, arm],
                                   selected_editable_objects=[mesh, arm]):
        bpy.ops.object.parent_set(type="ARMATURE_AUTO")
    seconds = time.perf_counter() - t
    return mesh, (arm if mesh.parent == arm and moves(mesh, arm) else None), seconds


def moves(mesh, arm) -> bool:
    """Whether any vertex of ``mesh`` follows ``arm``'s root bones (Blender's heat parents the mesh even
    where it finds no solution, with every weight 0)."""
    from reeb_addon.blender.armature_objects import evaluated_positions

    rest = evaluated_positions(mesh)
    roots = [pb for pb in arm.pose.bones if pb.parent is None]
    for pb in roots:
        pb.location = (0.0, 0.0, 1.0)
    moved = bool((np.abs(evaluated_positions(mesh) - rest).max(axis=1) > 1e-3).any()) if len(rest) else False
    for pb in roots:
        pb.location = (0.0, 0.0, 0.0)
    return moved


def bend(rigs, chain, degrees):
    for rig in rigs:
        pb = rig.pose.bones[chain[0]]
        pb.rotation_mode = "XYZ"
        pb.rotation_euler = (np.radians(degrees), 0.0, 0.0)


def compare(ob, rig, triangles, own=None):
    """(limbs, 4) (with ``own``: 6) per limb chain of ``rig`` turned by TURN at its first bone: edges stretched past 2× (or below
    0.5×) and the worst stretch on ``ob`` (our weights), then the same on a copy with Blender's own Automatic
    Weights on the same bones (-1 and nan when Blender weights nothing), then on ``own`` (object, rig: the same
    bones, our own bone heat); and Blender's seconds."""
    from reeb_addon.blender.armature_objects import evaluated_positions

    heat_ob, heat_rig, heat_s = blender_heat(ob, rig)
    rigs = [rig] + ([heat_rig] if heat_rig else []) + ([own[1]] if own else [])
    edges = edges_of(np.asarray(triangles))
    rest = evaluated_positions(ob).astype(np.float64)
    rows = []
    for chain in limb_chains(rig).values():
        bend(rigs, chain, TURN)
        ours = stretch(rest, evaluated_positions(ob).astype(np.float64), edges)
        heat = stretch(rest, evaluated_positions(heat_ob).astype(np.float64), edges) if heat_rig else None
        mine = stretch(rest, evaluated_positions(own[0]).astype(np.float64), edges) if own else None
        bend(rigs, chain, 0.0)
        rows.append(((ours > 2).sum(), ours.max(), (heat > 2).sum() if heat is not None else -1,
                     heat.max() if heat is not None else np.nan,
                     (mine > 2).sum() if mine is not None else -1, mine.max() if mine is not None else np.nan))
    rows = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return (rows if own else rows[:, :4]), heat_s


def measure(name, v, t):
    import bpy

    from reeb_addon import api
    from reeb_addon.blender.mesh_io import new_mesh_object

    bpy.ops.wm.read_homefile(use_empty=True)
    ob = new_mesh_object(name, scaled(v), t)
    start = time.perf_counter()
    rig = api.build_armature(ob, weights="AUTO")
    ours_s = time.perf_counter() - start
    own_ob = new_mesh_object(name + " own", scaled(v), t)
    start = time.perf_counter()
    own_rig = api.build_armature(own_ob, weights="HEAT")
    own_s = time.perf_counter() - start
    if sorted(own_rig.data.bones.keys()) != sorted(rig.data.bones.keys()):
        raise RuntimeError(f"{name}: the two builds made different bones")
    rows, heat_s = compare(ob, rig, t, own=(own_ob, own_rig))
    limbs = list(limb_chains(rig))
    heat_ran = bool(len(rows)) and rows[0, 2] >= 0
    fine = int(((rows[:, 0] <= rows[:, 2]) & (rows[:, 1] <= rows[:, 3] * (1 + 1e-6))).sum())
    own_fine = int(((rows[:, 4] <= rows[:, 2]) & (rows[:, 5] <= rows[:, 3] * (1 + 1e-6))).sum())
    used = rig["reeb_rig_weights"] + (f" (proxy {rig['reeb_rig_proxy']:,})" if rig.get("reeb_rig_proxy") else "")
    return dict(vertices=len(v), bones=len(rig.data.bones), limbs=len(rows), used=used,
                note=rig.get("reeb_rig_note", ""), ours=(int(rows[:, 0].sum()), rows[:, 1].max()),
                heat=(int(rows[:, 2].sum()), rows[:, 3].max()) if heat_ran else None, fine=fine,
                ours_s=ours_s, heat_s=heat_s, own=(int(rows[:, 4].sum()), rows[:, 5].max()), own_fine=own_fine,
                own_s=own_s, own_used=own_rig["reeb_rig_weights"], own_note=own_rig.get("reeb_rig_note", ""),
                rows=rows, limb_names=limbs)


def sized_figure(n):
    """``shapes.figure(4, 0.5)`` at about ``n`` vertices (its spacing from a probe's vertex count)."""
    from reeb_addon import shapes

    probe = 0.06
    return shapes.figure(4, 0.5, spacing=probe * np.sqrt(len(shapes.figure(4, 0.5, spacing=probe)[0]) / n))


def main():
    global SIZE
    import real_meshes
    from reeb_addon import shapes

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--meshes", nargs="*", default=list(REAL))
    ap.add_argument("--figures", nargs="*", type=int, default=[3, 4, 6])
    ap.add_argument("--sized", nargs="*", type=int, default=[50_000, 200_000],
                    help="figure 4 at about these many vertices (heavy meshes: our heat runs on a proxy)")
    ap.add_argument("--size", type=float, default=SIZE, help="every mesh scaled to this largest extent (units)")
    ap.add_argument("--limbs", action="store_true", help="a row per limb too")
    ap.add_argument("--own-no-limit", action="store_true",
                    help="our own heat without Blender's weight limit (core.rig.heat.LIMIT off)")
    args = ap.parse_args()
    SIZE = args.size
    if args.own_no_limit:
        from reeb_addon.core.rig import heat

        heat.LIMIT = False
    print(f"meshes scaled to {SIZE:g} units" + (", own heat without the weight limit" if args.own_no_limit else ""))
    items = list(real_meshes.load(tuple(args.meshes)).items())
    items += [(f"figure {k}", shapes.figure(k, 0.5)) for k in args.figures]
    items += [(f"figure 4, {n // 1000}k", sized_figure(n)) for n in args.sized]
    print(f"| mesh | vertices | bones | limbs | our weights | edges past 2× or below 0.5× (ours / Blender heat) "
          f"| worst stretch (ours / heat) | limbs ours ≤ heat on both | ours s (whole build) | heat s | ours / heat "
          f"| own heat: edges | own worst | limbs own ≤ heat on both | own s (whole build) |")
    print("|---|--:|--:|--:|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
    for name, (v, t) in items:
        r = measure(name, v, t)
        heat = f"{r['heat'][0]:,}" if r["heat"] else "failed"
        worst = f"{r['heat'][1]:.1f}×" if r["heat"] else "–"
        print(f"| {name} | {r['vertices']:,} | {r['bones']} | {r['limbs']} | {r['used']} | {r['ours'][0]:,} / {heat} "
              f"| {r['ours'][1]:.1f}× / {worst} | {r['fine']} of {r['limbs']} | {r['ours_s']:.2f} | {r['heat_s']:.2f} "
              f"| {r['ours_s'] / r['heat_s']:.2f} | {r['own'][0]:,} | {r['own'][1]:.1f}× "
              f"| {r['own_fine'] if r['heat'] else '–'} of {r['limbs']} | {r['own_s']:.2f} |")
        if r["note"]:
            print(f"|   | {r['note']} |")
        if r["own_note"] or r["own_used"] != "bone heat":
            print(f"|   | own heat: {r['own_used']}, {r['own_note']} |")
        if args.limbs:
            for limb, row in zip(r["limb_names"], r["rows"]):
                heat = f"{int(row[2]):,} / {row[3]:.3f}×" if row[2] >= 0 else "failed"
                flag = "" if row[2] < 0 or (row[4] <= row[2] and row[5] <= row[3] * (1 + 1e-6)) else " **worse**"
                print(f"|   | limb {limb}: ours {int(row[0]):,} / {row[1]:.3f}×, Blender heat {heat}, "
                      f"own heat {int(row[4]):,} / {row[5]:.3f}×{flag} |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
