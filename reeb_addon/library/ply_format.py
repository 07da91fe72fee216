"""PLY files (ASCII, binary little- and big-endian) parsed at numpy speed, polygons of any size (no bpy here).

``parse_ply(data: bytes)`` -> ``(vertices (m, 3) float64, triangles (F, 3) int64)``
or ``ValueError`` with the reason. The header names the elements in file order,
each with its count and properties (scalars ``property float x``, lists
``property list uchar uint vertex_indices``). Read: the ``vertex`` element's
``x y z`` among any other properties (normals, uv, colours), and the ``face``
element's ``vertex_indices`` (or ``vertex_index``) list among any others; other
elements are passed over. Each face is a polygon of any size, mixed in one file
(Blender writes its quads and n-gons as they are), cut into triangles that lie
within it (:func:`reeb_addon.core.mesh.polygons.triangulate_polygons`).

Binary: an element of scalars is one numpy structured array (its records are of
one size). An element with lists has records of varying size; their boundaries
are found by walking runs of records with equal list lengths: the records from
the current one on are viewed at the current one's size (a strided view, no copy)
and their counts compared with its counts, in windows that double while the run
lasts; a stretch of short runs (sizes alternating) is stepped record by record
for a while, reading only the counts. The lists are then taken with one gather.
ASCII: one record a line, read by the OFF reader's row functions
(:mod:`.off_format`). Nothing is evaluated; a file shorter than its header says
is reported as truncated.
"""

from __future__ import annotations

import struct

import numpy as np

from ..core.mesh.polygons import triangulate_polygons
from .off_format import BlankLines, face_rows, vertex_rows

__all__ = ["parse_ply"]

_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
          "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
          "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
_FACE_LISTS = ("vertex_indices", "vertex_index")
_WINDOW = 64          # records compared at once at the start of a run
_STEPPED = 256        # records stepped one by one after a short run


class _Element:
    def __init__(self, name: str, count: int):
        self.name, self.count = name, count
        self.properties: list = []       # (name, dtype) for scalars, (name, count dtype, item dtype) for lists

    @property
    def has_lists(self) -> bool:
        return any(len(p) == 3 for p in self.properties)


def parse_ply(data: bytes):
    """Vertices (m, 3) and triangles (F, 3) of a PLY file's bytes; see the module docstring."""
    encoding, elements, at = _header(data)
    vertices = sizes = corners = None
    if encoding == "ascii":
        vertices, sizes, corners = _ascii(data, at, elements)
    else:
        order = "<" if encoding == "binary_little_endian" else ">"
        for element in elements:
            if element.name == "vertex":
                vertices, at = _binary_vertices(data, at, element, order)
            elif element.name == "face":
                sizes, corners, at = _binary_lists(data, at, element, order, _face_list(element), keep=True)
            elif element.has_lists:
                at = _binary_lists(data, at, element, order, None, keep=False)[2]
            else:
                at += _scalar_dtype(element, order).itemsize * element.count
    if vertices is None:
        raise ValueError("no vertex element in the header")
    if sizes is None or len(sizes) == 0:
        return vertices, np.zeros((0, 3), np.int64)
    if len(corners) and (corners.min() < 0 or corners.max() >= len(vertices)):
        raise ValueError("a face refers to a vertex the file does not have")
    return vertices, triangulate_polygons(vertices, corners, sizes)


def _header(data: bytes):
    """(format, [elements], offset of the body)."""
    if data[:3] != b"ply" or data[3:4] not in (b"\n", b"\r"):
        raise ValueError("no PLY header (a PLY file starts with the line 'ply')")
    end = data.find(b"end_header")
    if end < 0:
        raise ValueError("the header has no end_header line")
    stop = data.find(b"\n", end)
    if stop < 0:
        raise ValueError("truncated after the header")
    lines = data[:end].decode("latin-1").splitlines()[1:]
    encoding, elements = None, []
    for line in lines:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        try:
            if words[0] == "format":
                encoding = words[1]
            elif words[0] == "element":
                elements.append(_Element(words[1], int(words[2])))
            elif words[0] == "property" and words[1] == "list":
                elements[-1].properties.append((words[4], np.dtype(_TYPES[words[2]]), np.dtype(_TYPES[words[3]])))
            elif words[0] == "property":
                elements[-1].properties.append((words[2], np.dtype(_TYPES[words[1]])))
        except (IndexError, KeyError, ValueError):
            raise ValueError(f"a header line PLY does not define: {line.strip()[:80]!r}") from None
    if encoding not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise ValueError(f"unknown PLY format {encoding!r}")
    if any(e.count < 0 for e in elements):
        raise ValueError("a negative element count in the header")
    return encoding, elements, stop + 1


def _face_list(element: _Element) -> int:
    """Position of the face element's list of vertex indices among its properties."""
    for i, prop in enumerate(element.properties):
        if len(prop) == 3 and prop[0] in _FACE_LISTS:
            return i
    raise ValueError("the face element has no vertex_indices list")


def _xyz(element: _Element):
    names = [p[0] for p in element.properties]
    try:
        return [names.index(c) for c in "xyz"]
    except ValueError:
        raise ValueError("the vertex element has no x, y and z") from None


def _scalar_dtype(element: _Element, order: str) -> np.dtype:
    if element.has_lists:
        raise ValueError(f"element {element.name!r} holds lists where only numbers were expected")
    return np.dtype([(f"p{i}", p[1].newbyteorder(order)) for i, p in enumerate(element.properties)])


def _binary_vertices(data: bytes, at: int, element: _Element, order: str):
    columns = _xyz(element)
    dtype = _scalar_dtype(element, order)
    size = dtype.itemsize * element.count
    if at + size > len(data):
        raise ValueError(f"truncated: {element.count} vertices announced, {max(0, len(data) - at) // dtype.itemsize} "
                         "in the file")
    rows = np.frombuffer(data, dtype, element.count, at)
    vertices = np.stack([rows[f"p{c}"].astype(np.float64) for c in columns], axis=1)
    return vertices, at + size


def _binary_lists(data: bytes, at: int, element: _Element, order: str, wanted: int | None, keep: bool):
    """(sizes (n,), flat items (sum,) of list ``wanted``, offset after the element), records of varying size."""
    props = [(p[0], p[1].newbyteorder(order)) if len(p) == 2 else
             (p[0], p[1].newbyteorder(order), p[2].newbyteorder(order)) for p in element.properties]
    n = element.count
    buf = np.frombuffer(data, np.uint8)
    one = _one_layout(data, buf, at, n, props, wanted)
    if one is not None:                                 # every record like the first: one strided view
        return one
    starts, counts = _record_starts(data, buf, at, n, props)       # counts: (n, number of lists)
    list_slots = [i for i, p in enumerate(props) if len(p) == 3]
    if not keep:
        return None, None, _end(starts, counts, props, n, at)
    column = list_slots.index(wanted)
    # Byte offset of the wanted list's count field within each record.
    offset = np.zeros(n, np.int64)
    seen = 0
    for i, p in enumerate(props[:wanted]):
        if len(p) == 2:
            offset += p[1].itemsize
        else:
            offset += p[1].itemsize + counts[:, seen] * p[2].itemsize
            seen += 1
    sizes = counts[:, column].astype(np.int64)
    count_type, item = props[wanted][1], props[wanted][2]
    first = starts + offset + count_type.itemsize        # each record's first item
    ends = np.cumsum(sizes)
    corners = np.empty(int(ends[-1]) if n else 0, item.newbyteorder("="))
    # Runs of records of one layout (all of them, in most files) are strided views; the rest one gather.
    change = np.flatnonzero(np.any(counts[1:] != counts[:-1], axis=1)) + 1
    bounds = np.concatenate(([0], change, [n]))
    long_runs = np.flatnonzero(np.diff(bounds) >= _WINDOW)
    gathered = np.ones(n, bool)
    for a, b in zip(bounds[long_runs].tolist(), bounds[long_runs + 1].tolist()):
        k = int(sizes[a])
        stride = int(starts[a + 1] - starts[a]) if b - a > 1 else 1
        view = np.ndarray((b - a, k), item, buf, int(first[a]), (stride, item.itemsize))
        corners[ends[a] - k:ends[b - 1]] = view.reshape(-1)
        gathered[a:b] = False
    if gathered.any():
        k = sizes[gathered]
        within = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
        byte = np.repeat(first[gathered], k) + within * item.itemsize
        values = buf[byte[:, None] + np.arange(item.itemsize)].ravel().view(item)
        corners[np.repeat(ends[gathered] - k, k) + within] = values
    return sizes, corners.astype(np.int64), _end(starts, counts, props, n, at)


def _one_layout(data, buf, at, n, props, wanted):
    """(sizes, items of list ``wanted``, end) when all n records have the first one's list lengths, else None."""
    if n == 0 or at >= len(data):
        return None
    try:
        k, size = _counts_at(data, at, props)
    except _Truncated:
        return None
    if size == 0 or at + n * size > len(data):
        return None
    where, j, item_at = 0, 0, None
    for i, prop in enumerate(props):
        if len(prop) == 3:
            if not (np.ndarray((n,), prop[1], buf, at + where, (size,)) == k[j]).all():
                return None
            if i == wanted:
                item_at = where + prop[1].itemsize
            where += prop[1].itemsize + k[j] * prop[2].itemsize
            j += 1
        else:
            where += prop[1].itemsize
    if wanted is None:
        return None, None, at + n * size
    item = props[wanted][2]
    width = k[[i for i, p in enumerate(props) if len(p) == 3].index(wanted)]
    view = np.ndarray((n, width), item, buf, at + item_at, (size, item.itemsize))
    return np.full(n, width, np.int64), view.astype(np.int64).ravel(), at + n * size


def _end(starts, counts, props, n, at) -> int:
    if n == 0:
        return at
    return int(starts[-1]) + _record_size(props, counts[-1].tolist())


def _record_size(props, list_counts) -> int:
    size, k = 0, iter(list_counts)
    for p in props:
        size += p[1].itemsize if len(p) == 2 else p[1].itemsize + next(k) * p[2].itemsize
    return size


def _counts_at(data: bytes, p: int, props) -> tuple[list, int]:
    """The list counts of the record at byte ``p`` and its size (read with struct: one record)."""
    counts, size = [], 0
    for prop in props:
        if len(prop) == 2:
            size += prop[1].itemsize
            continue
        c = prop[1]
        if p + size + c.itemsize > len(data):
            raise _Truncated
        k = struct.unpack_from(c.byteorder.replace("|", "=") + c.char, data, p + size)[0] if c.itemsize > 1 \
            else data[p + size] if c.kind == "u" else struct.unpack_from("b", data, p + size)[0]
        if k < 0:
            raise ValueError("a list with a negative length")
        counts.append(k)
        size += c.itemsize + k * prop[2].itemsize
    return counts, size


class _Truncated(Exception):
    pass


def _record_starts(data: bytes, buf: np.ndarray, at: int, n: int, props):
    """(starts (n,) int64, list counts (n, lists) int64) of n records of varying size from byte ``at``."""
    n_lists = sum(1 for p in props if len(p) == 3)
    starts = np.empty(n, np.int64)
    counts = np.empty((n, n_lists), np.int64)
    i, p, window = 0, at, _WINDOW
    try:
        while i < n:
            k, size = _counts_at(data, p, props)
            fits = (len(data) - p) // size if size else n - i
            w = min(window, n - i, fits)
            if w < 1:
                raise _Truncated
            same = np.ones(w, bool)
            where, j = 0, 0
            for prop in props:                              # every count field, at this record's layout
                if len(prop) == 3:
                    same &= np.ndarray((w,), prop[1], buf, p + where, (size,)) == k[j]
                    where += prop[1].itemsize + k[j] * prop[2].itemsize
                    j += 1
                else:
                    where += prop[1].itemsize
            run = w if same.all() else int(np.argmin(same))
            starts[i:i + run] = p + size * np.arange(run)
            counts[i:i + run] = k
            i, p = i + run, p + size * run
            if run == w:
                window = min(window * 2, 1 << 20)
                continue
            window = _WINDOW
            if run < 8:                                    # sizes alternate: step a stretch one by one
                stop = min(n, i + _STEPPED)
                step_starts, step_counts = [], []
                while i < stop:
                    k, size = _counts_at(data, p, props)
                    step_starts.append(p)
                    step_counts.append(k)
                    i, p = i + 1, p + size
                starts[i - len(step_starts):i] = step_starts
                counts[i - len(step_counts):i] = step_counts
        if n and p > len(data):
            i -= 1
            raise _Truncated
    except _Truncated:
        raise ValueError(f"truncated: {n} records announced, the file ends within record {i + 1}") from None
    return starts, counts


def _ascii(data: bytes, at: int, elements):
    """Vertices and the face lists of an ASCII body: one record a line, element after element."""
    buf = np.frombuffer(data, np.uint8)
    ends = np.flatnonzero(buf[at:] == 10) + at
    if data[-1:] != b"\n":
        ends = np.append(ends, len(data))
    vertices = sizes = corners = None
    line = 0
    for element in elements:
        if element.count == 0:
            continue
        if line + element.count > len(ends):
            raise ValueError(f"truncated: {element.count} {element.name} rows announced, "
                             f"{max(0, len(ends) - line)} in the file")
        begin = int(ends[line - 1]) + 1 if line else at
        text = data[begin:int(ends[line + element.count - 1]) + 1]
        try:
            if element.name == "vertex":
                vertices = vertex_rows(text, element.count, _xyz(element))
            elif element.name == "face":
                if _face_list(element) != 0:
                    raise ValueError("the face element's vertex_indices are not its first property")
                sizes, corners = face_rows(text, element.count)
        except BlankLines:
            raise ValueError(f"blank lines among the {element.name} rows") from None
        except ValueError as exc:
            if data[-1:] != b"\n" and int(ends[line + element.count - 1]) == len(data):
                raise ValueError(f"truncated: the file ends within its last {element.name} row ({exc})") from None
            raise
        line += element.count
    return vertices, sizes, corners
