"""What every verb of the API does with an object: the checked parameter set, the analysis of the
object's mesh (a :class:`~..errors.ReebError` naming the object), and the descriptor and figures cached
on it (valid while its geometry and the parameters are unchanged)."""

from __future__ import annotations

import json
import time

from ..blender.mesh_io import MeshData, read_object, writable
from ..core import ShapeAnalysis, ShapeDescriptor, analyse
from ..core.parameters import DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION, DEFAULT_USE_MODIFIERS, DescriptorParameters
from ..errors import ReebError


# The custom properties an object's cache is kept in.
DESCRIPTOR_PROP = "reeb_descriptor"
DESCRIPTOR_KEY_PROP = "reeb_descriptor_key"
STATS_PROP = "reeb_stats"


def parameters(resolution=DEFAULT_RESOLUTION, prune_threshold=DEFAULT_PRUNE_THRESHOLD, lam=None,
               paper=False) -> DescriptorParameters:
    """A :class:`~..core.parameters.DescriptorParameters`, checked (ReebError naming the value out of bounds)."""
    try:
        return DescriptorParameters(resolution, prune_threshold, lam, paper)
    except ValueError as exc:
        raise ReebError(str(exc)) from None


def analysed(obj, data: MeshData, p: DescriptorParameters, *, channels: bool) -> ShapeAnalysis:
    """The analysis of ``obj``'s mesh ``data`` (ReebError naming the object); ``channels``: with the fused
    search's channels, which the skeleton, the field and the rig do not need (they are most of the cost)."""
    if len(data.triangles) == 0:
        raise ReebError(f"'{obj.name}' has no faces: a skeleton needs a surface")
    try:
        return analyse(data.vertices, data.triangles, p.resolution, p.prune_threshold, p.lam, paper=p.paper,
                       channels=channels)
    except ValueError as exc:
        raise ReebError(f"'{obj.name}': {exc}") from None


def cache_key(data: MeshData, p: DescriptorParameters, use_modifiers: bool) -> str:
    """The key of a descriptor cached on an object: its geometry, the parameter set, the modifiers' use."""
    return data.key(p.key, bool(use_modifiers))


def store(obj, key: str, desc: ShapeDescriptor, stats: dict, fallback=None) -> None:
    """Cache ``desc`` and the ``stats`` figures on ``obj`` (the figures on ``fallback`` when ``obj`` is linked)."""
    target = obj if writable(obj) else fallback
    if target is None:
        return
    if target is obj and not (desc.channels is None and _has_channels(cached_descriptor(obj, key))):
        obj[DESCRIPTOR_PROP] = json.dumps(desc.to_dict())
        obj[DESCRIPTOR_KEY_PROP] = key
    target[STATS_PROP] = stats


def _has_channels(desc) -> bool:
    """A skeleton-only descriptor must not overwrite a cached one with every channel."""
    return desc is not None and desc.channels is not None


def cached_descriptor(obj, key: str) -> ShapeDescriptor | None:
    """The descriptor stored on ``obj`` if it was made from the same geometry and parameters."""
    if obj.get(DESCRIPTOR_KEY_PROP) != key or DESCRIPTOR_PROP not in obj:
        return None
    try:
        return ShapeDescriptor.from_dict(json.loads(obj[DESCRIPTOR_PROP]))
    except (ValueError, TypeError):
        return None


def object_descriptor(obj, resolution: int = DEFAULT_RESOLUTION, prune_threshold: float = DEFAULT_PRUNE_THRESHOLD,
                      lam: float | None = None, use_modifiers: bool = DEFAULT_USE_MODIFIERS, paper: bool = False,
                      depsgraph=None) -> ShapeDescriptor:
    """The descriptor of ``obj`` with every channel, from its cache when geometry and parameters are unchanged
    (``use_modifiers``: of the mesh with its modifiers, as the viewport shows it; see :func:`.read_object`)."""
    p = parameters(resolution, prune_threshold, lam, paper)
    data = read_object(obj, use_modifiers, depsgraph)
    key = cache_key(data, p, use_modifiers)
    cached = cached_descriptor(obj, key)
    if cached is not None and cached.channels is not None:
        return cached
    t0 = time.perf_counter()
    a = analysed(obj, data, p, channels=True)
    store(obj, key, a.descriptor, analysis_stats(data, a, time.perf_counter() - t0))
    return a.descriptor


def analysis_stats(data: MeshData, a: ShapeAnalysis, seconds: float) -> dict:
    """The figures of one analysis that :func:`~.skeleton.stats_of` gives back."""
    return {
        "vertices": len(data.vertices),
        "lambda": float(a.field.lam),
        "nodes": int(a.skeleton.n_nodes),
        "endpoints": int(a.descriptor.n_endpoints),
        "loops": int(a.skeleton.n_loops),
        "seconds": float(seconds),
    }
