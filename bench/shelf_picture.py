"""A search shown as the "Similar Shapes" asset shelf shows it: a figure composed from the results' previews.

    .venv/bin/python bench/shelf_picture.py [--out bench/out]

Blender draws no UI headless, so this is not a screenshot: it builds an asset library of generated
shapes (legged figures, hands, tori) in a temporary folder, runs *Find Similar* on one of its assets as
the Asset Browser does (:func:`reeb_addon.api.find_similar_to_asset`), and lays the results' previews out
as the shelf does (its header line, tiles by name, as Blender sorts a shelf), beside the sidebar's list
(ranked, with D). The previews are the add-on's own (headless Blender makes no asset previews; in
Blender the shelf shows each asset's own). Text is drawn by Blender's font module into the image.
Writes ``<out>/shelf.png``; docs/images/shelf.png is a copy.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
os.environ.setdefault("XDG_CACHE_HOME", tempfile.mkdtemp(prefix="reeb-shelf-cache-"))

TILE, GAP, HEADER, LIST_W = 104, 10, 34, 330
BG, TILE_BG, HEADER_BG = (0.16, 0.16, 0.16), (0.23, 0.23, 0.23), (0.2, 0.2, 0.2)
QUERY, TOP = "quadruped_1", 8


def library_shapes():
    from reeb_addon import shapes

    out = {}
    for i in range(4):
        out[f"quadruped_{i}"] = shapes.figure(4, 0.15 * i, spacing=0.075, seed=i)
        out[f"hexapod_{i}"] = shapes.figure(6, 0.15 * i, spacing=0.075, seed=10 + i)
        out[f"biped_{i}"] = shapes.figure(2, 0.2 * i, spacing=0.075, seed=20 + i)
    for i in range(3):
        out[f"hand_{i}"] = shapes.hand(5, 0.25 + 0.03 * i, 0.1 * i, spacing=0.05, seed=i)
        out[f"torus_{i}"] = shapes.genus_surface(2 + i % 2, spacing=0.07, hole=0.4 + 0.03 * i)
    return out


def make_library(root: str) -> str:
    """The shapes as marked object assets, one .blend per family, registered as an asset library."""
    import bpy
    from reeb_addon.blender.mesh_io import new_mesh_object

    bpy.ops.wm.read_homefile(use_empty=True)
    families = {}
    for name, (v, t) in library_shapes().items():
        ob = new_mesh_object(name, v, t)
        ob.asset_mark()
        families.setdefault(name.rsplit("_", 1)[0], set()).add(ob)
    for fam, obs in families.items():
        bpy.data.libraries.write(os.path.join(root, f"{fam}.blend"), obs, fake_user=True)
    return bpy.context.preferences.filepaths.asset_libraries.new(name="Shapes", directory=root).name


def _fill(img, x, y, w, h, rgb):
    """Rectangle with (x, y) its top-left corner, in an image stored top row first."""
    img[y:y + h, x:x + w, :3] = rgb
    img[y:y + h, x:x + w, 3] = 1.0


def compose(query: str, library: str, matches, pictures):
    """(pixels top row first, [(text, x, y from the top, size, rgb)]) of the shelf and the list."""
    shelf = sorted(range(len(matches)), key=lambda k: matches[k].name)     # Blender sorts a shelf by name
    w_shelf = GAP + len(matches) * (TILE + GAP)
    width, height = w_shelf + LIST_W, max(HEADER + TILE + 2 * GAP + 22, HEADER + 24 + 17 * len(matches))
    img = np.zeros((height, width, 4), np.float32)
    _fill(img, 0, 0, width, height, BG)
    _fill(img, 0, 0, w_shelf, HEADER, HEADER_BG)
    texts = [(f"Similar Shapes   |   Similar to '{query}' in {library}: {len(matches)} shape(s)", GAP, 22, 14,
              (0.9, 0.9, 0.9))]
    for slot, k in enumerate(shelf):
        x, y = GAP + slot * (TILE + GAP), HEADER + GAP
        _fill(img, x, y, TILE, TILE, TILE_BG)
        pic = pictures[k]
        if pic is not None:
            p = pic[::-1]                                   # Blender's rows run bottom to top
            h, w = p.shape[:2]
            ox, oy = x + (TILE - w) // 2, y + (TILE - h) // 2
            a = p[..., 3:4]
            img[oy:oy + h, ox:ox + w, :3] = a * p[..., :3] + (1 - a) * img[oy:oy + h, ox:ox + w, :3]
        texts.append((matches[k].name, x + 4, y + TILE + 16, 12, (0.85, 0.85, 0.85)))
    lx = w_shelf + GAP
    _fill(img, w_shelf, 0, LIST_W, height, (0.19, 0.19, 0.19))
    texts.append(("Sidebar ▸ Reeb ▸ Match: the ordered view", lx, 22, 13, (0.9, 0.9, 0.9)))
    for rank, m in enumerate(matches):
        y = HEADER + 10 + rank * 17
        texts.append((f"{rank + 1}.  {m.name}", lx, y + 12, 12, (0.85, 0.85, 0.85)))
        texts.append((f"D {m.dissimilarity:.4f}", lx + 200, y + 12, 12, (0.6, 0.8, 1.0)))
    return img, texts


def write_png(img, texts, path: str):
    import blf
    import bpy
    import imbuf

    h, w = img.shape[:2]
    image = bpy.data.images.new("shelf picture", w, h, alpha=True)
    image.pixels.foreach_set(np.ascontiguousarray(img[::-1]).ravel())
    image.filepath_raw, image.file_format = path, "PNG"
    image.save()
    buf = imbuf.load(path)
    font = 0
    with blf.bind_imbuf(font, buf):
        for text, x, y, size, rgb in texts:
            blf.size(font, size)
            blf.color(font, *rgb, 1.0)
            blf.position(font, x, h - y, 0)
            blf.draw_buffer(font, text)
    imbuf.write(buf, filepath=path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(HERE, "out"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    from reeb_addon import api

    root = tempfile.mkdtemp(prefix="reeb-shelf-library-")
    library = make_library(root)
    query_file = os.path.join(root, "quadruped.blend")
    matches = api.find_similar_to_asset(query_file, QUERY, library, top_k=TOP)
    for rank, m in enumerate(matches):
        print(f"{rank + 1:2d}. {m.name:14s} D {m.dissimilarity:.4f}  {os.path.basename(m.library_path)}")
    pictures = [api.match_preview(m, 96) for m in matches]
    img, texts = compose(QUERY, library, matches, pictures)
    path = os.path.join(args.out, "shelf.png")
    write_png(img, texts, path)
    print(f"{path}: {os.path.getsize(path) // 1024} kB")


if __name__ == "__main__":
    main()
