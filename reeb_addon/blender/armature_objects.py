"""Rig out: a :class:`~reeb_addon.core.rig.RigLayout` as an Armature, its weights as vertex groups.

``build(scene, view_layer, source, layout)`` makes ``"<source> Reeb Rig"`` in the "Reeb Skeletons"
collection, parented to ``source`` with an identity parent inverse (the bones are in the source's
local space and follow its transform). Bones are edit bones, so the armature enters Edit Mode for the
build: Blender's mode switch acts on the view layer's active object, so the armature is made active
for it and the previous active object and selection are restored after.

Weights (``source`` a mesh): :func:`heat_weights` runs Blender's automatic weights
(``parent_set(type='ARMATURE_AUTO')``) on a temporary object sharing the source's mesh, so the source's
parent and modifiers are never touched; it succeeds when every vertex ends up weighted (checked by
translating every root bone: a weighted vertex follows exactly, an unweighted one stays).
:func:`write_weights` writes weights of our own, one ``vertex_groups[...].add`` per bone and
weight value (weights quantised to 1/255). :func:`add_modifier` adds the Armature modifier.

The rig carries ``["reeb_source"]`` and ``["reeb_rig"]`` (the names of the vertex groups it owns,
and which weights were used); :func:`remove_for` removes the modifier pointing at it, those groups and
the armature. Positions, faces and every other attribute of the source's mesh are never written.
"""

from __future__ import annotations

from contextlib import contextmanager

import bpy
import numpy as np

from ..errors import ReebError
from .skeleton_objects import collection

RIG_PROP = "reeb_rig"
WEIGHTS_PROP = "reeb_rig_weights"   # "heat", "reeb" or "none"
LEVELS = 255                         # weights are written in steps of 1 / LEVELS


def find_for(source):
    """The rig made for ``source``, or None."""
    return next((ob for ob in bpy.data.objects if ob.get(RIG_PROP) is not None and ob.get("reeb_source") == source),
                None)


def remove_for(source) -> int:
    """Remove ``source``'s rig, the Armature modifier driven by it and its vertex groups; returns 1 or 0."""
    rig = find_for(source)
    if rig is None:
        return 0
    if source.library is None:
        for mod in [m for m in source.modifiers if m.type == "ARMATURE" and m.object == rig]:
            source.modifiers.remove(mod)
        owned = set(rig[RIG_PROP])
        for group in [g for g in source.vertex_groups if g.name in owned]:
            source.vertex_groups.remove(group)
    data = rig.data
    bpy.data.objects.remove(rig)
    if data.users == 0:
        bpy.data.armatures.remove(data)
    return 1


def check_group_names(source, names) -> None:
    """ReebError if ``source`` has vertex groups of its own named like bones (they would be overwritten)."""
    rig = find_for(source)
    owned = set(rig[RIG_PROP]) if rig is not None else set()
    taken = sorted((set(names) & set(source.vertex_groups.keys())) - owned)
    if taken:
        raise ReebError(f"'{source.name}' already has vertex groups named like the rig's bones "
                        f"({', '.join(taken[:3])}): rename them to build a rig with weights")


@contextmanager
def _active(view_layer, ob):
    """``ob`` the only selected, active object for the duration (the previous state restored after)."""
    before_active = view_layer.objects.active
    before_selected = [o for o in view_layer.objects if o.select_get(view_layer=view_layer)]
    for o in before_selected:
        o.select_set(False, view_layer=view_layer)
    ob.select_set(True, view_layer=view_layer)
    view_layer.objects.active = ob
    try:
        yield
    finally:
        ob.select_set(False, view_layer=view_layer)
        for o in before_selected:
            if o.name in view_layer.objects:
                o.select_set(True, view_layer=view_layer)
        view_layer.objects.active = before_active


def build(scene, view_layer, source, layout):
    """Replace ``source``'s rig with the bones of ``layout``; returns the armature object."""
    remove_for(source)
    arm = bpy.data.armatures.new(f"{source.name} Reeb Rig")
    arm.display_type = "OCTAHEDRAL"
    rig = bpy.data.objects.new(arm.name, arm)
    collection(scene).objects.link(rig)
    rig["reeb_source"] = source
    rig[RIG_PROP] = []
    rig[WEIGHTS_PROP] = "none"
    rig.parent = source
    rig.matrix_parent_inverse.identity()
    rig.show_in_front = True
    with _active(view_layer, rig):
        bpy.ops.object.mode_set(mode="EDIT")
        try:
            _edit_bones(arm, layout)
        finally:
            bpy.ops.object.mode_set(mode="OBJECT")
    if len(arm.bones) != layout.n_bones:
        remove_for(source)
        raise ReebError(f"'{source.name}' is too small for Blender's bones (some would have no length): "
                        "scale it up to build a rig")
    return rig


def _edit_bones(arm, layout) -> None:
    bones = []
    for i, name in enumerate(layout.names):
        eb = arm.edit_bones.new(name)
        eb.head = layout.heads[i]
        eb.tail = layout.tails[i]
        eb.align_roll(layout.z_axes[i])
        parent = int(layout.parents[i])
        if parent >= 0:
            eb.parent = bones[parent]
            eb.use_connect = bool(layout.connected[i])
        bones.append(eb)


def add_modifier(source, rig):
    mod = source.modifiers.new(rig.name, "ARMATURE")
    mod.object = rig
    mod.use_vertex_groups = True
    mod.use_bone_envelopes = False
    return mod


def _own_groups(rig, names) -> None:
    rig[RIG_PROP] = list(names)


def heat_weights(scene, view_layer, source, rig) -> bool:
    """Blender's automatic weights on ``source``'s mesh; True when every vertex got a weight.

    On failure the groups it made are removed again (nothing of it is left behind).
    """
    names = [b.name for b in rig.data.bones]
    probe = bpy.data.objects.new(f"{source.name} Reeb Probe", source.data)
    scene.collection.objects.link(probe)
    probe.matrix_world = source.matrix_world
    view_layer.update()
    try:
        with bpy.context.temp_override(active_object=rig, object=rig, selected_objects=[probe, rig],
                                       selected_editable_objects=[probe, rig], view_layer=view_layer,
                                       scene=scene):
            bpy.ops.object.parent_set(type="ARMATURE_AUTO")
        complete = probe.parent == rig and _all_weighted(probe, rig, view_layer)
    except RuntimeError:
        complete = False
    finally:
        bpy.data.objects.remove(probe)
    made = [g for g in source.vertex_groups if g.name in set(names)]
    if not complete:
        for g in made:
            source.vertex_groups.remove(g)
        return False
    _own_groups(rig, [g.name for g in made])
    rig[WEIGHTS_PROP] = "heat"
    return True


def _all_weighted(probe, rig, view_layer) -> bool:
    """Whether every vertex of ``probe`` (which has only the Armature modifier) follows a translation of
    every root bone: the Armature modifier leaves a vertex without weights where it is."""
    me = probe.data
    n = len(me.vertices)
    rest = np.empty(3 * n, np.float32)
    me.vertices.foreach_get("co", rest)
    shift = np.array([0.0, 0.0, 1.0]) * max(1.0, float(np.abs(rest).max()))
    roots = [pb for pb in rig.pose.bones if pb.parent is None]
    for pb in roots:
        pb.location = pb.bone.matrix_local.to_3x3().inverted() @ _vector(shift)
    try:
        view_layer.update()
        depsgraph = bpy.context.evaluated_depsgraph_get()
        evaluated = probe.evaluated_get(depsgraph)
        moved_mesh = evaluated.to_mesh()
        moved = np.empty(3 * len(moved_mesh.vertices), np.float32)
        moved_mesh.vertices.foreach_get("co", moved)
        evaluated.to_mesh_clear()
    finally:
        for pb in roots:
            pb.location = (0.0, 0.0, 0.0)
        view_layer.update()
    if len(moved) != len(rest):
        return False
    # The probe is a child of the rig, so only the bone shift (in the probe's local space) remains.
    offset = (moved - rest).reshape(-1, 3) - shift
    return bool((np.abs(offset).max(axis=1) < 1e-3 * shift[2]).all())


def _vector(x):
    from mathutils import Vector

    return Vector(tuple(float(c) for c in x))


def write_weights(source, rig, names, weights) -> None:
    """Our weights (scipy.sparse (m, n_bones), a column per bone of ``names``) as one vertex group per bone."""
    csc = weights.tocsc()
    groups = [source.vertex_groups.new(name=name) for name in names]
    for j, group in enumerate(groups):
        lo, hi = csc.indptr[j], csc.indptr[j + 1]
        level = np.rint(csc.data[lo:hi] * LEVELS).astype(np.int64)
        rows = csc.indices[lo:hi]
        order = np.argsort(level, kind="stable")
        level, rows = level[order], rows[order]
        cuts = np.flatnonzero(np.diff(level)) + 1
        for run_level, run_rows in zip(level[np.concatenate([[0], cuts])] if len(level) else [],
                                       np.split(rows, cuts)):
            if run_level > 0:
                group.add(run_rows.tolist(), run_level / LEVELS, "REPLACE")
    _own_groups(rig, names)
    rig[WEIGHTS_PROP] = "reeb"
