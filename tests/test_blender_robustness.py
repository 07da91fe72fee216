"""Section 5.2 with a real decimator: Blender's Decimate modifier, 25.6k -> 1.6k faces."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import meshes  # noqa: E402
from blender_helpers import mesh_object, select_only  # noqa: E402
from reeb_addon.blender.mesh_io import read_object  # noqa: E402
from reeb_addon.core import describe  # noqa: E402

pytestmark = pytest.mark.blender


@pytest.mark.parametrize("kind", ["figure3", "figure4", "figure6"])
def test_decimation_keeps_endpoint_count(kind):
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = meshes.articulated(kind, 25_600)
    ob = mesh_object(kind, v, t)
    full = describe(v, t).n_endpoints
    for faces in (6_400, 1_600):
        mod = ob.modifiers.new("Decimate", "DECIMATE")
        mod.ratio = faces / len(t)
        data = read_object(ob, use_modifiers=True)
        assert abs(len(data.triangles) - faces) < 0.1 * faces
        assert abs(describe(data.vertices, data.triangles).n_endpoints - full) <= 1, faces
        ob.modifiers.remove(mod)
    assert len(ob.modifiers) == 0 and np.isfinite(v).all()


def _failing(exc):
    def fail(*_args, **_kwargs):
        raise exc
    return fail


def test_operators_report_unexpected_errors_in_one_line(addon, monkeypatch):
    """Whatever an object meets (here a KeyError and a MemoryError from inside the api) is one report
    line, the operator is cancelled, and the objects stay as they were."""
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Figure", *meshes.articulated("figure4", 2000))
    select_only(ob)
    monkeypatch.setattr(addon.api, "compute_field", _failing(KeyError("position")))
    with pytest.raises(RuntimeError, match=r"'Figure': KeyError: 'position'"):
        bpy.ops.reeb.compute_field()
    assert "reeb_field" not in ob.data.attributes
    monkeypatch.setattr(addon.api, "search_steps", _failing(MemoryError()))
    lib = bpy.data.collections.new("Lib")
    bpy.context.scene.collection.children.link(lib)
    mesh_object("other", *meshes.articulated("figure3", 2000), collection=lib)
    s = bpy.context.scene.reeb
    s.library_kind, s.library_collection = "COLLECTION", lib
    with pytest.raises(RuntimeError, match="MemoryError"):
        bpy.ops.reeb.find_similar()
    assert len(s.results) == 0 and s.status == ""
