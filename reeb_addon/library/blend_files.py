"""Library files that need Blender: .blend asset files and glTF (the bpy side of indexing).

* :func:`blend_shapes` reads a .blend without touching the open file
  (``bpy.data.temp_data()`` + ``libraries.load(link=True)``): marked object
  assets only (or, for a query file, every mesh object), nothing written,
  script auto-execution forced off while reading.
* :func:`gltf_arrays` imports a glTF with Blender's importer into the open
  file and removes what it made again; all its meshes are one shape.

Every failure is a ``ValueError`` naming the file: bpy raises ``OSError`` for
files that are not .blend files (random bytes, empty, truncated), and that
must never escape, or the process can crash on its way out.
"""

from __future__ import annotations

from contextlib import contextmanager
import os

import bpy
import numpy as np

from ..blender.mesh_io import mesh_arrays

__all__ = ["BLEND_SUFFIXES", "GLTF_SUFFIXES", "blend_shapes", "gltf_arrays", "no_script_auto_exec",
           "user_cache_dir"]

BLEND_SUFFIXES = (".blend",)
GLTF_SUFFIXES = (".gltf", ".glb")


@contextmanager
def no_script_auto_exec():
    fp = bpy.context.preferences.filepaths
    before = fp.use_scripts_auto_execute
    fp.use_scripts_auto_execute = False
    try:
        yield
    finally:
        fp.use_scripts_auto_execute = before


def blend_shapes(path: str, describe, assets_only: bool = True, object_name: str | None = None):
    """(object name, ``describe(vertices, triangles)``) of the mesh objects of the .blend at ``path``.

    ``assets_only``: marked assets only (libraries); else every object, or the
    one named ``object_name`` (a query file).
    """
    name = os.path.basename(path)
    try:
        arrays = _linked_mesh_arrays(path, assets_only, object_name)
    except OSError as exc:
        raise ValueError(f"{name}: not a readable .blend file ({_first_line(exc)})") from None
    if object_name is not None and not arrays:
        raise ValueError(f"{name}: holds no mesh object named {object_name!r}")
    return [(ob_name, describe(v, t)) for ob_name, v, t in arrays]


def _linked_mesh_arrays(path, assets_only, object_name):
    with no_script_auto_exec(), bpy.data.temp_data() as temp:
        with temp.libraries.load(path, link=True, assets_only=assets_only) as (src, dst):
            dst.objects = [n for n in src.objects if object_name is None or n == object_name]
        return [(ob.name, *mesh_arrays(ob.data)) for ob in dst.objects if ob is not None and ob.type == "MESH"]


def gltf_arrays(path: str):
    """Vertices (world space) and triangles of every mesh a glTF file holds, imported then removed."""
    name = os.path.basename(path)
    kinds = (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.images)
    before = [set(coll) for coll in kinds]
    try:
        try:
            bpy.ops.import_scene.gltf(filepath=path)
        except (RuntimeError, OSError) as exc:
            raise ValueError(f"{name}: not a readable glTF file ({_first_line(exc)})") from None
        parts, offset = [], 0
        for ob in (ob for ob in bpy.data.objects if ob not in before[0]):
            if ob.type != "MESH":
                continue
            v, t = mesh_arrays(ob.data)
            m = np.asarray(ob.matrix_world)
            parts.append((v @ m[:3, :3].T + m[:3, 3], t + offset))
            offset += len(v)
        if not parts:
            raise ValueError(f"{name}: holds no mesh")
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    finally:
        for coll, old in zip(kinds, before):
            for item in [x for x in coll if x not in old]:
                coll.remove(item)


def user_cache_dir(package: str) -> str | None:
    """The extension's user folder for index caches, or None outside an installed extension."""
    try:
        return bpy.utils.extension_path_user(package, path="index_cache", create=True)
    except (ValueError, AttributeError):
        return None


def _first_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:200] if text else type(exc).__name__
