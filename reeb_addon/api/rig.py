"""The rig of the API: an object's pruned skeleton as an armature, with weights."""

from __future__ import annotations

import bpy
import numpy as np
import scipy.sparse as sp

from ..blender import armature_objects
from ..blender.mesh_io import MeshData, is_meshable, mesh_arrays, read_object, writable
from ..core import ShapeAnalysis
from ..core.parameters import (BONES_PER_BRANCH, DEFAULT_BONES_PER_BRANCH, DEFAULT_MIN_CHAIN_FRACTION,
                               DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION, DEFAULT_RIG_MIRROR, DEFAULT_USE_MODIFIERS,
                               DEFAULT_WEIGHT_SMOOTHING, MIN_CHAIN_FRACTION, WEIGHT_SMOOTHING)
from ..core.rig.bones import rig_layout
from ..core.rig.heat import bone_heat
from ..core.rig.proxy import HEAT_VERTICES, PROXY_ABOVE, carried_weights, heat_proxy
from ..core.rig.smoothing import smoothed_weights
from ..core.rig.weights import band_weights
from ..errors import ReebError
from .objects import analysed, parameters


# weights= of build_armature (True is "AUTO", False "NONE"): the operator's choices.
WEIGHT_MODES = {
    "AUTO": ("Automatic", "Blender's automatic (bone heat) weights, computed on the mesh at a fixed size (the "
             "same at any scale) and smoothed by Smooth Weights; where they fail, weights from the Reeb bands"),
    "HEAT": ("Bone Heat (ours)", "Our own bone heat (Baran & Popovic 2007 with Blender's constants and visibility "
             "rule), the same at any scale by construction; where it fails, weights from the Reeb bands"),
    "REEB": ("Reeb Bands", "Weights from the Reeb bands the skeleton was built from"),
    "NONE": ("None", "Bones only: no vertex groups, no modifier"),
}


def _weight_mode(weights) -> str:
    if weights is True or weights is False or weights is None:
        return "AUTO" if weights else "NONE"
    mode = str(weights).upper()
    if mode not in WEIGHT_MODES:
        raise ReebError(f"weights must be True, False or one of {', '.join(WEIGHT_MODES)}, got {weights!r}")
    return mode


def build_armature(obj, bones_per_branch: int = DEFAULT_BONES_PER_BRANCH, weights=True,
                   resolution: int = DEFAULT_RESOLUTION, prune_threshold: float = DEFAULT_PRUNE_THRESHOLD,
                   lam: float | None = None, paper: bool = False, scene=None, view_layer=None,
                   use_modifiers: bool = DEFAULT_USE_MODIFIERS,
                   min_chain_fraction: float = DEFAULT_MIN_CHAIN_FRACTION, mirror: bool = DEFAULT_RIG_MIRROR,
                   rig_shared: str = "REFUSE", weight_smoothing: float = DEFAULT_WEIGHT_SMOOTHING, progress=None):
    """Build ``obj``'s rig, ``"<name> Reeb Rig"``, from its pruned skeleton, or rebuild it in place (the same
    armature object, with its name, animation data, constraints and custom properties; its bones replaced,
    the mesh re-weighted); returns the armature.

    A non-deforming ``root`` bone at the floor, a ``body`` bone at the skeleton's root, and a chain of
    ``bones_per_branch`` bones per branch at least ``min_chain_fraction`` of the skeleton's size long
    (:mod:`.core.rig`); with ``mirror``, chains paired across the mesh's local X mirror plane are named
    ``.L``/``.R`` with mirrored rolls (X-Axis Mirror, Paste Flipped).

    ``weights``: True / "AUTO" (Blender's automatic bone-heat weights, run on a copy of the mesh normalised to one size, so the same at
    any scale, and not masked: a vertex follows the bones it sees; where heat fails, ours from the Reeb bands),
    "HEAT" (our own bone heat, :mod:`.core.rig.heat`, scale-free by construction; else the Reeb bands),
    "REEB" (ours), False / "NONE"; with weights the mesh gets a vertex group per bone and an Armature modifier,
    and the armature's ``["reeb_rig_weights"]`` says which were used ("heat", "bone heat", "reeb" or "none") and
    ``["reeb_rig_note"]`` why heat fell back (empty when it did not). Positions, faces and attributes of the mesh
    are never changed; the rest pose leaves it where it was. ``weight_smoothing`` (0: off): the heat weights
    smoothed along the surface (:mod:`.core.rig.smoothing`, as Weight Paint ▸ Smooth; not the band fallback).

    ``use_modifiers`` (default on): the bones come from the mesh as the viewport shows it, so a half
    with a Mirror modifier gets the whole model's rig, bones on both sides. Vertex groups belong to the
    object's own vertices, so each takes the weights of its nearest vertex of the evaluated mesh (its
    own where the modifiers keep the vertex count), and the Armature modifier is put first in the stack:
    it bends the own mesh, and the modifiers after it (the Mirror) follow: bending a bone on the own side
    bends the mirrored side as its mirror image, and the bones of the mirrored side move nothing.

    Linked duplicates (objects sharing ``obj``'s mesh): vertex groups belong to the mesh, so they share one
    set of groups. ``rig_shared`` "REFUSE" (default) refuses a second rig of a mesh another object's rig
    weights; "ALL" gives every object sharing the mesh its rig as a linked duplicate of one rig (its own
    armature object sharing one armature, as Alt+D makes it), the mesh's groups shared; rebuilding any of
    them rebuilds the shared armature and groups, and clearing one leaves the others theirs.

    ``progress(fraction, what)`` is called before each step. Above ``core.rig.proxy.PROXY_ABOVE`` vertices
    the heat runs on a proxy of ``HEAT_VERTICES`` (``["reeb_rig_proxy"]`` its vertex count, else 0).
    """
    progress = progress or (lambda fraction, what: None)
    if not is_meshable(obj):
        raise ReebError(f"'{obj.name}' is a {obj.type.lower()} object, not something with a surface")
    if rig_shared not in SHARED_MODES:
        raise ReebError(f"rig_shared must be one of {', '.join(SHARED_MODES)}, got {rig_shared!r}")
    sharer = _rigged_sharer(obj, rig_shared)
    mode = _weight_mode(weights)
    per_branch, min_fraction, tau = _checked(bones_per_branch, min_chain_fraction, weight_smoothing)
    p = parameters(resolution, prune_threshold, lam, paper)
    if bpy.context.mode != "OBJECT":
        raise ReebError("a rig is built in Object Mode: leave the current mode first")
    scene = scene or bpy.context.scene
    view_layer = view_layer or bpy.context.view_layer
    if sharer is not None and armature_objects.find_for(obj) is None:
        return armature_objects.link_duplicate(view_layer, obj, sharer)
    if mode != "NONE" and (obj.type != "MESH" or not writable(obj)):
        why = "linked from a library" if obj.type == "MESH" else f"a {obj.type.lower()}, not a mesh"
        raise ReebError(f"'{obj.name}' cannot take weights ({why}): build its rig with weights off")
    progress(0.0, "reading the mesh and its skeleton")
    with armature_objects.rig_at_rest(obj):
        data = read_object(obj, use_modifiers)
    a = analysed(obj, data, p, channels=False)
    try:
        layout = rig_layout(a.skeleton, per_branch, min_fraction, bool(mirror), data.vertices)
    except ValueError as exc:
        raise ReebError(f"'{obj.name}': {exc}") from None
    if mode != "NONE":
        armature_objects.check_group_names(obj, layout.deform_names())
    progress(0.3, "building the bones")
    rig = armature_objects.build(scene, view_layer, obj, layout)
    if mode == "NONE" and obj.library is None:
        armature_objects.remove_modifier(obj, rig)
    if mode != "NONE":
        _weigh(obj, data, a, layout, rig, mode, scene, view_layer, progress, tau)
    if obj.data is not None and obj.data.users > 1:
        armature_objects.share_with_duplicates(view_layer, obj, rig, link=rig_shared == "ALL")
    return rig


def _checked(bones_per_branch, min_chain_fraction, weight_smoothing):
    """The rig's numeric settings checked against their bounds (core/parameters.py), or ReebError naming one."""
    try:
        return (BONES_PER_BRANCH.check(bones_per_branch, integer=True), MIN_CHAIN_FRACTION.check(min_chain_fraction),
                WEIGHT_SMOOTHING.check(weight_smoothing))
    except ValueError as exc:
        raise ReebError(str(exc)) from None


def _weigh(obj, data: MeshData, a: ShapeAnalysis, layout, rig, mode: str, scene, view_layer, progress,
           tau: float = 0.0) -> None:
    """A vertex group per deforming bone on ``obj`` (``mode`` "AUTO": Blender's heat weights, "REEB" the band
    weights, also where heat fails; "HEAT": :func:`_weigh_own_heat`), the rig's notes of which and why, and the
    Armature modifier.

    A mesh of more than PROXY_ABOVE vertices gets its heat on a decimated proxy of HEAT_VERTICES
    (:mod:`.core.rig.proxy`), the weights carried back to every vertex; the rig's ``["reeb_rig_proxy"]``
    says how many vertices the heat ran on (0: the mesh itself). ``tau`` > 0: the heat weights smoothed
    (:func:`_smoothed`; on the proxy when there is one), written in steps of 2^-20."""
    if mode == "HEAT":
        return _weigh_own_heat(obj, data, a, layout, rig, progress, tau)
    heat_first = mode == "AUTO"
    deform = layout.deform_names()
    ours = _object_weights(obj, data, a, layout)[:, np.flatnonzero(layout.deform)]
    rig[armature_objects.PROXY_PROP] = 0
    heat, why, proxied = None, "", False
    if heat_first and len(obj.data.vertices) > PROXY_ABOVE:
        progress(0.4, "decimating a proxy for the heat weights")
        own_v, own_t = mesh_arrays(obj.data)
        pv, pt = heat_proxy(own_v, own_t, HEAT_VERTICES)
        progress(0.5, f"Blender's heat weights on a proxy of {len(pv):,} vertices")
        heat_p, why = armature_objects.heat_weights(scene, view_layer, obj, rig, deform, proxy=(pv, pt))
        if heat_p is not None:
            heat_p = _smoothed(pv, pt, heat_p, tau, progress)
            progress(0.85, "carrying the weights to every vertex")
            heat = carried_weights(own_v, pv, pt, heat_p)
            rig[armature_objects.PROXY_PROP] = len(pv)
            proxied = True
            why = ""        # counted again below on the mesh's own vertices, not the proxy's
    elif heat_first:
        progress(0.5, "Blender's heat weights")
        heat, why = armature_objects.heat_weights(scene, view_layer, obj, rig, deform)
    smooth_here = heat is not None and tau > 0 and not proxied
    progress(0.9, "writing vertex groups")
    if heat is None:
        armature_objects.write_weights(obj, rig, deform, ours, "reeb")
    elif why or proxied or smooth_here:         # vertices heat left bare take the band weights
        heat = sp.csr_matrix(heat)
        bare = np.asarray(heat.sum(axis=1)).ravel() <= 1e-4
        why = why or (f"the heat weights left {int(bare.sum())} of {len(bare)} vertices without weight"
                      if bare.any() else "")
        rows = (sp.diags((~bare).astype(np.float64)) @ heat + sp.diags(bare.astype(np.float64)) @ ours).tocsr()
        if smooth_here:
            armature_objects.remove_groups(obj, deform)     # Blender's, left on the mesh by heat_weights
            rows = _smoothed(*mesh_arrays(obj.data), rows, tau, progress)
        armature_objects.write_weights(obj, rig, deform, rows, "heat",
                                       armature_objects.FINE_LEVELS if tau > 0 else armature_objects.LEVELS)
    else:
        armature_objects.keep_heat_groups(obj, rig, deform)
    rig[armature_objects.NOTE_PROP] = (f"{why}: weights from the Reeb bands" if heat is None and why else
                                       f"{why}: those take weights from the Reeb bands" if why else "")
    armature_objects.add_modifier(obj, rig)


def _smoothed(v, t, weights, tau: float, progress):
    """``weights`` (m, n) of the mesh (v, t) smoothed by ``tau`` (:mod:`.core.rig.smoothing`), or as they are
    for tau 0."""
    if tau <= 0:
        return weights
    progress(0.8, "smoothing the weights")
    return smoothed_weights(v, t, weights, tau)


def _weigh_own_heat(obj, data: MeshData, a: ShapeAnalysis, layout, rig, progress, tau: float = 0.0) -> None:
    """A vertex group per deforming bone on ``obj`` from our own bone heat (:mod:`.core.rig.heat`), on a
    decimated proxy above PROXY_ABOVE vertices (the weights carried back), smoothed by ``tau``; the band
    weights where it fails, with the reason in the rig's note; and the Armature modifier."""
    deform = layout.deform_names()
    keep = np.flatnonzero(layout.deform)
    own_v, own_t = mesh_arrays(obj.data)
    rig[armature_objects.PROXY_PROP] = 0
    heavy = len(own_v) > PROXY_ABOVE
    if heavy:
        progress(0.4, "decimating a proxy for the heat weights")
        pv, pt = heat_proxy(own_v, own_t, HEAT_VERTICES)
    else:
        pv, pt = own_v, own_t
    where = f" on a proxy of {len(pv):,} vertices" if heavy else ""

    def step(done, total):
        progress(0.5 + 0.35 * done / total, f"bone heat{where}: bone {done} of {total}")

    heat, why = None, ""
    try:
        heat = bone_heat(pv, pt, layout.heads[keep], layout.tails[keep], progress=step)
    except (RuntimeError, ValueError, MemoryError) as exc:
        why = ("our bone heat found no solution on this mesh (a part without area, or one no bone reaches; "
               f"the solver said: {str(exc).strip()[:80]})")
    if heat is not None:
        heat = _smoothed(pv, pt, heat, tau, progress)
    if heat is not None and heavy:
        progress(0.85, "carrying the weights to every vertex")
        heat = carried_weights(own_v, pv, pt, heat)
        rig[armature_objects.PROXY_PROP] = len(pv)
    progress(0.9, "writing vertex groups")
    if heat is None:
        ours = _object_weights(obj, data, a, layout)[:, keep]
        armature_objects.write_weights(obj, rig, deform, ours, "reeb")
        rig[armature_objects.NOTE_PROP] = f"{why}: weights from the Reeb bands"
    else:
        armature_objects.write_weights(obj, rig, deform, heat, "bone heat", armature_objects.FINE_LEVELS)
        rig[armature_objects.NOTE_PROP] = ""
    armature_objects.add_modifier(obj, rig)


def _object_weights(obj, data: MeshData, a: ShapeAnalysis, layout):
    """Our weights (m, n_bones) of each of the object's own vertices (the analysis may have welded some, or
    read the mesh with modifiers: ``data.inverse`` maps them)."""
    w = band_weights(a.skeleton, layout, data.vertices, a.field)
    inverse = getattr(data, "inverse", None)
    if inverse is not None:
        w = w[inverse]
    if w.shape[0] != len(obj.data.vertices):
        raise ReebError(f"'{obj.name}': the skeleton's vertices do not match the mesh's")
    return w


# rig_shared= of build_armature: the operator's choices.
SHARED_MODES = {
    "REFUSE": ("Refuse", "A mesh shared with an object that has a rig is not rigged again (its vertex groups "
               "are the other rig's)"),
    "ALL": ("Rig All", "Every object sharing the mesh gets its rig: linked duplicates of one rig, one set of "
            "vertex groups"),
}


def _rigged_sharer(obj, rig_shared: str):
    """Another object sharing ``obj``'s mesh that has a rig (None when there is none); with "REFUSE", a
    ReebError instead: vertex groups belong to the mesh, so a second rig would take (and clearing it
    remove) the first one's groups."""
    data = getattr(obj, "data", None)
    if data is None or data.users < 2:
        return None
    own = armature_objects.find_for(obj)
    rigged = sorted((o for o in bpy.data.objects if o is not obj and o.data == data
                     and armature_objects.find_for(o) is not None
                     and (own is None or armature_objects.find_for(o).data != own.data)),   # not a linked duplicate
                    key=lambda o: o.name)
    if not rigged:
        return None
    if rig_shared == "REFUSE":
        name = rigged[0].name
        raise ReebError(f"'{obj.name}' shares its mesh data '{data.name}' with '{name}', which has a rig: "
                        "vertex groups belong to the mesh, so the two rigs would share the same groups. Rig "
                        f"both (Shared Mesh: Rig All; rig_shared='ALL'), rig '{name}' only, or give "
                        f"'{obj.name}' its own mesh first (Object > Relations > Make Single User > Object & Data)")
    return rigged[0]


def rig_of(obj):
    """``obj``'s rig (an armature object), or None."""
    return armature_objects.find_for(obj)


def clear_rig(obj) -> int:
    """Remove ``obj``'s rig (``obj`` the rigged object or its rig) with its Armature modifier and vertex
    groups, and give the object back the parent it had before; returns 1, or 0 when it had none."""
    return armature_objects.remove_for(obj.get("reeb_source") or obj)
