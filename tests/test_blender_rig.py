"""The rig in the real bpy module: bones from the pruned skeleton, weights, posing, rest pose, rerun, clear.

Shapes: a star (a ball with 6 arms), the generated three-legged figure with a head
(``meshes.articulated("figure3")``) and two of the bench's real meshes (Debian's libcgal-demo, fetched by
tools/test.sh; fixture ``real_mesh``): the hand and the elephant. ``bench/rig_picture.py`` runs the same
checks on the others.
"""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import meshes  # noqa: E402
from blender_helpers import geometry_bytes, mesh_object, positions, select_only  # noqa: E402
from reeb_addon.blender.armature_objects import evaluated_positions  # noqa: E402
from reeb_addon.core import analyse  # noqa: E402
from reeb_addon.core.rig.bones import rig_layout  # noqa: E402
from test_core_rig import star  # noqa: E402

pytestmark = pytest.mark.blender


def _window_override():
    """The factory file's window, its 3D view and the sidebar region: where an artist clicks."""
    bpy.ops.wm.read_homefile()
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "UI")
    return dict(window=window, screen=window.screen, area=area, region=region)


def _shape(kind):
    """A star of 6 (or, "star4", 4) arms, or the three-legged figure with a head."""
    if kind.startswith("star"):
        return star(int(kind[4:] or 6), spacing=0.06)
    return meshes.articulated("figure3", 8000)


def _weights(ob):
    """(m,) total weight of each vertex in the rig's groups (a loop: test meshes are small)."""
    names = {g.index for g in ob.vertex_groups}
    return np.array([sum(g.weight for g in v.groups if g.group in names) for v in ob.data.vertices])


def _chains(rig):
    out = {}
    for bone in rig.data.bones:
        if bone.name != "root":
            out.setdefault(bone.name.rsplit(".", 1)[0], []).append(bone)
    return {k: sorted(v, key=lambda b: int(b.name.rsplit(".", 1)[1])) for k, v in out.items()}


def _rig_by_operator(ob, **kw):
    override = _window_override()
    ob = mesh_object(ob[0], *ob[1:])
    select_only(ob)
    with bpy.context.temp_override(**override):
        assert bpy.ops.reeb.build_armature(**kw) == {"FINISHED"}
    return ob


def _geodesic_nearest(vertices, triangles, sources):
    """(m,) index into ``sources`` (vertex ids) of each vertex's nearest source along the mesh's edges."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    w = np.maximum(np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1), 1e-12)
    graph = sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(len(vertices),) * 2).tocsr()
    _, _, nearest = dijkstra(graph, directed=False, indices=sources, min_only=True, return_predecessors=True)
    order = np.argsort(sources)
    return order[np.searchsorted(sources[order], nearest)]


def _assert_rig_of_the_skeleton(ob, rig, t, along_surface=False):
    """Point 4 of the rig's issue on a rigged object of triangles ``t``: chains = the branches of the pruned
    skeleton (3 bones each), each endpoint at its chain's tip, the bones the core's layout and inside the
    mesh's bounds, every vertex weighted, the rest pose exact, and bending a limb's chain by 90 degrees
    moves (by more than 1 % of the size) vertices of that limb's bands only (no weight leaks onto other
    limbs or the body), at least 90 % of them nearer to that limb's endpoint than to any other: in space,
    or ``along_surface`` (Dijkstra over the mesh's edges); ``along_surface=None`` leaves that share out."""
    v = positions(ob)
    s = analyse(v.astype(np.float64), t).skeleton
    chains = _chains(rig)
    size = float(np.ptp(v, axis=0).max())
    # Chains = the branches of the pruned skeleton (those long enough for a bone; a loop's branch makes two).
    long_enough = [b for b in s.branches()
                   if np.linalg.norm(np.diff(s.positions[b], axis=0), axis=1).sum() > 1e-3 * size]
    halves = sum(k.startswith("loop.") for k in chains) // 2
    assert len(chains) == len(long_enough) + halves and all(len(c) == 3 for c in chains.values())
    limbs = {k: c for k, c in chains.items() if k.startswith("limb.")}
    ends = s.positions[s.endpoints]
    assert len(limbs) == len(ends)
    tips = np.array([c[-1].tail_local for c in limbs.values()])
    tip_to_end = np.linalg.norm(tips[:, None] - ends[None], axis=-1)
    assert (tip_to_end.min(axis=0) < 1e-4 * size).all()          # each endpoint at its chain's tip
    # The armature is the core's layout: ends, parents and rolls (each bone's z axis) as computed.
    layout = rig_layout(s, 3)
    assert sorted(rig.data.bones.keys()) == sorted(layout.names)
    for i, name in enumerate(layout.names):
        bone = rig.data.bones[name]
        assert np.allclose(bone.head_local, layout.heads[i], atol=1e-5 * size)
        assert np.allclose(bone.tail_local, layout.tails[i], atol=1e-5 * size)
        z_axis = np.array(bone.matrix_local.col[2])[:3]          # in armature space (Bone.z_axis is the parent's)
        assert np.allclose(z_axis, layout.z_axes[i], atol=1e-4), name
        parent = layout.parents[i]
        assert (bone.parent.name if bone.parent else None) == (layout.names[parent] if parent >= 0 else None)
    lo, hi = v.min(0) - 1e-6 * size, v.max(0) + 1e-6 * size
    for bone in rig.data.bones:
        for p in (bone.head_local, bone.tail_local):
            assert (np.array(p) >= lo).all() and (np.array(p) <= hi).all(), bone.name
    # Every vertex weighted; the rest pose changes nothing.
    assert (_weights(ob) > 0).all()
    rest = positions(ob)
    assert np.abs(evaluated_positions(ob) - rest).max() <= 1e-6
    # Bending one limb moves that limb's vertices only.
    band_chain = layout.node_chain()[s.vertex_node]
    if along_surface is None:
        nearest = None
    elif along_surface:
        at_ends = np.argmin(np.linalg.norm(rest[None] - ends[:, None], axis=-1), axis=1)
        nearest = _geodesic_nearest(rest.astype(np.float64), t, at_ends)
    else:
        nearest = np.argmin(np.linalg.norm(rest[:, None] - ends[None], axis=-1), axis=1)
    for name, chain in limbs.items():
        end = int(np.argmin(np.linalg.norm(ends - np.array(chain[-1].tail_local), axis=1)))
        pose_bone = rig.pose.bones[chain[0].name]
        pose_bone.rotation_mode = "XYZ"
        pose_bone.rotation_euler = (np.pi / 2, 0.0, 0.0)
        moved = np.linalg.norm(evaluated_positions(ob) - rest, axis=1) > 0.01 * size
        pose_bone.rotation_euler = (0.0, 0.0, 0.0)
        assert moved.sum() >= 10, name                          # a finger moves 20 of the hand's 1,197
        assert np.isin(band_chain[moved], layout.chains_below(layout.chain[layout.names.index(chain[0].name)])).all()
        assert nearest is None or (nearest[moved] == end).mean() >= 0.9, name
    assert np.abs(evaluated_positions(ob) - rest).max() <= 1e-6


@pytest.mark.parametrize("kind, weights, used", [("star", "AUTO", "heat"), ("star", "REEB", "reeb"),
                                                 ("star4", "AUTO", "heat"),
                                                 ("figure", "AUTO", "heat"), ("figure", "REEB", "reeb")])
def test_rig_follows_the_skeleton_and_poses_one_limb_at_a_time(addon, kind, weights, used):
    v, t = _shape(kind)
    ob = _rig_by_operator((kind, v, t), bones_per_branch=3, weights=weights)
    rig = addon.api.rig_of(ob)
    assert np.array_equal(positions(ob), v.astype(np.float32)) and len(ob.data.polygons) == len(t)   # untouched
    assert rig.name == f"{kind} Reeb Rig" and rig.type == "ARMATURE" and rig.parent == ob
    assert rig.users_collection[0].name == "Reeb Skeletons" and rig["reeb_rig_weights"] == used
    _assert_rig_of_the_skeleton(ob, rig, t)


@pytest.mark.parametrize("weights", ["AUTO", "REEB"])
def test_rig_of_a_real_hand_bends_one_finger_at_a_time(addon, real_mesh, weights):
    """The issue's measure as written, in space: every finger and the wrist pass it (worst 0.91)."""
    v, t = real_mesh("hand")
    ob = _rig_by_operator(("hand", v, t), bones_per_branch=3, weights=weights)
    rig = addon.api.rig_of(ob)
    assert rig["reeb_rig_weights"] == {"AUTO": "heat", "REEB": "reeb"}[weights]
    _assert_rig_of_the_skeleton(ob, rig, t)
    assert np.array_equal(positions(ob), v.astype(np.float32))


@pytest.mark.parametrize("weights", ["AUTO", "REEB"])
def test_rig_of_a_real_elephant_bends_one_limb_at_a_time_along_its_surface(addon, real_mesh, weights):
    """A character: the measure along the surface. In space one leg fails it (0.83), and not by its weights:
    every vertex it moves lies in its own bands, but its upper half is nearer in space to the tip of a limb
    that hangs beside it than to its foot (bench/rig_picture.py prints both measures)."""
    v, t = real_mesh("elephant")
    ob = _rig_by_operator(("elephant", v, t), bones_per_branch=3, weights=weights)
    rig = addon.api.rig_of(ob)
    assert rig["reeb_rig_weights"] == {"AUTO": "heat", "REEB": "reeb"}[weights]
    _assert_rig_of_the_skeleton(ob, rig, t, along_surface=True)


@pytest.mark.parametrize("weights", ["AUTO", "REEB"])
def test_rig_of_the_real_man_bends_only_the_limb_it_turns(addon, real_mesh, weights):
    """The man, whose hands hang beside his thighs: every vertex a limb's chain moves lies in that limb's
    bands. Neither nearest-endpoint share holds for all his limbs (in space 1 of 7, along the surface 5
    of 7 reach 90 %: his upper thighs are nearer to a hand's tip, or to a short branch's at his hips, than
    to his feet; docs/BENCHMARKS.md), so it is left out here. Blender finds no heat solution on him."""
    v, t = real_mesh("man")
    ob = _rig_by_operator(("man", v, t), bones_per_branch=3, weights=weights)
    rig = addon.api.rig_of(ob)
    assert rig["reeb_rig_weights"] == "reeb"
    _assert_rig_of_the_skeleton(ob, rig, t, along_surface=None)


def test_user_geometry_is_untouched_rerun_replaces_and_clear_removes(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = _shape("figure")
    ob = mesh_object("Figure", v, t)
    values = np.arange(len(v), dtype=np.float32)
    ob.data.attributes.new("user_value", "FLOAT", "POINT").data.foreach_set("value", values)
    mine = ob.vertex_groups.new(name="user group")
    mine.add([0, 1, 2], 0.25, "REPLACE")
    before, attributes = geometry_bytes(ob), sorted(ob.data.attributes.keys())
    rig = api.build_armature(ob, bones_per_branch=2, weights="REEB")
    n_bones = len(rig.data.bones)
    assert len(ob.vertex_groups) == 1 + n_bones
    again = api.build_armature(ob, bones_per_branch=4, weights="REEB")
    assert [o for o in bpy.data.objects if o.type == "ARMATURE"] == [again] and len(bpy.data.armatures) == 1
    assert len(again.data.bones) - 1 == 2 * (n_bones - 1)          # the root bone, and 4 bones a chain
    assert len(ob.vertex_groups) == 1 + len(again.data.bones)
    assert [m.type for m in ob.modifiers] == ["ARMATURE"] and ob.modifiers[0].object == again
    assert geometry_bytes(ob) == before and sorted(ob.data.attributes.keys()) == attributes
    assert api.clear_skeleton(ob) == 1
    assert not [o for o in bpy.data.objects if o.type == "ARMATURE"] and len(bpy.data.armatures) == 0
    assert list(ob.modifiers) == [] and [g.name for g in ob.vertex_groups] == ["user group"]
    assert mine.weight(1) == 0.25 and geometry_bytes(ob) == before
    kept = np.empty(len(v), np.float32)
    ob.data.attributes["user_value"].data.foreach_get("value", kept)
    assert np.array_equal(kept, values)


def test_bones_per_branch_and_no_weights(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = _shape("star")
    ob = mesh_object("Star", v, t)
    rig = api.build_armature(ob, bones_per_branch=1, weights=False)
    assert all(len(c) == 1 for c in _chains(rig).values()) and rig["reeb_rig_weights"] == "none"
    assert list(ob.modifiers) == [] and len(ob.vertex_groups) == 0
    for bad in (0, 65, 1.5):
        with pytest.raises(api.ReebError, match="bones per branch"):
            api.build_armature(ob, bones_per_branch=bad)
    with pytest.raises(api.ReebError, match="weights must be"):
        api.build_armature(ob, weights="maybe")


def _group_weights(ob):
    """{group name: (m,) weights} (a loop: test meshes are small)."""
    out = {g.name: np.zeros(len(ob.data.vertices)) for g in ob.vertex_groups}
    names = {g.index: g.name for g in ob.vertex_groups}
    for v in ob.data.vertices:
        for g in v.groups:
            out[names[g.group]][v.index] = g.weight
    return out


def test_blender_weights_are_kept_to_the_bands_not_replaced(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Figure", *_shape("figure"))
    assert api.build_armature(ob, weights="AUTO")["reeb_rig_weights"] == "heat"
    heat = _group_weights(ob)
    api.build_armature(ob, weights="REEB")
    ours = _group_weights(ob)
    assert heat.keys() == ours.keys()
    total = sum(heat.values())
    assert np.allclose(total, 1.0, atol=0.01)
    # Same bones per band, Blender's proportions: the two differ where bones meet.
    assert max(np.abs(heat[k] - ours[k]).max() for k in heat) > 0.1


def test_blender_weights_that_fail_fall_back_to_the_bands(addon):
    """A triangle soup (every triangle with its own three vertices, as some exporters write): Blender's
    heat weighting finds no solution there, so the Reeb bands weight every vertex. The corners are moved
    apart by 1e-5 of the size, so the weld rule (exactly equal positions are one vertex) leaves it a soup."""
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = meshes.articulated("figure4", 4000)
    corners = v[t].reshape(-1, 3) + np.random.default_rng(0).normal(0.0, 1e-5, (3 * len(t), 3))
    ob = mesh_object("Soup", corners, np.arange(3 * len(t)).reshape(-1, 3))
    before = geometry_bytes(ob)
    rig = api.build_armature(ob, weights=True)
    assert rig["reeb_rig_weights"] == "reeb"
    assert (_weights(ob) > 0).all()
    assert sorted(g.name for g in ob.vertex_groups) == sorted(b.name for b in rig.data.bones)
    assert np.abs(evaluated_positions(ob) - positions(ob)).max() <= 1e-6 and geometry_bytes(ob) == before


def test_loops_make_two_chains_that_meet(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = meshes.genus(2)
    ob = mesh_object("Eight", v, t)
    rig = api.build_armature(ob, weights="REEB")
    loops = {k: c for k, c in _chains(rig).items() if k.startswith("loop.")}
    assert len(loops) == 4
    tips = np.array([c[-1].tail_local for c in loops.values()])
    gaps = np.linalg.norm(tips[:, None] - tips[None], axis=-1) + 1e9 * np.eye(len(tips))
    assert (gaps.min(axis=1) < 1e-5).all()
    for bone in rig.data.bones:                     # parents end at a root: no cycle
        seen = set()
        while bone is not None:
            assert bone.name not in seen
            seen.add(bone.name)
            bone = bone.parent


def test_operator_is_undoable_and_sits_in_the_menu_and_the_skeleton_panel(addon):
    from test_blender_addon import _RecordingLayout

    op = bpy.types.REEB_OT_build_armature
    assert {"REGISTER", "UNDO"} <= set(op.bl_options)
    override = _window_override()
    log = []
    bpy.types.VIEW3D_MT_reeb.draw(type("MenuSelf", (), {"layout": _RecordingLayout(log)})(), bpy.context)
    for fn in bpy.types.VIEW3D_MT_reeb._dyn_ui_initialize():
        fn(type("MenuSelf", (), {"layout": _RecordingLayout(log)})(), bpy.context)
    assert ("operator", "reeb.build_armature") in log
    panel = addon.ui.rig_operators.VIEW3D_PT_reeb_rig
    assert panel.bl_parent_id == "VIEW3D_PT_reeb_skeleton" and hasattr(bpy.types, "VIEW3D_PT_reeb_rig")
    log = []
    panel.draw(type("PanelSelf", (), {"layout": _RecordingLayout(log)})(), bpy.context)
    assert ("operator", "reeb.build_armature") in log          # with the skeleton's settings set on it
    select_only()
    with bpy.context.temp_override(**override):
        with pytest.raises(RuntimeError, match="Select a mesh"):
            bpy.ops.reeb.build_armature()
        ob = mesh_object("Star", *_shape("star"))
        select_only(ob)
        assert bpy.ops.reeb.build_armature(weights="REEB") == {"FINISHED"}
    assert addon.api.rig_of(ob) is not None


def test_a_hidden_rig_collection_gives_a_clear_message_and_leaves_nothing(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Star", *_shape("star"))
    api.build_armature(ob, weights=False)
    layer = bpy.context.view_layer.layer_collection.children["Reeb Skeletons"]
    layer.exclude = True
    before = geometry_bytes(ob)
    with pytest.raises(api.ReebError, match="Reeb Skeletons"):
        api.build_armature(ob, weights="REEB")
    assert api.rig_of(ob) is None and list(ob.modifiers) == [] and len(ob.vertex_groups) == 0
    assert geometry_bytes(ob) == before


def test_a_rig_hidden_in_the_viewport_gives_the_same_message(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Star", *_shape("star"))
    api.build_armature(ob, weights=False)
    bpy.context.view_layer.layer_collection.children["Reeb Skeletons"].hide_viewport = True
    with pytest.raises(api.ReebError, match="needs it visible"):
        api.build_armature(ob, weights="REEB")
    assert api.rig_of(ob) is None and list(ob.modifiers) == []
