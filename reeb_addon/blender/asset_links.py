"""Bringing a found shape into the open file: an object asset of a .blend, or a mesh from arrays.

``bring_object(path, name, method, collection, location)`` -> ``(object, reused)``
puts object asset ``name`` of the .blend at ``path`` into ``collection``
with one of the Import Methods of Blender's asset libraries:

* ``LINK``: the library's object, linked (a relative path once the open file
  is saved); an object already linked from that file is used again, not
  linked twice. A linked object keeps the library's placement (Blender saves
  no change to linked data).
* ``PACK``: linked and packed into the open file, where this Blender can
  (5.2 and later); elsewhere as ``LINK``.
* ``APPEND``: a new local copy, at ``location``.
* ``APPEND_REUSE``: a new local object at ``location`` that shares the data
  (mesh, materials) of a copy appended before, else a new copy.

``place_mesh(name, vertices, triangles, source_key, collection, location)``
is the same for shapes read from a mesh file: a new mesh object, reusing the
mesh made from the same file before.
"""

from __future__ import annotations

import os

import bpy

from ..errors import ReebError
from .mesh_io import new_mesh

__all__ = ["IMPORT_METHODS", "import_methods", "library_holding", "library_import_method", "bring_object", "place_mesh"]

IMPORT_METHODS = ("LINK", "APPEND", "APPEND_REUSE", "PACK")
# Tag on local copies: which asset they came from, so APPEND_REUSE finds them again.
_SOURCE_TAG = "reeb_asset_source"


def import_methods() -> tuple:
    """The Import Methods this Blender's asset libraries offer (PACK from 5.0 on)."""
    prop = bpy.types.UserAssetLibrary.bl_rna.properties.get("import_method")
    return tuple(i.identifier for i in prop.enum_items) if prop is not None else IMPORT_METHODS[:3]


def library_holding(path: str):
    """The asset library (Preferences) whose folder holds ``path``, or None."""
    target = os.path.abspath(path)
    for lib in bpy.context.preferences.filepaths.asset_libraries:
        root = os.path.abspath(bpy.path.abspath(lib.path))
        if lib.path and os.path.commonpath([root, target]) == root:
            return lib
    return None


def library_import_method(path: str) -> str:
    """The Import Method of the asset library (Preferences) holding ``path``; for other folders Blender's
    default, Append (Reuse Data)."""
    lib = library_holding(path)
    return getattr(lib, "import_method", "APPEND_REUSE") if lib is not None else "APPEND_REUSE"


def _same_file(a: str, b: str) -> bool:
    return os.path.normcase(os.path.abspath(bpy.path.abspath(a))) == os.path.normcase(os.path.abspath(b))


def _linked_object(path: str, name: str):
    for ob in bpy.data.objects:
        if ob.library is not None and ob.name == name and _same_file(ob.library.filepath, path):
            return ob
    return None


def _load_object(path: str, name: str, link: bool, pack: bool = False):
    relative = bool(bpy.data.filepath)     # a relative path needs a saved file to be relative to
    extra = {"pack": True} if pack else {}
    try:
        with bpy.data.libraries.load(path, link=link, relative=relative, assets_only=True, **extra) as (src, dst):
            if name not in src.objects:
                raise ReebError(f"'{name}' is no longer an object asset of {bpy.path.basename(path)}")
            dst.objects = [name]
    except OSError as exc:
        raise ReebError(f"{bpy.path.basename(path)} cannot be read ({exc})") from None
    ob = dst.objects[0] if dst.objects else None
    if ob is None:
        raise ReebError(f"'{name}' could not be loaded from {bpy.path.basename(path)}")
    return ob


def _can_pack() -> bool:
    # libraries.load(pack=...) is there in 5.2.3 and not in 5.0.1 (checked), whose enum already lists PACK.
    return bpy.app.version >= (5, 1, 0)


def _earlier_copy(key: str):
    for ob in bpy.data.objects:
        if ob.library is None and ob.get(_SOURCE_TAG) == key and ob.data is not None:
            return ob
    return None


def _put(ob, collection, location):
    if collection not in ob.users_collection:     # (names alone are ambiguous: linked and local may share one)
        collection.objects.link(ob)
    if location is not None and ob.library is None:
        ob.location = location
    return ob


def bring_object(path: str, name: str, method: str, collection, location=None):
    """Object asset ``name`` of ``path`` in ``collection``; see the module docstring. Returns (object, reused)."""
    if method not in IMPORT_METHODS:
        raise ReebError(f"unknown import method {method!r}; use one of {', '.join(IMPORT_METHODS)}")
    if method in ("LINK", "PACK"):
        ob = _linked_object(path, name)
        reused = ob is not None
        if ob is None:
            ob = _load_object(path, name, link=True, pack=method == "PACK" and _can_pack())
        return _put(ob, collection, None), reused
    key = f"{os.path.abspath(path)}|{name}"
    earlier = _earlier_copy(key) if method == "APPEND_REUSE" else None
    if earlier is not None:
        ob = bpy.data.objects.new(earlier.name, earlier.data)
        ob.matrix_world = earlier.matrix_world
    else:
        ob = _load_object(path, name, link=False)
        ob[_SOURCE_TAG] = key
    return _put(ob, collection, location), earlier is not None


def place_mesh(name: str, vertices, triangles, source_key: str, collection, location=None):
    """A new mesh object of the arrays (or of the mesh made from ``source_key`` before); (object, reused)."""
    earlier = next((me for me in bpy.data.meshes if me.library is None and me.get(_SOURCE_TAG) == source_key),
                   None)
    mesh = earlier
    if mesh is None:
        mesh = new_mesh(name, vertices, triangles)
        mesh[_SOURCE_TAG] = source_key
    ob = bpy.data.objects.new(name, mesh)
    return _put(ob, collection, location), earlier is not None
