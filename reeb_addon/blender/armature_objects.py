"""Rig out: a :class:`~reeb_addon.core.rig.bones.RigLayout` as an Armature, its weights as vertex groups.

``build(scene, view_layer, source, layout)`` makes ``"<source> Reeb Rig"`` in the "Reeb Skeletons"
collection at ``source``'s world rotation with unit scale, its origin on the mirror plane (or at the
source's origin), or rebuilds the one it has in place (see :func:`build`) (the bones carry the source's
uniform scale; a non-uniform scale, a shear or a mirror is refused: "apply scale first"), and makes
``source`` its child as Ctrl+P does, at exactly its world transform (the difference goes into its
parent inverse; its location, rotation and scale are untouched); the parent it had is kept on the rig and
given back by :func:`remove_for`. Bones are edit bones, so the armature enters Edit Mode for the build:
Blender's mode switch acts on the view layer's active object, so the armature is made active for it and
the previous active object and selection are restored after.

Weights (``source`` a mesh): :func:`heat_weights` runs Blender's automatic weights
(``parent_set(type='ARMATURE_AUTO')``) on a probe object sharing the source's mesh and a helper sharing the
rig's armature, both placed by one normalising matrix (the mesh at HEAT_SIZE): Blender's bone heat depends
on the object's size (it finds no solution on CGAL's man one unit tall, and is the same from 4 units up),
so the weights are the same at any scale. The source's parent and modifiers are never touched. They are
read back as an array (:func:`_read_weights`, one evaluation per bone, no loop over vertices) to tell
whether heat failed (no vertex weighted) or left vertices bare; Blender's groups stay as it wrote them
when it weighted every vertex and the weights are not smoothed (:func:`keep_heat_groups`), else they are
removed (:func:`remove_groups`) for the weights made from them. :func:`write_weights` writes other weights,
one ``vertex_groups[...].add`` per bone and weight value (weights quantised to 1/255, or finer).
:func:`add_modifier` adds the Armature modifier, first in the stack.

The rig carries ``["reeb_source"]``, ``["reeb_rig"]`` (the names of the vertex groups it owns),
``["reeb_rig_weights"]`` (which weights: "heat" (Blender's), "bone heat" (ours), "reeb" or "none"), ``["reeb_rig_proxy"]`` (the vertex count of
the proxy the heat ran on, 0: the mesh itself) and ``["reeb_rig_note"]`` (why heat
fell back); :func:`remove_for` removes the modifier pointing at it, those groups (unless another object
sharing the mesh still has a rig: :func:`link_duplicate`) and the armature.
Bone collections: one per chain and ``Body`` (the root and body bones), their names on the armature's
``["reeb_rig_collections"]``; a rebuild reuses them and leaves the user's own collections alone.
Positions, faces and every other attribute of the source's mesh are never written.
"""

from __future__ import annotations

from contextlib import contextmanager

import bpy
import numpy as np

from ..errors import ReebError
from .mesh_io import new_mesh
from .skeleton_objects import COLLECTION, collection

RIG_PROP = "reeb_rig"
WEIGHTS_PROP = "reeb_rig_weights"   # "heat", "bone heat", "reeb" or "none"
NOTE_PROP = "reeb_rig_note"         # why Blender's heat weights fell back ("" when they did not)
LEVELS = 255                        # weights are written in steps of 1 / LEVELS
FINE_LEVELS = 1 << 20               # ... or of 1 / FINE_LEVELS (as fine as Blender's own float groups; written in bulk)


PROXY_PROP = "reeb_rig_proxy"       # the vertex count of the proxy the heat ran on (0: the mesh itself)
COLLECTIONS_PROP = "reeb_rig_collections"   # on the armature: {wanted name: name} of the collections the rig made
PARENT_PROP = "reeb_rig_parent"     # the source's parent before the rig: {"object", "type", "bone", "inverse"}


def find_for(source):
    """The rig made for ``source``, or None."""
    return next((ob for ob in bpy.data.objects if ob.get(RIG_PROP) is not None and ob.get("reeb_source") == source),
                None)


def remove_for(source) -> int:
    """Remove ``source``'s rig, the Armature modifier driven by it and its vertex groups, and give ``source``
    back the parent it had before the rig (with its parent inverse); returns 1 or 0."""
    rig = find_for(source)
    if rig is None:
        return 0
    if source.library is None:
        remove_modifier(source, rig)
        # Linked duplicates share the mesh's groups: they stay while another object of the mesh has a rig.
        shared = any(o is not source and o.data == source.data and find_for(o) is not None for o in bpy.data.objects)
        owned = set() if shared else set(rig[RIG_PROP])
        for group in [g for g in source.vertex_groups if g.name in owned]:
            source.vertex_groups.remove(group)
        if source.parent == rig:
            _restore_parent(source, rig)
    data = rig.data
    bpy.data.objects.remove(rig)
    if data.users == 0:
        bpy.data.armatures.remove(data)
    return 1


def _similarity(matrix, what: str):
    """(translation, rotation quaternion, uniform scale) of a 4x4 ``matrix``; ReebError for a non-uniform
    scale, a shear, a mirror or a zero scale (an armature's bones have one length in every direction)."""
    a = np.array(matrix.to_3x3(), dtype=np.float64)
    gram = a.T @ a
    s2 = float(np.trace(gram)) / 3.0
    if not s2 > 1e-24 or np.abs(gram - s2 * np.eye(3)).max() > 1e-4 * s2 or np.linalg.det(a) < 0:
        raise ReebError(f"{what} has a non-uniform, negative or zero scale (or a shear): apply scale first "
                        "(Object ▸ Apply ▸ Scale) to build a rig")
    loc, rot, _ = matrix.decompose()
    return loc, rot, float(np.sqrt(s2))


def _parent_to_rig(source, rig) -> None:
    """``source`` the child of ``rig`` (as Ctrl+P ▸ Object makes it), at exactly its world transform: its
    location, rotation and scale untouched, the difference in its parent inverse. The parent it had is kept
    on the rig for :func:`_restore_parent`."""
    world = source.matrix_world.copy()
    before = {"type": source.parent_type, "bone": source.parent_bone,
              "inverse": [v for row in source.matrix_parent_inverse for v in row]}
    if source.parent is not None:
        before["object"] = source.parent
    rig[PARENT_PROP] = before
    source.parent = rig
    source.parent_type = "OBJECT"
    source.matrix_parent_inverse = rig.matrix_world.inverted() @ world @ source.matrix_basis.inverted()


def _restore_parent(source, rig) -> None:
    from mathutils import Matrix

    before = rig.get(PARENT_PROP)
    if before is None:
        return
    parent, inverse = before.get("object"), list(before["inverse"])
    source.parent = parent
    if parent is not None:
        source.parent_type = before["type"]
        source.parent_bone = before["bone"]
    source.matrix_parent_inverse = Matrix([inverse[i:i + 4] for i in range(0, 16, 4)])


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
    """``ob`` the only selected, active object for the duration (the previous state restored after), in the
    view layer and in the context: a script's own ``temp_override(active_object=...)`` would otherwise keep
    its object active, and Edit Mode would be entered on that one, not on ``ob``."""
    before_active = view_layer.objects.active
    before_selected = [o for o in view_layer.objects if o.select_get(view_layer=view_layer)]
    for o in before_selected:
        o.select_set(False, view_layer=view_layer)
    ob.select_set(True, view_layer=view_layer)
    view_layer.objects.active = ob
    try:
        with bpy.context.temp_override(object=ob, active_object=ob, selected_objects=[ob],
                                       selected_editable_objects=[ob]):
            yield
    finally:
        ob.select_set(False, view_layer=view_layer)
        for o in before_selected:
            if o.name in view_layer.objects:
                o.select_set(True, view_layer=view_layer)
        view_layer.objects.active = before_active


def build(scene, view_layer, source, layout):
    """``source``'s rig with the bones of ``layout``, built in place when it has one; returns the armature.

    A new armature sits at ``source``'s world rotation with unit scale, its origin on the mirror plane
    (``source``'s origin when the layout has no mirrored chains), its bones carrying the source's uniform
    scale, and ``source`` becomes its child, at its own world transform. A rig built before is updated:
    its object (name, transform, animation data and action, constraints, custom properties) and its
    armature stay, its bones are replaced in Edit Mode (a bone of the same name is moved, keeping its pose
    channel's constraints and its collections), the vertex groups it owned are removed for new weights,
    and the source keeps whatever parent it has now."""
    rig = find_for(source)
    fresh = rig is None
    if fresh:
        view_layer.update()   # the source's world matrix with its parent
        loc, rot, _ = _similarity(source.matrix_world, f"'{source.name}'")
        arm = bpy.data.armatures.new(f"{source.name} Reeb Rig")
        arm.display_type = "OCTAHEDRAL"
        rig = bpy.data.objects.new(arm.name, arm)
        collection(scene).objects.link(rig)
        rig["reeb_source"] = source
        rig.show_in_front = True
        from mathutils import Matrix

        plane = float(layout.heads[1, 0]) if (layout.chain_partner >= 0).any() else 0.0
        rig.matrix_world = Matrix.LocRotScale(source.matrix_world @ _vector((plane, 0.0, 0.0)), rot, None)
    view_layer.update()   # the new object's visibility in this layer, the rig's world matrix
    if rig.name not in view_layer.objects or not rig.visible_get(view_layer=view_layer):
        if fresh:
            remove_for(source)
        raise ReebError(f"the rig of '{source.name}' is built in Edit Mode, which needs it visible: show the "
                        f"'{COLLECTION}' collection in this view layer" + ("" if fresh else " and the rig"))
    if not fresh:                 # checked before anything of the rig built before changes
        _similarity(rig.matrix_world, f"the rig '{rig.name}'")
        owned = set(rig.get(RIG_PROP, []))
        if source.library is None:
            for group in [g for g in source.vertex_groups if g.name in owned]:
                source.vertex_groups.remove(group)
    rig[RIG_PROP] = []
    rig[WEIGHTS_PROP] = "none"
    rig[NOTE_PROP] = ""
    # The layout (the source's coordinates) in the armature's: a similarity (the source's uniform scale).
    to_rig = rig.matrix_world.inverted() @ source.matrix_world
    _, _, scale = _similarity(to_rig, f"'{source.name}' relative to its rig")
    with _active(view_layer, rig):
        bpy.ops.object.mode_set(mode="EDIT")
        try:
            _edit_bones(rig.data, layout, to_rig, scale)
        finally:
            bpy.ops.object.mode_set(mode="OBJECT")
    if len(rig.data.bones) != layout.n_bones:
        if fresh:
            remove_for(source)
        raise ReebError(f"'{source.name}' is too small for Blender's bones (some would have no length): "
                        "scale it up to build a rig")
    _bone_collections(rig.data, layout)
    if fresh and source.library is None:
        _parent_to_rig(source, rig)
    return rig


def _edit_bones(arm, layout, to_rig, scale: float) -> None:
    """The layout's bones (in the source's coordinates) in the armature's (``to_rig``, a similarity of
    ``scale``): bones of the layout's names are reused, the others removed, the missing ones added."""
    edit = arm.edit_bones
    names = set(layout.names)
    for eb in list(edit):
        if eb.name not in names:
            edit.remove(eb)
    for eb in edit:
        eb.use_connect = False
        eb.parent = None
    m = np.array(to_rig, dtype=np.float64)
    heads = layout.heads @ m[:3, :3].T + m[:3, 3]
    tails = layout.tails @ m[:3, :3].T + m[:3, 3]
    z_axes = layout.z_axes @ (m[:3, :3] / scale).T
    bones = []
    for i, name in enumerate(layout.names):
        eb = edit.get(name) or edit.new(name)
        eb.head = heads[i]
        eb.tail = tails[i]
        eb.align_roll(z_axes[i])
        eb.use_deform = bool(layout.deform[i])
        parent = int(layout.parents[i])
        if parent >= 0:
            eb.parent = bones[parent]
            eb.use_connect = bool(layout.connected[i])
        bones.append(eb)


def _bone_collections(arm, layout) -> None:
    """A bone collection per chain and one for the root and body (``layout.collection_names()``), each bone
    in its own. The collections the rig made before (``arm[COLLECTIONS_PROP]``: the name each was wanted
    under -> the name it has) are reused (their order and visibility kept) and emptied of the rig's bones
    first, or removed when no chain needs them; the user's own collections, and the rig's bones in them,
    are left alone: a user's collection of a wanted name stays theirs, and Blender names ours "<name>.001"."""
    wanted = layout.collection_names()
    made_before = arm.get(COLLECTIONS_PROP, {})
    made_before = (made_before.to_dict() if hasattr(made_before, "to_dict")
                   else {name: name for name in made_before})          # a list in rigs of the release before
    kept = {}
    for want, actual in made_before.items():
        coll = arm.collections_all.get(actual)
        if coll is None:
            continue
        if want not in wanted:
            arm.collections.remove(coll)
            continue
        for bone in list(coll.bones):
            coll.unassign(bone)
        kept[want] = coll
    made = {}
    for name, want in zip(layout.names, wanted):
        coll = made.get(want)
        if coll is None:
            coll = kept.get(want) or arm.collections.new(want)
            made[want] = coll
        coll.assign(arm.bones[name])
    arm[COLLECTIONS_PROP] = {want: coll.name for want, coll in made.items()}


def link_duplicate(view_layer, source, sharer):
    """``source``'s rig as a linked duplicate of ``sharer``'s (the two share one mesh, so one set of vertex
    groups): its own armature object sharing that rig's armature, placed to ``source`` as that rig is to
    ``sharer``, ``source`` its child with the Armature modifier; returns it."""
    other = find_for(sharer)
    view_layer.update()
    _similarity(source.matrix_world, f"'{source.name}'")
    rig = bpy.data.objects.new(f"{source.name} Reeb Rig", other.data)
    for coll in other.users_collection:
        coll.objects.link(rig)
    rig.show_in_front = True
    rig["reeb_source"] = source
    _copy_props(other, rig)
    rig.matrix_world = source.matrix_world @ sharer.matrix_world.inverted() @ other.matrix_world
    view_layer.update()
    if source.library is None:
        _parent_to_rig(source, rig)
        if rig[RIG_PROP]:
            add_modifier(source, rig)
    return rig


def _copy_props(rig, to) -> None:
    to[RIG_PROP] = list(rig.get(RIG_PROP, []))
    to[WEIGHTS_PROP] = rig.get(WEIGHTS_PROP, "none")
    to[NOTE_PROP] = rig.get(NOTE_PROP, "")
    to[PROXY_PROP] = rig.get(PROXY_PROP, 0)


def share_with_duplicates(view_layer, source, rig, link: bool) -> None:
    """Every other object sharing ``source``'s mesh: a linked duplicate of ``rig`` when it has no rig (and
    ``link``); its rig (sharing ``rig``'s armature) told the groups and weights of ``rig`` when it has one."""
    for ob in [o for o in bpy.data.objects if o is not source and o.data == source.data]:
        other = find_for(ob)
        if other is None and link:
            link_duplicate(view_layer, ob, source)
        elif other is None:
            continue
        elif other.data == rig.data:
            _copy_props(rig, other)
            if ob.library is None and rig[RIG_PROP]:
                add_modifier(ob, other)
            elif ob.library is None:
                remove_modifier(ob, other)


def remove_modifier(source, rig) -> None:
    """Remove the Armature modifiers of ``source`` driven by ``rig``."""
    for mod in [m for m in source.modifiers if m.type == "ARMATURE" and m.object == rig]:
        source.modifiers.remove(mod)


def add_modifier(source, rig):
    """The Armature modifier driven by ``rig``, first in ``source``'s stack: the weights are of its own
    vertices, so it bends the own mesh and the user's modifiers (a Mirror, a Subdivision) follow it. A
    rig rebuilt in place keeps the modifier it had (where the user may have moved it)."""
    mod = next((m for m in source.modifiers if m.type == "ARMATURE" and m.object == rig), None)
    if mod is not None:
        return mod
    mod = source.modifiers.new(rig.name, "ARMATURE")
    source.modifiers.move(len(source.modifiers) - 1, 0)
    mod.object = rig
    mod.use_vertex_groups = True
    mod.use_bone_envelopes = False
    return mod


def _own_groups(rig, names) -> None:
    rig[RIG_PROP] = list(names)


HEAT_SIZE = 8.0   # Blender's bone heat runs on the mesh at this size (its largest extent): heat depends on scale


def _normalising(source) -> "Matrix":
    """The matrix taking ``source``'s mesh (its own coordinates) to its bounding box centred at the origin with
    its largest extent HEAT_SIZE."""
    from mathutils import Matrix

    n = len(source.data.vertices)
    co = np.empty(3 * n, np.float32)
    source.data.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3).astype(np.float64)
    lo, hi = (co.min(0), co.max(0)) if n else (np.zeros(3), np.ones(3))
    s = HEAT_SIZE / max(float((hi - lo).max()), 1e-30)
    return Matrix.Translation(_vector(-s * 0.5 * (lo + hi))) @ Matrix.Scale(s, 4)


def heat_weights(scene, view_layer, source, rig, names, proxy=None):
    """Blender's automatic (bone heat) weights of ``source``'s own mesh on ``rig``'s bones, computed on a
    normalised copy (the mesh at HEAT_SIZE, the same weights at any object or mesh scale) and not masked:
    ``(weights, reason)``, weights (m, len(names)) float32 with a column per bone of ``names`` and ``reason``
    "" where every vertex and bone got weight, else (weights or None, why). The groups Blender made stay on
    the mesh when every vertex got weight and are removed otherwise (the caller writes what it keeps).

    The probe object shares the source's mesh and a temporary armature object shares the rig's armature,
    both placed by the normalising matrix, so the source's parent, transform and modifiers are never
    touched and the rig's pose is not used.

    ``proxy`` (vertices (p, 3), triangles (q, 3) in the source's own coordinates, e.g. a decimated copy of
    its mesh): the heat runs on a temporary mesh of it instead, the weights (p, len(names)) are the proxy's
    and no group is left on the source."""
    before = set(source.vertex_groups.keys())
    norm = _normalising(source)
    proxy_mesh = new_mesh(f"{source.name} Reeb Proxy", *proxy) if proxy is not None else None
    probe = bpy.data.objects.new(f"{source.name} Reeb Probe", proxy_mesh or source.data)
    helper = bpy.data.objects.new(f"{rig.name} Reeb Probe", rig.data)
    for ob in (probe, helper):
        scene.collection.objects.link(ob)
    probe.matrix_world = norm
    # The rig's space in the source's, then normalised (the rig sits at the source's transform).
    helper.matrix_world = norm @ source.matrix_world.inverted() @ rig.matrix_world
    view_layer.update()
    weights, reason = None, ""
    try:
        with bpy.context.temp_override(active_object=helper, object=helper, selected_objects=[probe, helper],
                                       selected_editable_objects=[probe, helper], view_layer=view_layer,
                                       scene=scene):
            bpy.ops.object.parent_set(type="ARMATURE_AUTO")
        if probe.parent == helper:
            weights = _read_weights(probe, helper, names, view_layer)
        else:
            reason = "Blender's automatic weights did not parent the mesh"
    except RuntimeError as exc:
        reason = f"Blender's automatic weights failed ({str(exc).strip().splitlines()[-1][:120]})"
    finally:
        bpy.data.objects.remove(probe)
        bpy.data.objects.remove(helper)
        if proxy_mesh is not None:
            bpy.data.meshes.remove(proxy_mesh)
    if weights is not None:
        # Blender stops at the first bone its solver fails on (all of them, as its matrix is one for all);
        # a bone no vertex sees as nearest gets no weight on a mesh where the others do.
        bare = int((weights.sum(axis=1) <= 1e-4).sum())
        if bare == len(weights):
            reason = "Blender's heat weighting found no solution for this mesh"
            weights = None
        elif bare:
            reason = f"Blender's heat weighting left {bare} of {len(weights)} vertices without weight"
    if weights is None or reason:
        for g in [g for g in source.vertex_groups if g.name not in before]:
            source.vertex_groups.remove(g)
    return weights, reason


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
    rest = rest.reshape(-1, 3).astype(np.float64)
    mod = next(m for m in probe.modifiers if m.type == "ARMATURE")
    roots = [pb for pb in rig.pose.bones if pb.parent is None]
    # T in the probe's own coordinates (the rig and the probe may be placed and scaled differently), as long
    # as the mesh is wide, so float32 positions give the weights to ~1e-6.
    to_probe = (probe.matrix_world.inverted() @ rig.matrix_world).to_3x3()
    up = np.array(to_probe @ _vector((0.0, 0.0, 1.0)), dtype=np.float64)
    width = float(np.ptp(rest, axis=0).max()) if n else 1.0
    lift = _vector((0.0, 0.0, max(width, 1e-30) / max(float(np.linalg.norm(up)), 1e-30)))
    step = np.array(to_probe @ lift, dtype=np.float64)
    for pb in roots:
        pb.location = pb.bone.matrix_local.to_3x3().inverted() @ lift
    out = np.zeros((n, len(names)), np.float32)
    try:
        for j, name in enumerate(names):
            if name not in probe.vertex_groups:
                continue
            mod.vertex_group = name
            out[:, j] = (evaluated_positions(probe) - rest) @ step / (step @ step)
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


def remove_groups(source, names) -> None:
    """Remove ``source``'s vertex groups named in ``names`` (Blender's heat groups, before weights made from them
    are written)."""
    names = set(names)
    for group in [g for g in source.vertex_groups if g.name in names]:
        source.vertex_groups.remove(group)


def keep_heat_groups(source, rig, names) -> None:
    """Blender's heat groups (left on the mesh by :func:`heat_weights`) as the rig's weights, unquantised."""
    _own_groups(rig, [name for name in names if name in source.vertex_groups])
    rig[WEIGHTS_PROP] = "heat"


def write_weights(source, rig, names, weights, used: str, levels: int = LEVELS) -> None:
    """Weights (scipy.sparse (m, n_bones), a column per bone of ``names``) as one vertex group per bone, rounded
    to steps of 1 / ``levels``.

    ``levels`` FINE_LEVELS (or more): a float attribute per bone converted to its group (:func:`_write_steps`,
    one call per bone; the steps are exact in float32). Else, or where the mesh has an attribute named like a
    bone, ``group.add``, which takes a list of vertices and one weight: the weights sorted once by (bone, step),
    and each run of one bone and one step is one call (more levels, more calls: up to one per weight).
    """
    if levels >= FINE_LEVELS and not set(names) & set(source.data.attributes.keys()):
        _write_steps(source, names, weights, levels)
        _own_groups(rig, names)
        rig[WEIGHTS_PROP] = used
        return
    coo = weights.tocoo()
    step = np.rint(coo.data * levels).astype(np.int64)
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
                                     (step[starts] / levels).tolist() if len(vertices) else []):
        groups[b].add(vertices[start:stop], value, "REPLACE")
    _own_groups(rig, names)
    rig[WEIGHTS_PROP] = used


def _write_steps(source, names, weights, levels: int) -> None:
    """One vertex group per bone of ``names`` holding its column of ``weights`` (m, n) in steps of 1 / ``levels``:
    each column is set in bulk as a float point attribute and converted (Blender's *Attribute ▸ Convert to
    Vertex Group*, which keeps the nonzero weights only): one call per bone where ``group.add`` takes one per
    weight value. The steps make the weights of vertices at one place equal, as group.add's do (float32's own
    last digits differ: a 200k marching-cubes figure's near-coincident vertices then tear a 7,450× edge in
    bench/rig_bend.py). The mesh's active attribute is given back."""
    me = source.data
    w = weights.tocsc()
    w.data = np.rint(w.data * levels) / levels
    before = me.attributes.active.name if me.attributes.active is not None else None
    column = np.zeros(len(me.vertices), np.float32)
    try:
        for j, name in enumerate(names):
            column[:] = 0.0
            rows = slice(w.indptr[j], w.indptr[j + 1])
            column[w.indices[rows]] = w.data[rows]
            attribute = me.attributes.new(name, "FLOAT", "POINT")
            attribute.data.foreach_set("value", column)
            me.attributes.active = attribute
            with bpy.context.temp_override(object=source, active_object=source):
                bpy.ops.geometry.attribute_convert(mode="VERTEX_GROUP")
    finally:
        for name in names:                 # an attribute left by a conversion that failed
            if name in me.attributes and name not in source.vertex_groups:
                me.attributes.remove(me.attributes[name])
        if before is not None and before in me.attributes:
            me.attributes.active = me.attributes[before]
