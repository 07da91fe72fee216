"""What a library file holds: one descriptor per shape, whatever the file type (no bpy at import).

``file_shapes(path, parameters)`` -> ``[(shape name, ShapeDescriptor)]`` or a
``ValueError`` whose message names the file and says why. Mesh files (OBJ,
PLY, STL, OFF) are read by :mod:`.mesh_files` without Blender; bpy is
imported only when a .blend or glTF file is met (:mod:`.blend_files`).
This is the work a describer (:mod:`.describers`) runs, in this process,
in worker processes or on a Dask cluster.
"""

from __future__ import annotations

import os

from ..core import ShapeDescriptor, describe
from ..core.parameters import DescriptorParameters
from .mesh_files import MESH_SUFFIXES, read_mesh_file

__all__ = ["BLEND_SUFFIXES", "GLTF_SUFFIXES", "LIBRARY_SUFFIXES", "describe_with", "file_shapes"]

BLEND_SUFFIXES = (".blend",)
GLTF_SUFFIXES = (".gltf", ".glb")
LIBRARY_SUFFIXES = BLEND_SUFFIXES + MESH_SUFFIXES + GLTF_SUFFIXES


def describe_with(parameters: DescriptorParameters, vertices, triangles) -> ShapeDescriptor:
    p = parameters
    return describe(vertices, triangles, p.resolution, p.prune_threshold, p.lam, paper=p.paper)


def file_shapes(path: str, parameters: DescriptorParameters, object_name: str | None = None,
                assets_only: bool = True):
    """[(shape name, descriptor)] of one library file; ValueError naming the file when it cannot be read.

    Mesh files are one shape named after the file. A .blend gives one shape per
    marked mesh asset (``assets_only``), or per mesh object, or the one named ``object_name``.
    """
    suffix = os.path.splitext(path)[1].lower()
    name = os.path.basename(path)
    describe_mesh = lambda v, t: describe_with(parameters, v, t)  # noqa: E731
    if suffix in MESH_SUFFIXES:
        v, t = read_mesh_file(path)
        return [(os.path.splitext(name)[0], _described(name, describe_mesh, v, t))]
    if suffix not in BLEND_SUFFIXES + GLTF_SUFFIXES:
        raise ValueError(f"{name}: not a file this tool reads ({', '.join(LIBRARY_SUFFIXES)})")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{name}: cannot be read (permission denied)")
    if os.path.getsize(path) == 0:
        raise ValueError(f"{name}: the file is empty")
    try:
        from . import blend_files
    except ImportError as exc:
        raise ValueError(f"{name}: reading {suffix} files needs Blender (the bpy module: {exc})") from None
    if suffix in GLTF_SUFFIXES:
        v, t = blend_files.gltf_arrays(path)
        return [(os.path.splitext(name)[0], _described(name, describe_mesh, v, t))]
    return blend_files.blend_shapes(path, lambda v, t: _described(name, describe_mesh, v, t),
                                    assets_only=assets_only and object_name is None, object_name=object_name)


def _described(name, describe_mesh, v, t):
    try:
        return describe_mesh(v, t)
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from None
