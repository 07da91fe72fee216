"""The library in Blender: the panel's float32 parameters share the
command line's index, glTF folders leave the open file alone, planning is done in steps, and
the index stays out of the library unless asked."""

import os
import subprocess
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_helpers import mesh_object, select_only  # noqa: E402
from file_helpers import write_off  # noqa: E402
from reeb_addon import shapes  # noqa: E402

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))




def _folder(tmp_path, n=3):
    lib = tmp_path / "lib"
    lib.mkdir()
    for i in range(n):
        write_off(lib / f"s{i}.off", *shapes.figure(2 + i, 0.1, spacing=0.1, seed=i))
    return lib


@pytest.fixture
def beside(addon):
    prefs = bpy.context.preferences.addons[addon.__name__.rsplit(".", 1)[0]].preferences
    prefs.index_beside_library = True
    yield prefs
    prefs.index_beside_library = False


def test_the_panels_float32_settings_read_nothing_the_command_line_indexed(scene, addon, tmp_path, beside):
    lib = _folder(tmp_path)
    run = subprocess.run([sys.executable, "-m", "reeb_addon", "index", str(lib), "--index",
                          str(lib / ".reeb_index.sqlite")], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    s = scene.reeb
    assert s.prune_threshold != 0.01                       # the panel holds a 32-bit float
    report = addon.api.index_library(str(lib), resolution=s.resolution, prune_threshold=s.prune_threshold)
    assert report.indexed == [] and report.unchanged == 3 and report.db_path == str(lib / ".reeb_index.sqlite")


def test_by_default_the_index_is_in_the_extensions_user_folder(scene, addon, tmp_path):
    lib = _folder(tmp_path, 2)
    report = addon.api.index_library(str(lib))
    assert report.shapes == 2 and sorted(os.listdir(lib)) == ["s0.off", "s1.off"]
    assert os.path.commonpath([report.db_path, os.environ["BLENDER_USER_RESOURCES"]]) == \
        os.environ["BLENDER_USER_RESOURCES"]


def test_a_glb_folder_search_leaves_the_open_file_alone(scene, addon, tmp_path):
    import trimesh

    lib = _folder(tmp_path, 2)
    v, t = shapes.figure(4, 0.2, spacing=0.08, seed=3)
    trimesh.Scene(trimesh.Trimesh(v, t, process=False)).export(str(lib / "four.glb"))
    a = mesh_object("A", v, t)
    b = mesh_object("B", *shapes.torus(nu=32, nv=12))
    select_only(b)
    a.select_set(True)
    before = {"selected": {o.name for o in bpy.context.selected_objects},
              "active": bpy.context.view_layer.objects.active.name,
              "data": {k: len(getattr(bpy.data, k)) for k in ("objects", "meshes", "materials", "images",
                                                              "cameras", "lights", "collections")}}
    matches = addon.api.find_similar(a, str(lib), top_k=3)
    assert matches[0].name == "four" and matches[0].dissimilarity <= 0.02
    after = {"selected": {o.name for o in bpy.context.selected_objects},
             "active": bpy.context.view_layer.objects.active.name,
             "data": {k: len(getattr(bpy.data, k)) for k in before["data"]}}
    assert after == before


def test_library_messages_and_steps(scene, addon, tmp_path):
    api = addon.api
    ob = mesh_object("Q", *shapes.figure(3, 0.1, spacing=0.1, seed=1))
    with pytest.raises(api.ReebError, match="library folder .*missing.* does not exist"):
        api.find_similar(ob, str(tmp_path / "missing" / "dir"))
    lib = _folder(tmp_path, 3)
    with pytest.raises(api.ReebError, match="is a file, not a folder"):
        api.find_similar(ob, str(lib / "s0.off"))
    phases = [step.phase for step in api.index_library_steps(str(lib))]
    # The walk and the check of each file are steps (Esc is answered between them), then one per file described.
    assert phases == ["listing"] + ["checking"] * 3 + ["describing"] * 3


def test_an_undecodable_file_name_in_a_searched_folder_is_reported_not_raised(scene, addon, tmp_path):
    lib = _folder(tmp_path, 2)
    with open(os.path.join(os.fsencode(lib), b"caf\xe9.off"), "wb") as fh:
        fh.write((lib / "s0.off").read_bytes())
    ob = mesh_object("Q", *shapes.figure(2, 0.1, spacing=0.1, seed=0))
    matches = addon.api.find_similar(ob, str(lib), top_k=2)
    assert matches[0].name == "s0"
    report = addon.api.index_library(str(lib))
    assert report.shapes == 2 and any("caf\\xe9.off" in reason for reason in report.not_read.values())
