"""The search of the API: ranking a collection, an asset library or a folder against an object, and
the matches it gives (their pictures, bringing them into the file)."""

from __future__ import annotations

from dataclasses import dataclass
import os

import bpy

from ..blender import asset_links, thumbnails
from ..blender.mesh_io import is_meshable, read_object
from ..core import ShapeDescriptor
from ..core.parameters import (AUTO_TOLERANCE, DEFAULT_METHOD, DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION,
                               DEFAULT_TOP_K, DEFAULT_USE_MODIFIERS, TOP_K, DescriptorParameters,
                               check_index_tolerance)
from ..errors import ReebError
from .objects import object_descriptor, parameters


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
    # The top result of a fused search: which channels agree with it, and where each alone ranks it
    # (core/search/explain.py), e.g. "limbs, overall shape agree (rank 1-2); outline disagrees (rank 14)".
    why: str = ""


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
                        paper: bool = False, readonly: bool | None = False):
    """:func:`index_library` a file at a time: yields (i, n, path) after each described file, returns the report.

    Closing the generator early leaves the index with every file completed. ``readonly`` None (a
    search): an index that cannot be written is read as it is, what it lacks described in memory.
    """
    from ..library import indexer

    p = parameters(resolution, prune_threshold, lam, paper)
    root = _root_of(library)
    try:
        run = indexer.IndexRun(root, p, db_path=_index_path(root), readonly=readonly)
        yield from run.steps()     # the folder walk and the hashing are steps too: Esc is answered at once
    except ValueError as exc:
        raise ReebError(str(exc)) from None
    return run.report


def _index_path(root: str) -> str | None:
    """The index beside the library when the add-on's preference asks for it, else None (the user's cache)."""
    from ..library import indexer

    package = __package__.rsplit(".", 1)[0]      # reeb_addon, or its name below the extension root
    addon = bpy.context.preferences.addons.get(package.rsplit(".", 1)[0]) if "." in package else None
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
                       index_tolerance: int | None | str = AUTO_TOLERANCE, resolution: int = DEFAULT_RESOLUTION,
                       prune_threshold: float = DEFAULT_PRUNE_THRESHOLD, lam: float | None = None,
                       use_modifiers: bool = DEFAULT_USE_MODIFIERS, paper: bool = False, rerank: bool | None = None):
    """:func:`find_similar` a shape at a time: yields (i, n, name) as it goes, returns the matches."""
    p = parameters(resolution, prune_threshold, lam, paper)
    query = object_descriptor(obj, p.resolution, p.prune_threshold, p.lam, use_modifiers, p.paper)
    return (yield from search_steps(query, library, method, top_k, index_tolerance, p, use_modifiers, [obj], rerank))


def search_steps(query: ShapeDescriptor, library, method: str = DEFAULT_METHOD, top_k: int = DEFAULT_TOP_K,
                 index_tolerance: int | None | str = AUTO_TOLERANCE, p: DescriptorParameters = DescriptorParameters(),
                 use_modifiers: bool = DEFAULT_USE_MODIFIERS, exclude=(), rerank: bool | None = None):
    """The ranking of ``library`` against a ``query`` descriptor, as a generator of (i, n, name) steps
    returning the matches; arguments are checked here (ReebError), before the first step.

    Between steps it holds no Blender data, only names (a collection's members are
    looked up again at their step, and left out when they were deleted meanwhile), so
    a caller may run other code, or let the user work, between two steps.
    """
    from ..core import METHODS

    if method not in METHODS:
        raise ReebError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    try:
        top_k = int(TOP_K.check(top_k, integer=True))
        index_tolerance = check_index_tolerance(index_tolerance)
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
    from ..core import rank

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
    matches = [Match(kept[r.position][0], r.dissimilarity, source, object=_object_named(*kept[r.position]),
                     tier=r.tier) for r in ranked]
    if matches and ranking["method"] == "fused":
        from ..core import FusedTable

        matches[0].why = why_this_match(query, FusedTable.from_descriptors(descs), descs[ranked[0].position])
    return matches


def _folder_steps(query, root: str, p, ranking: dict):
    from ..library import indexer

    report = yield from index_library_steps(root, p.resolution, p.prune_threshold, p.lam, p.paper, readonly=None)
    if report.shapes == 0:
        raise ReebError(report.nothing_read(root))
    try:
        entries = indexer.query_library(query, root, parameters=p, db_path=report.db_path, report=report, **ranking)
    except ValueError as exc:
        raise ReebError(str(exc)) from None
    notes = "; ".join(n for n in (report.unread_formats(), report.readonly_note()) if n)
    matches = [Match(e.name, e.dissimilarity, e.path, library_path=e.path, tier=e.tier) for e in entries]
    if matches:
        matches[0].why = entries[0].why
    return FolderMatches(matches, notes)


def why_this_match(query: ShapeDescriptor, table, result: ShapeDescriptor) -> str:
    """Which channels of the fused D agree with ``result`` for ``query`` in the library ``table`` (a
    FusedTable), as a line for the panel (core/search/explain.py); "" for 3 shapes or fewer."""
    from ..core.search.explain import why_line

    return why_line(table, query, result)


class FolderMatches(list):
    """The matches of a folder library, and ``unread``: what the user should know of the search ("" when
    nothing): its files of formats not read, an index read as it is (it cannot be written)."""

    def __init__(self, matches, unread: str = ""):
        super().__init__(matches)
        self.unread = unread


def find_similar(obj, library, method: str = DEFAULT_METHOD, top_k: int = DEFAULT_TOP_K,
                 index_tolerance: int | None | str = AUTO_TOLERANCE, resolution: int = DEFAULT_RESOLUTION,
                 prune_threshold: float = DEFAULT_PRUNE_THRESHOLD, lam: float | None = None,
                 use_modifiers: bool = DEFAULT_USE_MODIFIERS, paper: bool = False, progress=None,
                 rerank: bool | None = None):
    """Rank the shapes of ``library`` by their dissimilarity to ``obj``, best first (by tier, then D).

    ``library``: a ``bpy.types.Collection`` of this file (nested collections
    included; descriptors cached on the objects), the name of an asset library
    from the Preferences, or a folder (indexed incrementally first).
    ``use_modifiers`` (default on): ``obj`` and a collection's members are read with their modifiers, as
    the viewport shows them; a library's .blend assets always are.
    ``index_tolerance``: the paper's endpoint-count index (None: none; "auto": see
    :func:`~..core.parameters.index_tolerance_for`). ``rerank``: fused only, D re-ranked by the results'
    neighbourhoods (core/search/rerank.py).
    """
    return _drain(find_similar_steps(obj, library, method, top_k, index_tolerance, resolution, prune_threshold,
                                     lam, use_modifiers, paper, rerank), progress)


def match_preview(match: Match, size: int = 96):
    """A picture (h, w, 4) of a matched shape: its stored preview, else one drawn from its mesh; or None."""
    if match.object is not None:
        pixels = thumbnails.object_preview(match.object)
        if pixels is None:
            data = read_object(match.object)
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
    from ..library.mesh_files import MESH_SUFFIXES, read_mesh_file

    if not path.lower().endswith(MESH_SUFFIXES):
        raise ReebError(f"{bpy.path.basename(path)} is not a mesh file this add-on reads "
                        f"({', '.join(MESH_SUFFIXES)})")
    try:
        return read_mesh_file(path)
    except ValueError as exc:
        raise ReebError(str(exc)) from None


def folder_path(text: str) -> str:
    """A folder as Blender's file fields take it: ``~`` is the home folder, ``//`` the saved blend file's
    folder, and a relative path is relative to the blend file's folder too when it is saved, else to the
    current directory; absolute as it is."""
    path = os.path.expanduser(bpy.path.abspath(text))
    if not os.path.isabs(path) and bpy.data.filepath:
        path = os.path.join(os.path.dirname(bpy.path.abspath(bpy.data.filepath)), path)
    return os.path.abspath(path)


def _root_of(library) -> str:
    """A folder given as such, or the folder of the asset library of that name."""
    path = os.path.expanduser(bpy.path.abspath(str(library)))
    if os.path.isdir(path):
        return path
    if bpy.context.preferences.filepaths.asset_libraries.get(str(library)) is None and \
            (os.sep in str(library) or "/" in str(library) or os.path.exists(path)):
        from ..library.file_problems import shown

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
