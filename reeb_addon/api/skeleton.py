"""The skeleton of the API: an object's Reeb skeleton as objects of the scene, its figures, and clearing
what the add-on stored for an object."""

from __future__ import annotations

from dataclasses import dataclass
import time

import bpy

from ..blender import armature_objects, field_attributes, skeleton_objects
from ..blender.mesh_io import in_edit_mode, is_meshable, read_object, writable
from ..core import ShapeAnalysis, ShapeDescriptor
from ..core.parameters import DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION, DEFAULT_USE_MODIFIERS
from ..errors import ReebError
from .objects import (DESCRIPTOR_KEY_PROP, DESCRIPTOR_PROP, STATS_PROP, analysed, analysis_stats, cache_key,
                      parameters, store)


# Skeleton tube radius and marker radius, as fractions of the enclosing-sphere radius.
BEVEL_FRACTION = 0.01
MARKER_FRACTION = 0.02


@dataclass
class SkeletonResult:
    """What :func:`build_skeleton` made: the curve and marker objects, the analysis, its descriptor, the time."""

    object: bpy.types.Object
    curve: bpy.types.Object
    markers: bpy.types.Object
    analysis: ShapeAnalysis
    descriptor: ShapeDescriptor
    seconds: float


def build_skeleton(obj, resolution: int = DEFAULT_RESOLUTION, prune_threshold: float = DEFAULT_PRUNE_THRESHOLD,
                   lam: float | None = None, marker_size: float = 1.0, use_modifiers: bool = DEFAULT_USE_MODIFIERS,
                   paper: bool = False, scene=None, depsgraph=None, in_renders: bool = False) -> SkeletonResult:
    """Build (or rebuild) ``obj``'s skeleton objects, of its mesh with its modifiers unless ``use_modifiers``
    is off (curves, text and metaballs always use their evaluated mesh).

    The skeleton is drawn in front of the surfaces and left out of renders unless ``in_renders``.
    """
    if not is_meshable(obj):
        raise ReebError(f"'{obj.name}' is a {obj.type.lower()} object, not something with a surface")
    p = parameters(resolution, prune_threshold, lam, paper)
    scene = scene or bpy.context.scene
    t0 = time.perf_counter()
    data = read_object(obj, use_modifiers, depsgraph)
    a = analysed(obj, data, p, channels=False)
    radius = a.field.radius
    curve, markers = skeleton_objects.build(scene, obj, a.skeleton, a.endpoint_nodes,
                                            bevel=BEVEL_FRACTION * radius,
                                            marker_radius=MARKER_FRACTION * radius * float(marker_size),
                                            in_renders=in_renders)
    seconds = time.perf_counter() - t0
    store(obj, cache_key(data, p, use_modifiers), a.descriptor, analysis_stats(data, a, seconds), fallback=curve)
    return SkeletonResult(obj, curve, markers, a, a.descriptor, seconds)


def clear_skeleton(obj) -> int:
    """Remove ``obj``'s skeleton objects (and the add-on's materials nothing else uses); its rig stays
    (:func:`.rig.clear_rig` removes it); returns how many objects."""
    return skeleton_objects.remove_for(obj)


def clear_orphaned_skeletons() -> int:
    """Remove the skeleton objects (markers, rigs) whose source object was deleted; returns how many."""
    return skeleton_objects.remove_objects(skeleton_objects.find_orphans())


def clear_data(obj) -> dict:
    """Remove what the add-on stored for ``obj`` (a source or one of its skeleton objects): field
    attributes, descriptor, figures, skeleton objects, rig; returns the counts removed, ``{"attributes",
    "properties", "skeleton_objects"}``. A linked mesh keeps its field; in Edit Mode: ReebError."""
    source = obj.get("reeb_source") or obj
    removed = {"attributes": 0, "properties": 0,
               "skeleton_objects": clear_skeleton(source) + armature_objects.remove_for(source)}
    if source.type == "MESH" and writable(source):
        if in_edit_mode(source) and any(n in source.data.attributes for n in
                                        (field_attributes.FIELD_ATTRIBUTE, field_attributes.COLOR_ATTRIBUTE)):
            raise ReebError(f"'{source.name}' is in Edit Mode: its field attributes are removed in Object Mode")
        removed["attributes"] = field_attributes.remove_field(source.data)
    if source.library is None:
        for key in (DESCRIPTOR_PROP, DESCRIPTOR_KEY_PROP, STATS_PROP):
            if key in source:
                del source[key]
                removed["properties"] += 1
    return removed


def skeleton_objects_of(obj) -> list:
    """The skeleton objects (curve, markers) built for ``obj``."""
    return skeleton_objects.find_for(obj)


def stats_of(obj) -> dict | None:
    """Figures of the last skeleton built for ``obj`` (stored on it, or on its skeleton when linked)."""
    if obj is None:
        return None
    src = obj.get("reeb_source") or obj
    for candidate in [src] + skeleton_objects.find_for(src):
        stats = candidate.get(STATS_PROP)
        if stats is not None:
            return {k: stats[k] for k in stats.keys()}
    return None
