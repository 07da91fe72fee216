"""An asset as the query: the search that *Find Similar* runs on an asset picked in the Asset Browser.

The asset is read from its library file as the folder search reads it (temporary data, the open file
never touched; :func:`~..library.reading.file_shapes`, what ``python -m reeb_addon query FILE --object
NAME`` reads too), so one asset gives one descriptor whichever surface asks. The ranking is the
library's (:func:`.search.search_steps`) with the asset itself left out: an artist asks what else is
like it. ``asset_key`` is the one spelling of "this asset of that file" that the results and the shelf's
``asset_poll`` (``AssetRepresentation.full_library_path`` and ``name``) compare.
"""

from __future__ import annotations

import os

import bpy

from ..blender import asset_links
from ..core import ShapeDescriptor
from ..core.parameters import AUTO_TOLERANCE, DEFAULT_METHOD, DEFAULT_TOP_K, TOP_K, DescriptorParameters
from ..errors import ReebError
from .objects import object_descriptor
from .search import FolderMatches, _drain, search_steps

__all__ = ["asset_key", "asset_library_of", "asset_descriptor", "find_similar_to_asset",
           "find_similar_to_asset_steps"]


def asset_key(path: str, name: str) -> tuple:
    """(file, name) of an asset, the file spelled as the shelf's ``full_library_path`` compares."""
    return os.path.normcase(os.path.normpath(bpy.path.abspath(path))), name


def asset_library_of(path: str) -> str:
    """The name of the asset library (Preferences) whose folder holds ``path``; ReebError when none does."""
    lib = asset_links.library_holding(bpy.path.abspath(path))
    if lib is None:
        raise ReebError(f"{bpy.path.basename(path)} is in no asset library of the Preferences: add its folder "
                        "under File Paths > Asset Libraries")
    return lib.name


def _local_object(path: str, name: str):
    """The object asset of the open file that ``path`` + ``name`` names (Current File assets), or None."""
    if path and not (bpy.data.filepath and asset_key(path, name) == asset_key(bpy.data.filepath, name)):
        return None
    ob = bpy.data.objects.get(name)
    return ob if ob is not None and ob.library is None else None


def asset_descriptor(path: str, name: str, p: DescriptorParameters = DescriptorParameters()) -> ShapeDescriptor:
    """The descriptor of object asset ``name`` of the .blend at ``path`` (an asset of the open file: of its
    object, as the viewport shows it); ReebError naming the asset when it cannot be read."""
    local = _local_object(path, name)
    if local is not None:
        return object_descriptor(local, p.resolution, p.prune_threshold, p.lam, True, p.paper)
    from ..library import reading

    if not os.path.isfile(bpy.path.abspath(path)):
        raise ReebError(f"'{name}': its file {path or '(none)'} is gone")
    try:
        return reading.file_shapes(bpy.path.abspath(path), p, object_name=name, assets_only=False)[0][1]
    except ValueError as exc:
        raise ReebError(str(exc)) from None


def find_similar_to_asset_steps(path: str, name: str, library: str | None = None, method: str = DEFAULT_METHOD,
                                top_k: int = DEFAULT_TOP_K, index_tolerance=AUTO_TOLERANCE,
                                p: DescriptorParameters = DescriptorParameters(), rerank: bool | None = None):
    """:func:`find_similar_to_asset` as (i, n, name) steps; returns the matches."""
    try:
        top_k = int(TOP_K.check(top_k, integer=True))
    except ValueError as exc:
        raise ReebError(str(exc)) from None
    library = library or asset_library_of(path)
    query = asset_descriptor(path, name, p)
    # One more than asked for: the asset itself is in its library's ranking (first, at D 0) and left out.
    search = search_steps(query, library, method, min(top_k + 1, int(TOP_K.maximum)), index_tolerance, p,
                          rerank=rerank)
    matches = yield from search
    itself = asset_key(path, name)
    others = [m for m in matches if asset_key(m.library_path, m.name) != itself][:top_k]
    return FolderMatches(others, getattr(matches, "unread", ""))


def find_similar_to_asset(path: str, name: str, library: str | None = None, method: str = DEFAULT_METHOD,
                          top_k: int = DEFAULT_TOP_K, index_tolerance=AUTO_TOLERANCE,
                          p: DescriptorParameters = DescriptorParameters(), rerank: bool | None = None,
                          progress=None):
    """The shapes of asset library ``library`` (default: the one holding ``path``) most like object asset
    ``name`` of the .blend at ``path``, best first, the asset itself left out (see the module docstring)."""
    return _drain(find_similar_to_asset_steps(path, name, library, method, top_k, index_tolerance, p, rerank),
                  progress)
