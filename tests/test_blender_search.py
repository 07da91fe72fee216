"""Similarity search on real libraries: asset .blend files on disk, collections, the SQLite index, the CLI."""

import json
import os
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_helpers import mesh_object, select_only  # noqa: E402
from reeb_addon import shapes  # noqa: E402
from reeb_addon.library.store import ShapeIndex, content_hash  # noqa: E402

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Families that differ in structure; members differ in pose and detail.
FAMILIES = {
    "quad": [lambda i: shapes.figure(4, 0.15 * i, spacing=0.075, seed=i) for i in range(4)],
    "hexapod": [lambda i: shapes.figure(6, 0.15 * i, spacing=0.075, seed=10 + i) for i in range(4)],
    "biped": [lambda i: shapes.figure(2, 0.2 * i, spacing=0.075, seed=20 + i) for i in range(4)],
    "hand": [lambda i: shapes.hand(5, 0.25 + 0.03 * i, 0.1 * i, spacing=0.05, seed=i) for i in range(4)],
    "torus3": [lambda i: shapes.genus_surface(3, spacing=0.07, hole=0.4 + 0.03 * i) for i in range(4)],
}


def _family_objects():
    out = []
    for fam, makers in FAMILIES.items():
        for i, make in enumerate(makers):
            v, t = make(i)
            out.append((f"{fam}_{i}", fam, v, t))
    return out


@pytest.fixture(scope="module")
def library(tmp_path_factory, addon):
    """An asset library on disk: one .blend per family, every object a marked asset."""
    root = tmp_path_factory.mktemp("assets")
    bpy.ops.wm.read_homefile(use_empty=True)
    members = _family_objects()
    by_family = {}
    for name, fam, v, t in members:
        ob = mesh_object(name, v, t)
        ob.asset_mark()
        ob.asset_data.tags.new(fam)
        by_family.setdefault(fam, []).append(ob)
    for fam, obs in by_family.items():
        bpy.data.libraries.write(str(root / f"{fam}.blend"), set(obs), fake_user=True)
    prefs = bpy.context.preferences.filepaths
    lib = prefs.asset_libraries.new(name="Reeb Test Library", directory=str(root))
    yield {"root": str(root), "name": lib.name, "members": {m[0]: m for m in members}}
    prefs.asset_libraries.remove(prefs.asset_libraries[lib.name])


def _query_object(members, name, seed=0):
    _, _, v, t = members[name]
    rng = np.random.default_rng(seed)
    w = shapes.add_noise(shapes.random_similarity(v, rng, (0.2, 5.0)), t, 0.05, rng)
    return mesh_object(f"query {name}", w, t)


def _library_hashes(root):
    return {f: content_hash(os.path.join(root, f)) for f in os.listdir(root) if f.endswith(".blend")}


def test_asset_library_query_ranks_the_asset_first(scene, library, addon):
    api = addon.api
    before = _library_hashes(library["root"])
    report = api.index_library(library["name"])
    assert len(report.indexed) == len(FAMILIES) and not report.failed
    assert report.shapes == sum(len(m) for m in FAMILIES.values())
    assert os.path.exists(report.db_path) and ".reeb_index.sqlite" not in os.listdir(library["root"])
    for name in ("quad_2", "hand_1", "biped_0"):
        q = _query_object(library["members"], name)
        for method in ("paper", "optimal"):
            matches = api.find_similar(q, library["name"], method=method, top_k=4)
            assert matches[0].name == name, (method, [(m.name, m.dissimilarity) for m in matches])
            family = name.split("_")[0]
            # The paper's greedy correspondence mixes families more than the optimal one does.
            assert sum(m.name.startswith(family) for m in matches) >= (3 if method == "optimal" else 2)
            assert matches[0].library_path.endswith(f"{family}.blend")
    # The user's library files are never written.
    assert _library_hashes(library["root"]) == before


def test_incremental_reindex(scene, library, addon):
    api, root = addon.api, library["root"]
    api.index_library(library["name"])
    again = api.index_library(library["name"])
    assert again.indexed == [] and again.unchanged == len(FAMILIES)
    # Touching a file (new mtime, same bytes) re-hashes it but does not read it.
    path = os.path.join(root, "hand.blend")
    os.utime(path, ns=(1_700_000_000_000_000_000, 1_700_000_000_000_000_000))
    touched = api.index_library(library["name"])
    assert touched.verified == [path] and touched.indexed == []
    # A changed file is the only one read again.
    extra = mesh_object("torus3_extra", *shapes.genus_surface(3, spacing=0.08))
    extra.asset_mark()
    with bpy.data.libraries.load(path, link=False, assets_only=True) as (src, dst):
        dst.objects = list(src.objects)
    bpy.data.libraries.write(path, set(dst.objects) | {extra}, fake_user=True)
    changed = api.index_library(library["name"])
    assert changed.indexed == [path] and changed.shapes == again.shapes + 1
    # A removed file is dropped with its shapes.
    spare = os.path.join(root, "spare.blend")
    bpy.data.libraries.write(spare, {extra}, fake_user=True)
    assert api.index_library(library["name"]).indexed == [spare]
    os.remove(spare)
    dropped = api.index_library(library["name"])
    assert dropped.removed == [spare] and dropped.shapes == changed.shapes


def test_unreadable_file_is_skipped_and_reported(scene, library, addon):
    bad = os.path.join(library["root"], "broken.blend")
    with open(bad, "wb") as fh:
        fh.write(b"BLENDER-v500 this is not a blend file" * 10)
    try:
        report = addon.api.index_library(library["name"])
        assert bad in report.failed
        assert report.shapes == sum(len(m) for m in FAMILIES.values()) + 1  # the extra torus of the test above
        # Recorded: not retried until it changes.
        assert bad not in addon.api.index_library(library["name"]).indexed
    finally:
        os.remove(bad)


def test_corrupt_index_is_set_aside_and_rebuilt(scene, library, addon):
    api = addon.api
    db = api.index_library(library["name"]).db_path
    with open(db, "r+b") as fh:
        fh.seek(0)
        fh.write(b"garbage, not sqlite" * 64)
    for suffix in ("-wal", "-shm"):
        if os.path.exists(db + suffix):
            os.remove(db + suffix)
    report = api.index_library(library["name"])
    assert any("unreadable" in m for m in report.messages)
    assert len(report.indexed) >= len(FAMILIES)
    assert [f for f in os.listdir(os.path.dirname(db)) if ".corrupt-" in f]


def test_index_killed_mid_transaction_keeps_completed_files(tmp_path):
    db = str(tmp_path / "index.sqlite")
    code = f"""
import os, sys
sys.path.insert(0, {ROOT!r})
import numpy as np
from reeb_addon.core import describe
from reeb_addon.library.store import ShapeIndex, FileState
from reeb_addon import shapes
d = describe(*shapes.torus(nu=40, nv=16))
idx = ShapeIndex({db!r}, d.parameters)
idx.put_file("/lib/a.blend", FileState(1, 1, "a"), [("A", d)])
idx.put_file("/lib/b.blend", FileState(2, 2, "b"), [("B1", d), ("B2", d)])
def dying():
    yield ("C1", d)
    os._exit(3)  # killed while the transaction of c.blend is open
idx.put_file("/lib/c.blend", FileState(3, 3, "c"), dying())
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 3, run.stderr
    from reeb_addon.core import describe

    d = describe(*shapes.torus(nu=40, nv=16))
    with ShapeIndex(db, d.parameters) as idx:
        assert set(idx.known_files()) == {"/lib/a.blend", "/lib/b.blend"}
        table, ids = idx.table()
        assert sorted(e.name for e in idx.entries_for(ids)) == ["A", "B1", "B2"]
        assert len(table) == 3
    assert sqlite3.connect(db).execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_collection_library_with_nested_collections(scene, addon):
    api = addon.api
    lib = bpy.data.collections.new("Library")
    scene.collection.children.link(lib)
    nested = bpy.data.collections.new("Nested")
    lib.children.link(nested)
    members = {}
    for k, (name, fam, v, t) in enumerate(_family_objects()):
        ob = mesh_object(name, v, t, collection=nested if k % 2 else lib)
        members[name] = (name, fam, v, t)
    q = _query_object(members, "hexapod_1", seed=4)
    matches = api.find_similar(q, lib, method="optimal", top_k=4)
    assert matches[0].name == "hexapod_1" and matches[0].object is bpy.data.objects["hexapod_1"]
    assert sum(m.name.startswith("hexapod") for m in matches) >= 3
    # Descriptors are cached on the members and reused while nothing changes.
    ob = bpy.data.objects["hexapod_1"]
    key = ob["reeb_descriptor_key"]
    keys = {o.name: o["reeb_descriptor_key"] for o in lib.all_objects}
    api.find_similar(q, lib, method="optimal", top_k=4)
    assert ob["reeb_descriptor_key"] == key
    # A changed member is the only one recomputed; a removed one is gone from the results.
    moved = bpy.data.objects["quad_0"]
    co = np.empty(len(moved.data.vertices) * 3, np.float32)
    moved.data.vertices.foreach_get("co", co)
    moved.data.vertices.foreach_set("co", co * 1.5)
    moved.data.update()
    api.find_similar(q, lib, method="optimal", top_k=4)
    changed = [o.name for o in lib.all_objects if o["reeb_descriptor_key"] != keys[o.name]]
    assert changed == ["quad_0"]
    bpy.data.objects.remove(bpy.data.objects["hexapod_0"])
    assert "hexapod_0" not in [m.name for m in api.find_similar(q, lib, top_k=30)]
    # The operators and the results list.
    s = scene.reeb
    s.library_kind, s.library_collection, s.top_k, s.method = "COLLECTION", lib, 5, "optimal"
    select_only(q)
    assert bpy.ops.reeb.find_similar() == {"FINISHED"}
    assert len(s.results) == 5 and s.results[0].name == "hexapod_1" and s.results[0].source == "Library"
    assert bpy.ops.reeb.select_match(index=0) == {"FINISHED"}
    assert bpy.context.active_object.name == "hexapod_1" and ob.select_get()
    from test_blender_addon import _RecordingLayout

    log = []
    addon.ui.panels.VIEW3D_PT_reeb_match.draw(type("P", (), {"layout": _RecordingLayout(log)})(), bpy.context)
    assert ("operator", "reeb.select_match") in log


def test_asset_operators_find_and_link(scene, library, addon):
    s = scene.reeb
    s.library_kind, s.asset_library, s.method = "ASSET_LIBRARY", library["name"], "optimal"
    assert bpy.ops.reeb.index_library() == {"FINISHED"}
    q = _query_object(library["members"], "torus3_2", seed=2)
    select_only(q)
    assert bpy.ops.reeb.find_similar() == {"FINISHED"}
    assert s.results[0].name.startswith("torus3") and s.results[0].library_path.endswith("torus3.blend")
    n = len(bpy.data.objects)
    assert bpy.ops.reeb.import_match(index=0, method="LINK") == {"FINISHED"}
    linked = [o for o in bpy.data.objects if o.library is not None]
    assert len(bpy.data.objects) == n + 1 and linked and linked[0].name == s.results[0].name
    assert bpy.ops.reeb.import_match(index=0, method="APPEND") == {"FINISHED"}
    assert any(o.name.startswith(s.results[0].name) and o.library is None for o in bpy.data.objects)
    with pytest.raises(RuntimeError, match="no asset library"):
        s.asset_library = "Nope"
        bpy.ops.reeb.find_similar()


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "reeb_addon", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout,
                          env={**os.environ, "BLENDER_USER_RESOURCES": os.environ["BLENDER_USER_RESOURCES"]})


def test_command_line_on_a_folder_of_mesh_files(scene, tmp_path):
    folder = tmp_path / "meshes"
    folder.mkdir()
    exporters = [("obj", lambda p: bpy.ops.wm.obj_export(filepath=p, export_selected_objects=True,
                                                         export_materials=False)),
                 ("ply", lambda p: bpy.ops.wm.ply_export(filepath=p, export_selected_objects=True)),
                 ("stl", lambda p: bpy.ops.wm.stl_export(filepath=p, export_selected_objects=True)),
                 ("glb", lambda p: bpy.ops.export_scene.gltf(filepath=p, use_selection=True,
                                                             export_materials="NONE"))]
    objs = _family_objects()
    for k, (name, fam, v, t) in enumerate(objs[::2]):
        ob = mesh_object(name, v, t)
        select_only(ob)
        ext, export = exporters[k % 4]
        export(str(folder / f"{name}.{ext}"))
    (folder / "junk.obj").write_text("this is not an obj file\nf 1 2 99999\n")
    run = _cli("index", str(folder))
    assert run.returncode == 0, run.stderr[-2000:]
    assert "shapes" in run.stdout and "[1/" in run.stderr
    assert f"{len(objs[::2])} shapes" in run.stdout and "junk.obj" in run.stderr  # one per file, junk reported
    assert {p.suffix for p in folder.iterdir()} >= {".obj", ".ply", ".stl", ".glb"}
    query = tmp_path / "query.ply"
    _, _, v, t = objs[2]
    q = mesh_object("q", shapes.random_similarity(v, np.random.default_rng(1), (0.5, 2.0)), t)
    select_only(q)
    bpy.ops.wm.ply_export(filepath=str(query), export_selected_objects=True)
    run = _cli("query", str(query), "--library", str(folder), "--top", "3", "--json")
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout)
    assert out["matches"][0]["name"] == objs[2][0] and len(out["matches"]) == 3
    table = _cli("query", str(query), "--library", str(folder), "--method", "optimal")
    lines = table.stdout.splitlines()
    assert table.returncode == 0 and lines[1].startswith("-- endpoint count within 2") and objs[2][0] in lines[2]
    missing = _cli("query", str(tmp_path / "nope.obj"), "--library", str(folder))
    assert missing.returncode == 1 and "no such file" in missing.stderr
    assert _cli("index").returncode == 2
    assert _cli("index", str(tmp_path / "no-such-dir")).returncode == 1


def test_a_mesh_file_gives_the_same_descriptor_in_blender_and_without_it(scene, addon, tmp_path):
    """Blender's importers and the bundled reader see the same surface, so the same descriptor."""
    from reeb_addon.library import reading
    from reeb_addon.core.parameters import DescriptorParameters

    api = addon.api
    _, _, v, t = _family_objects()[5]
    src = mesh_object("src", v, t)
    select_only(src)
    files = {"obj": tmp_path / "shape.obj", "stl": tmp_path / "shape.stl", "ply": tmp_path / "shape.ply"}
    bpy.ops.wm.obj_export(filepath=str(files["obj"]), export_selected_objects=True, export_materials=False,
                          export_uv=True, export_normals=True, forward_axis="Y", up_axis="Z")
    bpy.ops.wm.stl_export(filepath=str(files["stl"]), export_selected_objects=True, forward_axis="Y", up_axis="Z")
    bpy.ops.wm.ply_export(filepath=str(files["ply"]), export_selected_objects=True, forward_axis="Y",
                          up_axis="Z", export_normals=False, export_uv=False, export_colors="NONE")
    importers = {"obj": lambda p: bpy.ops.wm.obj_import(filepath=p, forward_axis="Y", up_axis="Z"),
                 "stl": lambda p: bpy.ops.wm.stl_import(filepath=p, forward_axis="Y", up_axis="Z"),
                 "ply": lambda p: bpy.ops.wm.ply_import(filepath=p, forward_axis="Y", up_axis="Z",
                                                        merge_verts=False)}
    for kind, path in files.items():
        before = set(bpy.data.objects)
        importers[kind](str(path))
        (imported,) = [ob for ob in bpy.data.objects if ob not in before]
        in_blender = api.object_descriptor(imported)
        ((_, outside),) = reading.file_shapes(str(path), DescriptorParameters())
        assert outside.n_endpoints == in_blender.n_endpoints and outside.n_loops == in_blender.n_loops, kind
        assert outside.n_nodes == in_blender.n_nodes, kind
        assert np.allclose(outside.features, in_blender.features, atol=1e-5), kind


def test_panel_search_of_a_folder_lists_previews_count_and_time(scene, addon, tmp_path):
    folder = tmp_path / "shapes"
    folder.mkdir()
    objs = _family_objects()
    for name, _, v, t in objs[:8]:
        ob = mesh_object(name, v, t)
        select_only(ob)
        bpy.ops.wm.obj_export(filepath=str(folder / f"{name}.obj"), export_selected_objects=True,
                              export_materials=False)
    q = _query_object({m[0]: m for m in objs}, objs[1][0], seed=4)
    select_only(q)
    s = scene.reeb
    s.library_kind, s.library_folder, s.top_k = "FOLDER", str(folder), 5
    assert bpy.ops.reeb.index_library() == {"FINISHED"}
    assert bpy.ops.reeb.find_similar() == {"FINISHED"}
    assert len(s.results) == 5 and s.results[0].name == objs[1][0] and s.result_seconds > 0
    assert [(r.tier, r.dissimilarity) for r in s.results] == sorted((r.tier, r.dissimilarity) for r in s.results)
    for row in s.results:
        px = addon.ui.previews.pixels(row.preview_key)
        assert px is not None and px.shape == (96, 96, 4)
        assert px[..., 3].any() and px[..., :3].std() > 0.01          # something drawn, and shaded
    from test_blender_addon import _RecordingLayout

    log = []
    addon.ui.panels.VIEW3D_PT_reeb_match.draw(type("P", (), {"layout": _RecordingLayout(log)})(), bpy.context)
    assert ("prop", "library_folder") in log
    assert any(k == "label" and "5 result(s) in" in str(v) for k, v in log)
    with pytest.raises(RuntimeError, match="Choose a library folder"):
        s.library_folder = ""
        bpy.ops.reeb.find_similar()


def test_collection_results_get_a_preview_drawn_from_the_object(scene, addon):
    lib = bpy.data.collections.new("Lib")
    scene.collection.children.link(lib)
    objs = _family_objects()
    for name, _, v, t in objs[:3]:
        mesh_object(name, v, t, collection=lib)
    q = _query_object({m[0]: m for m in objs}, objs[0][0])
    select_only(q)
    s = scene.reeb
    s.library_kind, s.library_collection = "COLLECTION", lib
    assert bpy.ops.reeb.find_similar() == {"FINISHED"}
    assert len(s.results) == 3
    assert all(addon.ui.previews.pixels(r.preview_key)[..., 3].any() for r in s.results)


def _star(arms, length, thickness, bend, spacing=0.05):
    """A flat star of ``arms`` two-segment arms around a ball; ``bend`` folds every arm at its middle."""
    segs = []
    for k in range(arms):
        a = 2 * np.pi * k / arms
        out = np.array([np.cos(a), np.sin(a), 0.0])
        mid = 0.3 * out + 0.5 * length * out
        tip = mid + 0.5 * length * (np.cos(bend) * out + np.sin(bend) * np.array([0.0, 0.0, 1.0]))
        segs += [(0.3 * out, mid), (mid, tip)]

    def sdf(p):
        ds = [shapes.sd_sphere(p, (0, 0, 0), 0.35)] + [shapes.sd_capsule(p, a, b, thickness) for a, b in segs]
        return shapes.smooth_union(ds, 0.05)

    pts = np.array([x for s in segs for x in s])
    return shapes.implicit_mesh(sdf, pts.min(0) - 0.5, pts.max(0) + 0.5, spacing)


def test_star_scene_finds_the_source_and_its_siblings(scene, addon):
    """Stars of 3-6 arms and rings, 5 of each, randomly rotated and scaled; a re-posed copy of a
    5-arm star, through api.find_similar with the default method."""
    rng = np.random.default_rng(12)
    lib = bpy.data.collections.new("Stars")
    scene.collection.children.link(lib)
    members = {}
    for kind in (3, 4, 5, 6, "ring"):
        for i in range(5):
            if kind == "ring":
                v, t = shapes.genus_surface(1, spacing=0.05, hole=rng.uniform(0.35, 0.6), tube_r=rng.uniform(0.15, 0.25))
                args = None
            else:
                args = (kind, rng.uniform(0.8, 1.3), rng.uniform(0.08, 0.14), rng.uniform(0.0, 0.3))
                v, t = _star(*args)
            name = f"star{kind}_{i}"
            mesh_object(name, shapes.random_similarity(v, rng, (0.3, 3.0)), t, collection=lib)
            members[name] = args
    arms, length, thickness, _ = members["star5_2"]
    v, t = _star(arms, length, thickness, bend=1.2)                 # the same star, arms folded up
    query = mesh_object("query", shapes.random_similarity(v, rng, (0.3, 3.0)), t)
    matches = addon.api.find_similar(query, lib, top_k=5)
    names = [m.name for m in matches]
    assert names[0] == "star5_2", names
    assert sum(n.startswith("star5_") for n in names[1:5]) >= 3, names


def test_the_panel_says_which_channels_agree_with_the_top_match(sidebar, addon, tmp_path):
    """Find Similar clicked in the sidebar on a folder: under the results, the top match's line of which
    channels agree (their ranks by each channel alone); the API's top Match carries the same line."""
    from file_helpers import write_off

    folder = tmp_path / "shapes"
    folder.mkdir()
    objs = _family_objects()
    for name, _, v, t in objs[::2]:
        write_off(folder / f"{name}.off", v, t)
    members = {m[0]: m for m in objs}
    query = _query_object(members, "hexapod_0", seed=3)
    select_only(query)
    s = bpy.context.scene.reeb
    s.library_kind, s.library_folder, s.top_k = "FOLDER", str(folder), 5
    assert sidebar("reeb.find_similar") == {"FINISHED"}
    assert s.results[0].name == "hexapod_0"
    why = s.top_why
    assert " agree" in why and "(rank 1" in why, why
    named = [label for label in addon.core.search.explain.CHANNEL_LABELS.values() if label in why]
    assert len(named) == 5, why                                   # every channel is placed
    from test_blender_addon import _RecordingLayout

    log = []
    addon.ui.panels.VIEW3D_PT_reeb_match.draw(type("P", (), {"layout": _RecordingLayout(log)})(), bpy.context)
    labels = [str(v) for k, v in log if k == "label"]
    assert "Why 'hexapod_0':" in labels and why.split("; ")[0] in labels, labels
    matches = addon.api.find_similar(query, str(folder), top_k=5)
    assert matches[0].name == "hexapod_0" and matches[0].why == why and all(m.why == "" for m in matches[1:])
    # A search that fails leaves no line of a search before it.
    s.library_folder = str(tmp_path / "nothing here")
    with pytest.raises(RuntimeError):
        sidebar("reeb.find_similar")
    assert s.top_why == ""
