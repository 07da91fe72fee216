"""OBJ files parsed at numpy speed, their polygons as the file lists them (no bpy here).

``parse_obj(data: bytes)`` -> ``(vertices (m, 3) float64, triangles (F, 3) int64)``
or ``ValueError`` with the reason. Only the statements that carry the surface are
read: ``v x y z [w | r g b]`` and ``f v1[/vt[/vn]] v2 ...`` (indices from 1, or back
from -1 for the vertices listed so far); texture coordinates, normals, groups,
objects, materials, smoothing groups, lines and points are passed over, so the
vertices are the file's own (not split by texture coordinate), every object of
the file is one surface, and nothing of the file is evaluated. ``#`` starts a
comment; a backslash at the end of a line continues it. Each face is a polygon
of any size, cut into triangles that lie within it
(:func:`reeb_addon.core.mesh.polygons.triangulate_polygons`: Blender writes its
quads and n-gons as they are, concave ones included).

Speed: the lines are classified from their first two bytes; the vertex rows are
read in one pass of numpy's C number reader over their bytes (gathered a block of
consecutive lines at a time), each face corner's vertex number is decoded from its
digits up to its first ``/`` with array operations (:func:`.off_format.integers`),
and the corner count of each face is its token count (checked against 3 with one
comparison per corner, counted otherwise). No Python loop runs per line.
"""

from __future__ import annotations

import re
import warnings

import numpy as np

from ..core.mesh.polygons import triangulate_polygons
from .off_format import integers

__all__ = ["parse_obj"]

_COMMENT = re.compile(rb"#[^\n]*")
_CONTINUED = re.compile(rb"\\[ \t]*\r?\n")
_INDENT = re.compile(rb"(?m)^[ \t]+")
_SPACE = np.zeros(256, bool)
_SPACE[[9, 10, 11, 12, 13, 32]] = True
_DELIMITER = _SPACE.copy()
_DELIMITER[ord("/")] = True


def parse_obj(data: bytes):
    """Vertices (m, 3) and triangles (F, 3) of an OBJ file's bytes; see the module docstring."""
    if b"#" in data:
        data = _COMMENT.sub(b"", data)
    if b"\\" in data:
        data = _CONTINUED.sub(b" ", data)
    if b"\n " in data or b"\n\t" in data or data[:1] in (b" ", b"\t"):
        data = _INDENT.sub(b"", data)
    buf = np.frombuffer(data + b"\n", np.uint8)
    ends = np.flatnonzero(buf == 10)
    starts = np.concatenate(([0], ends[:-1] + 1))
    first = buf[starts]
    second = buf[np.minimum(starts + 1, len(buf) - 1)]
    separated = _SPACE[second] & (second != 10)
    is_vertex = (first == ord("v")) & separated
    is_face = (first == ord("f")) & separated
    vertices = _vertex_rows(buf, starts[is_vertex], ends[is_vertex])
    sizes, corners = _face_rows(buf, starts[is_face], ends[is_face])
    if len(corners) and (corners == 0).any():
        raise ValueError("a face refers to vertex 0 (OBJ counts from 1)")
    if len(corners) and corners.min() < 0:
        # Relative indices: -1 is the last vertex listed before the face's line.
        listed = np.cumsum(is_vertex)[is_face]
        corners = np.where(corners < 0, np.repeat(listed, sizes) + corners, corners - 1)
    else:
        corners = corners - 1
    if len(corners) and (corners.min() < 0 or corners.max() >= len(vertices)):
        raise ValueError("a face refers to a vertex the file does not have")
    return vertices, triangulate_polygons(vertices, corners, sizes)


def _gathered(buf: np.ndarray, starts: np.ndarray, stops: np.ndarray):
    """The lines buf[starts[i]:stops[i] + 1] (each up to its newline at ``stops[i]``) as one array, with
    each line's first byte (its keyword, ``v`` or ``f``) blanked, and the (n,) positions of their newlines
    in it. Lines of one kind come in blocks (all vertices, then all faces of an object): one slice per
    block of consecutive lines; lines scattered one by one are taken by an index of their bytes."""
    lengths = stops - starts + 1
    ends = np.cumsum(lengths) - 1
    block = np.flatnonzero(np.concatenate(([True], starts[1:] != stops[:-1] + 1)))
    if len(block) <= 4096:
        last = np.concatenate((block[1:], [len(starts)])) - 1
        text = np.concatenate([buf[a:b + 1] for a, b in zip(starts[block].tolist(), stops[last].tolist())])
    else:
        text = buf[np.repeat(starts - (ends - lengths + 1), lengths) + np.arange(int(lengths.sum()))]
    text[ends - lengths + 1] = 32
    return text, ends


def _token_starts(text: np.ndarray) -> np.ndarray:
    """Positions of the whitespace-separated tokens of ``text`` (which starts with whitespace)."""
    space = _SPACE[text]
    return np.flatnonzero(space[:-1] & ~space[1:]) + 1


def _per_line(tokens: np.ndarray, ends: np.ndarray, width: int) -> np.ndarray:
    """Tokens on each line (newlines at ``ends``): checked to be ``width`` each when their number says so
    (one comparison per token), else counted."""
    n = len(ends)
    if len(tokens) == width * n:
        line = np.repeat(np.arange(n), width)
        begins = np.concatenate(([0], ends[:-1] + 1))
        if ((tokens >= begins[line]) & (tokens < ends[line])).all():
            return np.full(n, width, np.int64)
    return np.bincount(np.searchsorted(ends, tokens), minlength=n)[:n]


def _vertex_rows(buf, starts, stops) -> np.ndarray:
    n = len(starts)
    if n == 0:
        return np.zeros((0, 3))
    text, ends = _gathered(buf, starts, stops)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        try:
            flat = np.fromstring(text.tobytes(), dtype=np.float64, sep=" ")
        except (ValueError, DeprecationWarning):
            raise ValueError("a vertex row holds something that is not a number") from None
    counts = _per_line(_token_starts(text), ends, 3)
    if len(flat) != counts.sum() or counts.min() < 3:
        raise ValueError("a vertex row is not three numbers")
    if len(flat) == 3 * n:
        return flat.reshape(n, 3)
    return flat[(np.cumsum(counts) - counts)[:, None] + np.arange(3)]


def _face_rows(buf, starts, stops):
    """(corner count per face (F,), each corner's vertex number as written (sum,)): the number before a
    corner's first '/', decoded from its digits."""
    n = len(starts)
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    text, ends = _gathered(buf, starts, stops)
    tokens = _token_starts(text)
    corners = None if (text == ord("/")).any() else _whole_numbers(text)
    if corners is None or len(corners) != len(tokens):
        delimiters = np.flatnonzero(_DELIMITER[text])
        try:
            corners = integers(text, tokens, delimiters[np.searchsorted(delimiters, tokens)])
        except ValueError:
            raise ValueError("a face corner does not start with a vertex number") from None
    return _per_line(tokens, ends, 3), corners


def _whole_numbers(text: np.ndarray) -> np.ndarray | None:
    """Every token of ``text`` as an integer by numpy's C reader, or None where one is not."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        try:
            return np.fromstring(text.tobytes(), dtype=np.int64, sep=" ")
        except (ValueError, DeprecationWarning):
            return None
