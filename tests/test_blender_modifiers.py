"""Modifiers as the artist sees them: a half model with a Mirror modifier is the whole model for every
operator (clicked from the sidebar of a factory file, as in test_blender_artist.py), for the rig and for a
library's .blend asset; *Use Modifiers* off reads the half; the user's mesh is never changed."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_helpers import geometry_bytes, mesh_object, select_only  # noqa: E402
from reeb_addon import shapes  # noqa: E402
from reeb_addon.core.search.fusion import fused_dissimilarity  # noqa: E402

pytestmark = pytest.mark.blender


def _half(name="half"):
    """A four-limbed figure cut at y = 0 (limbs on both sides of the cut), with a Mirror modifier on Y."""
    import bmesh

    ob = mesh_object(name, *shapes.figure(4, 0.0, spacing=0.09))
    bm = bmesh.new()
    bm.from_mesh(ob.data)
    bmesh.ops.bisect_plane(bm, geom=bm.verts[:] + bm.edges[:] + bm.faces[:], plane_co=(0, 0, 0),
                           plane_no=(0, 1, 0), clear_inner=True)
    bm.to_mesh(ob.data)
    bm.free()
    mod = ob.modifiers.new("Mirror", "MIRROR")
    mod.use_axis = (False, True, False)
    mod.use_clip = True
    return ob


def _applied(ob, name="whole"):
    """A new object holding ``ob``'s mesh with its modifiers applied."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    whole = bpy.data.objects.new(name, bpy.data.meshes.new_from_object(ob.evaluated_get(depsgraph)))
    bpy.context.scene.collection.objects.link(whole)
    return whole


def test_mirrored_half_is_the_whole_for_every_operator_unless_turned_off(sidebar, addon):
    api = addon.api
    half = _half()
    whole = _applied(half)
    n_half, n_whole = len(half.data.vertices), len(whole.data.vertices)
    assert n_whole > 1.8 * n_half
    geometry = geometry_bytes(half)
    select_only(half)

    assert sidebar("reeb.build_skeleton") == {"FINISHED"}                         # Use Modifiers on by default
    seen = api.stats_of(half)["vertices"]
    assert seen > 1.8 * n_half
    d_whole = api.object_descriptor(whole)
    assert fused_dissimilarity(api.object_descriptor(half), d_whole) <= 0.01
    assert api.object_descriptor(half).n_endpoints == d_whole.n_endpoints
    assert geometry_bytes(half) == geometry

    assert sidebar("reeb.build_skeleton", use_modifiers=False) == {"FINISHED"}    # the redo panel's option
    assert api.stats_of(half)["vertices"] == n_half
    d_half = api.object_descriptor(half, use_modifiers=False)
    assert fused_dissimilarity(d_half, d_whole) > 0.05
    assert d_half.n_endpoints < d_whole.n_endpoints
    assert geometry_bytes(half) == geometry

    # The field: computed on the whole, written on the half's own vertices (each its own value).
    assert sidebar("reeb.compute_field") == {"FINISHED"}
    got = np.empty(n_half, np.float32)
    half.data.attributes["reeb_field"].data.foreach_get("value", got)
    api.compute_field(whole)
    ref = np.empty(n_whole, np.float32)
    whole.data.attributes["reeb_field"].data.foreach_get("value", ref)
    own = np.empty(3 * n_half, np.float32)
    half.data.vertices.foreach_get("co", own)
    other = np.empty(3 * n_whole, np.float32)
    whole.data.vertices.foreach_get("co", other)
    from scipy.spatial import cKDTree

    same = cKDTree(other.reshape(-1, 3)).query(own.reshape(-1, 3))[1]
    assert np.abs(got - ref[same]).max() < 1e-3
    assert sidebar("reeb.compute_field", use_modifiers=False) == {"FINISHED"}
    half.data.attributes["reeb_field"].data.foreach_get("value", got)
    assert np.abs(got - ref[same]).max() > 0.05                                   # the half's own field
    assert geometry_bytes(half) == geometry

    # Find Similar in a collection: the applied whole is the half's twin; off, it is not.
    library = bpy.data.collections.new("Library")
    bpy.context.scene.collection.children.link(library)
    library.objects.link(whole)
    mesh_object("hexapod", *shapes.figure(6, 0.0, spacing=0.09), collection=library)
    s = bpy.context.scene.reeb
    s.library_kind, s.library_collection = "COLLECTION", library
    select_only(half)
    assert sidebar("reeb.find_similar") == {"FINISHED"}
    assert s.results[0].name == "whole" and s.results[0].dissimilarity <= 0.01
    assert sidebar("reeb.find_similar", use_modifiers=False) == {"FINISHED"}
    assert next(r for r in s.results if r.name == "whole").dissimilarity > 0.05
    assert geometry_bytes(half) == geometry and len(half.data.vertices) == n_half


def test_rig_of_a_mirrored_half_has_bones_on_both_sides(sidebar, addon):
    half = _half()
    geometry = geometry_bytes(half)
    select_only(half)
    assert sidebar("reeb.build_armature", weights="REEB") == {"FINISHED"}
    rig = addon.api.rig_of(half)
    heads = np.array([b.head_local for b in rig.data.bones])
    assert (heads[:, 1] > 0.3).any() and (heads[:, 1] < -0.3).any()
    # The weights are of the half's own vertices, and the Armature modifier bends them before the Mirror.
    assert [m.type for m in half.modifiers] == ["ARMATURE", "MIRROR"]
    assert len(half.vertex_groups) == len(rig.data.bones) - 1           # every bone but the root
    assert geometry_bytes(half) == geometry
    # Rebuilt (the rig's own modifier is left out of the reading), and off: the half's bones only.
    assert sidebar("reeb.build_armature", weights="REEB") == {"FINISHED"}
    assert [m.type for m in half.modifiers] == ["ARMATURE", "MIRROR"]
    assert sidebar("reeb.build_armature", weights="NONE", use_modifiers=False) == {"FINISHED"}
    heads = np.array([b.head_local for b in addon.api.rig_of(half).data.bones])
    assert heads[:, 1].min() > -0.05
    assert geometry_bytes(half) == geometry


def test_edit_mode_reads_the_edits_with_the_modifiers(sidebar, addon):
    import bmesh

    half = _half()
    select_only(half)
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        bm = bmesh.from_edit_mesh(half.data)
        for v in bm.verts:
            v.co.z += 2.0
        bmesh.update_edit_mesh(half.data)
        from reeb_addon.blender.mesh_io import read_object

        data = read_object(half)
        assert len(data.vertices) > 1.8 * len(bm.verts)
        assert data.vertices[:, 2].min() > 0.5                     # the edit is read, on both sides
        assert data.vertices[:, 1].min() < -0.3
        assert sidebar("reeb.build_skeleton") == {"FINISHED"}
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")


def test_blend_asset_with_a_mirror_modifier_is_searched_whole(sidebar, addon, tmp_path):
    root = tmp_path / "assets"
    root.mkdir()
    half = _half("half asset")
    half.asset_mark()
    bpy.data.libraries.write(str(root / "half.blend"), {half}, fake_user=True)
    query = _applied(half, "query")
    bpy.data.objects.remove(half)
    scenes = [sc.name for sc in bpy.data.scenes]
    s = bpy.context.scene.reeb
    s.library_kind, s.library_folder = "FOLDER", str(root)
    select_only(query)
    assert sidebar("reeb.find_similar") == {"FINISHED"}
    assert [r.name for r in s.results] == ["half asset"]
    assert s.results[0].dissimilarity <= 0.01
    assert [sc.name for sc in bpy.data.scenes] == scenes           # evaluated in temporary data only
    assert not [ob for ob in bpy.data.objects if ob.name.startswith("half asset")]
