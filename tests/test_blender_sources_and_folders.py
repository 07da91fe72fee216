"""Issue 25 in Blender: a deleted source takes its skeleton, markers and rig with it (and
``orphans_purge`` then removes it and its mesh); Clear Reeb Data with nothing selected clears what a
deleted source left; linked duplicates are told plainly their mesh is shared; the Folder field takes
``~``, ``//``, relative and absolute paths; a failed search clears the old results and says why; the
add-on logs to the system console and its user folder."""

import logging
import os

import pytest

from file_helpers import write_off
from reeb_addon import shapes

bpy = pytest.importorskip("bpy")
pytestmark = pytest.mark.blender


def _sphere(click, name="Src"):
    click("mesh.primitive_uv_sphere_add")
    ob = bpy.context.active_object
    ob.name = name
    return ob


def _delete(click, *obs):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in obs:
        o.select_set(True)
    with bpy.context.temp_override(window=click.window, area=click.area,
                                   region=next(r for r in click.area.regions if r.type == "WINDOW")):
        bpy.ops.object.delete()


def test_deleting_a_source_takes_its_skeleton_markers_and_rig(sidebar, addon):
    ob = _sphere(sidebar)
    mesh_name = ob.data.name
    addon.api.build_skeleton(ob)
    addon.api.build_armature(ob, weights="REEB")
    made = [o.name for o in bpy.data.objects if o.get("reeb_source") == ob]
    assert len(made) == 3 and ob.users > 1
    _delete(sidebar, ob)
    assert not [n for n in made if n in bpy.data.objects]
    bpy.data.orphans_purge(do_recursive=True)
    assert "Src" not in bpy.data.objects and mesh_name not in bpy.data.meshes


def test_clear_data_with_nothing_selected_clears_what_a_deleted_source_left(sidebar, addon):
    from bl_ext.dev.reeb_addon.reeb_addon.ui import operators        # the handler of the enabled add-on

    ob = _sphere(sidebar)
    addon.api.build_skeleton(ob)
    handlers = bpy.app.handlers.depsgraph_update_post
    handlers.remove(operators.clear_left_behind)       # as in a file whose source went while we were off
    try:
        _delete(sidebar, ob)
        assert len([o for o in bpy.data.objects if o.get("reeb_role")]) == 2
        for o in bpy.context.view_layer.objects:
            o.select_set(False)
        assert sidebar("reeb.clear_data") == {"FINISHED"}
        assert not [o for o in bpy.data.objects if o.get("reeb_role")]
    finally:
        handlers.append(operators.clear_left_behind)


def test_linked_duplicates_are_told_their_mesh_is_shared(sidebar, addon):
    a = _sphere(sidebar, "A")
    b = a.copy()
    bpy.context.scene.collection.objects.link(b)
    b.name = "B"
    addon.api.build_armature(a, weights="REEB")
    groups = set(a.vertex_groups.keys())
    with pytest.raises(addon.api.ReebError, match="shares its mesh data .* with 'A', which has a rig"):
        addon.api.build_armature(b, weights="REEB")
    assert set(a.vertex_groups.keys()) == groups and groups          # A's rig and groups untouched


def test_the_folder_field_takes_home_blend_relative_and_relative_paths(sidebar, addon, tmp_path, monkeypatch):
    folder_path = addon.api.folder_path
    monkeypatch.setenv("HOME", str(tmp_path))
    assert folder_path("~/lib") == str(tmp_path / "lib")
    assert folder_path(str(tmp_path / "abs")) == str(tmp_path / "abs")
    monkeypatch.chdir(tmp_path)
    assert folder_path("lib") == str(tmp_path / "lib")                # unsaved: the current directory
    saved = tmp_path / "project"
    saved.mkdir()
    bpy.ops.wm.save_as_mainfile(filepath=str(saved / "scene.blend"))
    assert folder_path("//lib") == str(saved / "lib") == folder_path("lib")
    assert folder_path("//lib/") == str(saved / "lib")


def test_a_failed_search_clears_the_old_results_and_says_why(sidebar, addon, tmp_path, monkeypatch):
    lib = tmp_path / "lib"
    lib.mkdir()
    for i in range(3):
        write_off(lib / f"s{i}.off", *shapes.figure(2 + i, 0.1, spacing=0.1, seed=i))
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    _sphere(sidebar)
    s = bpy.context.scene.reeb
    s.library_kind, s.library_folder = "FOLDER", "~/lib"
    assert sidebar("reeb.find_similar") == {"FINISHED"} and len(s.results) == 3
    s.library_folder = "~/gone"
    with pytest.raises(RuntimeError, match="library folder .*gone does not exist"):   # the report, in one line
        sidebar("reeb.find_similar")
    assert len(s.results) == 0 and s.query_name == ""


def test_the_log_reaches_the_system_console_and_a_file_in_the_user_folder(addon):
    from bl_ext.dev.reeb_addon.reeb_addon.ui import registration

    path = registration.log_file()
    assert path and os.path.dirname(path) == bpy.utils.extension_path_user(
        addon.__name__.rsplit(".", 1)[0])
    logger = logging.getLogger(addon.__name__ + ".library.indexer")
    try:
        raise KeyError("a bug of ours")
    except KeyError:
        logger.error("x.off: failed in reeb_addon's own code", exc_info=True)
    for handler in logging.getLogger(addon.__name__).handlers:
        handler.flush()
    text = open(path, encoding="utf-8").read()
    assert "x.off: failed in reeb_addon's own code" in text and "KeyError: 'a bug of ours'" in text
