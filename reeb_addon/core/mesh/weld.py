"""One geometry, one descriptor: the weld rule for every input, and the triangles in an order of the geometry's.

Formats and carriers store shared corners differently (STL never shares them;
an OBJ read with its texture coordinates, a glTF file or a Blender mesh with
split seams has a copy of a vertex on each side of a seam). Welding exact
duplicates makes the surface the same connected one whichever carried it, so
the skeleton and the descriptor depend on the geometry only.

``weld_coincident(vertices (m, 3), triangles (F, 3))`` ->
``(vertices (k, 3) float64, triangles (F, 3) int64)``, and with
``return_inverse=True`` also ``inverse (m,) int64``: the welded vertex of each
input vertex, so per-vertex results map back to the input by ``values[inverse]``.

``geometric_order(vertices (m, 3), triangles (F, 3))`` -> ``(triangles (F, 3),
order (F,))``: the triangles sorted by a hash of their corners' positions, block
by block (small cubes of the mesh's frame, taken in an order of their own hash),
each turned (cyclically, so its orientation is kept) to start at the same corner,
and ``order`` the permutation taken (``areas[order]`` follows it). Formats and
importers order faces as they like; what decimates the surface in this order (the
spectrum's proxy) then depends on the surface alone.

``position_hashes(vertices (m, 3))`` -> (m,) uint64: a 64-bit hash of each
vertex's position (its coordinates' bits), the same wherever the vertex is
listed (the weld's exact test). The triangle order hashes each vertex's position
in the mesh's own frame instead, quantised (``_frame_cells``), so a moved or scaled
copy of the mesh hashes alike (its coordinates' bits all differ) and the order
depends on neither listing order nor placement or size. ``axis_symmetric_hashes``
and ``in_canonical_axes`` make turns and mirrors of the axes (Y-up exports) alike.
"""

from __future__ import annotations

import numpy as np

__all__ = ["weld_coincident", "may_have_coincident", "geometric_order", "position_hashes",
           "axis_symmetric_hashes", "in_canonical_axes", "COARSE_CELLS", "mix_bits"]

_TURNS = np.array([[0, 1, 2], [1, 2, 0], [2, 0, 1]])


def weld_coincident(vertices: np.ndarray, triangles: np.ndarray, return_inverse: bool = False):
    """Merge vertices at exactly equal positions; see the module docstring.

    The kept vertex is the first occurrence and kept vertices stay in input
    order, so without duplicates the arrays come back unchanged (and the
    inverse is the identity).
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64) + 0.0   # -0.0 and 0.0 are one position
    if may_have_coincident(v):
        rows = v.view(np.dtype((np.void, 24))).ravel()
        _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    else:
        first = None
    if first is None or len(first) == len(v):
        out = np.asarray(vertices, dtype=np.float64), np.asarray(triangles, dtype=np.int64)
        return (*out, np.arange(len(v), dtype=np.int64)) if return_inverse else out
    order = np.argsort(first, kind="stable")
    new_id = np.empty(len(first), np.int64)
    new_id[order] = np.arange(len(first))
    to_welded = new_id[inverse.ravel()]
    out = v[first[order]], to_welded[np.asarray(triangles)]
    return (*out, to_welded) if return_inverse else out


def may_have_coincident(vertices: np.ndarray) -> bool:
    """Whether two rows of ``vertices`` (m, 3) may be at exactly one position: a sort of one 64-bit hash
    of each row's bits, several times cheaper than the weld's sort of 24-byte rows. Most meshes share
    every corner already and stop here; an equal hash (a duplicate, or rarely a collision) goes on to
    the exact weld."""
    h = position_hashes(vertices)
    h.sort()
    return bool(len(h) > 1 and (h[1:] == h[:-1]).any())


def position_hashes(vertices: np.ndarray) -> np.ndarray:
    """(m,) uint64 hash of each row of ``vertices`` (m, 3) from its coordinates' bits (-0.0 is 0.0)."""
    return _row_hashes((np.ascontiguousarray(vertices, dtype=np.float64) + 0.0).reshape(-1, 3))


# Cells of the frame hashes per radius of the mesh. A moved or scaled copy's coordinates in the frame
# differ from the original's by rounding (~1e-16 relative), which moves a value into another cell only
# within that distance of a cell's edge: at 2^24 cells about one coordinate in 10^8.
FRAME_CELLS = 2 ** 24


# Coarse cells (per radius) for what a carrier's rounding must not move: OBJ writes 6 decimals (1e-6 of a
# unit mesh), and a rounded corner that lands in another cell re-draws its triangles' samples and moves
# them in QEM's order. At 2^10 cells about 0.1-1 % of a mesh's triangles do (at 2^24 all did: fused D
# 0.04-0.06 between a scene object and its .obj, a class's spread); distinct vertices share a coarse
# cell only inside details under a thousandth of the mesh's size.
COARSE_CELLS = 2 ** 10

# Blocks of QEM's triangle order (see geometric_order), per radius: a coarse cell's index shifted down.
_BLOCK_SHIFT = np.int64(5)
BLOCK_CELLS = COARSE_CELLS >> int(_BLOCK_SHIFT)        # 32
# The top 32 bits of a triangle's sort key are its block's hash, the low 32 its own: two blocks share a
# prefix about once in 2^32 / blocks² (they interleave then, which costs locality, not correctness).
_BLOCK_KEY_BITS = 32
_BLOCK_MASK = np.uint64(((1 << _BLOCK_KEY_BITS) - 1) << (64 - _BLOCK_KEY_BITS))


def _least_corner(coarse: np.ndarray, fine_hash: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(F,) the corner of each row of ``coarse`` (F, 3) of least hash, ties (corners in one cell) by
    ``fine_hash`` (m,) of the corners ``t`` (F, 3); the fine hashes are gathered for the ties only."""
    a, b, c = coarse[:, 0], coarse[:, 1], coarse[:, 2]
    low_ab = np.minimum(a, b)
    first = np.where(c < low_ab, 2, (b < a).astype(np.int64))
    low = coarse == np.minimum(low_ab, c)[:, None]
    tie = np.flatnonzero(low.sum(axis=1) > 1)
    if len(tie):
        first[tie] = np.argmin(np.where(low[tie], fine_hash[t[tie]], np.iinfo(np.uint64).max), axis=1)
    return first


def _frame_cells(vertices: np.ndarray, *cells: int) -> list[np.ndarray]:
    """(m, 3) int64 cell of each vertex in the mesh's frame (relative to the vertices' mean, over their
    largest distance from it) for each count of ``cells`` per radius; the frame is found once."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    if len(v) == 0:
        return [np.zeros((0, 3), np.int64) for _ in cells]
    centred = v - v.mean(axis=0)
    radius = np.sqrt(np.einsum("ij,ij->i", centred, centred).max())
    ok = radius > 0 and np.isfinite(radius)
    return [np.rint(centred * (float(n) / radius if ok else 1.0)).astype(np.int64) for n in cells]


def _row_hashes(words: np.ndarray) -> np.ndarray:
    """(m,) uint64 hash of each row of ``words`` (m, 3), any 64-bit dtype (its bits are hashed)."""
    bits = words.view(np.uint64)
    h = mix_bits(bits[:, 0])
    h = mix_bits(h ^ bits[:, 1])
    return mix_bits(h ^ bits[:, 2])


def axis_symmetric_hashes(cells: np.ndarray) -> np.ndarray:
    """(m,) uint64 hash of each row of integer ``cells`` (m, 3) that no turn or mirror of the axes
    changes: a hash of its coordinates' absolute values, sorted.

    Exporters store one model Z-up or Y-up, with any forward axis: a signed permutation of the
    axes, which maps the frame's cells (centred on the vertices' mean) onto cells. Hashed so, a cell
    and its image hash alike, and what is ordered by these hashes (the lattice crossings of
    :mod:`..descriptors.surface_points`) is ordered alike in every such pose. (QEM's triangle order
    needs none of this: the proxy turns the mesh into :func:`in_canonical_axes` first, and blocks
    hashed alike under mirrors would interleave far-apart blocks.)
    """
    a = np.abs(cells)
    low, high = np.minimum(a[:, 0], a[:, 1]), np.maximum(a[:, 0], a[:, 1])
    third = a[:, 2]
    ordered = np.stack([np.minimum(low, third), np.clip(third, low, high), np.maximum(high, third)], 1)
    return _row_hashes(np.ascontiguousarray(ordered))


def in_canonical_axes(vertices: np.ndarray) -> np.ndarray:
    """``vertices`` (m, 3) with their axes permuted and mirrored into an order of the geometry's own:
    by decreasing spread about the mean, each axis pointing where its third moment is positive.

    A Y-up export is the Z-up original with its axes permuted and signed; that is exact in floating
    point, and so is this: both poses come out as the same array, so arithmetic that is not exactly
    rotation-equivariant (QEM's quadric sums run over x, y, z in order) gives the same result.
    """
    v = np.asarray(vertices, dtype=np.float64)
    if len(v) == 0:
        return v
    # Column by column (a reduction along axis 0 of an (m, 3) array is many times slower in numpy);
    # a mirrored column gives exactly the negated mean, centred values and third moment.
    spread, skew = np.empty(3), np.empty(3)
    for j in range(3):
        c = v[:, j] - v[:, j].mean()
        square = c * c
        spread[j], skew[j] = square.sum(), (square * c).sum()
    axes = np.argsort(-spread, kind="stable")
    sign = np.where(skew[axes] < 0, -1.0, 1.0)
    if (axes == np.arange(3)).all() and (sign > 0).all():
        return v.copy()
    return v[:, axes] * sign


def mix_bits(z: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser: every input bit reaches every output bit (float32 values widened to
    float64 have 29 zero low bits, which a plain multiply would keep)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def geometric_order(vertices: np.ndarray, triangles: np.ndarray, salt: int = 0):
    """Triangles in an order the geometry decides, and the permutation; see the module docstring.

    Key of a triangle: a hash of its corners' coarse hashes (their wrapping sum, which no order of
    the corners changes, in :data:`COARSE_CELLS`, so a carrier's rounding moves few triangles) and
    ``salt`` (another salt, another such order), ties by the hashes of fine frame cells (:data:`FRAME_CELLS`); each triangle is
    turned (cyclically) to start at its corner of least hash. Triangles go by block, then by key: the
    block is the cube of side 1/:data:`BLOCK_CELLS` of the mesh's radius that holds that first corner, and
    blocks go in an order of their own hash, unrelated to where they are (two blocks whose hashes share
    their top 32 bits interleave, about once in 2^32 / blocks²).

    Why hashes: QEM's passes take the triangles in this order and stop where the target count is
    reached, mid-pass. Orders that sweep across the surface (by a projection) had them collapse
    unevenly (a 20k torus's proxy 1.0-2.9 % from its full spectrum, 0.14 % in a hash order). Why blocks:
    a block's triangles share their vertices, so QEM's pass reads memory it has just read (a pure hash
    order jumps across the whole mesh at every triangle: QEM of a 50k mesh took a quarter longer in it,
    ``bench/ab_core.py --fused``); a block is smaller than a triangle of the proxy, so where the last pass
    stops is as even, at the proxy's scale, as in a pure hash order (bench/spectrum_proxy.py).
    """
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    coarse_cells, fine_cells = _frame_cells(vertices, COARSE_CELLS, FRAME_CELLS)
    fine_hash = _row_hashes(fine_cells)
    coarse = _row_hashes(coarse_cells)[t]                                          # (F, 3)
    first = _least_corner(coarse, fine_hash, t)
    salt = np.uint64(salt)
    lead = t[np.arange(len(t)), first]
    block = mix_bits(_row_hashes(coarse_cells >> _BLOCK_SHIFT)[lead] ^ salt)
    key = mix_bits((coarse[:, 0] + coarse[:, 1] + coarse[:, 2]) ^ salt)
    order = _sorted_with_ties((block & _BLOCK_MASK) | (key >> np.uint64(_BLOCK_KEY_BITS)),
                              lambda rows: fine_hash[t[rows]].sum(axis=1))
    return t.ravel()[order[:, None] * 3 + _TURNS[first[order]]], order


def _sorted_with_ties(key: np.ndarray, tie_key) -> np.ndarray:
    """(F,) the permutation sorting ``key`` (F,) uint64, equal keys by ``tie_key(rows)`` (uint64) of those
    rows, then by row: ``np.lexsort((rows, tie_key(all rows), key))``, the second key looked up only where
    the first ties (a few rows in a thousand)."""
    order = np.argsort(key)
    ordered = key[order]
    tied = np.flatnonzero(ordered[1:] == ordered[:-1])
    if len(tied):
        at = np.unique(np.r_[tied, tied + 1])          # positions in runs of equal keys, ascending
        rows = order[at]
        order[at] = rows[np.lexsort((rows, tie_key(rows), ordered[at]))]
    return order
