"""The Blender round trip: read a mesh, write the field attributes, build the skeleton curves and markers;
then the rig of the same shapes.

    .venv/bin/python bench/perf_blender.py [--sizes 50000 1000000] [--rig-sizes 50000] [--heat]

Times (best of 3, in bpy background mode) of each step of what the two
operators do, next to the core analysis of the same mesh, and the ratio of
the glue to the core. The rig table sets the rig against the skeleton as
``api.build_skeleton`` makes it (read + analyse + curves and markers), in the
same run: the bones (layout and armature, no weights), and our weights from
the Reeb bands (computed and written as vertex groups, with the modifier);
``--heat`` adds one run of the whole build with Blender's automatic weights (on
a normalised copy; above 20k vertices on a proxy of 20k, see core/rig/proxy.py), which is much slower.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from sized_meshes import torus_of  # noqa: E402
from timing import timed  # noqa: E402


def main():
    import bpy

    from reeb_addon.api import BEVEL_FRACTION, MARKER_FRACTION
    from reeb_addon.blender import field_attributes, skeleton_objects
    from reeb_addon.blender.mesh_io import new_mesh_object, read_object
    from reeb_addon.core import analyse

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="*", default=[50_000, 1_000_000])
    ap.add_argument("--rig-sizes", type=int, nargs="*", default=[50_000])
    ap.add_argument("--heat", action="store_true", help="time Blender's automatic weights too (one run)")
    args = ap.parse_args()
    print("| vertices | read mesh ms | core ms | write attributes ms | build curves ms | glue / core |")
    print("|--:|--:|--:|--:|--:|--:|")
    for n in args.sizes:
        bpy.ops.wm.read_homefile(use_empty=True)
        v, t = torus_of(n)
        ob = new_mesh_object("torus", v, t)
        me = ob.data
        t_read, data = timed(lambda: read_object(ob))
        t_core, a = timed(lambda: analyse(data.vertices, data.triangles, channels=False))
        t_attr, _ = timed(lambda: field_attributes.write_field(me, a.field.values))
        r = a.field.radius
        t_curve, _ = timed(lambda: skeleton_objects.build(bpy.context.scene, ob, a.skeleton, a.endpoint_nodes,
                                                            BEVEL_FRACTION * r, MARKER_FRACTION * r))
        glue = t_read + t_attr + t_curve
        print(f"| {len(v):,} | {1000 * t_read:.1f} | {1000 * t_core:.1f} | {1000 * t_attr:.1f} | "
              f"{1000 * t_curve:.1f} | {glue / t_core:.2f} |")
        sys.stdout.flush()
    if args.rig_sizes:
        rig_table(args.rig_sizes, args.heat)


def rig_table(sizes, heat: bool):
    import bpy

    from reeb_addon import api, shapes
    from reeb_addon.blender import armature_objects
    from reeb_addon.blender.mesh_io import new_mesh_object, read_object
    from reeb_addon.core import analyse
    from reeb_addon.core.rig.bones import rig_layout
    from reeb_addon.core.rig.weights import band_weights

    print()
    print("| shape | vertices | bones | skeleton ms (core ms) | rig ms | rig / skeleton (/ core) | band weights ms "
          "(of it: computed) | weights / skeleton (/ core) |" + (" whole build with heat ms (weights) |" if heat else ""))
    print("|---|--:|--:|--:|--:|--:|--:|--:|" + ("--:|" if heat else ""))
    for n in sizes:
        probe = 0.06
        spacing = probe * np.sqrt(len(shapes.figure(4, 0.5, spacing=probe)[0]) / n)
        for name, (v, t) in (("figure", shapes.figure(4, 0.5, spacing=spacing)), ("torus", torus_of(n))):
            bpy.ops.wm.read_homefile(use_empty=True)
            ob = new_mesh_object(name, v, t)
            scene, layer = bpy.context.scene, bpy.context.view_layer
            t_skel, _ = timed(lambda: api.build_skeleton(ob))
            # The analysis of the mesh as read (welded: a marching-cubes surface at 200k has coincident
            # vertices), its per-vertex results taken back to the object's vertices through the weld.
            data = read_object(ob)
            t_core, a = timed(lambda: analyse(data.vertices, data.triangles, channels=False))

            def bones():
                return armature_objects.build(scene, layer, ob, rig_layout(a.skeleton, 3))

            t_rig, rig = timed(bones)
            layout = rig_layout(a.skeleton, 3)

            def weights():
                armature_objects.remove_for(ob)
                rig = armature_objects.build(scene, layer, ob, layout)
                t0 = time.perf_counter()
                w = band_weights(a.skeleton, layout, data.vertices, a.field)
                if data.inverse is not None:
                    w = w[data.inverse]
                t1 = time.perf_counter()
                deform = np.flatnonzero(layout.deform)
                armature_objects.write_weights(ob, rig, layout.deform_names(), w[:, deform], "reeb")
                armature_objects.add_modifier(ob, rig)
                return time.perf_counter() - t0, t1 - t0

            t_w, t_core_w = min(weights() for _ in range(3))
            row = (f"| {name} | {len(v):,} | {layout.n_bones} | {1000 * t_skel:.1f} ({1000 * t_core:.1f}) | "
                   f"{1000 * t_rig:.1f} | {t_rig / t_skel:.2f} ({t_rig / t_core:.2f}) | "
                   f"{1000 * t_w:.1f} ({1000 * t_core_w:.1f}) | "
                   f"{t_w / t_skel:.2f} ({t_w / t_core:.2f}) |")
            if heat:
                t0 = time.perf_counter()
                rig = api.build_armature(ob, weights="AUTO")
                proxy = rig.get("reeb_rig_proxy", 0)
                row += (f" {1000 * (time.perf_counter() - t0):.0f} ({rig['reeb_rig_weights']}"
                        + (f", proxy {proxy:,}" if proxy else "") + ") |")
            print(row)
            sys.stdout.flush()


if __name__ == "__main__":
    main()
