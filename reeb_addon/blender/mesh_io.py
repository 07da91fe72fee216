"""Mesh in: vertex positions and triangles of Blender objects as numpy arrays.

Everything is read through ``foreach_get`` / the attribute API; the user's
data is never written here. ``read_object`` returns a :class:`MeshData` with
``vertices`` (m, 3) float64 in the object's local space and ``triangles``
(F, 3) int32.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
import hashlib

import bpy
import numpy as np

from ..errors import ReebError

# Object types Blender can turn into a mesh (their evaluated mesh is used).
MESHABLE_TYPES = {"MESH", "CURVE", "SURFACE", "FONT", "META"}


@dataclass
class MeshData:
    vertices: np.ndarray
    triangles: np.ndarray

    def key(self, *parameters) -> str:
        """Hash of the geometry and the parameters: a cached descriptor is valid while it matches."""
        h = hashlib.blake2b(digest_size=16)
        h.update(np.ascontiguousarray(self.vertices, dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(self.triangles, dtype=np.int64).tobytes())
        h.update(repr(parameters).encode())
        return h.hexdigest()


def is_meshable(obj) -> bool:
    return obj is not None and obj.type in MESHABLE_TYPES


def mesh_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (m, 3) float64, triangles (F, 3) int32) of a ``bpy.types.Mesh``."""
    n = len(mesh.vertices)
    co = np.empty(n * 3, np.float32)
    if n:
        mesh.attributes["position"].data.foreach_get("vector", co)
    n_faces, n_corners = len(mesh.polygons), len(mesh.loops)
    # Every face has >= 3 corners, so 3 (or 4) corners a face means all triangles (or quads);
    # then the corner-vertex attribute, in face order, is the answer (100x faster than loop_triangles).
    if n_faces and n_corners in (3 * n_faces, 4 * n_faces):
        corners = np.empty(n_corners, np.int32)
        mesh.attributes[".corner_vert"].data.foreach_get("value", corners)
        if n_corners == 3 * n_faces:
            tris = corners.reshape(-1, 3)
        else:
            quads = corners.reshape(-1, 4)
            tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
        return co.reshape(-1, 3).astype(np.float64), tris
    mesh.calc_loop_triangles()
    tris = np.empty(len(mesh.loop_triangles) * 3, np.int32)
    if len(tris):
        mesh.loop_triangles.foreach_get("vertices", tris)
    return co.reshape(-1, 3).astype(np.float64), tris.reshape(-1, 3)


@contextmanager
def evaluated_mesh(obj, depsgraph=None):
    """The object's mesh with modifiers applied (a temporary, freed on exit)."""
    depsgraph = depsgraph or bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(depsgraph)
    mesh = ev.to_mesh()
    try:
        yield mesh
    finally:
        ev.to_mesh_clear()


def read_object(obj, use_modifiers: bool = False, depsgraph=None) -> MeshData:
    """Geometry of ``obj``: its own mesh, or the evaluated one (modifiers, curves, text, metaballs)."""
    if not is_meshable(obj):
        raise ReebError(f"'{obj.name}' is a {obj.type.lower()} object, not something with a surface")
    if obj.type == "MESH" and not use_modifiers:
        v, t = mesh_arrays(obj.data)
        return MeshData(v, t)
    with evaluated_mesh(obj, depsgraph) as mesh:
        if mesh is None:
            raise ReebError(f"'{obj.name}' has no surface to read")
        v, t = mesh_arrays(mesh)
    return MeshData(v, t)


def writable(obj) -> bool:
    """Whether the object and its data can be changed (not linked from a library, not an override of one)."""
    data = getattr(obj, "data", None)
    return obj.library is None and (data is None or (data.library is None and not getattr(data, "override_library", None)))


def new_mesh(name: str, vertices, triangles, smooth: bool = False):
    """A new triangle mesh from (m, 3) vertices and (F, 3) triangles (foreach_set)."""
    v = np.asarray(vertices, dtype=np.float32)
    t = np.asarray(triangles, dtype=np.int32)
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(v))
    me.vertices.foreach_set("co", v.ravel())
    me.loops.add(3 * len(t))
    me.loops.foreach_set("vertex_index", t.ravel())
    me.polygons.add(len(t))
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * len(t), 3, dtype=np.int32))
    me.polygons.foreach_set("loop_total", np.full(len(t), 3, np.int32))
    if smooth:
        me.polygons.foreach_set("use_smooth", np.ones(len(t), bool))
    me.update(calc_edges=True)
    return me


def new_mesh_object(name: str, vertices, triangles, collection=None, smooth: bool = False):
    """A new object with :func:`new_mesh`, linked into ``collection`` (default: the scene's collection)."""
    ob = bpy.data.objects.new(name, new_mesh(name, vertices, triangles, smooth))
    (collection or bpy.context.scene.collection).objects.link(ob)
    return ob
