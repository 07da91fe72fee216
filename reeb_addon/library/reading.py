"""What a library file holds: one descriptor per shape, whatever the file type (no bpy at import).

``file_shapes(path, parameters)`` -> ``[(shape name, ShapeDescriptor)]`` or a
``ValueError`` whose message names the file and says why (an
:class:`~.file_problems.EnvironmentProblem` when the reason is outside the
file, e.g. bpy missing for a .blend). Mesh files (OBJ, PLY, STL, OFF, glTF) are
read by :mod:`.mesh_files` without Blender; bpy is imported only when a
.blend file is met (:mod:`.blend_files`). Every shape, whatever carried it,
goes through the one weld rule (:func:`reeb_addon.core.mesh.weld.weld_coincident`)
before it is described, so one geometry gives one descriptor.
This is the work a describer (:mod:`.describers`) runs, in this process,
in worker processes or on a Dask cluster.
"""

from __future__ import annotations

import os

from ..core import ShapeDescriptor, describe
from ..core.parameters import DescriptorParameters
from ..core.mesh.weld import weld_coincident
from .file_problems import EnvironmentProblem, shown_name
from .mesh_files import GLTF_SUFFIXES, MESH_SUFFIXES, read_mesh_file

__all__ = ["BLEND_SUFFIXES", "GLTF_SUFFIXES", "LIBRARY_SUFFIXES", "describe_with", "file_shapes"]

BLEND_SUFFIXES = (".blend",)
LIBRARY_SUFFIXES = BLEND_SUFFIXES + MESH_SUFFIXES


def describe_with(parameters: DescriptorParameters, vertices, triangles) -> ShapeDescriptor:
    """The descriptor of a welded shape (the weld rule is applied here, for every carrier)."""
    p = parameters
    v, t = weld_coincident(vertices, triangles)
    return describe(v, t, p.resolution, p.prune_threshold, p.lam, paper=p.paper)


def file_shapes(path: str, parameters: DescriptorParameters, object_name: str | None = None,
                assets_only: bool = True):
    """[(shape name, descriptor)] of one library file; ValueError naming the file when it cannot be read.

    Mesh files are one shape named after the file. A .blend gives one shape per
    marked mesh asset (``assets_only``); a query .blend (``assets_only=False``)
    gives the one object named ``object_name``, else its only marked asset or
    only mesh object (:func:`.blend_files.query_shape`).
    """
    suffix = os.path.splitext(path)[1].lower()
    name = shown_name(path)
    described = lambda v, t: _described(name, parameters, v, t)  # noqa: E731
    if suffix in MESH_SUFFIXES:
        return [(os.path.splitext(os.path.basename(path))[0], described(*read_mesh_file(path, weld=False)))]
    if suffix not in BLEND_SUFFIXES:
        raise ValueError(f"{name}: not a file this tool reads ({', '.join(LIBRARY_SUFFIXES)})")
    if not os.access(path, os.R_OK):
        raise EnvironmentProblem(f"{name}: cannot be read (permission denied)")
    if os.path.getsize(path) == 0:
        raise ValueError(f"{name}: the file is empty")
    try:
        from . import blend_files
    except ImportError as exc:
        raise EnvironmentProblem(f"{name}: reading .blend files needs Blender's bpy module, which this Python "
                                 f"lacks ({exc}; pip install bpy)") from None
    if assets_only and object_name is None:
        return blend_files.blend_shapes(path, described)
    return [blend_files.query_shape(path, described, object_name)]


def _described(name, parameters, v, t):
    try:
        return describe_with(parameters, v, t)
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from None
