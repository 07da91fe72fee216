"""One geometry, one descriptor: the fused D between a scene object and the same geometry stored
otherwise, on the generated set and on the bench's real meshes (bpy, background mode).

    .venv/bin/python bench/storage_invariance.py [--per-class 1] [--real armadillo,camel,...] [--join-angle 10]
        [--centre default|vertex|mean|soft:TAU|valley:DELTA] [--roots]

Each mesh becomes a Blender object whose triangles are joined into quads where Blender can
(``mesh.tris_convert_to_quads``, pairs of triangles within ``--join-angle`` degrees of flat, as
modelled quads are; Blender's default, 40, makes quads whose two halves meet at up to 40 degrees, and
cutting such a quad along its other diagonal makes another surface), so that a triangulation
method has something to choose; its descriptor, read as the add-on reads the object, is the
reference. The same geometry is then

* listed otherwise: vertices permuted, faces permuted, corners rolled;
* triangulated otherwise: Blender's Triangulate modifier with each quad method (beauty, fixed,
  fixed alternate, shortest and longest diagonal) and each n-gon method (beauty, clip), and a fan of
  every face from its first corner;
* carried otherwise: written by Blender's own exporters (OBJ as polygons, OBJ triangulated, binary
  PLY, binary STL, GLB: Y-up, its UV seams split into separate vertices) and read back by the
  library's reader, and saved as a marked asset in a .blend that the library reads.

The fused D is taken on the pair scales (:data:`reeb_addon.core.search.fusion.PAIR_SCALES`), the D of
two shapes compared alone; a library's local scales never fall below a quarter of them, so a library
shows a copy at most four times this. ``--centre`` measures the paths field with another centre
(bench/paths_field.py's ``centre_variant``: the vertex, the default; the plain mean; the soft
minimum at a temperature between; or the distance to the valley of depth DELTA). Prints one row per mesh (its worst D and where) and the worst D of
each kind of change over every mesh, as markdown. ``--roots`` measures several roots as well
(bench/multi_root.py: up to H wells of E per shape, the paths distance the least over pairs of them) on
its grid of (δ, H, separation), and prints each mesh's worst D and well count for each.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import multi_root  # noqa: E402

QUAD_METHODS = ("BEAUTY", "FIXED", "FIXED_ALTERNATE", "SHORTEST_DIAGONAL", "LONGEST_DIAGONAL")
NGON_METHODS = ("BEAUTY", "CLIP")


def _arguments():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--per-class", type=int, default=1, help="generated shapes per class (default 1)")
    p.add_argument("--real", default="armadillo,camel,cow,elephant,hand,man,bear,dino,elk,pig",
                   help="the bench's real meshes to use, comma-separated (\"\" for none)")
    p.add_argument("--join-angle", type=float, default=10.0,
                   help="triangles joined into quads within this many degrees of flat (default 10)")
    p.add_argument("--centre", default="default",
                   help="the paths field's centre: default (the core's, the vertex), vertex, mean, soft:TAU, "
                        "valley:DELTA")
    p.add_argument("--roots", action="store_true",
                   help="also the fused D with several roots (bench/multi_root.py), on its grid of choices")
    return p.parse_args()


def _in_edit_mode(ob, edit):
    """Run ``edit()`` on all of the object's mesh in Edit Mode (Blender's own mesh operators)."""
    import bpy

    bpy.ops.object.select_all(action="DESELECT")
    ob.select_set(True)
    bpy.context.view_layer.objects.active = ob
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    edit()
    bpy.ops.object.mode_set(mode="OBJECT")


def _quads(ob, degrees):
    """Join the object's triangles into quads within ``degrees`` of flat, in place on the bench's object."""
    import math

    import bpy

    angle = math.radians(degrees)
    _in_edit_mode(ob, lambda: bpy.ops.mesh.tris_convert_to_quads(face_threshold=angle, shape_threshold=angle))


def _listed_otherwise(v, t, rng):
    p = rng.permutation(len(v))
    return {"vertices permuted": (v[p], np.argsort(p)[t]),
            "faces permuted": (v, t[rng.permutation(len(t))]),
            "corners rolled": (v, np.roll(t, 1, axis=1))}


def _triangulated_otherwise(ob):
    from reeb_addon.blender.mesh_io import fan_triangles, mesh_arrays, read_object

    out = {}
    for quad in QUAD_METHODS:
        for ngon in NGON_METHODS:
            mod = ob.modifiers.new("triangulate", "TRIANGULATE")
            mod.quad_method, mod.ngon_method, mod.min_vertices = quad, ngon, 4
            data = read_object(ob, use_modifiers=True)
            ob.modifiers.remove(mod)
            out[f"triangulate {quad.lower()}/{ngon.lower()}"] = (data.vertices, data.triangles)
    me = ob.data
    v, _ = mesh_arrays(me)
    starts = np.empty(len(me.polygons), np.int32)
    totals = np.empty(len(me.polygons), np.int32)
    corners = np.empty(len(me.loops), np.int32)
    me.polygons.foreach_get("loop_start", starts)
    me.polygons.foreach_get("loop_total", totals)
    me.loops.foreach_get("vertex_index", corners)
    out["fan of every face"] = (v, fan_triangles(starts, totals, corners))
    return out


def _carried_otherwise(ob, folder, roots=False):
    import bpy

    from reeb_addon.core.parameters import DescriptorParameters
    from reeb_addon.library.mesh_files import read_mesh_file
    from reeb_addon.library.reading import file_shapes

    bpy.ops.object.select_all(action="DESELECT")
    ob.select_set(True)
    bpy.context.view_layer.objects.active = ob
    writes = {
        "OBJ, polygons": ("poly.obj", lambda p: bpy.ops.wm.obj_export(filepath=p, export_selected_objects=True)),
        "OBJ, triangulated": ("tri.obj", lambda p: bpy.ops.wm.obj_export(
            filepath=p, export_selected_objects=True, export_triangulated_mesh=True)),
        "PLY, binary": ("bin.ply", lambda p: bpy.ops.wm.ply_export(filepath=p, export_selected_objects=True)),
        "STL, binary": ("bin.stl", lambda p: bpy.ops.wm.stl_export(filepath=p, export_selected_objects=True)),
        "GLB, seams split": ("m.glb", lambda p: bpy.ops.export_scene.gltf(filepath=p, use_selection=True,
                                                                          export_format="GLB")),
    }
    out = {}
    for label, (name, write) in writes.items():
        path = os.path.join(folder, f"{ob.name}-{name}")
        write(path)
        out[label] = ("arrays", read_mesh_file(path))
    ob.asset_mark()
    path = os.path.join(folder, f"{ob.name}.blend")
    bpy.data.libraries.write(path, {ob})
    ob.asset_clear()
    with multi_root.capturing(roots) as wells:
        out[".blend asset"] = ("descriptor", (file_shapes(path, DescriptorParameters())[0][1], wells[-1]))
    return out


def _uv_seams(ob):
    """Give the object UVs with seams (Smart UV Project), so the GLB export splits vertices there."""
    import bpy

    _in_edit_mode(ob, lambda: bpy.ops.uv.smart_project(angle_limit=1.15))


def _described(p, v, t, roots=False):
    """(descriptor, its :class:`multi_root.Wells` with ``roots``, else None) of a welded shape."""
    from reeb_addon.library.reading import describe_with

    with multi_root.capturing(roots) as wells:
        return describe_with(p, v, t), wells[-1]


def _changes(name, v, t, folder, rng, join_angle, roots=False):
    """{change: fused D on the pair scales} of one mesh (with ``roots``, {change: {choice: D}}: None today's,
    each of bench/multi_root.py's grid with several roots), its reference's vertex and face counts, and
    the reference's wells."""
    from reeb_addon.blender.mesh_io import new_mesh_object, read_object
    from reeb_addon.core.parameters import DescriptorParameters
    from reeb_addon.core.search.fusion import fused_dissimilarity

    p = DescriptorParameters()
    ob = new_mesh_object(name, v, t)
    _quads(ob, join_angle)
    _uv_seams(ob)
    data = read_object(ob, use_modifiers=False)
    ref = _described(p, data.vertices, data.triangles, roots)
    grid = multi_root.choices()

    def compared(other):
        if roots:
            return multi_root.fused_multi(ref[0], ref[1], other[0], other[1], grid)
        return fused_dissimilarity(ref[0], other[0])

    kinds = {"listing": _listed_otherwise(data.vertices, data.triangles, rng),
             "triangulation": _triangulated_otherwise(ob)}
    out = {}
    for kind, variants in kinds.items():
        for label, (vv, tt) in variants.items():
            out[(kind, label)] = compared(_described(p, vv, tt, roots))
    for label, (form, value) in _carried_otherwise(ob, folder, roots).items():
        out[("carrier", label)] = compared(_described(p, *value, roots) if form == "arrays" else value)
    return out, len(data.vertices), len(ob.data.polygons), ref[1]


def _roots_tables(results):
    """Print, for every choice of the grid (a row), each mesh's worst fused D with several roots and its
    well count (the reference's), and the worst over every mesh; ``results`` [(mesh, {change: {choice:
    D}}, wells)]."""
    grid = multi_root.choices()
    print("\n| δ, H, separation | worst | " + " | ".join(name for name, _, _ in results) + " |")
    print("|---|--:|" + "--:|" * len(results))
    for c in [None] + grid:
        cells = []
        for _, d, wells in results:
            count = "" if c is None or wells is None else f" ({wells.count(*c)})"
            cells.append((max(v[c] for v in d.values()), count))
        label = "one root (today)" if c is None else f"{c[0]}, {c[1]}, {c[2]}"
        print(f"| {label} | {max(x for x, _ in cells):.4f} | " + " | ".join(f"{x:.4f}{n}" for x, n in cells) + " |")


def main():
    args = _arguments()
    import bpy

    import dataset
    import paths_field
    import real_meshes

    bpy.ops.wm.read_homefile(use_empty=True)
    rng = np.random.default_rng(0)
    meshes = [(f"{c}", v, t) for c, v, t in dataset.make(args.per_class, seed=3)]
    real = tuple(name for name in args.real.split(",") if name)         # --real "": the generated set only
    if real:
        meshes += [(n, v, t) for n, (v, t) in real_meshes.load(real).items()]
    rows, worst, results = [], {}, []
    with tempfile.TemporaryDirectory() as folder, paths_field.centre_variant(args.centre):
        for i, (name, v, t) in enumerate(meshes):
            d, n_v, n_f, wells = _changes(f"m{i:02d}", np.asarray(v, np.float64), np.asarray(t, np.int64), folder,
                                          rng, args.join_angle, args.roots)
            if args.roots:
                results.append((name, d, wells))
                d = {k: value[None] for k, value in d.items()}
            key = max(d, key=d.get)
            rows.append(f"| {name} | {n_v:,} | {n_f:,} | {d[key]:.4f} | {key[1]} |")
            for (kind, label), value in d.items():
                worst[kind] = max(worst.get(kind, (0.0, "")), (value, f"{label}, {name}"))
            print(rows[-1], flush=True)
    print("\n| mesh | vertices | faces (after joining quads) | worst fused D | where |\n|---|--:|--:|--:|---|")
    print("\n".join(rows))
    print("\n| change | worst fused D over every mesh | where |\n|---|--:|---|")
    for kind, (value, where) in worst.items():
        print(f"| {kind} | {value:.4f} | {where} |")
    if args.roots:
        _roots_tables(results)


if __name__ == "__main__":
    main()
