"""Intrinsic channel of the fused descriptor: the Laplace–Beltrami spectrum ("Shape-DNA",
Reuter, Wolter & Peinecke 2006) and its eigenpairs, on a bounded-size proxy of the surface.

``laplace_spectrum(vertices (m, 3), triangles (F, 3), k)`` -> (k,) float64: the
first ``k`` non-zero eigenvalues λ_i of the Laplace–Beltrami operator of the
surface scaled to unit area, each divided by its Weyl estimate 4π i (so a
value is about 1 whatever the shape, and scale drops out). Bending a limb
leaves geodesic distances, hence the spectrum, nearly unchanged: a posed
character stays close to itself. ``spectrum_distance(a (k,), b (k,))`` is the
mean absolute log ratio. :func:`laplace_eigenpairs` returns the eigenpairs
themselves (:class:`Eigenpairs`), which the heat-kernel channel
(:mod:`.heat_kernel`) uses too.

The operator is the linear finite-element one: cotangent stiffness ``L`` and
lumped (barycentric) mass ``M``, and ``L x = λ M x`` is solved by
``scipy.sparse.linalg.eigsh`` in shift-invert mode around a small negative
shift (``L + εM`` is positive definite, so its factorisation never fails; it is
factorised as such, :func:`~..mesh.kernels.shifted_inverse`), as the standard
problem ``M^-½ L M^-½ y = λ y`` (M is diagonal: the same eigenpairs, x = M^-½ y,
without a product with M at every Lanczos step; :func:`~..mesh.kernels.scaled_shifted_inverse`).

The proxy (:func:`surface_proxy`)
---------------------------------
Meshes of 1M vertices would cost seconds per eigenproblem, so the operator is
built on a proxy of about :data:`PROXY_VERTICES` vertices, made by **quadric
error decimation** (Garland & Heckbert 1997, the ``fast_simplification``
package): edge collapses that keep the surface's shape, thin parts and
topology, and do not depend on the mesh's orientation in space (a grid would).
Exactly coincident vertices (a triangle soup, UV seams) are joined first
(:mod:`..mesh.weld`, the package's one rule), and so are the ends of edges shorter
than 2^-20 of the bounding box
(the near-duplicates of polygonisers, whose slivers would make the operator
singular); by edge length, so a rotation cannot change which are joined.
QEM takes the triangles in :func:`~..mesh.weld.geometric_order` (a hash of their
corners' positions, block by block), so the order a file gave its faces does not change the
collapses, each pass collapses evenly over the surface, and a pass reads memory it
has just read (a block's triangles share vertices).
Where the input is a closed manifold, a proxy that is not (non-manifold or
open edges, or another Euler characteristic) is made again with gentler
collapses (:data:`_AGGRESSION`), then in a second such order, so the proxy stays
watertight where the input is.

Meshes of more than :data:`QEM_LIMIT` vertices would take seconds in QEM
alone, so they are first reduced to about :data:`QEM_INPUT` vertices by
**vertex clustering that keeps the surface's connectivity**: the cluster of a
vertex is its cubic cell *and* its component among the mesh edges inside that
cell, so two sheets passing through one cell (touching limbs, the two sides of
a plate) stay apart; cells that fine rarely change the topology of a mesh that
large.

Real files: degenerate triangles (zero area) are dropped from the operator;
obtuse ones are fine (the FEM stiffness matrix is positive semi-definite
whatever the angles); non-manifold edges need nothing special; loose parts
each give a zero eigenvalue, so as many are skipped as the proxy has parts,
after parts under :data:`MIN_PART_AREA` of the area are left out (specks and
loose triangles carry no shape). A solver that does not converge within its
iteration limit falls back to a dense solve on a smaller proxy (bounded
time); a surface with no usable part gives NaN, which the fused distance
treats as "no information" for this channel.
"""

from __future__ import annotations

from dataclasses import dataclass

import fast_simplification
import numpy as np
import scipy.linalg
import scipy.sparse as sp
from scipy.sparse.linalg import ArpackError, ArpackNoConvergence, eigsh

from ..mesh.kernels import scaled_shifted_inverse, triangle_areas, weak_components
from ..mesh.weld import geometric_order, in_canonical_axes, weld_coincident

__all__ = ["laplace_spectrum", "laplace_eigenpairs", "Eigenpairs", "normalized_spectrum", "spectrum_distance",
           "spectrum_distances", "surface_proxy", "cotangent_operator", "SPECTRUM_SIZE", "PROXY_VERTICES"]

SPECTRUM_SIZE = 24
PROXY_VERTICES = 4000
QEM_LIMIT = 120_000
QEM_INPUT = 40_000
MIN_PART_AREA = 0.005
_AGGRESSION = (7.0, 5.0, 3.0)    # fast_simplification's default first, then gentler collapses
_ORDER_SALTS = (0, 1)            # the triangle orders QEM is tried in (see _decimated)
_MAX_PARTS = 64
_DENSE_VERTICES = 700
_JOIN_LENGTH = 2.0 ** -20   # edges shorter than this fraction of the bounding box are joined first
# Lanczos asked for exactly k eigenpairs can skip one of a repeated eigenvalue (a cube's, a cylinder's:
# symmetric meshes have them) and return the next instead, shifting every ratio after it (a Blender
# cube and its OBJ, 1e-8 apart, differed by 0.1 in the spectrum); asked for a few more, it finds them.
_SPARE_EIGENPAIRS = 4
_SHIFT = -1e-2          # in units of the unit-area surface's eigenvalues (the first non-zero is ~10-40)


@dataclass(frozen=True)
class Eigenpairs:
    """The smallest eigenpairs of the unit-area proxy's operator.

    values (c,) ascending, the first ``n_parts`` zero (one per loose part); vectors (p, c),
    M-orthonormal; mass (p,) the lumped mass of each proxy vertex (sums to 1); vertices (p, 3) and
    triangles (q, 3) the unit-area proxy itself (the paths channel's intrinsic field is built on it).
    """

    values: np.ndarray
    vectors: np.ndarray
    mass: np.ndarray
    n_parts: int
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None


def laplace_spectrum(vertices, triangles, k: int = SPECTRUM_SIZE, proxy_vertices: int = PROXY_VERTICES,
                     area: float | None = None) -> np.ndarray:
    """(k,) normalized eigenvalues λ_i / (4π i) of the unit-area surface; see the module docstring.

    ``area``: the surface area when the caller knows it already (it sets the proxy's cell size).
    """
    return normalized_spectrum(laplace_eigenpairs(vertices, triangles, k, proxy_vertices, area), k)


def normalized_spectrum(pairs: "Eigenpairs | None", k: int = SPECTRUM_SIZE) -> np.ndarray:
    """(k,) the non-zero eigenvalues of ``pairs`` over Weyl's 4π i (NaN where there are none)."""
    out = np.full(k, np.nan)
    if pairs is None:
        return out
    nonzero = pairs.values[pairs.n_parts:pairs.n_parts + k]
    out[:len(nonzero)] = np.maximum(nonzero, 1e-9) / (4 * np.pi * np.arange(1, len(nonzero) + 1))
    return out


def laplace_eigenpairs(vertices, triangles, k: int = SPECTRUM_SIZE, proxy_vertices: int = PROXY_VERTICES,
                       area: float | None = None) -> Eigenpairs | None:
    """The zero eigenpairs and the first ``k`` non-zero ones of the unit-area proxy (None: no usable surface)."""
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    pv, pt = surface_proxy(v, t, proxy_vertices, area)
    pv, pt, n_parts = _main_parts(pv, pt)
    if len(pt) == 0:
        return None
    pv = (pv - pv.mean(axis=0)) / np.sqrt(triangle_areas(pv, pt).sum())
    stiffness, mass = cotangent_operator(pv, pt)
    found = _smallest_eigenpairs(stiffness, mass, k + n_parts)
    if found is None:                      # ARPACK did not converge: a dense solve, smaller
        pv, pt = surface_proxy(pv, pt, _DENSE_VERTICES)
        pv, pt, n_parts = _main_parts(pv, pt)
        if len(pt) == 0:
            return None
        pv = pv / np.sqrt(triangle_areas(pv, pt).sum())
        stiffness, mass = cotangent_operator(pv, pt)
        found = _dense_eigenpairs(stiffness, mass, k + n_parts)
        if found is None:
            return None
    values, vectors = found
    order = np.argsort(values)
    return Eigenpairs(values[order], vectors[:, order], mass.diagonal().copy(), n_parts, pv, pt)


def spectrum_distances(rows, query) -> np.ndarray:
    """Mean |log(row_i / query_i)| of every row of ``rows`` (N, k) against ``query`` (k,), over the
    eigenvalues both have -> (N,) (NaN for a row that shares none). Computed in the rows' dtype."""
    rows = np.asarray(rows)
    with np.errstate(invalid="ignore", divide="ignore"):
        logs = np.abs(np.log(rows / np.asarray(query, dtype=rows.dtype)[None]))
    ok = np.isfinite(logs)
    n_ok = ok.sum(axis=1)
    return np.where(n_ok > 0, np.where(ok, logs, 0).sum(axis=1) / np.maximum(n_ok, 1), np.nan).astype(np.float64)


def spectrum_distance(a, b) -> float:
    """:func:`spectrum_distances` of two spectra (k,)."""
    return float(spectrum_distances(np.asarray(a, dtype=np.float64)[None], b)[0])


def surface_proxy(v: np.ndarray, t: np.ndarray, target: int = PROXY_VERTICES,
                  area: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """About ``target`` vertices (p, 3) and their triangles (q, 3): see "The proxy" in the module docstring.

    Meshes at or under ``target`` vertices get their coincident vertices joined and are refined
    (:func:`_refined`) towards ``target`` or :data:`PROXY_VERTICES`, whichever is smaller (a larger
    ``target`` asks for no decimation, not for more resolution than a proxy's).
    """
    v = in_canonical_axes(v)              # a Y-up export decimates as its Z-up original, bit for bit
    used = _used(len(v), t)
    n_used = int(used.sum())
    if n_used == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    inside = v if n_used == len(v) else v[used]
    # Column by column: a reduction along axis 0 of an (m, 3) array is about 15x slower in numpy.
    lo = np.array([inside[:, i].min() for i in range(3)])
    hi = np.array([inside[:, i].max() for i in range(3)])
    size = float((hi - lo).max())
    if size <= 0 or not np.isfinite(size):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    n_input = len(v)
    v, t = weld_coincident(v, t)          # the package's one weld rule (a soup, UV seams): exact positions
    if len(v) != n_input:
        n_used = int(_used(len(v), t).sum())
    if n_used > QEM_LIMIT:
        # Clustering contracts short edges and drops folded triangles itself.
        v, t = _clustered(v, t, n_used, 0.5 * (lo + hi), QEM_INPUT, area)
        n_used = len(np.unique(t))
    else:
        joined = _short_edges_joined(v, t, size * _JOIN_LENGTH)
        if joined is not None:
            v, t = joined
        else:
            t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])]
        n_used = int(_used(len(v), t).sum())
    if n_used <= target:
        return _refined(v, t, n_used, min(target, PROXY_VERTICES))
    # QEM's error thresholds are absolute: decimate in units of the bounding box, so scale and place
    # do not change the collapses (at 1e-3 they had left a table open).
    pv, pt = _decimated((v - lo) / size, t, n_used, int(round(len(t) * target / n_used)))
    return pv * size + lo, pt


def _refined(v, t, n_used: int, target: int):
    """(v, t) cut by flat midpoint subdivision (each triangle into four, no vertex moved) as often as
    the result stays at or under ``target`` vertices.

    Why: on a coarse mesh the operator's eigenvalues depend on where the triangles run, not only on
    the surface: a 64-vertex cylinder's quads cut along one diagonal or the other, its caps fanned or
    stripped, differ by 0.054 in the spectrum (mean |log ratio|, a class's spread); at 994 vertices
    by 0.004, at 3,970 by 0.001 (a 50k mesh's proxy has 4,000: no cost above that).
    """
    while len(t):
        edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
        unique, which = np.unique(edges, axis=0, return_inverse=True)
        if n_used + len(unique) > target:
            break
        mid = len(v) + which.reshape(3, -1)                  # (3, F): the new vertex on edge 01, 12, 20
        v = np.concatenate([v, 0.5 * (v[unique[:, 0]] + v[unique[:, 1]])])
        (a, b, c), (ab, bc, ca) = t.T, mid
        t = np.concatenate([np.stack(x, 1) for x in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
        n_used += len(unique)
    return v, t


def _used(n: int, t) -> np.ndarray:
    """(n,) bool: which of n vertices the triangles ``t`` use."""
    used = np.zeros(n, bool)
    used[t.ravel()] = True
    return used


def _decimated(v, t, n_used: int, faces: int):
    """QEM to about ``faces`` triangles; gentler, then in another order, where a closed input's proxy
    would not stay closed.

    QEM takes the triangles in :func:`~..mesh.weld.geometric_order` (so the order a file gave its faces
    does not change the collapses); which collapses leave a non-manifold edge depends on that order
    as much as on the aggression, so the second round of aggressions takes another such order.
    A proxy that is closed with the input's V − F/2 (its Euler characteristic if closed) is taken at
    once; only otherwise is the input itself checked, so the common case costs no pass over its edges.
    """
    if not 4 <= faces < len(t):
        return v, t
    input_closed = None
    ordered = {salt: None for salt in _ORDER_SALTS}
    for salt, aggression in ((salt, a) for salt in _ORDER_SALTS for a in _AGGRESSION):
        if ordered[salt] is None:
            ordered[salt] = geometric_order(v, t, salt)[0]
        pv, pt = fast_simplification.simplify(v, ordered[salt], target_count=faces, agg=aggression)
        euler = _closed_euler(pt)
        if euler is not None and 2 * euler == 2 * n_used - len(t):
            break
        if input_closed is None:
            input_closed = _closed_euler(t) is not None
        if not input_closed:
            break
    return np.asarray(pv, dtype=np.float64), np.asarray(pt, dtype=np.int64).reshape(-1, 3)


def _closed_euler(t) -> int | None:
    """V − E + F of the triangles ``t`` when every edge has exactly two of them (a closed manifold), else None."""
    if len(t) == 0:
        return None
    t = np.asarray(t, dtype=np.int64)
    n = int(t.max()) + 1
    _, counts = _edge_multiplicity(t, n)
    if not (counts == 2).all():
        return None
    return int(_used(n, t).sum()) - len(counts) + len(t)


def _edge_multiplicity(t, n: int):
    """(edges (E,) int64 keys ``a * n + b``, a < b, ascending; counts (E,): how many of the triangles ``t``
    (labels in [0, n)) hold each)."""
    a = t.ravel()
    b = t[:, [1, 2, 0]].ravel()
    keys = np.sort(np.minimum(a, b) * n + np.maximum(a, b))
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    return keys[starts], np.diff(np.r_[starts, len(keys)])


def _clustered(v, t, n_used, centre, target, area):
    """Vertex clustering that keeps the connectivity, to about ``target`` vertices (see the module docstring);
    ``n_used``: how many of the vertices ``v`` the triangles ``t`` use; cells centred on ``centre``
    (the bounding box's), so a turn or mirror of the axes maps cells onto cells."""
    if area is None:
        area = triangle_areas(v, t).sum()
    cell = np.sqrt(2.0 * area / target)         # a surface meets ~A / cell² cells, ~2 vertices each
    for _ in range(3):
        count, cluster = _clusters(len(v), t, _cell_keys(v, centre, cell))
        n = count - (len(v) - n_used)         # unused vertices are clusters of their own
        if 0.5 * target <= n <= 2.0 * target:
            break
        cell *= np.sqrt(n / target)
    return _collapse(v, t, cluster, count)


def _short_edges_joined(v, t, length):
    """(v, t) with the ends of every edge shorter than ``length`` joined, as :func:`_collapse` would join
    them; None if no edge is that short.

    Lengths, not grid cells: which vertices join does not depend on the mesh's orientation or place.
    Only the few vertices on short edges are grouped and only their triangles can fold or repeat,
    so the rest of the mesh is passed through.
    """
    corner = [v[t[:, i]] for i in range(3)]
    short = np.stack([np.einsum("ij,ij->i", d, d) for d in (corner[1] - corner[0], corner[2] - corner[1],
                                                              corner[0] - corner[2])], 1) < length * length
    if not short.any():
        return None
    rows, sides = np.nonzero(short)
    a, b = t[rows, sides], t[rows, (sides + 1) % 3]
    ends, local = np.unique(np.r_[a, b], return_inverse=True)
    _, group = weak_components(len(ends), local[:len(a)], local[len(a):])
    # A cluster is named by its least vertex, and clusters are numbered in that order (as a
    # traversal of all the vertices in index order would number them).
    least = np.full(len(ends), len(v), np.int64)
    np.minimum.at(least, group, ends)
    rep = np.arange(len(v))
    rep[ends] = least[group]
    is_rep = rep == np.arange(len(v))
    cluster = (np.cumsum(is_rep) - 1)[rep]
    # Centroids: the others stay where they are; a group's sum runs in index order, as a bincount's.
    pos = v[is_rep]
    members = cluster[ends]
    size = np.bincount(members, minlength=len(pos))[members]
    for i in range(3):
        pos[:, i][members] = np.bincount(members, weights=v[ends, i], minlength=len(pos))[members] / size
    moved = np.zeros(len(v), bool)
    moved[ends] = True
    touched = moved[t].any(axis=1)
    kept = _distinct_triangles(cluster[t[touched]], len(pos))
    keep = ~touched
    keep[np.flatnonzero(touched)[kept]] = True
    return pos, cluster[t[keep]]


def _cell_keys(v, centre, cell):
    """(m,) int64 key of each vertex's cubic cell of side ``cell``, one cell centred on ``centre``
    (rounding is odd, rint(-x) = -rint(x), so mirrored vertices fall in mirrored cells)."""
    q = np.rint((v - centre) / cell).astype(np.int64) + (1 << 20)
    q = np.clip(q, 0, (1 << 21) - 1)
    return (q[:, 0] << 42) | (q[:, 1] << 21) | q[:, 2]


def _clusters(n, t, cell_key):
    """(count, (n,) cluster of each vertex): components of the mesh edges inside one cell.

    As in the band graph, every triangle corner has one out-edge, so every edge
    lies on a cycle and one CSR index suffices: a triangle inside one cell keeps
    its cycle, one with a single side inside a cell joins that side's ends to each
    other, and any other corner points to itself.
    """
    t = np.ascontiguousarray(t, dtype=np.int32 if n < 2**31 - 1 else np.int64)
    t0, t1, t2 = t[:, 0], t[:, 1], t[:, 2]
    k0, k1, k2 = cell_key[t0], cell_key[t1], cell_key[t2]
    s01, s12, s20 = k0 == k1, k1 == k2, k2 == k0
    heads = np.stack([np.where(s01, t1, np.where(s20, t2, t0)),
                      np.where(s12, t2, np.where(s01, t0, t1)),
                      np.where(s20, t0, np.where(s12, t1, t2))], 1)
    return weak_components(n, t.ravel(), heads.ravel(), returns=True)


def _collapse(v, t, cluster, n):
    """Cluster centroids and the triangles between three different clusters, each once.

    ``cluster`` (m,): dense labels in [0, n), each used (as :func:`~..mesh.kernels.weak_components` gives them).
    """
    count = np.bincount(cluster, minlength=n).astype(float)
    pos = np.stack([np.bincount(cluster, weights=v[:, i], minlength=n) for i in range(3)], 1) / count[:, None]
    ct = cluster[t]
    return pos, ct[_distinct_triangles(ct, n)]


def _distinct_triangles(ct, n):
    """(kept,) ascending rows of ``ct`` (q, 3) with three different labels in [0, n), each triangle once."""
    rows = np.flatnonzero((ct[:, 0] != ct[:, 1]) & (ct[:, 1] != ct[:, 2]) & (ct[:, 2] != ct[:, 0]))
    if len(rows) == 0:
        return rows
    s = np.sort(ct[rows], axis=1)
    if n < 1 << 20:             # one int64 key per triangle: a 1-D unique, several times faster
        first = np.unique((s[:, 0] * n + s[:, 1]) * n + s[:, 2], return_index=True)[1]
    else:
        first = np.unique(s, axis=0, return_index=True)[1]
    return rows[np.sort(first)]


def _main_parts(v, t):
    """The proxy without parts under MIN_PART_AREA of the area (at most _MAX_PARTS kept); and the part count."""
    if len(t) == 0:
        return v, t, 0
    n_parts, part = weak_components(len(v), t.ravel(), t[:, [1, 2, 0]].ravel())
    area = triangle_areas(v, t)
    keep_area = area > 1e-12 * max(area.sum(), 1e-300)
    t, area = t[keep_area], area[keep_area]
    part_area = np.bincount(part[t[:, 0]], weights=area, minlength=n_parts)
    big = np.flatnonzero(part_area >= MIN_PART_AREA * part_area.sum())
    big = big[np.argsort(-part_area[big])][:_MAX_PARTS]
    t = t[np.isin(part[t[:, 0]], big)]
    used, t = np.unique(t, return_inverse=True)
    return v[used], t.reshape(-1, 3), len(big)


def cotangent_operator(v: np.ndarray, t: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Stiffness (cotangent) matrix L and lumped mass M, (p, p) each, of the triangle mesh (v, t)."""
    n = len(v)
    p = [v[t[:, i]] for i in range(3)]
    cross = np.cross(p[1] - p[0], p[2] - p[0])
    double_area = np.linalg.norm(cross, axis=1)
    rows, cols, vals = [], [], []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        u, w = p[j] - p[i], p[k] - p[i]
        cot = np.einsum("ij,ij->i", u, w) / double_area          # the angle at corner i faces edge j-k
        rows += [t[:, j], t[:, k]]
        cols += [t[:, k], t[:, j]]
        vals += [0.5 * cot, 0.5 * cot]
    w = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    stiffness = sp.diags(np.asarray(w.sum(axis=1)).ravel()) - w
    mass = np.bincount(t.ravel(), weights=np.repeat(double_area / 6.0, 3), minlength=n)
    return stiffness.tocsc(), sp.diags(np.maximum(mass, 1e-12 * mass.mean())).tocsc()


def _smallest_eigenpairs(stiffness, mass, count):
    """(values (count,), vectors (p, count)) by shift-invert Lanczos; None if ARPACK fails."""
    n = stiffness.shape[0]
    if count >= n - 1:
        return _dense_eigenpairs(stiffness, mass, count)
    asked = min(count + _SPARE_EIGENPAIRS, n - 2)
    try:
        # A fixed start vector: ARPACK's default is random, and the same mesh must give the same bytes.
        start = np.random.default_rng(0).random(n)
        # The standard problem M^-½ L M^-½ y = λ y (M is diagonal): the same eigenpairs, without a product
        # with M at every Lanczos step. In shift-invert mode eigsh uses its first argument only for its
        # shape and type, so the operator itself stands for it.
        inverse = scaled_shifted_inverse(stiffness, mass, _SHIFT)
        values, vectors = eigsh(inverse, k=asked, sigma=_SHIFT, which="LM", tol=1e-6, maxiter=300,
                                v0=start, OPinv=inverse)
    except (ArpackNoConvergence, ArpackError, RuntimeError):
        return None
    first = np.argsort(values)[:count]
    vectors = vectors[:, first] / np.sqrt(mass.diagonal())[:, None]          # x = M^-½ y: M-orthonormal
    return np.asarray(values[first], dtype=np.float64), np.asarray(vectors, dtype=np.float64)


def _dense_eigenpairs(stiffness, mass, count):
    n = stiffness.shape[0]
    if n < 2:
        return None
    try:
        values, vectors = scipy.linalg.eigh(stiffness.toarray(), mass.toarray(),
                                            subset_by_index=[0, min(count, n) - 1])
    except (np.linalg.LinAlgError, ValueError):
        return None
    return values, vectors
