"""Reading a Blender mesh: the fan of every face from its corner runs, Blender's loop_triangles, the weld.

    .venv/bin/python bench/mesh_read.py [--size 250]

For a size x size quad torus (all quads), the same torus with every other
quad cut into two triangles (a mix), and its triangle + pentagon version
(n-gons): milliseconds (best of 3, bpy background mode) of
``mesh_arrays`` (what ``read_object`` uses), of Blender's own triangulation
(``calc_loop_triangles`` + ``foreach_get``), of the exact weld and of
``read_object``'s weld (a hash sort first, the exact weld only where positions
may repeat), with the ratios measured in the same run.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from timing import timed  # noqa: E402


def best_ms(fn):
    return 1000 * timed(fn)[0]


def torus_faces(n: int, kind: str):
    u, w = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a, b = 2 * np.pi * u / n, 2 * np.pi * w / n
    verts = np.stack([(1 + 0.35 * np.cos(b)) * np.cos(a), (1 + 0.35 * np.cos(b)) * np.sin(a),
                      0.35 * np.sin(b)], -1).reshape(-1, 3)
    vid = lambda i, j: (i % n) * n + (j % n)  # noqa: E731
    i, j = u.ravel(), w.ravel()
    quads = np.stack([vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)], 1)
    if kind == "quads":
        return verts, list(quads)
    if kind == "mixed":
        cut = (i + j) % 2 == 0
        return verts, list(quads[~cut]) + list(quads[cut][:, [0, 1, 2]]) + list(quads[cut][:, [0, 2, 3]])
    keep = i % 2 == 0          # pairs of quads side by side: a triangle and a pentagon
    i0, j0 = i[keep], j[keep]
    tri = np.stack([vid(i0, j0), vid(i0 + 1, j0), vid(i0 + 2, j0)], 1)
    pent = np.stack([vid(i0, j0), vid(i0 + 2, j0), vid(i0 + 2, j0 + 1), vid(i0 + 1, j0 + 1), vid(i0, j0 + 1)], 1)
    return verts, list(tri) + list(pent)


def polygon_mesh(verts, faces):
    import bpy

    sizes = np.array([len(f) for f in faces], np.int32)
    me = bpy.data.meshes.new("bench")
    me.vertices.add(len(verts))
    me.vertices.foreach_set("co", verts.astype(np.float32).ravel())
    me.loops.add(int(sizes.sum()))
    me.loops.foreach_set("vertex_index", np.concatenate(faces).astype(np.int32))
    me.polygons.add(len(faces))
    me.polygons.foreach_set("loop_start", (np.cumsum(sizes) - sizes).astype(np.int32))
    me.polygons.foreach_set("loop_total", sizes)
    me.update(calc_edges=True)
    return me


def main():
    import bpy  # noqa: F401

    from reeb_addon.blender.mesh_io import _loop_triangles, mesh_arrays, welded
    from reeb_addon.core.mesh.weld import weld_coincident

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", type=int, default=250)
    args = ap.parse_args()
    print("| mesh | vertices | faces | mesh_arrays ms | loop_triangles ms | exact weld ms | read_object's weld ms |"
          " mesh_arrays / loop_triangles | read_object's weld / exact weld |")
    print("|---|--:|--:|--:|--:|--:|--:|--:|--:|")
    for kind in ("quads", "mixed", "ngons"):
        verts, faces = torus_faces(args.size, kind)
        me = polygon_mesh(verts, faces)
        t_read = best_ms(lambda: mesh_arrays(me))
        t_loop = best_ms(lambda: _loop_triangles(me))
        v, t = mesh_arrays(me)
        t_weld = best_ms(lambda: weld_coincident(v, t, return_inverse=True))
        t_check = best_ms(lambda: welded(v, t))
        print(f"| {kind} | {len(verts):,} | {len(faces):,} | {t_read:.1f} | {t_loop:.1f} | {t_weld:.1f} | "
              f"{t_check:.1f} | {t_read / t_loop:.2f} | {t_check / t_weld:.2f} |")


if __name__ == "__main__":
    main()
