"""Section 5.2 with a real decimator: Blender's Decimate modifier, 25.6k -> 1.6k faces."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import meshes  # noqa: E402
from blender_helpers import mesh_object  # noqa: E402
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
