"""A picture of a search: a query and its top 5 matches, one row per method (Workbench, headless).

    .venv/bin/python bench/search_picture.py [--out bench/out]

The library: 4 members of each of 12 generated classes (bench/dataset.py) and
the real meshes the bench fetches (Debian's libcgal-demo data, grouped into
quadrupeds, humanoids, hands, tori of genus 1-3 and other shapes). Two
queries: a re-posed generated quadruped not in the library, and the real
camel (left out of the library). Each row shows the query (blue), then its
top 5 by ``paper``, ``optimal`` and ``fused`` (the default), each labelled with
its rank and D; matches of the query's own class are green, others grey.
Prints, per row, how many of the top 5 are of the query's class (the README's
caption is written from those numbers). Writes ``<out>/search.png``; a second picture, ``<out>/scene.png``, shows the
scene as an artist sees it after the three operators: the query with its
field and skeleton beside its best match (field and skeleton too), and the
next matches coloured the same way (green: the query's class, grey: another).
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, ".."))

import dataset  # noqa: E402

GENERATED = ("biped", "tripod", "quadruped", "hexapod", "hand", "claw", "torus", "double torus", "snake",
             "cup", "chair", "vase")
REAL_CLASS = {"camel": "quadruped", "cow": "quadruped", "elephant": "quadruped", "dino": "quadruped",
              "bear": "quadruped", "elk": "quadruped", "pig": "quadruped", "armadillo": "biped", "man": "biped",
              "hand": "hand", "eight": "double torus", "double-torus-example": "double torus", "knot1": "torus",
              "3torus": "triple torus", "mushroom": "other", "femur": "other"}
METHODS = ("paper", "optimal", "fused")
QUERY_RGBA, SAME_RGBA, OTHER_RGBA = (0.25, 0.55, 1.0, 1.0), (0.2, 0.85, 0.35, 1.0), (0.55, 0.55, 0.58, 1.0)
CELL = 2.4


def library(rng):
    import real_meshes

    items = [(f"{c} {i + 1}", c, v, t) for i, (c, v, t) in
             enumerate(dataset.make(4, seed=5, classes=GENERATED))]
    items = [(f"{c} {k % 4 + 1}", c, v, t) for k, (_, c, v, t) in enumerate(items)]
    try:
        real = real_meshes.load(tuple(REAL_CLASS))
    except Exception as exc:  # no network, no apt: the generated half still makes the picture
        print(f"real meshes unavailable ({exc}); generated shapes only")
        real = {}
    items += [(name, REAL_CLASS[name], v, t) for name, (v, t) in real.items()]
    return items


def ranked(query, descs, method, k=5):
    from reeb_addon.core import rank

    return rank(query, descs, method=method, top_k=k)


def place(name, v, t, location, rgba):
    from reeb_addon import demo
    from reeb_addon.blender.mesh_io import new_mesh_object

    ob = new_mesh_object(name, demo.normalise(v) * 0.95, t, smooth=True)
    ob.location = location
    ob.color = rgba
    return ob


def paint(ob, rgba):
    """A plain colour attribute on ``ob``: the scene is rendered in attribute-colour mode (the
    fields of the query and its best match), where an object colour would not show."""
    mesh = ob.data
    mesh.color_attributes.new("class colour", "FLOAT_COLOR", "POINT")
    mesh.color_attributes["class colour"].data.foreach_set("color", np.tile(rgba, len(mesh.vertices)))
    mesh.color_attributes.active_color_name = "class colour"


def search_rows(items, descs, queries, k=5):
    """Objects and labels of the picture, one row per query and method; returns the rows as
    (query, method, names of the top ``k``, how many of them are of the query's class)."""
    from reeb_addon import demo

    rows = []
    for q_name, q_class, (qv, qt), q_desc in queries:
        for method in METHODS:
            z = -CELL * len(rows)
            place(f"query {q_name} {method}", qv, qt, (0.0, 0.0, z), QUERY_RGBA)
            demo.label(f"{method}\nquery: {q_name}", (0.0, -1.2, z - 1.0), size=0.17)
            names, same = [], 0
            for col, r in enumerate(ranked(q_desc, descs, method, k), start=1):
                name, cls, v, t = items[r.position]
                same += cls == q_class
                names.append(name if cls == q_class else f"*{name}*")
                place(f"{method} {col} {name}", v, t, (CELL * col, 0.0, z), SAME_RGBA if cls == q_class else OTHER_RGBA)
                demo.label(f"{col}. {name}\nD = {r.dissimilarity:.3g}", (CELL * col, -1.2, z - 1.0), size=0.17)
            rows.append((q_name, method, names, same))
    return rows


def print_rows(rows, k=5):
    """The picture's rows as a table: what its caption may say (class members among the top k)."""
    print(f"| query | method | in the query's class, of the top {k} | top {k} (*other classes*) |")
    print("|---|---|--:|---|")
    for q_name, method, names, same in rows:
        print(f"| {q_name} | {method} | {same} | {', '.join(names)} |")


def main():
    import bpy

    from reeb_addon import shapes
    from reeb_addon.core import describe

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(HERE, "out"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(3)
    items = library(rng)
    camel = [it for it in items if it[0] == "camel"]
    items = [it for it in items if it[0] != "camel"]
    descs = [describe(v, t) for _, _, v, t in items]
    qv, qt = dataset.CLASSES["quadruped"](np.random.default_rng(99), 0.07)
    qv = shapes.random_similarity(qv, rng, (0.5, 2.0))
    queries = [("re-posed quadruped", "quadruped", (qv, qt), describe(qv, qt))]
    if camel:
        _, _, cv, ct = camel[0]
        queries.append(("camel (real)", "quadruped", (cv, ct), describe(cv, ct)))

    from reeb_addon import demo

    bpy.ops.wm.read_homefile(use_empty=True)
    print_rows(search_rows(items, descs, queries))
    path = os.path.join(args.out, "search.png")
    demo.render(path, width=1100, color_type="OBJECT")
    print(f"wrote {path}")

    bpy.ops.wm.read_homefile(use_empty=True)
    _artist_scene(items, descs, queries[0])
    path = os.path.join(args.out, "scene.png")
    demo.render(path, width=1400)
    print(f"wrote {path}")


def _artist_scene(items, descs, query):
    """The query and its best match with field and skeleton, the next matches green (the query's
    class) or grey (another)."""
    import bpy

    from reeb_addon import demo

    q_name, q_class, (qv, qt), q_desc = query
    lib = bpy.data.collections.new("Library")
    bpy.context.scene.collection.children.link(lib)
    query_ob = place("query", qv, qt, (0.0, 0.0, 0.0), QUERY_RGBA)
    demo.show(query_ob, label_drop=1.05)
    best = ranked(q_desc, descs, "fused", k=6)
    for col, r in enumerate(best, start=1):
        name, cls, v, t = items[r.position]
        ob = place(name, v, t, (CELL * col, 0.0, 0.0), SAME_RGBA if cls == q_class else OTHER_RGBA)
        bpy.context.scene.collection.objects.unlink(ob)
        lib.objects.link(ob)
        if col == 1:                                       # the selected match: field and skeleton too
            ob.name = f"best, D = {r.dissimilarity:.3g}"
            demo.show(ob, label_drop=1.05)
        else:
            paint(ob, SAME_RGBA if cls == q_class else OTHER_RGBA)
            demo.label(f"{name}\nD = {r.dissimilarity:.3g}", (ob.location[0], -1.2, -1.05), size=0.2)


if __name__ == "__main__":
    main()
