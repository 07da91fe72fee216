"""Library files that need Blender: .blend asset files (the bpy side of indexing).

* :func:`blend_shapes` reads a .blend without touching the open file
  (``bpy.data.temp_data()`` + ``libraries.load(link=True)``): marked object
  assets only, nothing written, script auto-execution forced off while reading;
  each with its modifiers, as Blender shows it (evaluated in a scene of the
  temporary data, :func:`~..blender.mesh_io.arrays_in_temp_data`).
* :func:`query_shape` is the one shape of a query .blend: the object named,
  else the file's only marked asset, else its only mesh object; the add-on's
  own helper objects (skeletons, markers, rigs) never count.

glTF files are mesh files (:mod:`.mesh_files`, read through trimesh without
Blender). Every failure is a ``ValueError`` naming the file: bpy raises
``OSError`` for files that are not .blend files (random bytes, empty,
truncated), and that must never escape, or the process can crash on its way out.
"""

from __future__ import annotations

from contextlib import contextmanager
import os

import bpy

from ..blender.mesh_io import arrays_in_temp_data
from .file_problems import shown_name

__all__ = ["blend_shapes", "query_shape", "no_script_auto_exec", "user_cache_dir", "HELPER_SUFFIXES"]

# Objects the add-on makes beside a shape ("<name> Reeb Skeleton", ...), also marked ["reeb_role"].
HELPER_SUFFIXES = (" Reeb Skeleton", " Reeb Markers", " Reeb Rig")


@contextmanager
def no_script_auto_exec():
    fp = bpy.context.preferences.filepaths
    before = fp.use_scripts_auto_execute
    fp.use_scripts_auto_execute = False
    try:
        yield
    finally:
        fp.use_scripts_auto_execute = before


def blend_shapes(path: str, describe):
    """[(asset name, ``describe(vertices, triangles)``)] of the marked mesh assets of the .blend at ``path``.

    A file whose meshes are not marked as assets says so (it is not searched until it changes).
    """
    arrays = _linked(path, lambda src: list(src.objects), assets_only=True)
    if not arrays:
        meshes = _listed(path, lambda src: [n for n in src.meshes if not _helper_name(n)])
        if meshes:
            raise ValueError(f"{shown_name(path)}: holds {len(meshes)} mesh(es) but no marked asset: mark the "
                             "shapes to search as assets in Blender (Mark as Asset) and save the file")
    return [(ob_name, describe(v, t)) for ob_name, v, t in arrays]


def query_shape(path: str, describe, object_name: str | None = None):
    """(object name, descriptor) of a query .blend: the named object, its only asset or its only mesh."""
    name = shown_name(path)
    if object_name is not None:
        arrays = _linked(path, lambda src: [n for n in src.objects if n == object_name], assets_only=False)
        if not arrays:
            raise ValueError(f"{name}: holds no mesh object named {object_name!r}")
    else:
        arrays = _linked(path, lambda src: list(src.objects), assets_only=True) or \
            _linked(path, lambda src: list(src.objects), assets_only=False)
        if len(arrays) != 1:
            names = ", ".join(repr(a[0]) for a in arrays[:8]) + (", ..." if len(arrays) > 8 else "")
            raise ValueError(f"{name}: holds no mesh object" if not arrays else
                             f"{name}: holds {len(arrays)} mesh objects ({names}): choose one with --object")
    ob_name, v, t = arrays[0]
    return ob_name, describe(v, t)


def _listed(path, names):
    """Names of the file's datablocks chosen by ``names(src)``, without loading any."""
    try:
        with no_script_auto_exec(), bpy.data.temp_data() as temp:
            with temp.libraries.load(path, link=True, assets_only=False) as (src, _):
                return names(src)
    except OSError as exc:
        raise ValueError(f"{shown_name(path)}: not a readable .blend file ({_first_line(exc)})") from None


def _linked(path, choose, assets_only):
    """(name, vertices, triangles) of the mesh objects ``choose(src)`` picks (with their modifiers), helpers
    left out."""
    try:
        with no_script_auto_exec(), bpy.data.temp_data() as temp:
            with temp.libraries.load(path, link=True, assets_only=assets_only) as (src, dst):
                dst.objects = [n for n in choose(src) if not _helper_name(n)]
            obs = [ob for ob in dst.objects if ob is not None and ob.type == "MESH" and not ob.get("reeb_role")]
            return [(ob.name, *arrays) for ob, arrays in zip(obs, arrays_in_temp_data(temp, obs))]
    except OSError as exc:
        raise ValueError(f"{shown_name(path)}: not a readable .blend file ({_first_line(exc)})") from None


def _helper_name(name: str) -> bool:
    return name.endswith(HELPER_SUFFIXES)


def user_cache_dir(package: str) -> str | None:
    """The extension's user folder for index caches, or None outside an installed extension."""
    try:
        return bpy.utils.extension_path_user(package, path="index_cache", create=True)
    except (ValueError, AttributeError):
        return None


def _first_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:200] if text else type(exc).__name__
