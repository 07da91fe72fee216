"""A rendered gallery: real meshes (Debian's libcgal-demo data) and generated ones, coloured by the
field, with their skeletons and endpoints (Workbench), every row framed.

    .venv-bench/bin/python bench/gallery.py [--out bench/out]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, ".."))

# name: (x, z) rotation in degrees that stands the model up facing -y
REAL = {"armadillo": (90, 180), "camel": (90, 90), "cow": (90, 0), "elephant": (90, 0), "man": (0, 0),
        "hand": (0, 0), "dino": (90, 0), "eight": (0, 0), "knot1": (90, 0), "femur": (0, 0)}
COLUMNS = 6
CELL_X, CELL_Z = 2.5, 2.9     # a normalised mesh spans at most 2 (half-diagonal 1); its label hangs below


def lay_out(items, columns: int = COLUMNS):
    """Each (name, (vertices, triangles), (x, z) rotation in degrees) as a mesh with its field, skeleton
    and label, ``columns`` to a row; returns the mesh objects."""
    from reeb_addon import demo
    from reeb_addon.blender.mesh_io import new_mesh_object

    obs = []
    for k, (name, (v, t), (rx, rz)) in enumerate(items):
        ob = new_mesh_object(name, demo.normalise(v), t, smooth=True)
        ob.rotation_euler = (np.radians(rx), 0.0, np.radians(rz))
        ob.location = (CELL_X * (k % columns), 0.0, -CELL_Z * (k // columns))
        demo.show(ob, label_drop=1.05)
        obs.append(ob)
    return obs


def main():
    import bpy

    import real_meshes
    from reeb_addon import demo, shapes

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default=os.path.join(HERE, "out"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    bpy.ops.wm.read_homefile(use_empty=True)
    meshes = real_meshes.load(tuple(REAL))
    items = [(n, meshes[n], REAL[n]) for n in REAL if n in meshes]
    items += [("figure", shapes.figure(6, 0.6, spacing=0.05, seed=3, articulation=1.0), (0, 0)),
              ("hidden handle", shapes.handle_in_one_band(0.02), (90, 0))]
    lay_out(items)
    path = os.path.join(args.out, "gallery.png")
    demo.render(path, width=1600)
    print(f"wrote {path} ({bpy.context.scene.render.resolution_x} x {bpy.context.scene.render.resolution_y})")


if __name__ == "__main__":
    main()
