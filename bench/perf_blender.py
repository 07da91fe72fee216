"""The Blender round trip: read a mesh, write the field attributes, build the skeleton curves and markers.

    .venv/bin/python bench/perf_blender.py [--sizes 50000 1000000]

Times (best of 3, in bpy background mode) of each step of what the two
operators do, next to the core analysis of the same mesh, and the ratio of
the glue to the core.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def best_of(fn, repeat=3):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    import bpy

    from perf_core import torus_of
    from reeb_addon.api import BEVEL_FRACTION, MARKER_FRACTION
    from reeb_addon.blender import field_attributes, skeleton_objects
    from reeb_addon.blender.mesh_io import new_mesh_object, read_object
    from reeb_addon.core import analyse

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[50_000, 1_000_000])
    args = ap.parse_args()
    print("| vertices | read mesh ms | core ms | write attributes ms | build curves ms | glue / core |")
    print("|--:|--:|--:|--:|--:|--:|")
    for n in args.sizes:
        bpy.ops.wm.read_homefile(use_empty=True)
        v, t = torus_of(n)
        ob = new_mesh_object("torus", v, t)
        me = ob.data
        t_read, data = best_of(lambda: read_object(ob))
        t_core, a = best_of(lambda: analyse(data.vertices, data.triangles))
        t_attr, _ = best_of(lambda: field_attributes.write_field(me, a.field.values))
        r = a.field.radius
        t_curve, _ = best_of(lambda: skeleton_objects.build(bpy.context.scene, ob, a.skeleton, a.endpoint_nodes,
                                                            BEVEL_FRACTION * r, MARKER_FRACTION * r))
        glue = t_read + t_attr + t_curve
        print(f"| {len(v):,} | {1000 * t_read:.1f} | {1000 * t_core:.1f} | {1000 * t_attr:.1f} | "
              f"{1000 * t_curve:.1f} | {glue / t_core:.2f} |")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
