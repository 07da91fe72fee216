"""OFF files (OFF, NOFF, COFF and other ``*OFF`` headers) parsed at numpy speed (no bpy here).

``parse_off(data: bytes)`` -> ``(vertices (m, 3) float64, triangles (F, 3) int64)``
or ``ValueError`` with the reason. The format: a header word, the counts
``m F E`` (on the header line or the next), ``m`` vertex rows ``x y z [extra]``,
``F`` face rows ``k i_1 .. i_k [colour]``; ``#`` starts a comment. Polygons of
any size, mixed in one file, are cut into triangles that lie within them
(k - 2 each, :mod:`reeb_addon.core.mesh.polygons`: a fan when convex, ear clipping
when concave); faces of fewer than 3 corners carry no surface.

Speed (a 1M-vertex file in about a second): comments and blank lines are
removed with one regular expression each, only when the file has them; rows
of one width (the common case) go through numpy's C number reader in one
pass (``np.fromstring`` with a separator, correctly rounded, so a file written
with ``repr`` gives back the same floats), other vertex rows through its text
reader (``np.loadtxt``); face rows of mixed sizes are cut
into tokens and the integers decoded from their digits with array operations,
so no Python loop runs per row whatever the mix of polygon sizes.
"""

from __future__ import annotations

import io
import re
import warnings

import numpy as np

from ..core.mesh.polygons import triangulate_polygons

__all__ = ["parse_off", "vertex_rows", "face_rows", "integers", "BlankLines"]

_COMMENT = re.compile(rb"#[^\n]*")
_BLANK_LINE = re.compile(rb"(?m)^[ \t\r\f\v]*\n")
_MAX_DIGITS = 18          # an int64 holds every 18-digit number


def parse_off(data: bytes):
    """Vertices (m, 3) and triangles (F, 3) of an OFF file's bytes; see the module docstring."""
    if b"#" in data:
        data = _COMMENT.sub(b"", data)
    try:
        return _parse_rows(data)
    except BlankLines:
        return _parse_rows(_BLANK_LINE.sub(b"", data))


class BlankLines(Exception):
    """The rows were counted as if the file had no blank lines, and it has some."""


def _parse_rows(data: bytes):
    n_vertices, n_faces, at = _header(data)
    ends = np.flatnonzero(np.frombuffer(data, np.uint8)[at:] == 10) + at
    if data[-1:] != b"\n":
        ends = np.append(ends, len(data))
    if len(ends) < n_vertices + n_faces:
        if _BLANK_LINE.search(data, at):
            raise BlankLines
        raise ValueError(f"truncated: {n_vertices} vertices and {n_faces} faces announced, {len(ends)} rows found")
    split = int(ends[n_vertices - 1]) + 1 if n_vertices else at
    face_end = int(ends[n_vertices + n_faces - 1]) + 1 if n_faces else split
    vertices = vertex_rows(data[at:split], n_vertices)
    sizes, corners = face_rows(data[split:face_end], n_faces)
    if len(corners) and (corners.min() < 0 or corners.max() >= len(vertices)):
        raise ValueError("a face refers to a vertex the file does not have")
    return vertices, triangulate_polygons(vertices, corners, sizes)


def _header(data: bytes):
    """(vertex count, face count, offset of the first vertex row); blank lines before the counts skipped."""
    at, words = 0, []
    while len(words) < 3 and at < len(data):
        stop = data.find(b"\n", at)
        stop = len(data) if stop < 0 else stop
        words += data[at:stop].split()
        at = stop + 1
        if words and not words[0].upper().endswith(b"OFF"):
            raise ValueError("no OFF header")
    try:
        n_vertices, n_faces = int(words[1]), int(words[2])
    except (IndexError, ValueError):
        raise ValueError("no vertex and face counts after the OFF header") from None
    if n_vertices < 0 or n_faces < 0:
        raise ValueError("negative vertex or face count")
    return n_vertices, n_faces, at


def _numbers(text: bytes, dtype) -> np.ndarray | None:
    """Every whitespace-separated number of ``text`` by numpy's C reader (correctly rounded), or None
    where a token is not a number of that type (numpy warns there, and will raise)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        try:
            return np.fromstring(text, dtype=dtype, sep=" ")
        except (ValueError, DeprecationWarning):
            return None


def _rows_of_one_width(flat: np.ndarray | None, text: bytes, n: int) -> np.ndarray | None:
    """``flat`` as n rows of one width when the text's first and last rows have that many tokens."""
    if flat is None or n == 0 or flat.size % n:
        return None
    width = flat.size // n
    body = text.strip()
    first, last = body[:body.find(b"\n") % (len(body) + 1)], body[body.rfind(b"\n") + 1:]
    if body.count(b"\n") + 1 != n or len(first.split()) != width or len(last.split()) != width:
        return None
    return flat.reshape(n, width)


def vertex_rows(text: bytes, n: int, columns=(0, 1, 2)) -> np.ndarray:
    """(n, 3) float64: the ``columns`` of the n rows of numbers in ``text`` (also an ASCII PLY's vertices)."""
    if n == 0:
        return np.zeros((0, 3))
    rows = _rows_of_one_width(_numbers(text, np.float64), text, n)     # the common case, in one C pass
    if rows is not None and rows.shape[1] > max(columns):
        return np.ascontiguousarray(rows[:, list(columns)])
    try:
        v = np.loadtxt(io.BytesIO(text), dtype=np.float64, usecols=tuple(columns), ndmin=2, comments=None)
    except ValueError as exc:
        raise ValueError(f"a vertex row is not three numbers ({str(exc).splitlines()[0][:120]})") from None
    if v.shape != (n, 3):
        raise BlankLines        # loadtxt skips blank rows: the counted rows held some
    return v


def face_rows(text: bytes, n: int):
    """(per-face corner count k (n,), flat corner indices (sum k,)) of n rows ``k i_1 .. i_k [more]`` (an
    OFF's faces, an ASCII PLY's): rows of one size by numpy's C number
    reader alone, any other mix by tokens (with the numbers from that reader where all are integers)."""
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    flat = _numbers(text, np.int64)
    rows = _rows_of_one_width(flat, text, n)
    if rows is not None:
        k = rows[:, 0]
        if (k == k[0]).all() and 0 <= k[0] < rows.shape[1]:
            return k, rows[:, 1:1 + int(k[0])].ravel()
    return _mixed_face_rows(text, n, flat)


def _mixed_face_rows(text: bytes, n: int, flat: np.ndarray | None):
    """:func:`face_rows` for any mix of polygon sizes and trailing values: the tokens of every row at once.

    ``flat``: every token as an integer, when all are (else None: colours; the counts and indices are
    then decoded from their digits)."""
    buf = np.frombuffer(text, np.uint8)
    if flat is not None:
        k = _leading_counts(buf, n)
        if k is not None and (k >= 0).all() and int((k + 1).sum()) == len(flat):   # corners only, no extras
            first = np.cumsum(k + 1) - (k + 1)
            within = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
            return k, flat[np.repeat(first + 1, k) + within]
    space = buf <= 32
    starts = np.flatnonzero(~space & np.concatenate(([True], space[:-1])))
    stops = np.flatnonzero(~space & np.concatenate((space[1:], [True]))) + 1
    row = np.searchsorted(np.flatnonzero(buf == 10), starts)
    per_row = np.bincount(row, minlength=n)
    first = np.concatenate(([0], np.cumsum(per_row)[:-1]))
    if len(per_row) > n or (per_row == 0).any():
        raise BlankLines
    if flat is not None and len(flat) != len(starts):
        flat = None
    token = (lambda at: flat[at]) if flat is not None else (lambda at: integers(buf, starts[at], stops[at]))
    k = token(first)
    if (k < 0).any():
        raise ValueError("a face with a negative corner count")
    if (per_row < k + 1).any():
        raise ValueError(f"a face of {int(k[np.argmax(per_row < k + 1)])} corners lists fewer indices")
    # Token positions of every face's corners: first + 1 .. first + k, for all faces at once.
    within = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
    return k, token(np.repeat(first + 1, k) + within)


def _leading_counts(buf: np.ndarray, n: int, widest: int = 4) -> np.ndarray | None:
    """The first number of each of the n rows (a face's corner count), read where each row starts:
    one pass for the row starts, then a few digits; None when a row does not start with a short number."""
    starts = np.concatenate(([0], np.flatnonzero(buf == 10)[:n - 1] + 1))
    if len(starts) != n or starts[-1] >= len(buf):
        return None
    padded = np.concatenate((buf, np.full(widest + 1, 32, np.uint8)))
    stops = np.full(n, -1, np.int64)
    for j in range(1, widest + 1):
        ends_here = (stops < 0) & (padded[starts + j] <= 32)
        stops[ends_here] = starts[ends_here] + j
    if (stops < 0).any():
        return None
    try:
        return integers(padded, starts, stops)
    except ValueError:
        return None


def integers(buf: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """The decimal integers at buf[starts[i]:stops[i]] (an optional leading '-'), decoded from their digits."""
    if len(starts) == 0:
        return np.zeros(0, np.int64)
    negative = buf[starts] == ord("-")
    starts = starts + negative
    width = stops - starts
    if width.min() < 1 or width.max() > _MAX_DIGITS:
        raise ValueError("a face index that is not a whole number")
    w = int(width.max())
    # Digit by digit from the left, for every token at once (tokens are right-aligned: w - width leading zeros).
    value = np.zeros(len(starts), np.int64)
    for j in range(w):
        pos = stops - w + j
        inside = pos >= starts
        digit = buf[np.where(inside, pos, 0)].astype(np.int64) - ord("0")
        if ((inside & ((digit < 0) | (digit > 9)))).any():
            raise ValueError("a face index that is not a whole number")
        value = value * 10 + np.where(inside, digit, 0)
    return np.where(negative, -value, value)
