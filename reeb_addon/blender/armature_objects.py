"""Rig out: a :class:`~reeb_addon.core.rig.bones.RigLayout` as an Armature, its weights as vertex groups.

``build(scene, view_layer, source, layout)`` makes ``"<source> Reeb Rig"`` in the "Reeb Skeletons"
collection, parented to ``source`` with an identity parent inverse (the bones are in the source's
local space and follow its transform). Bones are edit bones, so the armature enters Edit Mode for the
build: Blender's mode switch acts on the view layer's active object, so the armature is made active
for it and the previous active object and selection are restored after.

Weights (``source`` a mesh): :func:`heat_weights` runs Blender's automatic weights
(``parent_set(type='ARMATURE_AUTO')``) on a temporary object sharing the source's mesh, so the source's
parent and modifiers are never touched, and reads them back as an array (:func:`_read_weights`, one
evaluation per bone, no loop over vertices); they failed when a vertex is left unweighted.
:func:`write_weights` writes the weights kept, one ``vertex_groups[...].add`` per bone and weight value
(weights quantised to 1/255). :func:`add_modifier` adds the Armature modifier, first in the stack.

The rig carries ``["reeb_source"]``, ``["reeb_rig"]`` (the names of the vertex groups it owns) and
``["reeb_rig_weights"]`` (which weights: "heat", "reeb" or "none"); :func:`remove_for` removes the
modifier pointing at it, those groups and the armature. Positions, faces and every other attribute of
the source's mesh are never written.
"""

from __future__ import annotations

from contextlib import contextmanager

import bpy
import numpy as np

from ..errors import ReebError
from .skeleton_objects import COLLECTION, collection

RIG_PROP = "reeb_rig"
WEIGHTS_PROP = "reeb_rig_weights"   # "heat", "reeb" or "none"
LEVELS = 255                        # weights are written in steps of 1 / LEVELS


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


@contextmanager
def rig_at_rest(source):
    """``source`` without its rig's deformation for the duration (its Armature modifier hidden from the
    viewport, shown again after): a rig is rebuilt from the mesh, not from its pose."""
    rig = find_for(source)
    hidden = [m for m in source.modifiers if m.type == "ARMATURE" and rig is not None and m.object == rig
              and m.show_viewport] if source.library is None else []
    for mod in hidden:
        mod.show_viewport = False
    try:
        yield
    finally:
        for mod in hidden:
            mod.show_viewport = True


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
    view_layer.update()   # the new object's visibility in this layer
    if rig.name not in view_layer.objects or not rig.visible_get(view_layer=view_layer):
        remove_for(source)
        raise ReebError(f"the rig of '{source.name}' is built in Edit Mode, which needs it visible: show the "
                        f"'{COLLECTION}' collection in this view layer")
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
    """The Armature modifier driven by ``rig``, first in ``source``'s stack: the weights are of its own
    vertices, so it bends the own mesh and the user's modifiers (a Mirror, a Subdivision) follow it."""
    mod = source.modifiers.new(rig.name, "ARMATURE")
    source.modifiers.move(len(source.modifiers) - 1, 0)
    mod.object = rig
    mod.use_vertex_groups = True
    mod.use_bone_envelopes = False
    return mod


def _own_groups(rig, names) -> None:
    rig[RIG_PROP] = list(names)


def heat_weights(scene, view_layer, source, rig, names):
    """Blender's automatic weights of ``source``'s mesh as (m, len(names)) float32, a column per bone of
    ``names``, or None when they leave a vertex unweighted. The groups it made are removed again either way
    (the caller writes the weights it keeps)."""
    probe = bpy.data.objects.new(f"{source.name} Reeb Probe", source.data)
    scene.collection.objects.link(probe)
    probe.matrix_world = source.matrix_world
    view_layer.update()
    before = set(source.vertex_groups.keys())
    weights = None
    try:
        with bpy.context.temp_override(active_object=rig, object=rig, selected_objects=[probe, rig],
                                       selected_editable_objects=[probe, rig], view_layer=view_layer,
                                       scene=scene):
            bpy.ops.object.parent_set(type="ARMATURE_AUTO")
        if probe.parent == rig:
            weights = _read_weights(probe, rig, names, view_layer)
    except RuntimeError:
        weights = None
    finally:
        bpy.data.objects.remove(probe)
        for g in [g for g in source.vertex_groups if g.name not in before]:
            source.vertex_groups.remove(g)
    if weights is None or not (weights.sum(axis=1) > 1e-4).all():
        return None
    return weights


def _read_weights(probe, rig, names, view_layer) -> np.ndarray:
    """(m, len(names)) weights of ``probe``'s groups ``names``, read without a loop over vertices.

    Every root bone is translated by T, so every weighted vertex of the probe (whose only modifier is
    the Armature one, and which is a child of the rig) follows by exactly T; with the modifier's own
    vertex group set to group g, it follows by w_g T instead. One evaluation per group.
    """
    me = probe.data
    n = len(me.vertices)
    rest = np.empty(3 * n, np.float32)
    me.vertices.foreach_get("co", rest)
    rest = rest.reshape(-1, 3)[:, 2].astype(np.float64)
    shift = max(1.0, float(np.abs(rest).max()) if n else 1.0)
    mod = next(m for m in probe.modifiers if m.type == "ARMATURE")
    roots = [pb for pb in rig.pose.bones if pb.parent is None]
    for pb in roots:
        pb.location = pb.bone.matrix_local.to_3x3().inverted() @ _vector((0.0, 0.0, shift))
    out = np.zeros((n, len(names)), np.float32)
    try:
        for j, name in enumerate(names):
            if name not in probe.vertex_groups:
                continue
            mod.vertex_group = name
            out[:, j] = (evaluated_positions(probe)[:, 2] - rest) / shift
    finally:
        for pb in roots:
            pb.location = (0.0, 0.0, 0.0)
        view_layer.update()
    return np.clip(out, 0.0, 1.0)


def evaluated_positions(ob) -> np.ndarray:
    """(m, 3) float32 vertex positions of ``ob`` with its modifiers (the depsgraph brought up to date)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    evaluated = ob.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    co = np.empty(3 * len(mesh.vertices), np.float32)
    mesh.vertices.foreach_get("co", co)
    evaluated.to_mesh_clear()
    return co.reshape(-1, 3)


def _vector(x):
    from mathutils import Vector

    return Vector(tuple(float(c) for c in x))


def write_weights(source, rig, names, weights, used: str) -> None:
    """Weights (scipy.sparse (m, n_bones), a column per bone of ``names``) as one vertex group per bone.

    ``group.add`` takes a list of vertices and one weight, so the weights are rounded to steps of
    1 / LEVELS, sorted once by (bone, step), and each run of one bone and one step is one call.
    """
    coo = weights.tocoo()
    step = np.rint(coo.data * LEVELS).astype(np.int64)
    keep = step > 0
    bone, step, vertex = coo.col[keep], step[keep], coo.row[keep]
    order = np.lexsort((step, bone))
    bone, step = bone[order], step[order]
    vertices = vertex[order].tolist()
    cuts = np.flatnonzero((np.diff(bone) != 0) | (np.diff(step) != 0)) + 1
    starts = np.concatenate([[0], cuts]).astype(np.int64)
    stops = np.concatenate([cuts, [len(vertices)]]).astype(np.int64)
    groups = [source.vertex_groups.new(name=name) for name in names]
    for start, stop, b, value in zip(starts.tolist(), stops.tolist(), bone[starts].tolist(),
                                     (step[starts] / LEVELS).tolist() if len(vertices) else []):
        groups[b].add(vertices[start:stop], value, "REPLACE")
    _own_groups(rig, names)
    rig[WEIGHTS_PROP] = used
