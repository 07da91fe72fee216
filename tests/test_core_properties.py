"""Property-based tests: any mesh gives a skeleton or the documented ValueError."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from reeb_addon.core import ShapeDescriptor, analyse, describe, dissimilarity
from reeb_addon.core.descriptors.channels import CHANNEL_SIZES

# Every ValueError the core may raise for bad input names one of these reasons.
DOCUMENTED = (
    "at least 4", "NaN or infinite", "coincide", "no triangles", "shape", "index vertices",
    "integer vertex indices", "distinct vertices",
)


@st.composite
def meshes(draw):
    m = draw(st.integers(0, 40))
    kind = draw(st.sampled_from(["random", "planar", "collinear", "grid", "duplicates"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = 10.0 ** draw(st.integers(-8, 8))
    v = rng.normal(size=(m, 3)) * scale
    if kind == "planar":
        v[:, 2] = 0.0
    elif kind == "collinear":
        v[:, 1:] = 0.0
    elif kind == "grid":
        v = np.round(v / scale * 2) * scale  # many coincident vertices
    elif kind == "duplicates" and m:
        v = np.concatenate([v, v[: m // 2]])
    if m and draw(st.booleans()) and draw(st.integers(0, 9)) == 0:
        v[draw(st.integers(0, len(v) - 1)), draw(st.integers(0, 2))] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    n_tri = draw(st.integers(0, 60))
    hi = max(len(v), 1) + (1 if draw(st.integers(0, 19)) == 0 else 0)  # sometimes out of range
    t = rng.integers(0, hi, size=(n_tri, 3))
    if draw(st.booleans()) and n_tri:
        t[: n_tri // 3, 1] = t[: n_tri // 3, 0]  # degenerate triangles
    return v, t


@settings(max_examples=1200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(meshes(), st.sampled_from([2, 3, 22]), st.sampled_from([0.0, 0.01, 0.5]))
def test_any_mesh_gives_a_skeleton_or_a_documented_error(mesh, resolution, threshold):
    v, t = mesh
    try:
        a = analyse(v, t, resolution=resolution, prune_threshold=threshold, channels=False)
    except ValueError as exc:
        assert any(reason in str(exc) for reason in DOCUMENTED), str(exc)
        return
    s = a.skeleton
    assert np.isfinite(a.field.values).all()
    assert ((a.field.values >= 0) & (a.field.values <= 1)).all()
    assert np.isfinite(s.positions).all() and np.isfinite(a.descriptor.features).all()
    assert s.n_components == 1
    assert s.n_loops >= 0
    assert a.descriptor.n_endpoints == len(s.endpoints)
    used = np.unique(np.asarray(t))
    assert (s.vertex_node[used] >= 0).all()


@pytest.mark.slow
@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(meshes())
def test_any_mesh_gives_every_channel_or_a_documented_error(mesh):
    """The fused channels cope with whatever the skeleton copes with, and never change the input."""
    v, t = mesh
    before = (np.array(v, copy=True), np.array(t, copy=True))
    try:
        d = describe(v, t)
    except ValueError as exc:
        assert any(reason in str(exc) for reason in DOCUMENTED), str(exc)
        return
    finally:
        assert np.array_equal(v, before[0], equal_nan=True) and np.array_equal(t, before[1])
    c = d.channels
    assert np.isfinite(c.profiles).all() and c.profiles.shape[1:] == (CHANNEL_SIZES[0],)
    for x in (c.spectrum, c.sh, c.d2):
        assert not np.isinf(x).any() and (x[np.isfinite(x)] >= 0).all()
    assert ShapeDescriptor.from_bytes(d.to_bytes()) == d
    assert dissimilarity(d, d, "fused") == 0.0 or np.isnan(dissimilarity(d, d, "fused"))


def test_core_imports_without_bpy():
    root = Path(__file__).resolve().parents[1]
    code = (
        "import sys; sys.modules['bpy'] = None; sys.modules['mathutils'] = None\n"
        "import reeb_addon, reeb_addon.core, reeb_addon.shapes\n"
        "v, t = reeb_addon.shapes.torus(nu=20, nv=10)\n"
        "print(reeb_addon.core.describe(v, t).n_loops)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "1"
    for path in (root / "reeb_addon" / "core").glob("*.py"):
        assert "import bpy" not in path.read_text()
