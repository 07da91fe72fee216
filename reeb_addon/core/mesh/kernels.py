"""The tuned part of the core: the few kernels whose speed decides the skeleton's, behind names
that say what they compute.

Everything here gives the same result as the plain numpy/scipy one-liner its
docstring names; what differs is memory traffic and the GIL. The private scipy
entry points (``coo_tocsr``, the undirected traversal) are used only here,
each with a fallback to the public API should a scipy move them.

* :func:`grouped` - stable counting sort (a CSR index), O(e + groups);
* :func:`weak_components` - connected components of an edge list, directions ignored;
* :func:`triangle_areas` - areas of triangles, a cache-sized block at a time;
* :func:`in_local_order` - triangles reordered by vertex block when their order jumps around;
* :func:`flat_ranges` - the integer ranges [s, s + c) flattened;
* :func:`corners_apart` - per integer vertex field, which triangles' corners differ in it (a bit set);
* :func:`rows_by_count` - per-entry row blocks grouped by their count, as views where the layout allows;
* :func:`shifted_inverse` - x -> (L - σM)⁻¹ x for shift-invert Lanczos, from one symmetric sparse LU;
  :func:`scaled_shifted_inverse` - the same for the standard problem M^-½ L M^-½ of a diagonal M.
* :func:`l1_to_row`, :func:`l2_to_row` - L1 / L2 distance of every row to one row, a cache-sized block at a time.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import LinearOperator, splu

try:  # scipy's own traversal, without the float64 copy and transpose of the public wrapper
    from scipy.sparse._sparsetools import coo_tocsr as _coo_tocsr
    from scipy.sparse.csgraph._traversal import _connected_components_undirected
except ImportError:  # pragma: no cover - a scipy that moved them; the public path is used
    _coo_tocsr = _connected_components_undirected = None

from .threads import in_background

__all__ = ["grouped", "weak_components", "triangle_areas", "in_local_order", "flat_ranges", "corners_apart",
           "rows_by_count", "shifted_inverse", "scaled_shifted_inverse", "l1_to_row", "l2_to_row"]

# Edges per CSR index from which the two counting sorts run side by side (below, a thread's
# start and its GIL hand-overs cost more than it saves).
_PARALLEL_EDGES = 1 << 18
# Triangle reordering (see in_local_order): vertices per block, the least triangle count worth it,
# and the share of consecutive triangles jumping between blocks above which it pays.
_LOCAL_BLOCK_BITS = 10
_LOCAL_MIN_TRIANGLES = 1 << 17
_LOCAL_MAX_JUMPS = 0.4
# Bits per field where corners_apart packs three integer fields into one 32-bit word.
_PACKED_BITS = 10


def grouped(keys: np.ndarray, n_groups: int, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stable counting sort: (indptr (n_groups + 1,), ``values`` in order of ``keys``), int32.

    keys, values : (e,) int32, keys in [0, n_groups). Group g is
    ``values[indptr[g]:indptr[g + 1]]`` - a CSR index when the values are column numbers.
    One O(e + n_groups) pass (scipy's ``coo_tocsr``, which frees the GIL), no comparison sort;
    the same as ``values[np.argsort(keys, kind="stable")]``.
    """
    e = len(keys)
    if _coo_tocsr is None:  # see the import
        indptr = np.concatenate([[0], np.cumsum(np.bincount(keys, minlength=n_groups))]).astype(np.int32)
        return indptr, values[np.argsort(keys, kind="stable")].astype(np.int32)
    indptr = np.empty(n_groups + 1, np.int32)
    out = np.empty(e, np.int32)
    # coo_tocsr also moves a data array; int8 keeps that traffic small.
    _coo_tocsr(n_groups, n_groups, e, keys, values, np.zeros(e, np.int8), indptr, out, np.empty(e, np.int8))
    return indptr, out


def weak_components(n: int, rows: np.ndarray, cols: np.ndarray, *, returns: bool = False,
                    also: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[int, np.ndarray]:
    """Connected components of the graph on ``n`` nodes with edges ``rows[i] -> cols[i]``, directions ignored.

    rows, cols : (e,) int node indices. Returns (count, (n,) int32 labels), as
    ``connected_components(csr_matrix(...), connection="weak")`` would.
    ``returns=True`` promises that every edge u -> v has a path back from v to
    u (each edge lies on a directed cycle or comes with its reverse); reaching
    is then symmetric, so the components are the sets reached along the edges
    as given, and one CSR index suffices. ``also`` is a second (rows, cols)
    edge list (under the same promise, which then holds for the union); the
    traversal walks two CSR indices, so it needs no concatenation.

    Builds the CSR index arrays with one counting sort each (side by side on two
    threads when both lists are long: the sort frees the GIL) and runs scipy's
    undirected traversal on them directly: about half the time of the public
    call on a mesh, which converts the data to float64 and transposes the matrix first.
    """
    if also is not None and (not returns or _connected_components_undirected is None):
        rows, cols, also = np.concatenate([rows, also[0]]), np.concatenate([cols, also[1]]), None
    e = len(rows)
    if _connected_components_undirected is None or n >= 2**31 - 1 or e >= 2**31 - 1:
        g = sp.csr_matrix((np.ones(e, np.int8), (rows, cols)), shape=(n, n))
        count, labels = connected_components(g, directed=True, connection="weak")
        return int(count), labels.astype(np.int32, copy=False)
    if returns:
        pairs = [(rows, cols), also if also is not None else (rows[:0], cols[:0])]
    else:
        pairs = [(rows, cols), (cols, rows)]
    pairs = [(np.ascontiguousarray(a, dtype=np.int32), np.ascontiguousarray(b, dtype=np.int32)) for a, b in pairs]
    if min(len(a) for a, _ in pairs) >= _PARALLEL_EDGES:
        first = in_background(grouped, pairs[0][0], n, pairs[0][1])  # the counting sort frees the GIL
        second = grouped(pairs[1][0], n, pairs[1][1])
        first = first.result()
    else:
        first, second = (grouped(a, n, b) for a, b in pairs)
    labels = np.empty(n, np.int32)
    count = _connected_components_undirected(first[1], first[0], second[1], second[0], labels)
    return int(count), labels


def triangle_areas(v: np.ndarray, tri: np.ndarray, out: np.ndarray | None = None, block: int = 1 << 14) -> np.ndarray:
    """(F,) areas of the triangles ``tri`` (F, 3) of ``v`` (m, 3), a cache-sized block at a time.

    The same as ``0.5 * norm(cross(v[t1] - v[t0], v[t2] - v[t0]))``, with the
    cross product written out in place so no (F, 3) temporary is made.
    """
    if out is None:
        out = np.empty(len(tri))
    for s in range(0, len(tri), block):
        corner = tri[s:s + block].T.astype(np.intp)
        p0 = np.take(v, corner[0], axis=0)
        u = np.take(v, corner[1], axis=0)
        w = np.take(v, corner[2], axis=0)
        u -= p0
        w -= p0
        ux, uy, uz = u.T
        wx, wy, wz = w.T
        cx = uy * wz
        cx -= uz * wy
        cy = uz * wx
        cy -= ux * wz
        cz = ux * wy
        cz -= uy * wx
        cx *= cx
        cy *= cy
        cz *= cz
        cx += cy
        cx += cz
        np.sqrt(cx, out=out[s:s + block])
    out *= 0.5
    return out


def in_local_order(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """(``tri`` with its rows in order of first corner // 1024 (stable), that order (F,) int32)
    when its order jumps around; ``(tri, None)`` when it does not.

    Triangles listed in an order unrelated to their vertices' (common in real files: 20-94 % of the
    consecutive triangles of the CGAL demo meshes jump between blocks of 1/128 of their vertices)
    make every per-triangle gather and the CSR's counting sort miss cache; one counting sort by
    block puts them near each other. It pays only on badly ordered meshes: at 1M, with the
    reordering on the second thread, -7 % on a shuffled torus (100 % jumps), even at 36 % jumps,
    +5-15 % at 3-10 % (the genus-2 bench mesh, a torus with 5 % of its triangles moved). Meshes
    under 40 % jumps in three sampled runs of 32k triangles are returned as they are. The
    skeleton has no per-triangle output, so the order is invisible outside.
    """
    n = len(tri)
    if n < _LOCAL_MIN_TRIANGLES:
        return tri, None
    run = 1 << 15
    jumps = sum(np.count_nonzero(np.diff(tri[s:s + run, 0] >> _LOCAL_BLOCK_BITS))
                for s in (0, (n - run) // 2, n - run)) / (3 * run)
    if jumps < _LOCAL_MAX_JUMPS:
        return tri, None
    key = (tri[:, 0] >> _LOCAL_BLOCK_BITS).astype(np.int32)
    _, order = grouped(key, int(key.max()) + 1, np.arange(n, dtype=np.int32))
    return np.take(tri, order, axis=0), order


def flat_ranges(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The integer ranges [s, s + c) flattened: (owner index, value) per element, (Σ counts,) each."""
    counts = counts.astype(np.int64)
    owner = np.repeat(np.arange(len(counts)), counts)
    first = np.cumsum(counts) - counts
    value = starts.astype(np.int64)[owner] + (np.arange(int(counts.sum())) - first[owner])
    return owner, value


def corners_apart(fields, corners) -> np.ndarray:
    """(F,) uint8 bit set: bit i where a triangle's corners do not all share the value of integer
    vertex field i (three (m,) int32 arrays; ``corners`` the triangles' three corner columns, (F,)
    each), i.e. ``(f[c0] != f[c1]) | (f[c1] != f[c2])`` for field f = fields[i].

    Where each field spans fewer than 2^10 values the three go into one 32-bit word per vertex: one
    gather per corner instead of three (the gathers are most of the cost on a fine mesh).
    """
    lows = [int(f.min()) if len(f) else 0 for f in fields]
    spans = [int(f.max()) - low if len(f) else 0 for f, low in zip(fields, lows)]
    out = np.zeros(len(corners[0]), np.uint8)
    if max(spans) >= 1 << _PACKED_BITS:
        for i, f in enumerate(fields):
            r0, r1, r2 = (np.take(f, c) for c in corners)
            out |= ((r0 != r1) | (r1 != r2)).view(np.uint8) << np.uint8(i)
        return out
    packed = np.zeros(len(fields[0]), np.int32)
    for f, low in zip(fields, lows):
        packed <<= _PACKED_BITS
        packed |= f - np.int32(low)
    w0, w1, w2 = (np.take(packed, c) for c in corners)
    differ = (w0 ^ w1) | (w1 ^ w2)
    field_bits = np.int32((1 << _PACKED_BITS) - 1)
    for i in range(3):
        apart = (differ & (field_bits << np.int32(_PACKED_BITS * (2 - i)))) != 0
        out |= apart.view(np.uint8) << np.uint8(i)
    return out


def rows_by_count(counts: np.ndarray, rows: np.ndarray) -> dict:
    """{n: (positions (G,), (G, n, d))} of entries with ``counts`` (N,) rows each, stacked in ``rows``.

    Entries sorted by count (as an index packs them) give views of ``rows``, not copies.
    """
    starts = np.cumsum(counts) - counts
    width = rows.shape[1]
    out = {}
    if len(counts) and (np.diff(counts) >= 0).all():
        edges = np.flatnonzero(np.r_[True, counts[1:] != counts[:-1], True])
        for lo, hi in zip(edges[:-1], edges[1:]):
            n = int(counts[lo])
            out[n] = (np.arange(lo, hi), rows[starts[lo]:starts[lo] + n * (hi - lo)].reshape(hi - lo, n, width))
        return out
    for n in np.unique(counts):
        pos = np.flatnonzero(counts == n)
        out[int(n)] = (pos, rows[starts[pos][:, None] + np.arange(n)[None, :]].reshape(len(pos), n, width))
    return out


def shifted_inverse(stiffness, mass, shift: float) -> LinearOperator:
    """x -> (L - σM)⁻¹ x, (p, p), from one sparse LU of ``stiffness - shift * mass``: what
    ``eigsh(L, M=M, sigma=shift)`` builds itself, given to it as ``OPinv``.

    For a shift below the spectrum of a positive semi-definite L with a positive diagonal M the
    matrix is symmetric positive definite, so SuperLU is told so: a minimum-degree ordering of
    A + Aᵀ and no pivoting, about half the fill of its default column ordering; the factorisation
    and each of the ~65 solves of a 4,000-vertex proxy take about half the time. A factorisation
    that fails that way (a matrix not positive definite after all) is made the default way.
    """
    shifted = (stiffness - shift * mass).tocsc()
    try:
        lu = splu(shifted, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError:
        lu = splu(shifted)
    return LinearOperator(shifted.shape, matvec=lu.solve, dtype=np.float64)


def scaled_shifted_inverse(stiffness, mass, shift: float) -> LinearOperator:
    """y -> (C - σI)⁻¹ y with C = M^-½ L M^-½, (p, p), for a diagonal ``mass`` M: the same shift-invert
    operator as :func:`shifted_inverse`, for the *standard* eigenproblem C y = λ y, whose eigenvalues are
    those of L x = λ M x (x = M^-½ y, M-orthonormal where the y are orthonormal).

    It is ``M^½ (L - σM)⁻¹ M^½ y``: one LU solve between two scalings. Why: given ``M``, ARPACK's generalized
    mode asks for a product with M at every step besides the solve (about three times as many calls, each
    through scipy's operator wrappers, and B-inner products in its reorthogonalisation); on a 4,000-vertex
    proxy the standard form takes about four fifths of the time for the same eigenpairs (to ~1e-15).
    """
    solve = shifted_inverse(stiffness, mass, shift).matvec
    root = np.sqrt(np.asarray(mass.diagonal(), dtype=np.float64))
    return LinearOperator(stiffness.shape, matvec=lambda y: root * solve(root * np.ravel(y)), dtype=np.float64)



# Rows per block of the row-distance passes: a block's temporaries (block x width float32) stay in the
# cache, where one pass over a million rows would write and read them back from memory.
_ROW_BLOCK = 16384


def l1_to_row(rows: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Σ_j |rows[i, j] − row[j]| of every row of ``rows`` (N, W) -> (N,) float64, in ``rows``' dtype.

    The same sums as ``np.abs(rows - row).sum(axis=1)``, a block of rows at a time: at a million rows of
    24-80 float32 about half the time of the one-pass form (bench/perf_search.py)."""
    row = np.asarray(row, dtype=rows.dtype)
    out = np.empty(len(rows))
    for lo in range(0, len(rows), _ROW_BLOCK):
        out[lo:lo + _ROW_BLOCK] = np.abs(rows[lo:lo + _ROW_BLOCK] - row).sum(axis=1)
    return out


def l2_to_row(rows: np.ndarray, row: np.ndarray) -> np.ndarray:
    """‖rows[i] − row‖ of every row of ``rows`` (N, W) -> (N,) float64, in ``rows``' dtype, a block of
    rows at a time (as :func:`l1_to_row`; the squares summed by einsum, no square array kept)."""
    row = np.asarray(row, dtype=rows.dtype)
    out = np.empty(len(rows))
    for lo in range(0, len(rows), _ROW_BLOCK):
        d = rows[lo:lo + _ROW_BLOCK] - row
        out[lo:lo + _ROW_BLOCK] = np.sqrt(np.einsum("ij,ij->i", d, d))
    return out
