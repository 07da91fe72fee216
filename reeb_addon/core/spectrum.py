"""Intrinsic channel of the fused descriptor: the Laplace–Beltrami spectrum ("Shape-DNA",
Reuter, Wolter & Peinecke 2006), on a bounded-size proxy of the surface.

``laplace_spectrum(vertices (m, 3), triangles (F, 3), k)`` -> (k,) float64: the
first ``k`` non-zero eigenvalues λ_i of the Laplace–Beltrami operator of the
surface scaled to unit area, each divided by its Weyl estimate 4π i (so a
value is about 1 whatever the shape, and scale drops out). Bending a limb
leaves geodesic distances, hence the spectrum, nearly unchanged: a posed
character stays close to itself. ``spectrum_distance(a (k,), b (k,))`` is the
mean absolute log ratio.

The operator is the linear finite-element one: cotangent stiffness ``L`` and
lumped (barycentric) mass ``M``, and ``L x = λ M x`` is solved by
``scipy.sparse.linalg.eigsh`` in shift-invert mode around a small negative
shift (``L + εM`` is positive definite, so its factorisation never fails).

The proxy (:func:`surface_proxy`)
---------------------------------
Meshes of 1M vertices would cost seconds per eigenproblem, so the operator is
built on a proxy of about :data:`PROXY_VERTICES` vertices: **vertex clustering
that keeps the surface's connectivity**. Vertices are put in cubic cells (the
cell side chosen from the surface area for the target count), and the cluster
of a vertex is its cell *and* its component among the mesh edges inside that
cell: two sheets that pass through one cell (touching limbs, the two sides of
a thin plate) stay two clusters, so contact does not glue the surface (a
point-cloud Laplacian of surface samples does, and loses the pose
invariance). Exactly coincident vertices (a triangle soup, UV seams) are
joined first. Each cluster sits at the mean of its vertices; triangles keep
their connectivity through the clusters and collapsed ones are dropped.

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

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from scipy.sparse.linalg import ArpackError, ArpackNoConvergence, eigsh

from .kernels import triangle_areas, weak_components

__all__ = ["laplace_spectrum", "spectrum_distance", "spectrum_distances", "surface_proxy", "cotangent_operator", "SPECTRUM_SIZE",
           "PROXY_VERTICES"]

SPECTRUM_SIZE = 24
PROXY_VERTICES = 2500
MIN_PART_AREA = 0.005
_MAX_PARTS = 64
_DENSE_VERTICES = 700
_SHIFT = -1e-2          # in units of the unit-area surface's eigenvalues (the first non-zero is ~10-40)


def laplace_spectrum(vertices, triangles, k: int = SPECTRUM_SIZE, proxy_vertices: int = PROXY_VERTICES,
                     area: float | None = None) -> np.ndarray:
    """(k,) normalized eigenvalues λ_i / (4π i) of the unit-area surface; see the module docstring.

    ``area``: the surface area when the caller knows it already (it sets the proxy's cell size).
    """
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    pv, pt = surface_proxy(v, t, proxy_vertices, area)
    pv, pt, n_parts = _main_parts(pv, pt)
    if len(pt) == 0:
        return np.full(k, np.nan)
    area = triangle_areas(pv, pt).sum()
    pv = (pv - pv.mean(axis=0)) / np.sqrt(area)
    values = _smallest_eigenvalues(pv, pt, k + n_parts)
    if values is None:                      # ARPACK did not converge: a dense solve, smaller
        sv, st = surface_proxy(pv, pt, _DENSE_VERTICES)
        sv, st, n_parts = _main_parts(sv, st)
        values = _dense_eigenvalues(*cotangent_operator(sv, st), k + n_parts) if len(st) else None
        if values is None:
            return np.full(k, np.nan)
    out = np.full(k, np.nan)
    nonzero = np.sort(values)[n_parts:n_parts + k]
    out[:len(nonzero)] = np.maximum(nonzero, 1e-9) / (4 * np.pi * np.arange(1, len(nonzero) + 1))
    return out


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

    Meshes at or under ``target`` vertices only get their coincident vertices joined.
    """
    used = np.zeros(len(v), bool)
    used[t.ravel()] = True
    if not used.any():
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    lo, hi = v[used].min(axis=0), v[used].max(axis=0)
    size = float((hi - lo).max())
    if size <= 0 or not np.isfinite(size):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    same_position = _coincident_pairs(_cell_keys(v, lo, size / (1 << 20)))
    n_used = int(used.sum())
    if n_used <= target:
        return _collapse(v, t, _clusters(len(v), t, None, same_position)[1])
    if area is None:
        area = triangle_areas(v, t).sum()
    cell = np.sqrt(2.0 * area / target)         # a surface meets ~A / cell² cells, ~2 vertices each
    for _ in range(3):
        count, cluster = _clusters(len(v), t, _cell_keys(v, lo, cell), same_position)
        n = count - (len(v) - n_used)         # unused vertices are clusters of their own
        if 0.5 * target <= n <= 2.0 * target:
            break
        cell *= np.sqrt(n / target)
    return _collapse(v, t, cluster)


def _cell_keys(v, lo, cell):
    """(m,) int64 key of each vertex's cubic cell of side ``cell`` (corner ``lo``)."""
    q = np.floor((v - lo) / cell).astype(np.int64)
    q = np.clip(q, 0, (1 << 21) - 1)
    return (q[:, 0] << 42) | (q[:, 1] << 21) | q[:, 2]


def _coincident_pairs(key):
    """(d, 2) pairs joining every vertex to the first vertex with the same position key (both ways)."""
    if len(np.unique(key)) == len(key):
        return np.zeros((0, 2), np.int64)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    rep = first[inverse.ravel()]
    moved = np.flatnonzero(rep != np.arange(len(key)))
    one_way = np.stack([moved, rep[moved]], 1)
    return np.concatenate([one_way, one_way[:, ::-1]])


def _clusters(n, t, cell_key, pairs):
    """(count, (n,) cluster of each vertex): components of the mesh edges inside one cell, plus ``pairs``.

    As in the band graph, every triangle corner has one out-edge, so every edge
    lies on a cycle and one CSR index suffices: a triangle inside one cell keeps
    its cycle, one with a single side inside a cell joins that side's ends to each
    other, and any other corner points to itself. ``cell_key`` None: no mesh edge.
    """
    t = np.ascontiguousarray(t, dtype=np.int32 if n < 2**31 - 1 else np.int64)
    t0, t1, t2 = t[:, 0], t[:, 1], t[:, 2]
    if cell_key is None:
        heads = t.copy()
    else:
        k0, k1, k2 = cell_key[t0], cell_key[t1], cell_key[t2]
        s01, s12, s20 = k0 == k1, k1 == k2, k2 == k0
        heads = np.stack([np.where(s01, t1, np.where(s20, t2, t0)),
                          np.where(s12, t2, np.where(s01, t0, t1)),
                          np.where(s20, t0, np.where(s12, t1, t2))], 1)
    return weak_components(n, t.ravel(), heads.ravel(), returns=True, also=(pairs[:, 0], pairs[:, 1]))


def _collapse(v, t, cluster):
    """Cluster centroids and the triangles between three different clusters, each once."""
    _, dense = np.unique(cluster, return_inverse=True)
    dense = dense.ravel()
    n = int(dense.max()) + 1
    count = np.bincount(dense, minlength=n).astype(float)
    pos = np.stack([np.bincount(dense, weights=v[:, i], minlength=n) for i in range(3)], 1) / count[:, None]
    ct = dense[t]
    ok = (ct[:, 0] != ct[:, 1]) & (ct[:, 1] != ct[:, 2]) & (ct[:, 2] != ct[:, 0])
    ct = ct[ok]
    if len(ct):
        ct = ct[np.unique(np.sort(ct, axis=1), axis=0, return_index=True)[1]]
    return pos, ct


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


def _smallest_eigenvalues(v, t, count):
    stiffness, mass = cotangent_operator(v, t)
    n = len(v)
    if count >= n - 1:
        return _dense_eigenvalues(stiffness, mass, count)
    try:
        # A fixed start vector: ARPACK's default is random, and the same mesh must give the same bytes.
        start = np.random.default_rng(0).random(n)
        values = eigsh(stiffness, k=count, M=mass, sigma=_SHIFT, which="LM", tol=1e-6, maxiter=300,
                       v0=start, return_eigenvectors=False)
    except (ArpackNoConvergence, ArpackError, RuntimeError):
        return None
    return np.asarray(values, dtype=np.float64)


def _dense_eigenvalues(stiffness, mass, count):
    n = stiffness.shape[0]
    if n < 2:
        return None
    try:
        values = scipy.linalg.eigh(stiffness.toarray(), mass.toarray(), eigvals_only=True,
                                   subset_by_index=[0, min(count, n) - 1])
    except (np.linalg.LinAlgError, ValueError):
        return None
    return values
