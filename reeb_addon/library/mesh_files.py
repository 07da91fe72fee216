"""Mesh files without Blender: OBJ, PLY, STL, OFF (NOFF, COFF) and glTF (.gltf, .glb) (no bpy here).

``read_mesh_file(path)`` -> ``(vertices (m, 3) float64, triangles (F, 3) int64)``
or :class:`MeshFileError` (a ``ValueError``) whose message names the file
and the reason, whatever went wrong: missing, unreadable, empty, truncated,
random bytes, no faces, content of another format than the name says.

Our own parsers say what is wrong with a file's bytes by a ``ValueError``; any other exception of
theirs is a bug of ours and is raised as it is (the file is not blamed). OBJ and PLY are parsed by
:mod:`.obj_format` and :mod:`.ply_format` at numpy
speed, with their polygons as the file lists them (Blender's exporters write
quads and n-gons, concave ones too), cut into triangles that lie within each
polygon (:mod:`reeb_addon.core.mesh.polygons`). STL and glTF are parsed by trimesh
(``process=False``: nothing repaired or reordered), a numpy-only reader bundled
with the extension; trimesh's glTF reader is given bytes, and no optional
character-set module is ever needed. A glTF file is read
without Blender, so nothing of the open .blend file is touched: every mesh
primitive of every node, placed by the scene graph's world transform, is one
surface. OFF is parsed by :mod:`.off_format` at numpy speed (trimesh's OFF
reader fails on files that mix polygon sizes). Library files then go through
the project's weld rule (:mod:`reeb_addon.core.mesh.weld`, see :mod:`.reading`);
``read_mesh_file(path, weld=True)`` applies it here too.
"""

from __future__ import annotations

import io
import os

import numpy as np

from ..core.mesh.weld import weld_coincident
from .file_problems import EnvironmentProblem, shown_name
from .obj_format import parse_obj
from .off_format import parse_off
from .ply_format import parse_ply

__all__ = ["MESH_SUFFIXES", "GLTF_SUFFIXES", "MeshFileError", "MeshFileAccessError", "read_mesh_file"]

GLTF_SUFFIXES = (".gltf", ".glb")
# trimesh imports one of these to guess the encoding of text that is not UTF-8 (optional modules).
_ENCODING_GUESSERS = ("charset_normalizer", "chardet")
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off") + GLTF_SUFFIXES


class MeshFileError(ValueError):
    """A mesh file that cannot be read; the message names the file and says why."""


class MeshFileAccessError(MeshFileError, EnvironmentProblem):
    """A mesh file that cannot be opened (missing, no permission): not a property of its content."""


def read_mesh_file(path: str, weld: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (m, 3) and triangles (F, 3) of the mesh file at ``path``; see the module docstring."""
    suffix = os.path.splitext(path)[1].lower()
    name = shown_name(path)
    if suffix not in MESH_SUFFIXES:
        raise MeshFileError(f"{name}: not a mesh file this reader knows ({', '.join(MESH_SUFFIXES)})")
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise MeshFileAccessError(f"{name}: cannot be read ({exc.strerror or exc})") from None
    if not data.strip():
        raise MeshFileError(f"{name}: the file is empty")
    try:
        vertices, triangles = _parse(data, suffix[1:], path)
    except (MeshFileError, ValueError) as exc:
        raise MeshFileError(f"{name}: {_what_is_wrong(data, suffix) or exc}") from None
    except ImportError as exc:
        if exc.name in _ENCODING_GUESSERS:   # asked for only when the bytes are not UTF-8 text: not this format
            raise MeshFileError(f"{name}: {_what_is_wrong(data, suffix) or _unreadable(suffix, exc)}") from None
        raise EnvironmentProblem(f"{name}: a module the reader needs is missing here ({exc})") from None
    except Exception as exc:  # trimesh meeting bytes it does not expect raises anything; ours, ValueError only
        if suffix[1:] in _OWN_PARSERS:
            raise                       # a bug of ours, not the file's fault (never recorded against it)
        raise MeshFileError(f"{name}: {_what_is_wrong(data, suffix) or _unreadable(suffix, exc)}") from None
    if len(triangles) == 0:
        raise MeshFileError(f"{name}: {_other_format(data, suffix) or 'holds no faces (a skeleton needs a surface)'}")
    if not np.isfinite(vertices).all():
        raise MeshFileError(f"{name}: has vertex coordinates that are not finite numbers")
    return weld_coincident(vertices, triangles) if weld else (vertices, triangles)


def _parse(data: bytes, file_type: str, path: str):
    """Vertices and triangles of one file's bytes, by its format."""
    if file_type in _OWN_PARSERS:
        return _OWN_PARSERS[file_type](data)
    import logging

    logging.getLogger("trimesh").setLevel(logging.ERROR)  # its debug chatter is not the user's business
    if file_type in ("gltf", "glb"):
        return _gltf(data, file_type, path)
    from trimesh.exchange.load import mesh_loaders

    loaded = mesh_loaders[file_type](io.BytesIO(data), file_type=file_type)
    meshes = list(loaded["geometry"].values()) if "geometry" in loaded else [loaded]
    return _concatenated([(m.get("vertices"), m.get("faces")) for m in meshes])


_OWN_PARSERS = {"off": parse_off, "obj": parse_obj, "ply": parse_ply}


def _gltf(data: bytes, file_type: str, path: str):
    """Every mesh primitive of a glTF scene, each placed by its node's world transform."""
    import trimesh

    source = io.BytesIO(data) if file_type == "glb" else path   # a .gltf may name .bin files beside it
    scene = trimesh.load_scene(source, file_type=file_type, process=False, skip_materials=True)
    parts = []
    for node in scene.graph.nodes_geometry:
        transform, geometry = scene.graph[node]
        mesh = scene.geometry.get(geometry)
        if mesh is None or not hasattr(mesh, "faces"):
            continue                  # point clouds and lines carry no surface
        v = np.asarray(mesh.vertices, dtype=np.float64)
        parts.append((v @ transform[:3, :3].T + transform[:3, 3], mesh.faces))
    return _concatenated(parts)


def _concatenated(parts):
    """One (vertices, triangles) of several (vertices, faces) pieces, checked."""
    kept, offset = [], 0
    for vertices, faces in parts:
        if faces is None or vertices is None:
            continue
        v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        f = np.asarray(faces, dtype=np.int64)
        if f.size == 0:
            continue
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError("faces that are not triangles after triangulation")
        if f.min() < 0 or f.max() >= len(v):
            raise ValueError("a face refers to a vertex the file does not have")
        kept.append((v, f + offset))
        offset += len(v)
    if not kept:
        raise MeshFileError("holds no faces (a skeleton needs a surface)")
    return np.concatenate([p[0] for p in kept]), np.concatenate([p[1] for p in kept])


def _text(data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")      # every byte is a character: names and comments survive


_SIGNATURES = ((".glb", lambda d: d[:4] == b"glTF"), (".blend", lambda d: d[:7] == b"BLENDER"),
               (".ply", lambda d: d[:4] in (b"ply\n", b"ply\r")),
               (".off", lambda d: d.lstrip()[:12].split()[:1] in ([b"OFF"], [b"NOFF"], [b"COFF"], [b"STOFF"])))


def _other_format(data: bytes, suffix: str) -> str | None:
    """'holds OFF content, not .stl' when the bytes are plainly another format than the name says."""
    for other, matches in _SIGNATURES:
        if other != suffix and matches(data[:64]):
            return (f"holds {other[1:].upper()} content, not {suffix[1:].upper()}: name it {other} "
                    "(the extension picks the reader)")
    return None


def _what_is_wrong(data: bytes, suffix: str) -> str | None:
    """What the bytes show to be wrong once the parser failed: another format's content, or an OBJ face
    that names no vertex; None when neither (the parser's own reason is given then)."""
    return _other_format(data, suffix) or _obj_face_problem(data, suffix)


def _obj_face_problem(data: bytes, suffix: str) -> str | None:
    """The first face line of an OBJ file that names no vertex of the file, as "line N: ..." (None if
    every face does). Asked only after the parser failed, whose own words ("index 8 is out of bounds
    for axis 0 with size 4") would not tell the user where to look. Lines are read as the parser reads
    them: a backslash at the end continues a line, ``#`` starts a comment; N is the line the face starts on."""
    if suffix != ".obj":
        return None
    statements = []                       # (first line number, fields) of each logical line
    start, pending = 1, ""
    for number, raw in enumerate(_text(data).replace("\r\n", "\n").split("\n"), 1):
        line = raw.split("#", 1)[0]
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            continue
        statements.append((start if pending else number, (pending + line).split()))
        pending, start = "", number + 1
    n_vertices = sum(1 for _, fields in statements if fields[:1] == ["v"])
    for number, fields in statements:
        if fields[:1] != ["f"]:
            continue
        for corner in fields[1:]:
            head = corner.split("/")[0]
            try:
                index = int(head)
            except ValueError:
                return f"line {number}: face corner {_shortened(corner)!r} does not start with a vertex number"
            if index == 0 or not -n_vertices <= index <= n_vertices:
                return (f"line {number}: a face refers to vertex {_shortened(head)}, but the file has "
                        f"{n_vertices} vertices (OBJ counts from 1, or back from -1)")
    return None


def _shortened(text: str, most: int = 24) -> str:
    return text if len(text) <= most else text[:most - 3] + "..."


def _unreadable(suffix: str, exc: Exception) -> str:
    if isinstance(exc, ImportError):
        return f"not a readable {suffix[1:].upper()} file (neither its binary form nor text)"
    return f"not a readable {suffix[1:].upper()} file ({_reason(exc)})"


def _reason(exc: Exception) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text[:160]
