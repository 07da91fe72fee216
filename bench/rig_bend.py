"""How cleanly a rig's limbs bend: our rig's weights against Blender's own Automatic Weights, one run.

``.venv/bin/python bench/rig_bend.py [--meshes man camel ...] [--figures 3 4 6 2:1 ...] [--sized 50000 200000]
[--size 2] [--limbs] [--moved] [--folds] [--follow] [--no-own] [--choice] [--smoothing tau] [--smooth tau ...]
[--per-bone bone|chain] [--smoothing-time]``

Each mesh (the bench's ten real meshes, Debian's libcgal-demo, and generated figures
``reeb_addon.shapes.figure``, and figure 4 at ``--sized`` vertex counts, where our heat runs on a proxy) is scaled to 2 units (its largest extent) and rigged by
``api.build_armature(weights="AUTO")`` (Blender's heat on a normalised copy, smoothed by the default
``weight_smoothing``). A second copy of the mesh gets Blender's own *Ctrl+P ▸ With
Automatic Weights* (``parent_set(type="ARMATURE_AUTO")``) on a copy of the same bones. Then each limb
chain in turn is turned 60° at its first bone (about the bone's own x axis, the same in both), and on
both meshes every edge's length (and on a third copy rigged with ``weights="HEAT"``, our own bone heat,
``core/rig/heat.py``, the "own" columns) is compared with its rest length: an edge *stretched* past 2× or below
0.5× is counted, and the worst stretch max(r, 1/r) kept. Printed per mesh: the sums over its limbs, the
worst over them, and on how many limbs ours is at most Blender's on both counts, with each weighting's
time (ours: the whole build, bones and weights; Blender's: its operator alone) and their ratio; the
own heat's counts, on how many limbs it is at most Blender's on both, and its whole build's time.
``--size`` scales every mesh to that many units instead of 2; ``--limbs`` prints a row per limb too;
``--own-no-limit`` runs our heat without Blender's weight limit; ``--moved`` prints how many vertices the turned limbs
move (past 1 % of the size), ours against Blender's heat; ``--folds`` the triangles they turn over (ours,
Blender's heat, then the other columns'); ``--follow`` how far each turned limb's tip follows the turn (the
TIP vertices nearest the chain's tip: their mean displacement over that of a rigid turn; 1 is a limb whose end
moves with its bones). ``--choice`` runs the choice set instead (CGAL's homer,
mannequin-devil and bull, figures 2 and 5, and 3, 4, 6 at pose 1: none of the report's), ``--smoothing`` sets our
builds' ``weight_smoothing`` and ``--smooth tau ...`` adds a column per tau of our weights smoothed by
``core.rig.smoothing`` (with ``--smoothing 0``: Blender's heat at 8 units smoothed), to choose tau; with
``--per-bone bone`` (or ``chain``) those values are kappa of the smoothing scaled by each bone's (or its chain's)
length (``smoothed_weights(bone_lengths=)``). With ``--follow`` each mesh and the run also count the limbs that pass
both rules of ``tests/test_blender_rig.py``: at most Blender's heat on both stretch counts, and the tip following at
least Blender's less FOLLOW_SLACK.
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
MOVED = 0.01        # a vertex a turned limb moves by more than this share of the size counts as moved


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


def flipped(rest, bent, triangles) -> int:
    """How many of ``triangles`` (F, 3) the bend turns over: the normal at ``bent`` against the normal at
    ``rest`` (negative dot). A fold shows here whatever length its edges pass through; the stretch of an
    edge in a fold peaks where it crosses zero length, and an edge folded past zero can read short."""
    def normals(x):
        return np.cross(x[triangles[:, 1]] - x[triangles[:, 0]], x[triangles[:, 2]] - x[triangles[:, 0]])

    return int(((normals(rest) * normals(bent)).sum(axis=1) < 0).sum())


TIP = 20           # the vertices nearest a chain's tip whose share of the chain's turn is measured


def tip_share(ob, rig, chain, rest, bent) -> float:
    """How far the TIP vertices of ``ob`` nearest the tip of ``chain`` (turned at its first bone) follow the
    turn: their mean displacement ``bent - rest`` over the mean displacement of the same vertices moved
    rigidly with the first bone (1: the limb's end follows its bones, 0: it stays)."""
    import bpy

    bpy.context.view_layer.update()
    pb = rig.pose.bones[chain[0]]
    to_rig = rig.matrix_world.inverted() @ ob.matrix_world
    m = np.array(to_rig.inverted() @ pb.matrix @ pb.bone.matrix_local.inverted() @ to_rig)
    tip = np.array(to_rig.inverted() @ rig.data.bones[chain[-1]].tail_local)
    near = np.argsort(np.linalg.norm(rest - tip, axis=1))[:TIP]
    rigid = rest[near] @ m[:3, :3].T + m[:3, 3]
    return float(np.linalg.norm(bent[near] - rest[near], axis=1).mean()
                 / max(np.linalg.norm(rigid - rest[near], axis=1).mean(), 1e-30))


def compare(ob, rig, triangles, others=(), moved=None, folds=None, follow=None):
    """(limbs, 4 + 2 k) per limb chain of ``rig`` turned by TURN at its first bone: edges stretched past 2× (or
    below 0.5×) and the worst stretch on ``ob`` (our weights), then the same on a copy with Blender's own
    Automatic Weights on the same bones (-1 and nan when Blender weights nothing), then on each of the k
    ``others`` (object, rig: the same bones, other weights); and Blender's seconds. ``moved`` (a list): a row
    per limb appended, the vertices each weighting moves by more than MOVED of the size (-1: no weights);
    ``folds`` (a list): likewise the triangles each weighting turns over (:func:`flipped`); ``follow`` (a list):
    likewise how far the limb's tip follows its turn (:func:`tip_share`, nan: no weights)."""
    from reeb_addon.blender.armature_objects import evaluated_positions

    heat_ob, heat_rig, heat_s = blender_heat(ob, rig)
    rigs = [rig] + ([heat_rig] if heat_rig else []) + list({id(r): r for _, r in others if r is not rig}.values())
    tris = np.asarray(triangles)
    edges = edges_of(tris)
    rest = evaluated_positions(ob).astype(np.float64)
    rows = []
    for chain in limb_chains(rig).values():
        bend(rigs, chain, TURN)
        row, far, over, share = [], [], [], []
        for o, used in [(ob, True), (heat_ob, heat_rig is not None)] + [(o, True) for o, _ in others]:
            bent = evaluated_positions(o).astype(np.float64) if used else None
            s = stretch(rest, bent, edges) if used else None
            row += [(s > 2).sum(), s.max()] if s is not None else [-1, np.nan]
            far.append(int((np.linalg.norm(bent - rest, axis=1) > MOVED * SIZE).sum()) if used else -1)
            over.append(flipped(rest, bent, tris) if used else -1)
            share.append(tip_share(ob, rig, chain, rest, bent) if used and follow is not None else np.nan)
        bend(rigs, chain, 0.0)
        rows.append(row)
        if moved is not None:
            moved.append(far)
        if folds is not None:
            folds.append(over)
        if follow is not None:
            follow.append(share)
    return np.array(rows, dtype=np.float64).reshape(-1, 4 + 2 * len(others)), heat_s


PER_BONE = None      # --per-bone bone|chain: the --smooth values are kappa, the step scaled by those lengths


def smoothed_copies(ob, rig, taus):
    """For each tau a copy of ``ob`` whose groups are ``ob``'s rig weights (read back from Blender) smoothed by
    ``core.rig.smoothing.smoothed_weights(tau)`` (with PER_BONE: tau is kappa, with the bones' lengths), bent by
    ``rig`` itself (an Armature modifier on it)."""
    import bpy

    from reeb_addon.blender import armature_objects
    from reeb_addon.blender.mesh_io import mesh_arrays
    from reeb_addon.core.rig.smoothing import smoothed_weights

    names = list(rig[armature_objects.RIG_PROP])
    mod = next(m for m in ob.modifiers if m.type == "ARMATURE")
    w = armature_objects._read_weights(ob, rig, names, bpy.context.view_layer).astype(np.float64)
    mod.vertex_group = ""            # the read sets the modifier's own group: every group deforms again
    v, t = mesh_arrays(ob.data)
    scale = np.array(ob.matrix_world.inverted() @ rig.matrix_world)[:3, :3]
    lengths = bone_lengths(rig, names, scale, PER_BONE) if PER_BONE else None
    out = []
    for tau in taus:
        copy = bpy.data.objects.new(f"{ob.name} smooth {tau:g}", ob.data.copy())
        bpy.context.scene.collection.objects.link(copy)
        copy.matrix_world = ob.matrix_world
        for g in list(copy.vertex_groups):
            copy.vertex_groups.remove(g)
        armature_objects.write_weights(copy, {}, names, smoothed_weights(v, t, w, tau, lengths), "smoothed",
                                       armature_objects.FINE_LEVELS)
        armature_objects.add_modifier(copy, rig)
        out.append((copy, rig))
    bpy.context.view_layer.update()
    return out


FOLLOW_SLACK = 0.05    # tests/test_blender_rig.py's rule: every tip follows at least Blender's heat less this


def both_rules(rows, follow, col, share_col):
    """(limbs,) bool: the weights of columns ``col``, ``col + 1`` at most Blender's heat on both counts and their
    tip (``follow`` column ``share_col``) following at least Blender's less FOLLOW_SLACK."""
    return at_most(rows, col) & (follow[:, share_col] >= follow[:, 1] - FOLLOW_SLACK)


def bone_lengths(rig, names, scale, kind):
    """(n,) the length of each of ``rig``'s bones ``names`` in the mesh's units (``scale``: the rig's axes in the
    mesh's), for ``smoothed_weights(bone_lengths=)``: ``kind`` "bone" each bone's own, "chain" the summed length
    of its chain (``limb.07.1``, ``.2``, ... and a pair's side apart), the ``body`` stub infinite (no say)."""
    own = np.array([np.linalg.norm(scale @ np.array(rig.data.bones[b].vector)) for b in names])
    if kind == "bone":
        return own
    chain = np.array([".".join(b.split(".")[:2] + b.split(".")[3:]) if b.count(".") >= 2 else "" for b in names])
    summed = {c: own[chain == c].sum() for c in set(chain) if c}
    return np.array([summed[c] if c else np.inf for c in chain])


def at_most(rows, col):
    """(limbs,) bool: the weights of columns ``col``, ``col + 1`` at most Blender's heat on both counts."""
    return (rows[:, col] <= rows[:, 2]) & (rows[:, col + 1] <= rows[:, 3] * (1 + 1e-6))


def measure(name, v, t, own=True, smoothing=None, taus=()):
    import bpy

    from reeb_addon import api
    from reeb_addon.blender.mesh_io import new_mesh_object

    bpy.ops.wm.read_homefile(use_empty=True)
    ob = new_mesh_object(name, scaled(v), t)
    extra = {} if smoothing is None else {"weight_smoothing": smoothing}
    start = time.perf_counter()
    rig = api.build_armature(ob, weights="AUTO", **extra)
    ours_s = time.perf_counter() - start
    others, own_s, own_rig = [], 0.0, None
    if own:
        own_ob = new_mesh_object(name + " own", scaled(v), t)
        start = time.perf_counter()
        own_rig = api.build_armature(own_ob, weights="HEAT", **extra)
        own_s = time.perf_counter() - start
        if sorted(own_rig.data.bones.keys()) != sorted(rig.data.bones.keys()):
            raise RuntimeError(f"{name}: the two builds made different bones")
        others.append((own_ob, own_rig))
    others += smoothed_copies(ob, rig, taus)
    moved, folds, follow = [], [], []
    rows, heat_s = compare(ob, rig, t, others, moved, folds, follow)
    follow_a = np.array(follow, dtype=np.float64).reshape(len(rows), -1)
    limbs = list(limb_chains(rig))
    heat_ran = bool(len(rows)) and rows[0, 2] >= 0
    used = rig["reeb_rig_weights"] + (f" (proxy {rig['reeb_rig_proxy']:,})" if rig.get("reeb_rig_proxy") else "")
    first = 6 if own else 4
    return dict(vertices=len(v), bones=len(rig.data.bones), limbs=len(rows), used=used,
                note=rig.get("reeb_rig_note", ""), ours=(int(rows[:, 0].sum()), rows[:, 1].max()),
                heat=(int(rows[:, 2].sum()), rows[:, 3].max()) if heat_ran else None,
                fine=int(at_most(rows, 0).sum()), ours_s=ours_s, heat_s=heat_s,
                own=(int(rows[:, 4].sum()), rows[:, 5].max()) if own else None,
                own_fine=int(at_most(rows, 4).sum()) if own else 0, own_s=own_s,
                own_used=own_rig["reeb_rig_weights"] if own else "bone heat",
                own_note=own_rig.get("reeb_rig_note", "") if own else "",
                smooth=[(tau, int(rows[:, c].sum()), rows[:, c + 1].max(), int(at_most(rows, c).sum()))
                        for tau, c in zip(taus, range(first, rows.shape[1], 2))],
                both=[int(both_rules(rows, follow_a, c, k).sum()) for c, k in       # ours, then each tau's column
                      zip([0] + list(range(first, rows.shape[1], 2)),
                          [0] + list(range(first // 2, first // 2 + len(taus))))],
                rows=rows, limb_names=limbs, first=first, moved=np.array(moved).reshape(len(rows), -1).sum(axis=0),
                folds=np.array(folds).reshape(len(rows), -1),
                follow=np.array(follow, dtype=np.float64).reshape(len(rows), -1))


def sized_figure(n):
    """``shapes.figure(4, 0.5)`` at about ``n`` vertices (its spacing from a probe's vertex count)."""
    from reeb_addon import shapes

    probe = 0.06
    return shapes.figure(4, 0.5, spacing=probe * np.sqrt(len(shapes.figure(4, 0.5, spacing=probe)[0]) / n))


def smoothing_times(sizes, kappa=0.3, tau=0.03):
    """Print, for figure 4 at each of ``sizes`` vertices, the seconds of ``smoothed_weights`` with one tau and
    scaled by the bones' lengths (26 columns of smooth synthetic weights, 26 lengths from 0.05 to 0.4 of the size),
    best of 2, same process: the scaled step costs one conductance per edge more, on the same one factorisation."""
    from reeb_addon.core.rig.smoothing import smoothed_weights

    rng = np.random.default_rng(0)
    for n in sizes:
        v, t = sized_figure(n)
        d = np.linalg.norm(v[:, None] - v[rng.choice(len(v), 26, replace=False)][None], axis=2)
        w = np.exp(-d / (0.025 * np.ptp(v, axis=0).max()))
        w /= w.sum(axis=1, keepdims=True)
        lengths = rng.uniform(0.05, 0.4, 26) * np.ptp(v, axis=0).max()
        best = [np.inf, np.inf]
        for _ in range(2):
            for k, extra in enumerate(((tau,), (kappa, lengths))):
                start = time.perf_counter()
                smoothed_weights(v, t, w, *extra)
                best[k] = min(best[k], time.perf_counter() - start)
        print(f"smoothing, figure 4 at {len(v):,} vertices: one tau {best[0]:.2f} s, scaled by the bones "
              f"{best[1]:.2f} s ({best[1] / best[0]:.2f}×)")


CHOICE_MESHES = ("homer", "mannequin-devil", "bull")     # the choice set: none of the report's meshes
CHOICE_FIGURES = ("2", "5", "3:1", "4:1", "6:1")          # ... nor its figures (3, 4, 6 at pose 0.5)


def figure_items(specs):
    """``k`` (pose 0.5) or ``k:pose`` -> [(name, (vertices, triangles))] of ``shapes.figure(k, pose)``."""
    from reeb_addon import shapes

    out = []
    for spec in specs:
        k, _, pose = str(spec).partition(":")
        pose = float(pose) if pose else 0.5
        out.append((f"figure {k}" + ("" if pose == 0.5 else f" pose {pose:g}"), shapes.figure(int(k), pose)))
    return out


def main():
    global SIZE
    import real_meshes

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--meshes", nargs="*", default=None, help="CGAL meshes by name (default: the ten real ones)")
    ap.add_argument("--figures", nargs="*", default=None, help="generated figures: k (pose 0.5) or k:pose")
    ap.add_argument("--sized", nargs="*", type=int, default=None,
                    help="figure 4 at about these many vertices (heavy meshes: our heat runs on a proxy)")
    ap.add_argument("--choice", action="store_true",
                    help="the choice set (CGAL's homer, mannequin-devil, bull; figures 2 and 5, and 3, 4, 6 at "
                         "pose 1), for choosing constants on meshes the report does not use")
    ap.add_argument("--size", type=float, default=SIZE, help="every mesh scaled to this largest extent (units)")
    ap.add_argument("--limbs", action="store_true", help="a row per limb too")
    ap.add_argument("--moved", action="store_true",
                    help="a row per mesh: the vertices a turned limb moves (past MOVED of the size), summed")
    ap.add_argument("--folds", action="store_true",
                    help="the triangles the turned limbs turn over (folds), summed per mesh and, with --limbs, "
                         "per limb")
    ap.add_argument("--follow", action="store_true",
                    help="how far each turned limb's tip follows the turn (its TIP nearest vertices), the least "
                         "and the mean over a mesh's limbs and, with --limbs, per limb")
    ap.add_argument("--no-own", action="store_true", help="no column of our own bone heat (weights='HEAT')")
    ap.add_argument("--smoothing", type=float, default=None,
                    help="weight_smoothing of our builds (default: the parameter's default)")
    ap.add_argument("--smooth", nargs="*", type=float, default=[],
                    help="columns of our AUTO weights smoothed by core.rig.smoothing with these tau")
    ap.add_argument("--per-bone", choices=("bone", "chain"), default=None,
                    help="the --smooth values are kappa: the step at each vertex kappa times the squared length "
                         "of its bones (bone) or of their chains (chain; the body stub has no say)")
    ap.add_argument("--own-no-limit", action="store_true",
                    help="our own heat without Blender's weight limit (core.rig.heat.LIMIT off)")
    ap.add_argument("--smoothing-time", nargs="*", type=int, default=None,
                    help="only time core.rig.smoothing on figure 4 at these vertex counts (one tau against "
                         "scaled by the bones), no Blender")
    args = ap.parse_args()
    if args.smoothing_time is not None:
        return smoothing_times(args.smoothing_time or [20_000, 200_000])
    SIZE = args.size
    global PER_BONE
    PER_BONE = args.per_bone
    if args.own_no_limit:
        from reeb_addon.core.rig import heat

        heat.LIMIT = False
    meshes = args.meshes if args.meshes is not None else (list(CHOICE_MESHES) if args.choice else list(REAL))
    figures = args.figures if args.figures is not None else (list(CHOICE_FIGURES) if args.choice else ["3", "4", "6"])
    sized = args.sized if args.sized is not None else ([] if args.choice else [50_000, 200_000])
    print(f"meshes scaled to {SIZE:g} units" + (", own heat without the weight limit" if args.own_no_limit else "")
          + (f", weight_smoothing {args.smoothing:g}" if args.smoothing is not None else ""))
    items = list(real_meshes.load(tuple(meshes)).items())
    items += figure_items(figures)
    items += [(f"figure 4, {n // 1000}k", sized_figure(n)) for n in sized]
    own = not args.no_own
    smooth_head = "".join(f" smoothed {tau:g}: edges | worst | limbs ≤ heat |" for tau in args.smooth)
    print(f"| mesh | vertices | bones | limbs | our weights | edges past 2× or below 0.5× (ours / Blender heat) "
          f"| worst stretch (ours / heat) | limbs ours ≤ heat on both | ours s (whole build) | heat s | ours / heat "
          + ("| own heat: edges | own worst | limbs own ≤ heat on both | own s (whole build) |" if own else "|")
          + smooth_head)
    print("|---|--:|--:|--:|---|--:|--:|--:|--:|--:|--:|" + ("--:|" * 4 if own else "") + "--:|" * 3 * len(args.smooth))
    totals, both_totals = {}, {}
    for name, (v, t) in items:
        r = measure(name, v, t, own=own, smoothing=args.smoothing, taus=args.smooth)
        heat = f"{r['heat'][0]:,}" if r["heat"] else "failed"
        worst = f"{r['heat'][1]:.1f}×" if r["heat"] else "–"
        line = (f"| {name} | {r['vertices']:,} | {r['bones']} | {r['limbs']} | {r['used']} | {r['ours'][0]:,} / {heat} "
                f"| {r['ours'][1]:.1f}× / {worst} | {r['fine']} of {r['limbs']} | {r['ours_s']:.2f} | {r['heat_s']:.2f} "
                f"| {r['ours_s'] / r['heat_s']:.2f} |")
        if own:
            line += (f" {r['own'][0]:,} | {r['own'][1]:.1f}× | {r['own_fine'] if r['heat'] else '–'} of {r['limbs']} "
                     f"| {r['own_s']:.2f} |")
        for tau, edges, worst_s, fine in r["smooth"]:
            line += f" {edges:,} | {worst_s:.1f}× | {fine if r['heat'] else '–'} of {r['limbs']} |"
        print(line)
        if r["heat"]:
            for key, fine in [("ours", r["fine"])] + [(tau, f) for tau, _, _, f in r["smooth"]]:
                got = totals.setdefault(key, [0, 0])
                got[0] += fine
                got[1] += r["limbs"]
            for key, fine in zip(["ours"] + list(args.smooth), r["both"]):
                got = both_totals.setdefault(key, [0, 0])
                got[0] += fine
                got[1] += r["limbs"]
            if args.follow:
                labels = ["ours"] + [f"smoothed {tau:g}" for tau in args.smooth]
                print("|   | limbs at most Blender's heat on both counts and with the tip following at least Blender's "
                      f"less {FOLLOW_SLACK:g}: "
                      + ", ".join(f"{label} {n} of {r['limbs']}" for label, n in zip(labels, r["both"])) + " |")
        if args.moved:
            m = r["moved"]
            heat_moved = f"{m[1]:,}" if r["heat"] else "–"
            print(f"|   | vertices moved past {MOVED:.0%} of the size, summed over the limbs: ours {m[0]:,}, Blender heat "
                  f"{heat_moved}" + "".join(f", {label} {x:,}" for label, x in zip(
                      (["own heat"] if own else []) + [f"smoothed {tau:g}" for tau in args.smooth], m[2:])) + " |")
        if args.folds:
            f = r["folds"].sum(axis=0)
            print(f"|   | triangles turned over, summed over the limbs: ours {f[0]:,}, Blender heat "
                  f"{f[1] if r['heat'] else '–'}" + "".join(f", {label} {x:,}" for label, x in zip(
                      (["own heat"] if own else []) + [f"smoothed {tau:g}" for tau in args.smooth], f[2:])) + " |")
        if args.follow:
            f = r["follow"]
            print("|   | the turned limbs' tips follow the turn, least / mean over the limbs: " + ", ".join(
                f"{label} {np.nanmin(f[:, k]):.2f} / {np.nanmean(f[:, k]):.2f}" for k, label in enumerate(
                    ["ours", "Blender heat"] + (["own heat"] if own else []) + [f"smoothed {tau:g}" for tau in args.smooth])
                if not np.isnan(f[:, k]).all()) + " |")
        if r["note"]:
            print(f"|   | {r['note']} |")
        if own and (r["own_note"] or r["own_used"] != "bone heat"):
            print(f"|   | own heat: {r['own_used']}, {r['own_note']} |")
        if args.limbs:
            for limb, row, fold, share in zip(r["limb_names"], r["rows"], r["folds"], r["follow"]):
                heat = f"{int(row[2]):,} / {row[3]:.3f}×" if row[2] >= 0 else "failed"
                worse = lambda c: "" if row[2] < 0 or (row[c] <= row[2] and row[c + 1] <= row[3] * (1 + 1e-6)) else " **worse**"  # noqa: E731
                text = f"|   | limb {limb}: ours {int(row[0]):,} / {row[1]:.3f}×{worse(0)}, Blender heat {heat}"
                if own:
                    text += f", own heat {int(row[4]):,} / {row[5]:.3f}×{worse(4)}"
                for tau, c in zip(args.smooth, range(r["first"], len(row), 2)):
                    text += f", smoothed {tau:g} {int(row[c]):,} / {row[c + 1]:.3f}×{worse(c)}"
                if args.folds:
                    text += "; turned over: " + ", ".join(f"{x:,}" for x in fold)
                if args.follow:
                    text += "; tip follows: " + ", ".join(f"{x:.2f}" for x in share)
                print(text + " |")
        sys.stdout.flush()
    print("limbs at most Blender's heat on both, over the meshes where it ran: "
          + ", ".join(f"{'ours' if k == 'ours' else f'smoothed {k:g}'} {a} of {b}" for k, (a, b) in totals.items()))
    if args.follow:
        print(f"limbs at most Blender's heat on both and every tip following at least Blender's less {FOLLOW_SLACK:g}: "
              + ", ".join(f"{'ours' if k == 'ours' else f'smoothed {k:g}'} {a} of {b}"
                          for k, (a, b) in both_totals.items()))


if __name__ == "__main__":
    main()
