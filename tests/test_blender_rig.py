"""The rig in the real bpy module: bones from the pruned skeleton, weights, posing, rest pose, rerun, clear.

Shapes: a star (a ball with 6 arms), the generated three-legged figure with a head
(``meshes.articulated("figure3")``) and two of the bench's real meshes (Debian's libcgal-demo, fetched by
tools/test.sh; fixture ``real_mesh``): the hand and the elephant. ``bench/rig_picture.py`` runs the same
checks on the others.
"""

import os
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "bench"))

import meshes  # noqa: E402
import rig_bend  # noqa: E402  (the bench's bend measure: bench/rig_bend.py)
from blender_helpers import geometry_bytes, mesh_object, positions, select_only  # noqa: E402
from reeb_addon.blender.armature_objects import evaluated_positions  # noqa: E402
from reeb_addon.core import analyse  # noqa: E402
from reeb_addon.core.rig.bones import MIRROR_TOLERANCE, rig_layout  # noqa: E402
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
        if bone.name not in ("root", "body"):
            base, side = (bone.name[:-2], bone.name[-2:]) if bone.name.endswith((".L", ".R")) else (bone.name, "")
            out.setdefault(base.rsplit(".", 1)[0] + side, []).append((int(base.rsplit(".", 1)[1]), bone))
    return {k: [b for _, b in sorted(v, key=lambda x: x[0])] for k, v in out.items()}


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
    """A rigged object of triangles ``t``: chains = the branches of the pruned skeleton (3 bones each), each
    endpoint at its chain's tip, the bones the core's layout and inside the mesh's bounds, every vertex
    weighted, the rest pose exact; heat weights bend every limb as cleanly as Blender's own, band weights
    move one limb's bands only (``along_surface``: see :func:`_assert_band_weights_bend_one_limb`)."""
    v = positions(ob)
    s = analyse(v.astype(np.float64), t).skeleton
    chains = _chains(rig)
    size = float(np.ptp(v, axis=0).max())
    # The armature is the core's layout (chains of the branches long enough, mirrored pairs snapped
    # together, the rig's origin on the mirror plane): ends, parents, rolls (each bone's z axis), deform.
    layout = rig_layout(s, 3, points=v)
    assert len(chains) == len(layout.chain_kind) and all(len(c) == 3 for c in chains.values())
    extent = float(np.linalg.norm(np.ptp(s.positions, axis=0)))
    for c in np.flatnonzero(layout.chain_kind == "limb"):       # each limb's tip at its endpoint
        tip = layout.tails[layout.chain_bones(c)[-1]]
        assert np.linalg.norm(tip - s.positions[layout.chain_end[c]]) <= 0.5 * MIRROR_TOLERANCE * extent
    to_rig = np.array(rig.matrix_world.inverted() @ ob.matrix_world)
    assert sorted(rig.data.bones.keys()) == sorted(layout.names)
    for i, name in enumerate(layout.names):
        bone = rig.data.bones[name]
        assert np.allclose(bone.head_local, to_rig[:3, :3] @ layout.heads[i] + to_rig[:3, 3], atol=1e-5 * size)
        assert np.allclose(bone.tail_local, to_rig[:3, :3] @ layout.tails[i] + to_rig[:3, 3], atol=1e-5 * size)
        z_axis = np.array(bone.matrix_local.col[2])[:3]          # in armature space (Bone.z_axis is the parent's)
        assert np.allclose(z_axis, to_rig[:3, :3] @ layout.z_axes[i], atol=1e-4), name
        parent = layout.parents[i]
        assert (bone.parent.name if bone.parent else None) == (layout.names[parent] if parent >= 0 else None)
        assert bone.use_deform == bool(layout.deform[i]) and (name in ob.vertex_groups) == bone.use_deform
    v_rig = v @ to_rig[:3, :3].T + to_rig[:3, 3]
    lo, hi = v_rig.min(0) - 1e-6 * size, v_rig.max(0) + 1e-6 * size
    for bone in rig.data.bones:
        for p in (bone.head_local, bone.tail_local):
            assert (np.array(p) >= lo).all() and (np.array(p) <= hi).all(), bone.name
    # Every vertex weighted; the rest pose changes nothing.
    assert (_weights(ob) > 0).all()
    rest = positions(ob)
    assert np.abs(evaluated_positions(ob) - rest).max() <= 1e-6
    if rig["reeb_rig_weights"] == "heat":
        _assert_bends_as_cleanly_as_blenders_own(ob, rig, t)
    else:
        _assert_band_weights_bend_one_limb(ob, rig, s, layout, t, along_surface)
    assert np.abs(evaluated_positions(ob) - rest).max() <= 1e-6


def _assert_bends_as_cleanly_as_blenders_own(ob, rig, t):
    """Each limb chain turned 60 degrees at its first bone: edges stretched past 2x (or below 0.5x), the worst
    stretch and the triangles turned over (folds), over all limbs, at most those of Blender's own Automatic
    Weights on the same bones (to the solver's noise, 0.1 %; ours run at another size), on every limb within 1 %
    of them, and every limb's tip following its turn at least as Blender's does, less 0.05 (the default weights
    are not smoothed: smoothing loosens that, docs/BENCHMARKS.md, "Bending")."""
    folds, follow = [], []
    rows, _ = rig_bend.compare(ob, rig, t, folds=folds, follow=follow)
    folds, follow = np.array(folds), np.array(follow)
    assert len(rows) and (rows[:, 2] >= 0).all()                    # Blender's own found a solution
    assert rows[:, 0].sum() <= rows[:, 2].sum() and rows[:, 1].max() <= rows[:, 3].max() * (1 + 1e-3), rows
    assert (rows[:, 0] <= 1.01 * rows[:, 2]).all() and (rows[:, 1] <= rows[:, 3] * 1.01).all(), rows
    assert folds[:, 0].sum() <= 1.01 * folds[:, 1].sum(), folds
    assert (follow[:, 0] >= follow[:, 1] - 0.05).all(), follow


def _assert_band_weights_bend_one_limb(ob, rig, s, layout, t, along_surface):
    """Band weights: bending a limb's chain by 90 degrees moves (by more than 1 % of the size) vertices of
    that limb's bands only, at least 90 % of them nearer to its endpoint than to any other: in space, or
    ``along_surface`` (Dijkstra over the mesh's edges); ``along_surface=None`` leaves that share out."""
    rest = positions(ob)
    size = float(np.ptp(rest, axis=0).max())
    ends = s.positions[s.endpoints]
    limbs = {k: c for k, c in _chains(rig).items() if k.startswith("limb.")}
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


@pytest.mark.parametrize("kind, weights, used", [("star", "AUTO", "heat"), ("star", "REEB", "reeb"),
                                                 ("star4", "AUTO", "heat"),
                                                 ("figure", "AUTO", "heat"), ("figure", "REEB", "reeb")])
def test_rig_follows_the_skeleton_and_poses_one_limb_at_a_time(addon, kind, weights, used):
    v, t = _shape(kind)
    ob = _rig_by_operator((kind, v, t), bones_per_branch=3, weights=weights)
    rig = addon.api.rig_of(ob)
    assert np.array_equal(positions(ob), v.astype(np.float32)) and len(ob.data.polygons) == len(t)   # untouched
    assert rig.name == f"{kind} Reeb Rig" and rig.type == "ARMATURE" and ob.parent == rig and rig.parent is None
    assert rig.users_collection[0].name == "Reeb Skeletons" and rig["reeb_rig_weights"] == used
    _assert_rig_of_the_skeleton(ob, rig, t)


@pytest.mark.parametrize("name, weights", [("hand", "AUTO"), ("hand", "REEB"), ("elephant", "AUTO"),
                                           ("elephant", "REEB"), ("man", "AUTO"), ("camel", "AUTO")])
def test_rig_of_real_meshes_bends_as_cleanly_as_blenders_own(addon, real_mesh, name, weights):
    """The bench's real meshes at 2 units (as bench/rig_bend.py): with AUTO, every limb turned 60 degrees
    stretches no more edges past 2x, and none worse, than Blender's own Automatic Weights on the same bones;
    with REEB (band weights), the bent limb's bands move only, the hand's nearest-endpoint share in space
    and the elephant's along its surface at least 90 % (bench/rig_picture.py prints both measures)."""
    v, t = real_mesh(name)
    v = rig_bend.scaled(v)
    ob = _rig_by_operator((name, v, t), bones_per_branch=3, weights=weights)
    rig = addon.api.rig_of(ob)
    assert rig["reeb_rig_weights"] == {"AUTO": "heat", "REEB": "reeb"}[weights] and rig["reeb_rig_note"] == ""
    _assert_rig_of_the_skeleton(ob, rig, t, along_surface={"hand": False, "elephant": True}.get(name))
    assert np.array_equal(positions(ob), v.astype(np.float32))


def test_heat_runs_on_a_normalised_copy_where_blenders_own_fails(addon, real_mesh):
    """The man one unit tall: Blender's own bone heat finds no solution at that size; ours (run at one
    size) does, and its weights are those of the man at 2 units."""
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = real_mesh("man")
    v = rig_bend.scaled(v)
    weights = {}
    for size in (1.0, 2.0):
        ob = mesh_object(f"man {size}", v * (size / 2.0), t)
        rig = api.build_armature(ob, weights="AUTO")
        assert rig["reeb_rig_weights"] == "heat" and rig["reeb_rig_note"] == ""
        weights[size] = _group_weights(ob)
        if size == 1.0:
            rows, _ = rig_bend.compare(ob, rig, t)
            assert (rows[:, 2] == -1).all()                           # Blender's own: no solution here
    assert max(np.abs(weights[1.0][k] - weights[2.0][k]).max() for k in weights[2.0]) < 1e-3


def test_user_geometry_is_untouched_rerun_updates_in_place_and_clear_rig_removes(addon):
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
    assert len(ob.vertex_groups) == 1 + n_bones - 1                 # a group per bone but the root
    # What an animator added to the rig: a new name, an action, an object constraint, a custom
    # property, a bone constraint.
    rig.name = "Hero"
    action = bpy.data.actions.new("Walk")
    rig.animation_data_create().action = action
    rig.constraints.new("COPY_LOCATION")
    rig["mine"] = 7
    rig.pose.bones["body"].constraints.new("COPY_ROTATION")
    again = api.build_armature(ob, bones_per_branch=4, weights="REEB")
    assert again == rig and again.name == "Hero" and again.animation_data.action == action and action.users >= 1
    assert [c.type for c in again.constraints] == ["COPY_LOCATION"] and again["mine"] == 7
    assert [c.type for c in again.pose.bones["body"].constraints] == ["COPY_ROTATION"]
    assert [o for o in bpy.data.objects if o.type == "ARMATURE"] == [again] and len(bpy.data.armatures) == 1
    assert len(again.data.bones) - 2 == 2 * (n_bones - 2)          # root and body, and 4 bones a chain
    assert len(ob.vertex_groups) == 1 + len(again.data.bones) - 1
    assert sorted(g.name for g in ob.vertex_groups) == sorted(["user group"] + again.data.bones.keys()[1:])
    assert [m.type for m in ob.modifiers] == ["ARMATURE"] and ob.modifiers[0].object == again
    assert ob.parent == again and geometry_bytes(ob) == before and sorted(ob.data.attributes.keys()) == attributes
    assert api.clear_skeleton(ob) == 0 and api.rig_of(ob) == again            # the skeleton's clear leaves it
    assert api.clear_rig(ob) == 1 and api.clear_rig(ob) == 0
    assert not [o for o in bpy.data.objects if o.type == "ARMATURE"] and len(bpy.data.armatures) == 0
    assert list(ob.modifiers) == [] and [g.name for g in ob.vertex_groups] == ["user group"] and ob.parent is None
    assert mine.weight(1) == 0.25 and geometry_bytes(ob) == before
    kept = np.empty(len(v), np.float32)
    ob.data.attributes["user_value"].data.foreach_get("value", kept)
    assert np.array_equal(kept, values)


def test_clears_confirm_from_the_ui_and_run_from_scripts(addon):
    override = _window_override()
    ob = mesh_object("Star", *_shape("star"))
    select_only(ob)
    with bpy.context.temp_override(**override):
        assert bpy.ops.reeb.build_skeleton() == {"FINISHED"}
        assert bpy.ops.reeb.build_armature(weights="REEB") == {"FINISHED"}
        # From the UI they ask first (Blender runs invoke_confirm's operator directly when headless, so
        # the popup itself cannot be seen here); EXEC_DEFAULT (scripts) runs them directly.
        for cls in ("REEB_OT_clear_skeleton", "REEB_OT_clear_rig", "REEB_OT_clear_data"):
            assert getattr(bpy.types, cls).invoke is addon.ui.operators.ConfirmFromUI.invoke
        assert bpy.ops.reeb.clear_skeleton() == {"FINISHED"}
        assert addon.api.rig_of(ob) is not None and not addon.api.skeleton_objects_of(ob)
        assert bpy.ops.reeb.clear_rig() == {"FINISHED"} and addon.api.rig_of(ob) is None
        assert not bpy.ops.reeb.clear_rig.poll()
        assert bpy.ops.reeb.build_armature(weights="REEB") == {"FINISHED"}
        assert bpy.ops.reeb.clear_data() == {"FINISHED"} and addon.api.rig_of(ob) is None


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


def test_blender_weights_are_not_kept_to_the_bands(addon):
    """A junction's band never follows the limbs hanging from it, so band-masked weights crumple knees and
    hips: Blender's heat weights are kept as they are, and vertices of the body's bands near a hip follow
    the leg they lie on (most of their weight on its bones), which band weights never do."""
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = _shape("figure")
    ob = mesh_object("Figure", v, t)
    s = analyse(v.astype(np.float64), t).skeleton
    layout = rig_layout(s, 3)
    band_chain = layout.node_chain()[s.vertex_node]
    limb_bones = [n for n in layout.names if n.startswith("limb.")]
    on_limb = {}
    for mode in ("AUTO", "REEB"):
        rig = api.build_armature(ob, weights=mode)
        w = _group_weights(ob)
        total = sum(w.values())
        assert (total > 0).all()
        on_limb[mode] = sum(w[n] for n in limb_bones if n in w) / total
        del rig
    body = ~np.isin(band_chain, np.flatnonzero(layout.chain_kind == "limb"))
    assert (on_limb["REEB"][body] <= 0.5).all()                 # band weights: the body's bands stay
    assert (on_limb["AUTO"][body] > 0.5).sum() >= 50            # heat: the hips' vertices follow the legs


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
    assert rig["reeb_rig_weights"] == "reeb" and "no solution" in rig["reeb_rig_note"]
    assert (_weights(ob) > 0).all()
    assert sorted(g.name for g in ob.vertex_groups) == sorted(b.name for b in rig.data.bones if b.use_deform)
    assert np.abs(evaluated_positions(ob) - positions(ob)).max() <= 1e-6 and geometry_bytes(ob) == before


def test_loops_make_two_chains_that_meet(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = meshes.genus(2)
    ob = mesh_object("Eight", v, t)
    rig = api.build_armature(ob, weights="REEB", min_chain_fraction=0.0)     # the default drops short halves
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


def test_a_hidden_rig_collection_gives_a_clear_message_and_changes_nothing(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Star", *_shape("star"))
    rig = api.build_armature(ob, weights=False)
    bones = rig.data.bones.keys()
    layer = bpy.context.view_layer.layer_collection.children["Reeb Skeletons"]
    layer.exclude = True
    before = geometry_bytes(ob)
    with pytest.raises(api.ReebError, match="Reeb Skeletons"):
        api.build_armature(ob, weights="REEB", bones_per_branch=2)
    # The rig built before stays as it was (a rebuild is in place); nothing new on the mesh.
    assert api.rig_of(ob) == rig and rig.data.bones.keys() == bones
    assert list(ob.modifiers) == [] and len(ob.vertex_groups) == 0 and geometry_bytes(ob) == before
    layer.exclude = False
    api.clear_rig(ob)
    layer.exclude = True
    with pytest.raises(api.ReebError, match="Reeb Skeletons"):       # a new rig: nothing is left
        api.build_armature(ob, weights="REEB")
    assert api.rig_of(ob) is None and list(ob.modifiers) == [] and len(ob.vertex_groups) == 0


def test_a_rig_hidden_in_the_viewport_gives_the_same_message(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Star", *_shape("star"))
    api.build_armature(ob, weights=False)
    bpy.context.view_layer.layer_collection.children["Reeb Skeletons"].hide_viewport = True
    with pytest.raises(api.ReebError, match="needs it visible"):
        api.build_armature(ob, weights="REEB")
    assert api.rig_of(ob) is not None and list(ob.modifiers) == [] and len(ob.vertex_groups) == 0


def test_a_heat_fallback_is_a_warning_with_its_reason(addon, capfd):
    """From the menu: the soup's fallback to the band weights is reported as a WARNING naming the reason."""
    v, t = meshes.articulated("figure4", 2000)
    corners = v[t].reshape(-1, 3) + np.random.default_rng(0).normal(0.0, 1e-5, (3 * len(t), 3))
    capfd.readouterr()
    ob = _rig_by_operator(("Soup", corners, np.arange(3 * len(t)).reshape(-1, 3)), weights="AUTO")
    text = capfd.readouterr().out
    warnings = [ln for ln in text.splitlines() if ln.startswith("Warning:") and "'Soup'" in ln]
    assert len(warnings) == 1 and "no solution" in warnings[0] and "Reeb bands" in warnings[0]
    assert addon.api.rig_of(ob)["reeb_rig_weights"] == "reeb"


def _world(ob):
    return np.array(ob.matrix_world)


@pytest.mark.parametrize("scale", [0.02, 200.0])
def test_the_same_weights_at_any_object_scale_and_the_mesh_a_child_of_the_rig(addon, scale):
    """The figure at object scale 0.02 and 200, under a parent, moved and turned: the armature sits at its
    world location and rotation with unit scale, the mesh is its child at exactly its world transform
    (location, rotation, scale untouched), the weights are those at scale 1, the rest pose exact, and
    clearing the rig gives the mesh its parent and parent inverse back."""
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = _shape("figure")
    weights = {}
    for s in (1.0, scale):
        holder = bpy.data.objects.new("Holder", None)
        bpy.context.scene.collection.objects.link(holder)
        holder.location, holder.rotation_euler = (1.0, 2.0, 3.0), (0.3, 0.2, 0.1)
        ob = mesh_object(f"Figure {s}", v, t)
        ob.parent = holder
        ob.location, ob.rotation_euler, ob.scale = (0.5, 0.0, 0.0), (0.0, 0.4, 0.0), (s, s, s)
        bpy.context.view_layer.update()
        world, inverse, basis = _world(ob), np.array(ob.matrix_parent_inverse), np.array(ob.matrix_basis)
        rig = api.build_armature(ob, weights="AUTO")
        bpy.context.view_layer.update()
        assert ob.parent == rig and rig.parent is None and rig["reeb_rig_weights"] == "heat"
        assert np.allclose(np.array(rig.matrix_world.to_scale()), 1.0, atol=1e-6)
        assert np.allclose(np.array(rig.matrix_world.translation), world[:3, 3], atol=1e-6)
        assert np.abs(_world(ob) - world).max() <= 1e-5 * max(s, 1.0)
        assert np.array_equal(np.array(ob.matrix_basis), basis)
        assert np.abs(evaluated_positions(ob) - positions(ob)).max() <= 1e-5
        weights[s] = _group_weights(ob)
        assert api.clear_rig(ob) == 1
        bpy.context.view_layer.update()
        assert ob.parent == holder and np.array_equal(np.array(ob.matrix_parent_inverse), inverse)
        assert np.abs(_world(ob) - world).max() <= 1e-6 * max(s, 1.0) and len(ob.vertex_groups) == 0
    assert weights[1.0].keys() == weights[scale].keys()
    assert max(np.abs(weights[1.0][k] - weights[scale][k]).max() for k in weights[1.0]) < 1e-3


def test_a_non_uniform_scale_is_refused_and_nothing_is_left(addon):
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Star", *_shape("star"))
    ob.scale = (1.0, 2.0, 1.0)
    bpy.context.view_layer.update()
    before = geometry_bytes(ob)
    with pytest.raises(api.ReebError, match="apply scale first"):
        api.build_armature(ob, weights="AUTO")
    assert api.rig_of(ob) is None and ob.parent is None and list(ob.modifiers) == [] and len(ob.vertex_groups) == 0
    assert not bpy.data.armatures and geometry_bytes(ob) == before


def test_ctrl_p_automatic_weights_works_on_the_rig(addon):
    """Blender's own Ctrl+P ▸ With Automatic Weights, mesh selected and the rig active, re-weights the mesh
    (the mesh is the rig's child: no "Loop in parents") and the mesh keeps its world transform."""
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Figure", *_shape("figure"))
    ob.location = (1.0, 0.0, 0.5)
    rig = api.build_armature(ob, weights="REEB")
    bpy.context.view_layer.update()
    world = _world(ob)
    select_only(rig, ob)
    with bpy.context.temp_override(active_object=rig, object=rig, selected_objects=[ob, rig],
                                   selected_editable_objects=[ob, rig]):
        assert bpy.ops.object.parent_set(type="ARMATURE_AUTO") == {"FINISHED"}
    bpy.context.view_layer.update()
    assert ob.parent == rig and np.abs(_world(ob) - world).max() <= 1e-6
    assert (_weights(ob) > 0).all()


@pytest.mark.parametrize("fmt", ["FBX", "GLTF"])
def test_fbx_and_gltf_bring_back_the_armature_and_the_skinned_mesh(addon, tmp_path, fmt):
    """Blender's own exporters and importers: the armature with every bone, the mesh its child with an
    Armature modifier and a vertex group per deforming bone."""
    api = addon.api
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Figure", *_shape("figure"))
    rig = api.build_armature(ob, weights="REEB")
    bones = sorted(rig.data.bones.keys())
    # The exporters write the groups that weight some vertex (a band-weighted bone may have none).
    weighted = {ob.vertex_groups[g.group].name for v in ob.data.vertices for g in v.groups if g.weight > 0}
    select_only(rig, ob)
    path = str(tmp_path / ("rig.fbx" if fmt == "FBX" else "rig.glb"))
    if fmt == "FBX":
        bpy.ops.export_scene.fbx(filepath=path, use_selection=True, add_leaf_bones=False)
    else:
        bpy.ops.export_scene.gltf(filepath=path, use_selection=True, export_format="GLB")
    bpy.ops.wm.read_homefile(use_empty=True)
    if fmt == "FBX":
        bpy.ops.import_scene.fbx(filepath=path)
    else:
        bpy.ops.import_scene.gltf(filepath=path)
    arms = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    skinned = [o for o in bpy.context.scene.objects if o.type == "MESH" and o.vertex_groups]   # not glTF's bone shape
    assert len(arms) == 1 and len(skinned) == 1
    assert sorted(arms[0].data.bones.keys()) == bones
    mesh = skinned[0]
    assert mesh.parent == arms[0]
    assert [m.object for m in mesh.modifiers if m.type == "ARMATURE"] == [arms[0]]
    groups = {g.name for g in mesh.vertex_groups}
    assert groups <= set(bones) and weighted <= groups and len(weighted) >= len(bones) - 4
    rest = evaluated_positions(mesh)
    limb = next(n for n in bones if n.startswith("limb.") and n.endswith(".1"))
    arms[0].pose.bones[limb].rotation_mode = "XYZ"
    arms[0].pose.bones[limb].rotation_euler = (1.0, 0.0, 0.0)
    assert (np.linalg.norm(evaluated_positions(mesh) - rest, axis=1) > 0.01).sum() > 100    # it bends


def test_mirrored_limbs_are_named_for_blenders_x_axis_mirror_and_the_root_deforms_nothing(addon):
    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = _shape("star")
    ob = mesh_object("Star", v + np.array([0.4, 0.0, 0.0]), t)       # the mirror plane off the object's origin
    rig = addon.api.build_armature(ob, weights="REEB")
    bones = rig.data.bones
    left = [b for b in bones if b.name.endswith(".L")]
    assert len(left) == 3                                          # the ±x arms pair
    for b in left:
        r = bones[bpy.utils.flip_name(b.name)]                       # Blender's own pairing of names
        flip = np.diag([-1.0, 1.0, 1.0])
        assert np.array(b.head_local)[0] >= -1e-6 and np.array(b.tail_local)[0] > 0   # +X is .L
        # Mirrored across the armature's X = 0, as X-Axis Mirror and Paste Flipped read them.
        assert np.allclose(flip @ np.array(b.head_local), r.head_local, atol=1e-5)
        assert np.allclose(flip @ np.array(b.tail_local), r.tail_local, atol=1e-5)
        assert np.allclose(flip @ np.array(b.matrix_local.col[2])[:3], np.array(r.matrix_local.col[2])[:3], atol=1e-4)
    root = bones["root"]
    assert not root.use_deform and "root" not in ob.vertex_groups and root.parent is None
    low = float((np.array(ob.matrix_world) @ np.c_[positions(ob), np.ones(len(v))].T)[2].min())
    assert np.isclose((rig.matrix_world @ root.head_local).z, low, atol=1e-5)
    assert all(b.use_deform for b in bones if b.name != "root")
    again = addon.api.build_armature(ob, weights="REEB", mirror=False)
    assert again == rig and not [b for b in again.data.bones if b.name.endswith((".L", ".R"))]


def test_rig_settings_in_the_sidebar_and_the_preferences(addon):
    from test_blender_addon import _RecordingLayout

    prefs = addon.ui.preferences.preferences()
    for name in addon.ui.properties.RIG_SETTINGS:
        assert hasattr(prefs, name) and hasattr(bpy.context.scene.reeb, name)
    assert np.isclose(prefs.min_chain_fraction, addon.core.parameters.MIN_CHAIN_FRACTION.default)
    override = _window_override()
    s = bpy.context.scene.reeb
    s.bones_per_branch, s.weights, s.min_chain_fraction, s.mirror = 2, "REEB", 0.1, False
    log = []
    addon.ui.rig_operators.VIEW3D_PT_reeb_rig.draw(type("PanelSelf", (), {"layout": _RecordingLayout(log)})(),
                                                    bpy.context)
    assert all(("prop", name) in log for name in addon.ui.properties.RIG_SETTINGS), log
    # A script's call takes the preferences' defaults.
    prefs.bones_per_branch, prefs.weights = 2, "NONE"
    try:
        ob = mesh_object("Star", *_shape("star"))
        select_only(ob)
        with bpy.context.temp_override(**override):
            assert bpy.ops.reeb.build_armature() == {"FINISHED"}
        rig = addon.api.rig_of(ob)
        assert rig["reeb_rig_weights"] == "none" and len(rig.data.bones) == 2 + 2 * 6
    finally:
        prefs.bones_per_branch, prefs.weights = 3, "AUTO"


def test_a_heavy_mesh_gets_its_heat_on_a_proxy_and_bends_as_cleanly(addon, monkeypatch):
    """Above PROXY_ABOVE the heat runs on a QEM proxy of HEAT_VERTICES and the weights come back to every
    vertex (the limits lowered here, so the test mesh counts as heavy): the operator says so and shows
    its steps, and the limbs bend about as cleanly as with Blender's own heat on the whole mesh (edges past
    2x summed over the limbs, the worst stretch)."""
    # The module the operator's call runs in (the add-on's own, however often it was enabled).
    called = addon.ui.rig_operators.api.build_armature.__globals__
    monkeypatch.setitem(called, "HEAT_VERTICES", 2000)
    monkeypatch.setitem(called, "PROXY_ABOVE", 3000)       # the figure has 3,948 vertices
    v, t = _shape("figure")
    ob = _rig_by_operator(("Figure", v, t), weights="AUTO")
    rig = addon.api.rig_of(ob)
    assert rig["reeb_rig_weights"] == "heat" and 1500 < rig["reeb_rig_proxy"] < 2500 and not rig["reeb_rig_note"]
    assert (_weights(ob) > 0).all() and "Reeb Proxy" not in " ".join(bpy.data.meshes.keys())
    rows, _ = rig_bend.compare(ob, rig, t)
    # A proxy of half the vertices bends within 5 % of the whole mesh's heat.
    assert (rows[:, 2] >= 0).all() and rows[:, 0].sum() <= 1.05 * rows[:, 2].sum(), rows
    assert rows[:, 1].max() <= rows[:, 3].max() * 1.05, rows


def test_a_bone_collection_per_limb_and_the_users_own_kept(addon):
    """One bone collection per chain, named as its bones (a mirrored pair's two matching, as Blender's
    name flip reads them) and Body for the root and body bones; a rebuild in place remakes them and leaves
    the user's own collection, with its bones, alone."""
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Star", *_shape("star"))
    rig = addon.api.build_armature(ob, weights="NONE")
    arm = rig.data

    def ours():
        return {c.name: sorted(b.name for b in c.bones) for c in arm.collections_all if c.name != "Mine"}

    first = ours()
    assert first["Body"] == ["body", "root"]
    assert sum(len(b) for b in first.values()) == len(arm.bones)       # each bone in one of them
    for name, bones in first.items():
        assert all(b.startswith(name.rsplit(".", 1)[0] if name.endswith((".L", ".R")) else name) for b in bones
                   if name != "Body")
        if name.endswith(".L"):
            assert sorted(bpy.utils.flip_name(b) for b in bones) == first[bpy.utils.flip_name(name)]
    assert len([n for n in first if n.endswith((".L", ".R"))]) == 2 and len(first) == 1 + 6
    mine = arm.collections.new("Mine")
    mine.assign(arm.bones["body"])
    again = addon.api.build_armature(ob, weights="NONE", bones_per_branch=2, mirror=False)
    assert again == rig and "Mine" in arm.collections_all and [b.name for b in mine.bones] == ["body"]
    second = ours()
    assert "Body" in second and not [n for n in second if n.endswith((".L", ".R"))] and len(second) == 1 + 6
    assert sorted(arm["reeb_rig_collections"]) == sorted(second)
    assert sum(len(b) for b in second.values()) == len(arm.bones) == 2 + 2 * 6


def test_a_users_collection_of_our_name_stays_theirs_and_ours_keeps_its_settings(addon):
    """A user's collection holding a name the rig wants: ours is "<name>.001", and a rebuild finds it again
    (its visibility kept) instead of making another."""
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Star", *_shape("star"))
    arm = addon.api.build_armature(ob, weights="NONE").data
    name = next(c.name for c in arm.collections_all if c.name.endswith(".L"))
    addon.api.build_armature(ob, weights="NONE", mirror=False)
    assert name not in arm.collections_all
    arm.collections.new(name)                                   # the user's, of a name a mirrored rig wants
    addon.api.build_armature(ob, weights="NONE")
    ours = arm.collections_all[arm["reeb_rig_collections"][name]]
    assert ours.name != name and len(ours.bones) > 0 and len(arm.collections_all[name].bones) == 0
    ours.is_visible = False
    count = len(arm.collections_all)
    addon.api.build_armature(ob, weights="NONE")
    again = arm.collections_all[arm["reeb_rig_collections"][name]]
    assert again.name == ours.name and again.is_visible is False and len(again.bones) > 0
    assert len(arm.collections_all) == count and len(arm.collections_all[name].bones) == 0


def _select_pose_bone(rig, name):
    """Only bone ``name`` selected in Pose Mode (the selection is the pose bone's from Blender 5.0, the
    bone's before)."""
    for pb in rig.pose.bones:
        (pb if hasattr(pb, "select") else pb.bone).select = pb.name == name


def test_paste_flipped_and_x_axis_mirror_reach_the_partner(addon):
    """Blender's own mirror tools on the rig, as an animator uses them in the 3D view: a .L bone's pose
    copied and pasted flipped onto its .R twin arrives mirrored; with X-Axis Mirror on, moving a .L bone's
    tail in Edit Mode moves the .R twin's tail by the mirrored amount."""
    override = _window_override()
    ob = mesh_object("Star", *_shape("star"))
    rig = addon.api.build_armature(ob, weights="NONE")
    left = next(b.name for b in rig.data.bones if b.name.endswith(".1.L"))
    right = bpy.utils.flip_name(left)
    select_only(rig)
    bpy.context.view_layer.objects.active = rig
    with bpy.context.temp_override(**override, active_object=rig, object=rig):
        bpy.ops.object.mode_set(mode="POSE")
        try:
            pose = rig.pose.bones
            pose[left].rotation_mode = pose[right].rotation_mode = "QUATERNION"
            pose[left].rotation_quaternion = (0.9, 0.3, 0.2, 0.1)
            pose[left].rotation_quaternion.normalize()
            pose[left].location = (0.05, 0.02, -0.03)
            _select_pose_bone(rig, left)
            assert bpy.ops.pose.copy() == {"FINISHED"}
            _select_pose_bone(rig, right)
            assert bpy.ops.pose.paste(flipped=True) == {"FINISHED"}
            bpy.context.view_layer.update()
            # Mirrored across the armature's X = 0: the pose matrices' reflections agree.
            flip = np.diag([-1.0, 1.0, 1.0, 1.0])
            assert np.allclose(flip @ np.array(pose[left].matrix) @ flip, np.array(pose[right].matrix), atol=1e-4)
            assert not np.allclose(np.array(pose[right].matrix_basis), np.eye(4), atol=1e-3)
        finally:
            bpy.ops.object.mode_set(mode="OBJECT")
        rig.data.use_mirror_x = True
        bpy.ops.object.mode_set(mode="EDIT")
        try:
            edit = rig.data.edit_bones
            before_left, before_right = np.array(edit[left].tail), np.array(edit[right].tail)
            bpy.ops.armature.select_all(action="DESELECT")
            edit[left].select_tail = True
            bpy.ops.transform.translate(value=(0.0, 0.0, 0.1), mirror=True)
            assert np.allclose(np.array(edit[left].tail) - before_left, (0.0, 0.0, 0.1), atol=1e-5)
            assert np.allclose(np.array(edit[right].tail) - before_right, (0.0, 0.0, 0.1), atol=1e-5)
        finally:
            bpy.ops.object.mode_set(mode="OBJECT")


def test_the_operators_bone_heat_is_our_own_and_the_same_at_any_size(addon):
    """weights='HEAT' (our own bone heat, core/rig/heat.py) from the operator: the rig says so, every vertex is
    weighted, the groups are the core's weights on the rig's deforming bones (smoothed as the default
    weight_smoothing says), and the star at 1/50 of its size
    gets the same weights."""
    from reeb_addon.blender.mesh_io import mesh_arrays
    from reeb_addon.core.parameters import WEIGHT_SMOOTHING
    from reeb_addon.core.rig.heat import bone_heat
    from reeb_addon.core.rig.smoothing import smoothed_weights

    v, t = _shape("star")
    weights = {}
    for scale in (1.0, 0.02):
        ob = _rig_by_operator((f"star {scale}", v * scale, t), weights="HEAT")
        rig = addon.api.rig_of(ob)
        assert rig["reeb_rig_weights"] == "bone heat" and rig["reeb_rig_note"] == ""
        weights[scale] = _group_weights(ob)
        assert (_weights(ob) > 0.999).all()
        names = [b.name for b in rig.data.bones if b.use_deform]
        to_mesh = np.array(ob.matrix_world.inverted() @ rig.matrix_world)
        heads = np.array([rig.data.bones[n].head_local for n in names]) @ to_mesh[:3, :3].T + to_mesh[:3, 3]
        tails = np.array([rig.data.bones[n].tail_local for n in names]) @ to_mesh[:3, :3].T + to_mesh[:3, 3]
        mesh = mesh_arrays(ob.data)
        core = smoothed_weights(*mesh, bone_heat(*mesh, heads, tails), WEIGHT_SMOOTHING.default).toarray()
        assert max(np.abs(weights[scale].get(n, 0) - core[:, j]).max() for j, n in enumerate(names)) < 1e-4
    assert weights[1.0].keys() == weights[0.02].keys()
    assert max(np.abs(weights[1.0][k] - weights[0.02][k]).max() for k in weights[1.0]) < 1e-4


def test_smoothing_the_heat_weights_from_the_operator_and_off(addon):
    """weight_smoothing from the operator: 0 (the default) keeps Blender's own heat groups as it wrote them; 0.03
    writes those weights smoothed by the core (core/rig/smoothing.py), which bend the figure's limbs with fewer
    stretched edges than the unsmoothed ones, measured side by side (bench/rig_bend.py's compare)."""
    from reeb_addon.blender.armature_objects import _read_weights
    from reeb_addon.blender.mesh_io import mesh_arrays
    from reeb_addon.core.parameters import WEIGHT_SMOOTHING
    from reeb_addon.core.rig.smoothing import smoothed_weights

    v, t = _shape("figure")
    override = _window_override()
    plain, smooth = mesh_object("Plain", v, t), mesh_object("Smooth", v, t)
    tau = 0.03
    assert WEIGHT_SMOOTHING.default == 0.0
    for ob, kw in ((plain, {}), (smooth, dict(weight_smoothing=tau))):
        select_only(ob)
        with bpy.context.temp_override(**override):
            assert bpy.ops.reeb.build_armature(weights="AUTO", **kw) == {"FINISHED"}
    plain_rig, rig = addon.api.rig_of(plain), addon.api.rig_of(smooth)
    assert plain_rig["reeb_rig_weights"] == "heat" and not plain_rig["reeb_rig_note"]
    names = list(plain_rig["reeb_rig"])
    blender = _read_weights(plain, plain_rig, names, bpy.context.view_layer).astype(np.float64)
    next(m for m in plain.modifiers if m.type == "ARMATURE").vertex_group = ""
    assert rig["reeb_rig_weights"] == "heat" and list(rig["reeb_rig"]) == names
    got = _group_weights(smooth)
    want = smoothed_weights(*mesh_arrays(smooth.data), blender, tau).toarray()
    assert max(np.abs(got.get(n, 0) - want[:, j]).max() for j, n in enumerate(names)) < 1e-4
    assert max(np.abs(got.get(n, 0) - blender[:, j]).max() for j, n in enumerate(names)) > 0.05
    rows, _ = rig_bend.compare(smooth, rig, t, [(plain, plain_rig)])
    assert rows[:, 0].sum() < rows[:, 4].sum() and rows[:, 1].max() < rows[:, 5].max(), rows
    # One home: the preferences' default is the parameter's, and the API refuses a value out of its bounds.
    assert np.isclose(addon.ui.preferences.preferences().weight_smoothing, WEIGHT_SMOOTHING.default)
    for bad in (-0.1, WEIGHT_SMOOTHING.maximum * 2):
        with pytest.raises(addon.api.ReebError, match="weight smoothing must be between"):
            addon.api.build_armature(smooth, weights="AUTO", weight_smoothing=bad)


def test_fine_weights_are_written_in_bulk_and_the_meshs_attributes_kept(addon):
    """write_weights at FINE_LEVELS: the weights in steps of 2^-20 through a float attribute per bone converted
    to its group; zero weights are in no group, the user's active attribute stays active and no attribute is
    left; where the mesh has an attribute named like a bone, the same steps by group.add, and that attribute
    stays."""
    import scipy.sparse as sp
    from reeb_addon.blender.armature_objects import FINE_LEVELS, write_weights

    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = _shape("star")
    rng = np.random.default_rng(1)
    w = rng.random((len(v), 3)) * (rng.random((len(v), 3)) < 0.5)
    for clash in (False, True):
        ob = mesh_object(f"Star {clash}", v, t)
        ob.data.attributes.new("paint", "FLOAT", "POINT")
        ob.data.attributes.active = ob.data.attributes["paint"]
        if clash:
            ob.data.attributes.new("b.2", "FLOAT", "POINT")
        record = {}
        write_weights(ob, record, ["b.1", "b.2", "b.3"], sp.csr_matrix(w), "test", FINE_LEVELS)
        assert record["reeb_rig"] == ["b.1", "b.2", "b.3"] and [g.name for g in ob.vertex_groups] == record["reeb_rig"]
        got = _group_weights(ob)
        for j, name in enumerate(record["reeb_rig"]):
            assert np.abs(got[name] - np.rint(w[:, j] * FINE_LEVELS) / FINE_LEVELS).max() < 1e-9, (clash, name)
        in_groups = np.array([[g.group for g in vert.groups] for vert in ob.data.vertices], dtype=object)
        assert all(len(g) == (w[i] > 0).sum() for i, g in enumerate(in_groups))
        assert ob.data.attributes.active.name == "paint"
        assert sorted(a.name for a in ob.data.attributes if a.name.startswith("b.")) == (["b.2"] if clash else [])


def test_a_script_that_pins_the_active_object_still_gets_the_whole_rig(addon):
    """A script running the operator inside its own ``temp_override(active_object=mesh)`` (the context pinned
    to the mesh): the bones are still made in the rig's Edit Mode, all of them (before, Edit Mode was entered
    on the pinned mesh, the bones never reached the armature, and the build failed as "too small")."""
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = mesh_object("Pinned", *_shape("star"))
    select_only(ob)
    with bpy.context.temp_override(object=ob, active_object=ob, selected_objects=[ob]):
        assert bpy.ops.reeb.build_armature(weights="NONE") == {"FINISHED"}
    rig = addon.api.rig_of(ob)
    assert rig is not None and len(rig.data.bones) > 3 and all(b.length > 0 for b in rig.data.bones)
    assert bpy.context.mode == "OBJECT" and ob.mode == "OBJECT" and rig.mode == "OBJECT"
