"""The field of the API: the normalized mixture distance of an object, stored as attributes of its mesh."""

from __future__ import annotations

from dataclasses import dataclass
import time

import bpy

from ..blender import field_attributes
from ..blender.mesh_io import in_edit_mode, read_object, writable
from ..core.parameters import DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION, DEFAULT_USE_MODIFIERS
from ..errors import ReebError
from .objects import analysed, analysis_stats, cache_key, parameters, store


@dataclass
class FieldResult:
    """What :func:`compute_field` wrote: the values per vertex of the object, λ, and the time it took."""

    object: bpy.types.Object
    values: object  # (m,) numpy array
    lam: float
    seconds: float


def compute_field(obj, lam: float | None = None, use_modifiers: bool = DEFAULT_USE_MODIFIERS, paper: bool = False,
                  depsgraph=None, resolution: int = DEFAULT_RESOLUTION,
                  prune_threshold: float = DEFAULT_PRUNE_THRESHOLD) -> FieldResult:
    """Write the normalized mixture distance of ``obj`` as attributes of its mesh.

    With ``use_modifiers`` (the default) the field is computed on the mesh with its modifiers, as the
    viewport shows it, and written on the object's own vertices: each takes the value of its own
    vertex where the modifiers keep the vertex count, else of the nearest vertex of the evaluated mesh
    (a half with a Mirror modifier gets the whole model's field on its half).
    The skeleton is computed on the way (with ``resolution`` and
    ``prune_threshold``) so the object's descriptor is cached for matching.
    """
    t0 = time.perf_counter()
    p = parameters(resolution, prune_threshold, lam, paper)
    if obj.type != "MESH":
        raise ReebError(f"'{obj.name}' is a {obj.type.lower()} object: the field is stored on mesh objects "
                        "only (its skeleton can still be built)")
    if not writable(obj):
        raise ReebError(f"'{obj.name}' is linked from a library and cannot be changed: make it local to "
                        "store the field (its skeleton can still be built)")
    if in_edit_mode(obj):
        raise ReebError(f"'{obj.name}' is in Edit Mode, where a mesh takes no new values: store the field "
                        "in Object Mode (the Compute Reeb Field operator leaves Edit Mode for it and comes back)")
    data = read_object(obj, use_modifiers, depsgraph)
    base_count = len(obj.data.vertices)
    if base_count == 0 or not len(data.vertices):
        raise ReebError(f"'{obj.name}' has no vertices")
    try:
        a = analysed(obj, data, p, channels=False)
    except ReebError:
        # No usable surface (no faces, too few of them): the field alone is still defined.
        from ..core import mixture_distance

        try:
            fld = mixture_distance(data.vertices, lam, paper=paper)
        except ValueError as exc:
            raise ReebError(f"'{obj.name}': {exc}") from None
    else:
        fld = a.field
        seconds = time.perf_counter() - t0
        store(obj, cache_key(data, p, use_modifiers), a.descriptor, analysis_stats(data, a, seconds))
    values = data.to_object_vertices(fld.values)
    field_attributes.write_field(obj.data, values)
    return FieldResult(obj, values, fld.lam, time.perf_counter() - t0)


def show_field_colours(screen) -> int:
    """Switch Solid shading of the 3D views of ``screen`` to attribute colours; returns how many."""
    return field_attributes.show_vertex_colours(screen)
