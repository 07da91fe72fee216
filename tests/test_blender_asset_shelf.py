"""The "Similar Shapes" asset shelf and *Find Similar* on an asset of the Asset Browser, as an artist clicks.

A factory file with an Asset Browser area (the Timeline's area turned into one) and its 3D view; an asset
library of marked assets registered in the Preferences. Headless Blender draws no shelf and no browser,
so it lists no ``AssetRepresentation`` and gives no ``context.asset``: the shelf's class and its poll
functions are tested directly (``asset_poll`` given each asset of the library as the three fields Blender
passes it: ``id_type``, ``full_library_path``, ``name``), and the browser's operator is run in the
browser's context with the asset given explicitly (``library_path`` + ``asset_name``, what the context
menu and the browser's sidebar fill from ``context.asset``). The drop is Blender's own; the test runs what
it runs for each Import Method (Blender's link or append of the asset, then ``object.transform_to_mouse``
in the 3D view) and checks the shelf leaves the drag to Blender.
"""

import json
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from reeb_addon import shapes  # noqa: E402

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOP = 4

FAMILIES = {
    "quad": [shapes.figure(4, 0.15 * i, spacing=0.1, seed=i) for i in range(3)],
    "hexapod": [shapes.figure(6, 0.15 * i, spacing=0.1, seed=10 + i) for i in range(3)],
    "torus": [shapes.genus_surface(2, spacing=0.1, hole=0.4 + 0.05 * i) for i in range(3)],
}
OWN_PREVIEW = "quad_0"      # the one asset saved with a preview of its own


def _own_preview_pixels():
    px = np.zeros((16, 16, 4), np.float32)
    px[..., 0], px[..., 3] = np.linspace(0, 1, 16)[None, :], 1.0
    return px


@pytest.fixture(scope="module")
def library(tmp_path_factory, addon):
    """An asset library of marked object assets, one .blend per family, Import Method Link."""
    from blender_helpers import mesh_object

    root = tmp_path_factory.mktemp("shelf-assets")
    bpy.ops.wm.read_homefile(use_empty=True)
    for fam, members in FAMILIES.items():
        obs = set()
        for i, (v, t) in enumerate(members):
            ob = mesh_object(f"{fam}_{i}", v, t)
            ob.asset_mark()
            if ob.name == OWN_PREVIEW:
                preview = ob.preview_ensure()
                preview.image_size = (16, 16)
                preview.image_pixels_float.foreach_set(_own_preview_pixels().ravel())
            obs.add(ob)
        bpy.data.libraries.write(str(root / f"{fam}.blend"), obs, fake_user=True)
    prefs = bpy.context.preferences.filepaths
    lib = prefs.asset_libraries.new(name="Shelf Test Library", directory=str(root))
    lib.import_method = "LINK"
    assets = [(str(root / f"{fam}.blend"), f"{fam}_{i}") for fam, m in FAMILIES.items() for i in range(len(m))]
    yield SimpleNamespace(root=str(root), name=lib.name, assets=assets, path=lambda fam: str(root / f"{fam}.blend"))
    prefs.asset_libraries.remove(prefs.asset_libraries[lib.name])


@pytest.fixture
def screen(addon):
    """The factory file with its Timeline turned into an Asset Browser: ``browser(idname, **props)`` runs an
    operator in the browser's main region, ``view3d(...)`` in the 3D view's, ``sidebar(...)`` in its sidebar."""
    bpy.ops.wm.read_homefile()
    window = bpy.context.window
    browser = next(a for a in window.screen.areas if a.ui_type == "TIMELINE")
    browser.ui_type = "ASSETS"
    view3d = next(a for a in window.screen.areas if a.type == "VIEW_3D")

    from blender_helpers import clicker

    return SimpleNamespace(browser=clicker(window, browser), view3d=clicker(window, view3d),
                           sidebar=clicker(window, view3d, "UI"), window=window)


def _ui(addon, name):
    """A module of the enabled add-on's UI (its own instance: the previews and the shelf's cache live there)."""
    import importlib
    return importlib.import_module(f"{addon.__name__}.ui.{name}")


def _rows():
    s = bpy.context.scene.reeb
    return [(r.library_path, r.name, r.dissimilarity) for r in s.results]


def _asset(path, name, id_type="OBJECT"):
    """An asset as the shelf's asset_poll sees it (Blender passes these three fields; see the docstring)."""
    return SimpleNamespace(id_type=id_type, full_library_path=path, name=name)


def _find_from_browser(screen, library, name="quad_1", **props):
    fam = name.split("_")[0]
    assert screen.browser.area.spaces.active.browse_mode == "ASSETS"
    return screen.browser("reeb.find_similar_asset", library_path=library.path(fam), asset_name=name,
                          top_k=TOP, **props)


def test_shelf_and_browser_entries_are_registered_for_blenders_own_drag(addon):
    shelf = bpy.types.VIEW3D_AST_reeb_similar
    assert issubclass(shelf, bpy.types.AssetShelf) and shelf.bl_space_type == "VIEW_3D"
    # Dragging stays Blender's own asset drop: no drag operator of ours, dragging not switched off.
    assert "NO_ASSET_DRAG" not in shelf.bl_options and not getattr(shelf, "bl_drag_operator", "")
    assert "DEFAULT_VISIBLE" in shelf.bl_options
    assert bpy.types.VIEW3D_HT_reeb_similar_shelf.bl_region_type == "ASSET_SHELF_HEADER"
    menu = bpy.types.ASSETBROWSER_MT_context_menu
    assert any(getattr(f, "__name__", "") == "asset_context_menu" for f in menu._dyn_ui_initialize())
    assert bpy.types.ASSETBROWSER_PT_reeb_similar.bl_space_type == "FILE_BROWSER"


def test_find_similar_from_the_asset_browser_fills_shelf_and_list(screen, library, addon):
    before = {f: os.path.getmtime(os.path.join(library.root, f)) for f in os.listdir(library.root)}
    assert _find_from_browser(screen, library) == {"FINISHED"}
    s = bpy.context.scene.reeb
    rows = _rows()
    assert s.query_name == "quad_1" and len(rows) == TOP
    # The asset itself is left out; its family comes first; the list is ordered by D.
    assert ("quad_1" not in [r[1] for r in rows]) and {r[1] for r in rows[:2]} == {"quad_0", "quad_2"}
    assert [r[2] for r in rows] == sorted(r[2] for r in rows)
    assert rows == [(m.library_path, m.name, pytest.approx(m.dissimilarity, abs=1e-6)) for m in
                    addon.api.find_similar_to_asset(library.path("quad"), "quad_1", top_k=TOP)]
    # The open file was not touched (nothing linked or appended), nor the library's files.
    assert not bpy.data.libraries and not [o for o in bpy.data.objects if o.name.startswith(("quad", "hex"))]
    assert {f: os.path.getmtime(os.path.join(library.root, f)) for f in os.listdir(library.root)
            if f in before} == before
    # The 3D view now shows the shelf and the sidebar; the shelf polls in the 3D view's object mode.
    space = screen.view3d.area.spaces.active
    assert space.show_region_asset_shelf and space.show_region_ui
    shelf = bpy.types.VIEW3D_AST_reeb_similar
    with bpy.context.temp_override(window=screen.window, area=screen.view3d.area, region=screen.view3d.region):
        assert shelf.poll(bpy.context)
    # asset_poll admits exactly the results, of every asset of the library; never another ID type.
    admitted = {(p, n) for p, n in library.assets if shelf.asset_poll(_asset(p, n))}
    assert admitted == {(p, n) for p, n, _ in rows}
    assert not shelf.asset_poll(_asset(rows[0][0], rows[0][1], id_type="MATERIAL"))
    # The header says what the shelf was ranked against.
    header = _ui(addon, "asset_shelf").header_text(bpy.context.scene)
    assert "'quad_1'" in header and library.name in header and f"{TOP} shape(s)" in header


def test_the_browser_library_and_errors(screen, library, addon):
    # An asset that is not in the file says so, in one line.
    with pytest.raises(RuntimeError, match="no mesh object named 'nothing'"):
        screen.browser("reeb.find_similar_asset", library_path=library.path("quad"), asset_name="nothing")
    with pytest.raises(RuntimeError, match="Choose an object asset"):
        screen.browser("reeb.find_similar_asset")
    # A file outside every asset library, with no library named, says where to add it.
    outside = os.path.join(os.path.dirname(library.root), "outside.blend")
    with pytest.raises(RuntimeError, match="in no asset library"):
        screen.browser("reeb.find_similar_asset", library_path=outside, asset_name="quad_1")
    # No results: the shelf does not poll (no empty shelf in the viewport).
    bpy.context.scene.reeb.results.clear()
    with bpy.context.temp_override(window=screen.window, area=screen.view3d.area, region=screen.view3d.region):
        assert not bpy.types.VIEW3D_AST_reeb_similar.poll(bpy.context)
    # Headless Blender gives the browser no active asset: its sidebar entry does not poll without one.
    with bpy.context.temp_override(window=screen.window, area=screen.browser.area, region=screen.browser.region):
        assert not bpy.types.ASSETBROWSER_PT_reeb_similar.poll(bpy.context)


def _cli(library, fam, name, top):
    run = subprocess.run([sys.executable, "-m", "reeb_addon", "query", library.path(fam), "--object", name,
                          "--library", library.root, "--top", str(top), "--json", "--jobs", "1"],
                         capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)["matches"]


def test_one_ranking_for_an_asset_however_it_is_the_query(screen, library, addon):
    """The active object (the asset appended), the .blend on the command line, the asset in the browser."""
    name = "hexapod_2"
    assert _find_from_browser(screen, library, name) == {"FINISHED"}
    browser = [(n, d) for _, n, d in _rows()]
    # The command line ranks the asset itself first (D 0); the browser leaves it out.
    cli = _cli(library, "hexapod", name, TOP + 1)
    assert cli[0]["name"] == name and cli[0]["dissimilarity"] == pytest.approx(0, abs=1e-9)
    assert [n for n, _ in browser] == [m["name"] for m in cli[1:]]
    assert [d for _, d in browser] == pytest.approx([m["dissimilarity"] for m in cli[1:]], abs=1e-6)
    # The asset appended into the file and searched from the sidebar as the active object.
    ob, _ = addon.api.bring_asset(addon.api.Match(name, 0.0, library.path("hexapod"),
                                                  library_path=library.path("hexapod")), "APPEND")
    from blender_helpers import select_only
    select_only(ob)
    s = bpy.context.scene.reeb
    s.library_kind, s.asset_library = "ASSET_LIBRARY", library.name
    assert screen.sidebar("reeb.find_similar", top_k=TOP + 1) == {"FINISHED"}
    active = [(n, d) for _, n, d in _rows()]
    assert active[0] == (name, pytest.approx(0, abs=1e-9))
    assert active[1:] == [(n, pytest.approx(d, abs=1e-6)) for n, d in browser]
    # A search from the sidebar over an asset library opens the shelf too.
    assert screen.sidebar.area.spaces.active.show_region_asset_shelf


def _blender_asset_drop(screen, path, name, method):
    """What Blender's asset drop runs for an object asset: the asset brought in by ``method`` (its link or
    append, as the drag's import settings say), then ``object.transform_to_mouse`` in the 3D view."""
    directory = os.path.join(path, "Object") + os.sep
    before = set(bpy.data.objects)
    if method == "LINK":
        screen.view3d("wm.link", directory=directory, filename=name, instance_object_data=False)
    else:
        screen.view3d("wm.append", directory=directory, filename=name, clear_asset_data=True,
                      do_reuse_local_id=method == "APPEND_REUSE", instance_object_data=False)
    (ob,) = set(bpy.data.objects) - before
    screen.view3d("object.transform_to_mouse", session_uid=ob.session_uid, drop_x=200, drop_y=150)
    return ob


@pytest.mark.parametrize("method", ["LINK", "APPEND", "APPEND_REUSE"])
def test_a_shelf_asset_dropped_comes_by_its_librarys_import_method(screen, library, addon, method):
    lib = bpy.context.preferences.filepaths.asset_libraries[library.name]
    try:
        lib.import_method = method
    except TypeError:        # 5.0 and later: Link, Append and Pack for a library; 4.x: Link, Append, Append (Reuse)
        pytest.skip(f"this Blender's asset libraries offer no {method}")
    try:
        assert _find_from_browser(screen, library, "torus_0") == {"FINISHED"}
        path, name, _ = _rows()[0]
        assert bpy.types.VIEW3D_AST_reeb_similar.asset_poll(_asset(path, name))
        # The drag's import settings come from the library: what the add-on reads for its own Link button.
        assert addon.api.asset_import_method(path) == method
        ob = _blender_asset_drop(screen, path, name, method)
        assert ob.name.startswith(name) and ob.name in bpy.context.scene.objects
        assert (ob.library is not None) == (method == "LINK")
        if method != "LINK":
            assert ob.asset_data is None            # an appended copy is no longer an asset
        # The sidebar's Link / Append button brings the same row in the same way.
        s = bpy.context.scene.reeb
        s.result_index = 0
        assert screen.view3d("reeb.import_match") == {"FINISHED"}
        ours = bpy.context.view_layer.objects.active
        assert (ours.library is not None) == (method == "LINK")
        if method == "APPEND_REUSE":
            assert ours.data == ob.data or ours.data.name.startswith(ob.data.name.split(".")[0])
    finally:
        lib.import_method = "LINK"


def test_previews_are_the_assets_own_else_ours(screen, library, addon):
    api = addon.api
    own = api.match_preview(api.Match(OWN_PREVIEW, 0.0, "", library_path=library.path("quad")))
    assert own is not None and own.shape == (16, 16, 4)
    np.testing.assert_allclose(own, _own_preview_pixels(), atol=1e-2)
    ours = api.match_preview(api.Match("quad_1", 0.0, "", library_path=library.path("quad")), 48)
    assert ours.shape == (48, 48, 4) and 0.05 < (ours[..., 3] > 0).mean() < 0.95
    # The list's rows get them: the asset's own where it has one.
    assert _find_from_browser(screen, library, "quad_2") == {"FINISHED"}
    previews = _ui(addon, "previews")
    rows = {r.name: r.preview_key for r in bpy.context.scene.reeb.results}
    assert previews.pixels(rows[OWN_PREVIEW]).shape == (16, 16, 4)
    assert previews.pixels(rows["quad_1"]).shape == (96, 96, 4)
