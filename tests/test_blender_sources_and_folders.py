"""Issue 25 in Blender: a deleted source takes its skeleton, markers and rig with it (and
``orphans_purge`` then removes it and its mesh); Clear Reeb Data with nothing selected clears what a
deleted source left; linked duplicates are told plainly their mesh is shared; the Folder field takes
``~``, ``//``, relative and absolute paths; a failed search clears the old results and says why; the
add-on logs to the system console and its user folder."""

import logging
import os

import numpy as np
import pytest

from blender_helpers import select_only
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


def test_linked_duplicates_rigged_all_share_one_rig_and_one_set_of_groups(sidebar, addon):
    api = addon.api
    a = _sphere(sidebar, "A")
    b = a.copy()
    bpy.context.scene.collection.objects.link(b)
    b.name = "B"
    b.location.x += 3.0
    c = a.copy()
    bpy.context.scene.collection.objects.link(c)
    c.name = "C"
    rig_a = api.build_armature(a, weights="REEB")
    groups = set(a.vertex_groups.keys())
    rig_b = api.build_armature(b, weights="REEB", rig_shared="ALL")
    # B's rig: its own object, a linked duplicate of A's (one armature), placed to B as A's is to A.
    assert rig_b != rig_a and rig_b.data == rig_a.data and b.parent == rig_b and api.rig_of(b) == rig_b
    assert [m.object for m in b.modifiers if m.type == "ARMATURE"] == [rig_b] and set(b.vertex_groups.keys()) == groups
    assert np.allclose(np.array(rig_b.matrix_world.translation) - np.array(rig_a.matrix_world.translation),
                       [3.0, 0.0, 0.0], atol=1e-6)
    assert api.rig_of(c) is None                                   # only the one asked for
    # Rebuilding A (the default, REFUSE) rebuilds the shared armature; B follows it.
    api.build_armature(a, weights="REEB", bones_per_branch=2)
    assert rig_b.data == rig_a.data and rig_b["reeb_rig"] == rig_a["reeb_rig"] and api.rig_of(a) == rig_a
    # From the menu with Rig All: the duplicate without a rig gets one too.
    select_only(a)
    assert sidebar("reeb.build_armature", weights="REEB", rig_shared="ALL") == {"FINISHED"}
    assert api.rig_of(c) is not None and api.rig_of(c).data == rig_a.data and c.parent == api.rig_of(c)
    # Clearing one leaves the others their groups; the last takes them.
    groups = set(a.vertex_groups.keys())
    assert api.clear_rig(b) == 1 and b.parent is None and not [m for m in b.modifiers if m.type == "ARMATURE"]
    assert set(a.vertex_groups.keys()) == groups and groups and api.rig_of(a) == rig_a
    assert api.clear_rig(c) == 1 and api.clear_rig(a) == 1
    assert len(a.vertex_groups) == 0 and not [o for o in bpy.data.objects if o.type == "ARMATURE"]
    assert len(bpy.data.armatures) == 0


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
