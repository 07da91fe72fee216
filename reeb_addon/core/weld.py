"""One weld rule for every input: vertices at exactly the same position are one vertex.

Formats and carriers store shared corners differently (STL never shares them;
an OBJ read with its texture coordinates, a glTF file or a Blender mesh with
split seams has a copy of a vertex on each side of a seam). Welding exact
duplicates makes the surface the same connected one whichever carried it, so
the skeleton and the descriptor depend on the geometry only.

``weld_coincident(vertices (m, 3), triangles (F, 3))`` ->
``(vertices (k, 3) float64, triangles (F, 3) int64)``, and with
``return_inverse=True`` also ``inverse (m,) int64``: the welded vertex of each
input vertex, so per-vertex results map back to the input by ``values[inverse]``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["weld_coincident"]


def weld_coincident(vertices: np.ndarray, triangles: np.ndarray, return_inverse: bool = False):
    """Merge vertices at exactly equal positions; see the module docstring.

    The kept vertex is the first occurrence and kept vertices stay in input
    order, so without duplicates the arrays come back unchanged (and the
    inverse is the identity).
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64) + 0.0   # -0.0 and 0.0 are one position
    rows = v.view(np.dtype((np.void, 24))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    if len(first) == len(v):
        out = np.asarray(vertices, dtype=np.float64), np.asarray(triangles, dtype=np.int64)
        return (*out, np.arange(len(v), dtype=np.int64)) if return_inverse else out
    order = np.argsort(first, kind="stable")
    new_id = np.empty(len(first), np.int64)
    new_id[order] = np.arange(len(first))
    to_welded = new_id[inverse.ravel()]
    out = v[first[order]], to_welded[np.asarray(triangles)]
    return (*out, to_welded) if return_inverse else out
