"""Mesh in: vertex positions and triangles of Blender objects as numpy arrays.

Everything is read through ``foreach_get`` / the attribute API; the user's
data is never written here (an object in Edit Mode has its edits flushed to
its mesh with ``update_from_editmode``, which is what leaving Edit Mode does).

* :func:`mesh_arrays` -> ``(vertices (m, 3) float64, triangles (F, 3) int32)``:
  every face triangulated within itself, whatever mix of triangles, quads and
  n-gons the mesh holds (:func:`fan_triangles`; meshes with n-gons, which may
  be concave, through Blender's own triangulation).
* :func:`read_object` -> :class:`MeshData`: the object's surface in its local
  space, by default with its modifiers (as the viewport shows it and Blender's
  exporters write it), welded by the project's one rule (:func:`~reeb_addon.core.mesh.weld.weld_coincident`)
  so a scene object gives the descriptor its exported file gives; ``inverse``
  (m_object,) maps per-vertex results back to the object's own vertices (across
  modifiers that change the vertex count, by the nearest vertex read).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
import hashlib

import bpy
import numpy as np

from ..core.mesh.weld import weld_coincident
from ..core.parameters import DEFAULT_USE_MODIFIERS
from ..errors import ReebError

# Object types Blender can turn into a mesh (their evaluated mesh is used).
MESHABLE_TYPES = {"MESH", "CURVE", "SURFACE", "FONT", "META"}


@dataclass
class MeshData:
    """Welded vertices (k, 3) float64, triangles (F, 3), and the welded vertex of each object vertex (m,)."""

    vertices: np.ndarray
    triangles: np.ndarray
    inverse: np.ndarray | None = None

    @property
    def object_vertex_count(self) -> int:
        return len(self.vertices) if self.inverse is None else len(self.inverse)

    def to_object_vertices(self, values: np.ndarray) -> np.ndarray:
        """Per-vertex ``values`` (k,) of the welded surface as values (m,) of the object's vertices."""
        return values if self.inverse is None else np.asarray(values)[self.inverse]

    def key(self, *parameters) -> str:
        """Hash of the geometry and the parameters: a cached descriptor is valid while it matches."""
        h = hashlib.blake2b(digest_size=16)
        h.update(np.ascontiguousarray(self.vertices, dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(self.triangles, dtype=np.int64).tobytes())
        h.update(repr(parameters).encode())
        return h.hexdigest()


def is_meshable(obj) -> bool:
    return obj is not None and obj.type in MESHABLE_TYPES


def fan_triangles(loop_start: np.ndarray, loop_total: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Triangles (sum(k - 2), 3) of faces given as runs of ``corners``: a fan from each face's first corner.

    Face f has corners ``corners[loop_start[f] : loop_start[f] + loop_total[f]]``;
    its triangles are (c0, c_j, c_j+1) for j = 1 .. k-2, face after face, so
    every triangle lies within its own face (right for convex faces: triangles
    and quads, planar or not, and convex n-gons).
    """
    total = np.asarray(loop_total)
    c = np.asarray(corners, dtype=np.int32)
    k = int(total[0]) if len(total) else 3
    if len(total) and (total == k).all() and len(c) == k * len(total):
        # One face size (all triangles, or all quads): the runs are rows of a (faces, k) array.
        rows = c.reshape(-1, k)
        return np.stack([np.repeat(rows[:, :1], k - 2, 1), rows[:, 1:-1], rows[:, 2:]], -1).reshape(-1, 3)
    start = np.asarray(loop_start, dtype=np.int64)
    per_face = total.astype(np.int64) - 2
    first = np.repeat(start, per_face)                                   # c0 of each triangle's face
    j = np.arange(len(first)) - np.repeat(np.cumsum(per_face) - per_face, per_face)  # 0 .. k-3 in its face
    second = first + j + 1
    return np.stack([c[first], c[second], c[second + 1]], axis=1)


def _positions(mesh) -> np.ndarray:
    n = len(mesh.vertices)
    co = np.empty(n * 3, np.float32)
    position = mesh.attributes.get("position")
    if n and position is not None and len(position.data) == n:
        position.data.foreach_get("vector", co)
    elif n:   # a mesh in Edit Mode has no "position" attribute: its vertices hold the flushed edits
        mesh.vertices.foreach_get("co", co)
    return co.reshape(-1, 3).astype(np.float64)


def _corner_vertices(mesh) -> np.ndarray:
    corners = np.empty(len(mesh.loops), np.int32)
    corner_vert = mesh.attributes.get(".corner_vert")
    if corner_vert is not None and len(corner_vert.data) == len(corners):
        corner_vert.data.foreach_get("value", corners)
    elif len(corners):
        mesh.loops.foreach_get("vertex_index", corners)
    return corners


def mesh_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (m, 3) float64, triangles (F, 3) int32) of a ``bpy.types.Mesh``; see the module docstring."""
    vertices = _positions(mesh)
    n_faces = len(mesh.polygons)
    if n_faces == 0:
        return vertices, np.zeros((0, 3), np.int32)
    n_corners = len(mesh.loops)
    if n_corners == 3 * n_faces:
        # Every face has >= 3 corners, so 3 corners a face on average means all triangles (4 on average
        # proves nothing: a triangle and a pentagon make 8); the corners in face order are the answer.
        return vertices, _corner_vertices(mesh).reshape(-1, 3)
    # Faces are stored as consecutive runs of corners, so each face's size is the gap to the next start.
    loop_start = np.empty(n_faces, np.int32)
    mesh.polygons.foreach_get("loop_start", loop_start)
    loop_total = np.diff(loop_start, append=np.int32(n_corners))
    if loop_total.max() > 4 or loop_total.min() < 3:
        # An n-gon may be concave (lettering, cut-outs), where a fan leaves its face and overlaps
        # itself: Blender's own triangulation is right for every polygon.
        return vertices, _loop_triangles(mesh)
    return vertices, fan_triangles(loop_start, loop_total, _corner_vertices(mesh))


def _loop_triangles(mesh) -> np.ndarray:
    mesh.calc_loop_triangles()
    tris = np.empty(len(mesh.loop_triangles) * 3, np.int32)
    if len(tris):
        mesh.loop_triangles.foreach_get("vertices", tris)
    return tris.reshape(-1, 3)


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


def in_edit_mode(obj) -> bool:
    return obj.type == "MESH" and bool(getattr(obj.data, "is_editmode", False))


def read_object(obj, use_modifiers: bool = DEFAULT_USE_MODIFIERS, depsgraph=None) -> MeshData:
    """Geometry of ``obj``, welded: with ``use_modifiers`` its evaluated mesh (modifiers and shape keys
    as the viewport shows them), else its own mesh; curves, text and metaballs are always evaluated, and
    an object in Edit Mode is read with its current edits either way.

    ``inverse`` maps the object's own vertices to the vertices read, so per-vertex results (the field,
    a rig's weights) land on the object's own mesh: through the weld where the modifiers keep the vertex
    count (deforming modifiers keep the order too), else (Mirror, Subdivision, ...) each own vertex to
    the nearest vertex read (:func:`nearest_vertices`).
    """
    if not is_meshable(obj):
        raise ReebError(f"'{obj.name}' is a {obj.type.lower()} object, not something with a surface")
    if in_edit_mode(obj):
        obj.update_from_editmode()
    if obj.type == "MESH" and not (use_modifiers and shows_modifiers(obj)):
        return welded(*mesh_arrays(obj.data))
    with evaluated_mesh(obj, depsgraph) as mesh:
        if mesh is None:
            raise ReebError(f"'{obj.name}' has no surface to read")
        data = welded(*mesh_arrays(mesh))
    if obj.type == "MESH" and data.object_vertex_count != len(obj.data.vertices) and len(data.vertices):
        data.inverse = nearest_vertices(data.vertices, _positions(obj.data))
    return data


def shows_modifiers(obj) -> bool:
    """Whether the viewport shows ``obj`` (a mesh object) other than its own mesh: modifiers or shape keys."""
    return any(m.show_viewport for m in obj.modifiers) or obj.data.shape_keys is not None


def arrays_in_temp_data(temp, objects) -> list:
    """(vertices, triangles) of each mesh object of ``temp`` (a ``bpy.data.temp_data()``: a library's
    objects, linked or appended into it) with its modifiers, as the viewport would show them.

    They are evaluated in a scene made in ``temp``, with ``temp`` as the context's data for the scene's
    creation (so its view layer is synced in ``temp``, not in the open file) and for its depsgraph; the
    open file, its scenes and its depsgraphs are not touched, and everything goes with ``temp``.
    """
    if not any(shows_modifiers(ob) for ob in objects):
        return [mesh_arrays(ob.data) for ob in objects]
    with bpy.context.temp_override(blend_data=temp):
        scene = temp.scenes.new("Reeb Evaluation")
        for ob in objects:
            scene.collection.objects.link(ob)
        view_layer = scene.view_layers[0]
        with bpy.context.temp_override(blend_data=temp, scene=scene, view_layer=view_layer):
            depsgraph = bpy.context.evaluated_depsgraph_get()
            out = []
            for ob in objects:
                with evaluated_mesh(ob, depsgraph) as mesh:
                    out.append(mesh_arrays(mesh) if mesh is not None else mesh_arrays(ob.data))
    return out


def nearest_vertices(points: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """The index (m,) of the nearest of ``points`` (k, 3) to each of ``positions`` (m, 3)."""
    from scipy.spatial import cKDTree

    return cKDTree(points).query(positions)[1].astype(np.intp)


def welded(vertices: np.ndarray, triangles: np.ndarray) -> MeshData:
    """:class:`MeshData` of the arrays after the one weld rule (the inverse kept for per-vertex results).

    Most scene meshes share every corner already (the weld's hash check shows it cheaply): the
    arrays are then the weld's answer as they are, with no inverse to apply.
    """
    v, t, inverse = weld_coincident(vertices, triangles, return_inverse=True)
    if len(v) == len(vertices):
        return MeshData(vertices, triangles, None)
    return MeshData(v, t.astype(np.int32, copy=False), inverse)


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
