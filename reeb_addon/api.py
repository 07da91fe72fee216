"""Python API for scripts, in Blender or headless (``import bpy`` in background mode).

Functions take objects and return results; they raise :class:`ReebError`
(a ``ValueError``) with a reason worded for the user when an object cannot
be used. The operators of the add-on are thin wrappers around them.

    import bpy
    from reeb_addon import api        # installed: from bl_ext.user_default.reeb_addon import api
    ob = bpy.data.objects["Suzanne"]
    field = api.compute_field(ob)     # attribute "reeb_field" + colour "reeb_field_color"
    result = api.build_skeleton(ob, resolution=22)
    print(result.descriptor.n_endpoints, result.analysis.skeleton.n_loops)
    api.clear_data(ob)                # field attributes, stored descriptor, skeleton
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import os
import time

import bpy

from .blender import armature_objects, asset_links, field_attributes, skeleton_objects, thumbnails
from .blender.asset_links import import_methods
from .blender.mesh_io import MeshData, in_edit_mode, is_meshable, read_object, writable
from .core import ShapeAnalysis, ShapeDescriptor, analyse
from .core.parameters import (BONES_PER_BRANCH, DEFAULT_BONES_PER_BRANCH, DEFAULT_METHOD, DEFAULT_PRUNE_THRESHOLD,
                              DEFAULT_RESOLUTION, DEFAULT_TOP_K, TOP_K, DescriptorParameters)
from .core.rig.bones import rig_layout
from .core.rig.weights import band_weights, weights_within_bands
from .errors import ReebError

__all__ = [
    "ReebError", "FieldResult", "SkeletonResult", "compute_field", "build_skeleton", "clear_skeleton",
    "clear_data", "clear_orphaned_skeletons", "object_descriptor",
    "skeleton_objects_of", "stats_of", "Match", "find_similar", "find_similar_steps", "search_steps",
    "index_library", "index_library_steps", "bring_asset", "asset_import_method", "import_methods",
    "show_field_colours", "parameters", "is_meshable", "match_preview", "build_armature", "rig_of", "WEIGHT_MODES",
]

DESCRIPTOR_PROP = "reeb_descriptor"
DESCRIPTOR_KEY_PROP = "reeb_descriptor_key"
STATS_PROP = "reeb_stats"
# Skeleton tube radius and marker radius, as fractions of the enclosing-sphere radius.
BEVEL_FRACTION = 0.01
MARKER_FRACTION = 0.02


@dataclass
class FieldResult:
    object: bpy.types.Object
    values: object  # (m,) numpy array
    lam: float
    seconds: float


@dataclass
class SkeletonResult:
    object: bpy.types.Object
    curve: bpy.types.Object
    markers: bpy.types.Object
    analysis: ShapeAnalysis
    descriptor: ShapeDescriptor
    seconds: float


def parameters(resolution=DEFAULT_RESOLUTION, prune_threshold=DEFAULT_PRUNE_THRESHOLD, lam=None,
               paper=False) -> DescriptorParameters:
    """The checked parameter set (ReebError naming the value out of bounds)."""
    try:
        return DescriptorParameters(resolution, prune_threshold, lam, paper)
    except ValueError as exc:
        raise ReebError(str(exc)) from None


def _analyse(obj, data: MeshData, p: DescriptorParameters, channels: bool = False) -> ShapeAnalysis:
    if len(data.triangles) == 0:
        raise ReebError(f"'{obj.name}' has no faces: a skeleton needs a surface")
    try:
        return analyse(data.vertices, data.triangles, p.resolution, p.prune_threshold, p.lam, paper=p.paper,
                       channels=channels)
    except ValueError as exc:
        raise ReebError(f"'{obj.name}': {exc}") from None


def _cache_key(data: MeshData, p: DescriptorParameters, use_modifiers: bool) -> str:
    return data.key(p.key, bool(use_modifiers))


def _store(obj, key: str, desc: ShapeDescriptor, stats: dict, fallback=None) -> None:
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


def compute_field(obj, lam: float | None = None, use_modifiers: bool = False, paper: bool = False,
                  depsgraph=None, resolution: int = DEFAULT_RESOLUTION,
                  prune_threshold: float = DEFAULT_PRUNE_THRESHOLD) -> FieldResult:
    """Write the normalized mixture distance of ``obj`` as attributes of its mesh.

    With ``use_modifiers`` the field is computed on the evaluated mesh and
    written to the base mesh, which needs the modifiers to keep the vertices.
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
    if data.object_vertex_count != base_count:
        raise ReebError(f"modifiers of '{obj.name}' change its vertex count ({base_count} -> "
                        f"{data.object_vertex_count}), so the field cannot be stored on its mesh: apply them, "
                        "or turn off Use Modifiers")
    if base_count == 0:
        raise ReebError(f"'{obj.name}' has no vertices")
    try:
        a = _analyse(obj, data, p)
    except ReebError:
        # No usable surface (no faces, too few of them): the field alone is still defined.
        from .core import mixture_distance

        try:
            fld = mixture_distance(data.vertices, lam, paper=paper)
        except ValueError as exc:
            raise ReebError(f"'{obj.name}': {exc}") from None
    else:
        fld = a.field
        _store(obj, _cache_key(data, p, use_modifiers), a.descriptor, _stats(data, a, time.perf_counter() - t0))
    values = data.to_object_vertices(fld.values)
    field_attributes.write_field(obj.data, values)
    return FieldResult(obj, values, fld.lam, time.perf_counter() - t0)


def object_descriptor(obj, resolution: int = DEFAULT_RESOLUTION, prune_threshold: float = DEFAULT_PRUNE_THRESHOLD,
                      lam: float | None = None, use_modifiers: bool = False, paper: bool = False,
                      depsgraph=None) -> ShapeDescriptor:
    """The descriptor of ``obj`` with every channel, from its cache when geometry and parameters are unchanged."""
    p = parameters(resolution, prune_threshold, lam, paper)
    data = read_object(obj, use_modifiers or obj.type != "MESH", depsgraph)
    key = _cache_key(data, p, use_modifiers)
    cached = cached_descriptor(obj, key)
    if cached is not None and cached.channels is not None:
        return cached
    t0 = time.perf_counter()
    a = _analyse(obj, data, p, channels=True)
    _store(obj, key, a.descriptor, _stats(data, a, time.perf_counter() - t0))
    return a.descriptor


def _stats(data: MeshData, a: ShapeAnalysis, seconds: float) -> dict:
    return {
        "vertices": len(data.vertices),
        "lambda": float(a.field.lam),
        "nodes": int(a.skeleton.n_nodes),
        "endpoints": int(a.descriptor.n_endpoints),
        "loops": int(a.skeleton.n_loops),
        "seconds": float(seconds),
    }


def build_skeleton(obj, resolution: int = DEFAULT_RESOLUTION, prune_threshold: float = DEFAULT_PRUNE_THRESHOLD,
                   lam: float | None = None, marker_size: float = 1.0, use_modifiers: bool = False,
                   paper: bool = False, scene=None, depsgraph=None, in_renders: bool = False) -> SkeletonResult:
    """Build (or rebuild) ``obj``'s skeleton objects; curves, text and metaballs use their evaluated mesh.

    The skeleton is drawn in front of the surfaces and left out of renders unless ``in_renders``.
    """
    if not is_meshable(obj):
        raise ReebError(f"'{obj.name}' is a {obj.type.lower()} object, not something with a surface")
    p = parameters(resolution, prune_threshold, lam, paper)
    scene = scene or bpy.context.scene
    t0 = time.perf_counter()
    data = read_object(obj, use_modifiers or obj.type != "MESH", depsgraph)
    a = _analyse(obj, data, p)
    radius = a.field.radius
    curve, markers = skeleton_objects.build(scene, obj, a.skeleton, a.endpoint_nodes,
                                            bevel=BEVEL_FRACTION * radius,
                                            marker_radius=MARKER_FRACTION * radius * float(marker_size),
                                            in_renders=in_renders)
    seconds = time.perf_counter() - t0
    _store(obj, _cache_key(data, p, use_modifiers), a.descriptor, _stats(data, a, seconds), fallback=curve)
    return SkeletonResult(obj, curve, markers, a, a.descriptor, seconds)


def show_field_colours(screen) -> int:
    """Switch Solid shading of the 3D views of ``screen`` to attribute colours; returns how many."""
    return field_attributes.show_vertex_colours(screen)


def clear_skeleton(obj) -> int:
    """Remove ``obj``'s skeleton objects (and the add-on's materials nothing else uses) and its rig (with
    the rig's modifier and vertex groups); returns how many objects."""
    return armature_objects.remove_for(obj) + skeleton_objects.remove_for(obj)


def clear_orphaned_skeletons() -> int:
    """Remove the skeleton objects whose source object was deleted; returns how many."""
    return skeleton_objects.remove_objects(skeleton_objects.find_orphans())


def clear_data(obj) -> dict:
    """Remove what the add-on stored for ``obj`` (a source or one of its skeleton objects): field
    attributes, descriptor, figures, skeleton objects, rig; returns the counts removed, ``{"attributes",
    "properties", "skeleton_objects"}``. A linked mesh keeps its field; in Edit Mode: ReebError."""
    source = obj.get("reeb_source") or obj
    removed = {"attributes": 0, "properties": 0, "skeleton_objects": clear_skeleton(source)}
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


# --- similarity search ----------------------------------------------------------------------


@dataclass
class Match:
    """One ranked library shape: its name, D, and where it comes from.

    ``tier`` 0: its endpoint count passed the paper's index (within the
    tolerance of the query's); 1: listed after those, so its D may be smaller
    than the D of a row above it.
    """

    name: str
    dissimilarity: float
    source: str                       # collection name, or library file path
    object: object = None             # the object, for collection libraries
    library_path: str = ""            # the .blend (or mesh file) for asset/folder libraries
    tier: int = 0


def _collection_shapes(collection, exclude):
    skip = set(exclude)
    return [ob for ob in collection.all_objects
            if is_meshable(ob) and not ob.get("reeb_role") and ob not in skip]


def asset_library_path(name: str) -> str:
    libs = bpy.context.preferences.filepaths.asset_libraries
    lib = libs.get(name)
    if lib is None:
        known = ", ".join(l.name for l in libs) or "none"
        raise ReebError(f"no asset library named '{name}' (registered: {known})")
    return bpy.path.abspath(lib.path)


def index_library_steps(library, resolution: int = DEFAULT_RESOLUTION,
                        prune_threshold: float = DEFAULT_PRUNE_THRESHOLD, lam: float | None = None,
                        paper: bool = False):
    """:func:`index_library` a file at a time: yields (i, n, path) after each described file, returns the report.

    Closing the generator early leaves the index with every file completed.
    """
    from .library import indexer

    p = parameters(resolution, prune_threshold, lam, paper)
    root = _root_of(library)
    try:
        run = indexer.IndexRun(root, p, db_path=_index_path(root))
        yield from run.steps()     # the folder walk and the hashing are steps too: Esc is answered at once
    except ValueError as exc:
        raise ReebError(str(exc)) from None
    return run.report


def _index_path(root: str) -> str | None:
    """The index beside the library when the add-on's preference asks for it, else None (the user's cache)."""
    from .library import indexer

    addon = bpy.context.preferences.addons.get(__package__.rsplit(".", 1)[0]) if "." in __package__ else None
    if addon is not None and getattr(addon.preferences, "index_beside_library", False):
        return indexer.beside_index_path(root)
    return None


def index_library(library, resolution: int = DEFAULT_RESOLUTION, prune_threshold: float = DEFAULT_PRUNE_THRESHOLD,
                  lam: float | None = None, paper: bool = False, progress=None):
    """Index an asset library (by name) or a folder; returns an :class:`~.library.indexer.IndexReport`."""
    return _drain(index_library_steps(library, resolution, prune_threshold, lam, paper), progress)


def _drain(steps, progress):
    while True:
        try:
            step = next(steps)
        except StopIteration as done:
            return done.value
        if progress:
            progress(*step)


def find_similar_steps(obj, library, method: str = DEFAULT_METHOD, top_k: int = DEFAULT_TOP_K,
                       index_tolerance: int | None | str = "auto", resolution: int = DEFAULT_RESOLUTION,
                       prune_threshold: float = DEFAULT_PRUNE_THRESHOLD, lam: float | None = None,
                       use_modifiers: bool = False, paper: bool = False, rerank: bool | None = None):
    """:func:`find_similar` a shape at a time: yields (i, n, name) as it goes, returns the matches."""
    p = parameters(resolution, prune_threshold, lam, paper)
    query = object_descriptor(obj, p.resolution, p.prune_threshold, p.lam, use_modifiers, p.paper)
    return (yield from search_steps(query, library, method, top_k, index_tolerance, p, use_modifiers, [obj], rerank))


def search_steps(query: ShapeDescriptor, library, method: str = DEFAULT_METHOD, top_k: int = DEFAULT_TOP_K,
                 index_tolerance: int | None | str = "auto", p: DescriptorParameters = DescriptorParameters(),
                 use_modifiers: bool = False, exclude=(), rerank: bool | None = None):
    """The ranking of ``library`` against a ``query`` descriptor, as a generator of (i, n, name) steps
    returning the matches; arguments are checked here (ReebError), before the first step.

    Between steps it holds no Blender data, only names (a collection's members are
    looked up again at their step, and left out when they were deleted meanwhile), so
    a caller may run other code, or let the user work, between two steps.
    """
    from .core import METHODS

    if method not in METHODS:
        raise ReebError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    try:
        top_k = int(TOP_K.check(top_k, integer=True))
        if index_tolerance not in (None, "auto") and index_tolerance < 0:
            index_tolerance = None
    except ValueError as exc:
        raise ReebError(str(exc)) from None
    if rerank and method != "fused":
        raise ReebError(f"re-ranking by the results' neighbourhoods is for the fused method, not {method!r}")
    ranking = dict(method=method, top_k=top_k, index_tolerance=index_tolerance, rerank=rerank)
    if isinstance(library, bpy.types.Collection):
        members = [(ob.name, ob.session_uid) for ob in _collection_shapes(library, exclude)]
        if not members:
            raise ReebError(f"collection '{library.name}' holds no other mesh objects")
        return _collection_steps(query, library.name, members, p, use_modifiers, ranking)
    return _folder_steps(query, _root_of(library), p, ranking)


def _object_named(name: str, session_uid: int):
    ob = bpy.data.objects.get(name)
    if ob is not None and ob.session_uid == session_uid:
        return ob
    return next((o for o in bpy.data.objects if o.session_uid == session_uid), None)


def _collection_steps(query, source: str, members: list, p, use_modifiers: bool, ranking: dict):
    from .core import rank

    descs, kept = [], []
    for i, (name, uid) in enumerate(members):
        yield i, len(members), name
        ob = _object_named(name, uid)
        if ob is None:
            continue  # deleted since the search began
        try:
            descs.append(object_descriptor(ob, p.resolution, p.prune_threshold, p.lam, use_modifiers, p.paper))
            kept.append((ob.name, uid))
        except ReebError:
            continue  # an unusable member is left out of the ranking
    ranked = rank(query, descs, **ranking)
    return [Match(kept[r.position][0], r.dissimilarity, source, object=_object_named(*kept[r.position]),
                  tier=r.tier) for r in ranked]


def _folder_steps(query, root: str, p, ranking: dict):
    from .library import indexer

    report = yield from index_library_steps(root, p.resolution, p.prune_threshold, p.lam, p.paper)
    if report.shapes == 0:
        raise ReebError(report.nothing_read(root))
    try:
        entries = indexer.query_library(query, root, parameters=p, db_path=report.db_path, **ranking)
    except ValueError as exc:
        raise ReebError(str(exc)) from None
    return [Match(e.name, e.dissimilarity, e.path, library_path=e.path, tier=e.tier) for e in entries]


def find_similar(obj, library, method: str = DEFAULT_METHOD, top_k: int = DEFAULT_TOP_K,
                 index_tolerance: int | None | str = "auto", resolution: int = DEFAULT_RESOLUTION,
                 prune_threshold: float = DEFAULT_PRUNE_THRESHOLD, lam: float | None = None,
                 use_modifiers: bool = False, paper: bool = False, progress=None, rerank: bool | None = None):
    """Rank the shapes of ``library`` by their dissimilarity to ``obj``, best first (by tier, then D).

    ``library``: a ``bpy.types.Collection`` of this file (nested collections
    included; descriptors cached on the objects), the name of an asset library
    from the Preferences, or a folder (indexed incrementally first).
    ``index_tolerance``: the paper's endpoint-count index (None or -1: none; "auto": 2 for the
    endpoint methods, none for "fused"). ``rerank``: fused only, D re-ranked by the results' neighbourhoods (core/search/rerank.py).
    """
    return _drain(find_similar_steps(obj, library, method, top_k, index_tolerance, resolution, prune_threshold,
                                     lam, use_modifiers, paper, rerank), progress)


def match_preview(match: Match, size: int = 96):
    """A picture (h, w, 4) of a matched shape: its stored preview, else one drawn from its mesh; or None."""
    if match.object is not None:
        pixels = thumbnails.object_preview(match.object)
        if pixels is None:
            data = read_object(match.object, match.object.type != "MESH")
            pixels = thumbnails.render_thumbnail(data.vertices, data.triangles, size)
        return pixels
    path = match.library_path
    if path.lower().endswith(".blend"):
        return thumbnails.asset_picture(path, match.name, size)
    try:
        return thumbnails.render_thumbnail(*_mesh_file_arrays(path), size)
    except ReebError:
        return None


def _mesh_file_arrays(path: str):
    """(vertices, triangles) of a mesh file through the library's reader (no importer, nothing in the file)."""
    from .library.mesh_files import MESH_SUFFIXES, read_mesh_file

    if not path.lower().endswith(MESH_SUFFIXES):
        raise ReebError(f"{bpy.path.basename(path)} is not a mesh file this add-on reads "
                        f"({', '.join(MESH_SUFFIXES)})")
    try:
        return read_mesh_file(path)
    except ValueError as exc:
        raise ReebError(str(exc)) from None


def _root_of(library) -> str:
    """A folder given as such, or the folder of the asset library of that name."""
    path = bpy.path.abspath(str(library))
    if os.path.isdir(path):
        return path
    if bpy.context.preferences.filepaths.asset_libraries.get(str(library)) is None and \
            (os.sep in str(library) or "/" in str(library) or os.path.exists(path)):
        from .library.file_problems import shown

        what = "is a file, not a folder" if os.path.exists(path) else "does not exist"
        raise ReebError(f"library folder {shown(path)} {what}")
    return asset_library_path(str(library))


asset_import_method = asset_links.library_import_method


def bring_asset(match: Match, method: str | None = None, collection=None, location=None):
    """Bring a matched shape into ``collection`` (default: the active one) at ``location`` (default: the
    3D cursor), reusing what came from the same source before; returns (object, reused). A .blend asset
    comes by ``method`` (an Import Method, :mod:`.blender.asset_links`; None: its library's own), a
    mesh file as a new mesh object of its arrays."""
    collection = collection or bpy.context.collection or bpy.context.scene.collection
    location = bpy.context.scene.cursor.location.copy() if location is None else location
    path = match.library_path
    if not path:
        raise ReebError(f"'{match.name}' is an object of this file, not a library shape")
    if not os.path.exists(path):
        raise ReebError(f"{path} is gone: search again")
    if path.lower().endswith(".blend"):
        method = method or asset_import_method(path)
        if method not in asset_links.import_methods():
            raise ReebError(f"this Blender has no import method {method!r}")
        return asset_links.bring_object(path, match.name, method, collection, location)
    v, t = _mesh_file_arrays(path)
    stat = os.stat(path)
    key = f"{os.path.abspath(path)}|{stat.st_size}|{stat.st_mtime_ns}"
    return asset_links.place_mesh(match.name, v, t, key, collection, location)


# --- the rig: the pruned skeleton as an armature ------------------------------------------------

# weights= of build_armature (True is "AUTO", False "NONE"): the operator's choices.
WEIGHT_MODES = {
    "AUTO": ("Automatic", "Blender's automatic (heat) weights kept to each band's bones; where they fail, "
             "weights from the Reeb bands"),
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
                   lam: float | None = None, paper: bool = False, scene=None, view_layer=None):
    """Build (or rebuild) ``obj``'s rig, ``"<name> Reeb Rig"``, from its pruned skeleton; returns the armature.

    A chain of ``bones_per_branch`` bones per branch (:mod:`.core.rig`). ``weights``: True / "AUTO"
    (Blender's automatic weights kept to the bones of each vertex's band and its neighbours, else ours
    from the Reeb bands), "REEB" (ours), False / "NONE"; with
    weights the mesh gets a vertex group per bone and an Armature modifier, and the armature's
    ``["reeb_rig_weights"]`` says which were used ("heat", "reeb" or "none"). Positions, faces and
    attributes of the mesh are never changed; the rest pose leaves it where it was.
    """
    if not is_meshable(obj):
        raise ReebError(f"'{obj.name}' is a {obj.type.lower()} object, not something with a surface")
    mode = _weight_mode(weights)
    try:
        per_branch = BONES_PER_BRANCH.check(bones_per_branch, integer=True)
    except ValueError as exc:
        raise ReebError(str(exc)) from None
    p = parameters(resolution, prune_threshold, lam, paper)
    if bpy.context.mode != "OBJECT":
        raise ReebError("a rig is built in Object Mode: leave the current mode first")
    if mode != "NONE" and (obj.type != "MESH" or not writable(obj)):
        why = "linked from a library" if obj.type == "MESH" else f"a {obj.type.lower()}, not a mesh"
        raise ReebError(f"'{obj.name}' cannot take weights ({why}): build its rig with weights off")
    data = read_object(obj, obj.type != "MESH")
    a = _analyse(obj, data, p)
    try:
        layout = rig_layout(a.skeleton, per_branch)
    except ValueError as exc:
        raise ReebError(f"'{obj.name}': {exc}") from None
    if mode != "NONE":
        armature_objects.check_group_names(obj, layout.names)
    scene = scene or bpy.context.scene
    view_layer = view_layer or bpy.context.view_layer
    rig = armature_objects.build(scene, view_layer, obj, layout)
    if mode != "NONE":
        ours, vertex_node = _object_weights(obj, data, a, layout)
        heat = armature_objects.heat_weights(scene, view_layer, obj, rig, layout.names) if mode == "AUTO" else None
        if heat is None:
            armature_objects.write_weights(obj, rig, layout.names, ours, "reeb")
        else:
            kept = weights_within_bands(a.skeleton, layout, heat, ours, vertex_node)
            armature_objects.write_weights(obj, rig, layout.names, kept, "heat")
        armature_objects.add_modifier(obj, rig)
    return rig


def _object_weights(obj, data: MeshData, a: ShapeAnalysis, layout):
    """Our weights (m, n_bones) and the skeleton node (m,) of each of the object's own vertices (the
    analysis may have welded some)."""
    w = band_weights(a.skeleton, layout, data.vertices, a.field)
    node = a.skeleton.vertex_node
    inverse = getattr(data, "inverse", None)
    if inverse is not None:
        w, node = w[inverse], node[inverse]
    if w.shape[0] != len(obj.data.vertices):
        raise ReebError(f"'{obj.name}': the skeleton's vertices do not match the mesh's")
    return w, node


def rig_of(obj):
    """``obj``'s rig (an armature object), or None."""
    return armature_objects.find_for(obj)
