"""Mesh files without Blender: OBJ, PLY, STL and OFF (NOFF, COFF) through trimesh (no bpy here).

``read_mesh_file(path)`` -> ``(vertices (m, 3) float64, triangles (F, 3) int64)``
or :class:`MeshFileError` (a ``ValueError``) whose message names the file
and the reason, whatever went wrong: missing, unreadable, empty, truncated,
random bytes, no faces.

Parsing of OBJ, PLY and STL is trimesh's (``process=False``: nothing repaired
or reordered), a well-kept numpy-only reader of every ASCII and binary
variant of these formats; it is bundled with the extension. OFF is parsed
here (:func:`_parse_off`): trimesh's OFF reader fails on files that mix
polygon sizes (5 of the 60 OFF files of CGAL's demo data, a standard source
of such meshes), and the format is a header, two counts and plain rows.
One more step is the
project's weld rule (:mod:`reeb_addon.core.weld`): vertices at exactly the
same position are one vertex, so the descriptor does not depend on the
format. A file without duplicate positions keeps its vertices and their
order exactly.
"""

from __future__ import annotations

import os

import numpy as np

from ..core.weld import weld_coincident

__all__ = ["MESH_SUFFIXES", "MeshFileError", "read_mesh_file"]

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off")


class MeshFileError(ValueError):
    """A mesh file that cannot be read; the message names the file and says why."""


def read_mesh_file(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (m, 3) and triangles (F, 3) of the mesh file at ``path``; see the module docstring."""
    suffix = os.path.splitext(path)[1].lower()
    name = os.path.basename(path)
    if suffix not in MESH_SUFFIXES:
        raise MeshFileError(f"{name}: not a mesh file this reader knows ({', '.join(MESH_SUFFIXES)})")
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise MeshFileError(f"{name}: cannot be read ({exc.strerror or exc})") from None
    if not data.strip():
        raise MeshFileError(f"{name}: the file is empty")
    try:
        vertices, triangles = _parse(data, suffix[1:])
    except MeshFileError as exc:
        raise MeshFileError(f"{name}: {exc}") from None
    except Exception as exc:  # a parser meeting bytes it does not expect raises anything
        raise MeshFileError(f"{name}: not a readable {suffix[1:].upper()} file ({_reason(exc)})") from None
    if len(triangles) == 0:
        raise MeshFileError(f"{name}: holds no faces (a skeleton needs a surface)")
    if not np.isfinite(vertices).all():
        raise MeshFileError(f"{name}: has vertex coordinates that are not finite numbers")
    return weld_coincident(vertices, triangles)


def _parse(data: bytes, file_type: str):
    """Vertices and triangles from trimesh's format loader (its mesh kwargs only: no visuals built)."""
    if file_type == "off":
        return _parse_off(data)
    import io
    import logging

    logging.getLogger("trimesh").setLevel(logging.ERROR)  # its debug chatter is not the user's business
    from trimesh.exchange.load import mesh_loaders

    loaded = mesh_loaders[file_type](io.BytesIO(data), file_type=file_type, skip_materials=True)
    meshes = list(loaded["geometry"].values()) if "geometry" in loaded else [loaded]
    parts, offset = [], 0
    for m in meshes:
        if m.get("faces") is None or m.get("vertices") is None:
            continue
        v = np.asarray(m["vertices"], dtype=np.float64).reshape(-1, 3)
        f = np.asarray(m["faces"], dtype=np.int64)
        if f.size == 0:
            continue
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError("faces that are not triangles after triangulation")
        if f.min() < 0 or f.max() >= len(v):
            raise ValueError("a face refers to a vertex the file does not have")
        parts.append((v, f + offset))
        offset += len(v)
    if not parts:
        raise MeshFileError("holds no faces (a skeleton needs a surface)")
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _parse_off(data: bytes):
    """OFF, NOFF, COFF (and other ``*OFF`` headers): (vertices (m, 3), triangles (F, 3)).

    Comments (#) and blank lines are skipped, values after a vertex's x y z or a
    face's indices (normals, colours) ignored, polygons fanned into triangles.
    """
    rows = [ln.split(b"#", 1)[0].split() for ln in data.splitlines()]
    rows = [r for r in rows if r]
    head = rows[0]
    if not head[0].upper().endswith(b"OFF"):
        raise MeshFileError("no OFF header")
    counts, body = (head[1:], rows[1:]) if len(head) > 1 else (rows[1], rows[2:])
    n_vertices, n_faces = int(counts[0]), int(counts[1])
    if len(body) < n_vertices + n_faces:
        raise MeshFileError(f"truncated: {n_vertices} vertices and {n_faces} faces announced, "
                            f"{len(body)} rows found")
    vertices = np.array([r[:3] for r in body[:n_vertices]], dtype=np.float64).reshape(-1, 3)
    faces = body[n_vertices:n_vertices + n_faces]
    sizes = np.array([int(r[0]) for r in faces], dtype=np.int64)
    parts = []
    for k in np.unique(sizes):
        if k < 3:
            continue                  # points and edges carry no surface
        polygons = np.array([r[1:1 + k] for r, n in zip(faces, sizes) if n == k], dtype=np.int64)
        if polygons.shape[1] != k:
            raise MeshFileError(f"a face of {k} corners lists fewer indices")
        parts.append(np.stack([polygons[:, [0, i, i + 1]] for i in range(1, k - 1)], 1).reshape(-1, 3))
    triangles = np.concatenate(parts) if parts else np.zeros((0, 3), np.int64)
    if len(triangles) and (triangles.min() < 0 or triangles.max() >= len(vertices)):
        raise MeshFileError("a face refers to a vertex the file does not have")
    if len(triangles) == 0:
        raise MeshFileError("holds no faces (a skeleton needs a surface)")
    return vertices, triangles


def _reason(exc: Exception) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text[:160]
