"""Weights of a heavy mesh from a decimated proxy: the proxy, and the weights carried back to every vertex.

``heat_proxy(vertices (m, 3), triangles (F, 3), target)`` -> (proxy vertices (p, 3), proxy triangles (q, 3)),
about ``target`` vertices, by quadric error decimation (Garland & Heckbert 1997, the ``fast_simplification``
package), in units of the mesh's bounding box (QEM's thresholds are absolute) and after coincident vertices are
joined (a soup decimates as its welded surface).

``carried_weights(vertices (m, 3), proxy_vertices (p, 3), proxy_triangles (q, 3), proxy_weights (p, n))`` ->
scipy.sparse CSR (m, n): each vertex takes the proxy's weights interpolated at its closest point on the
proxy surface, barycentrically in that triangle (the linear interpolation a mesh's weights mean). The closest
point is sought among the CANDIDATES proxy triangles whose centroids are nearest the vertex: each is a
point-in-triangle test of the vertex's projection, else the nearest of the three edges (Ericson 2005,
*Real-Time Collision Detection* 5.1.5, written per case as array operations), in blocks of BLOCK vertices.

Why: Blender's bone heat (Baran & Popović 2007) solves one sparse system per bone over the whole mesh, and at
200k vertices of a generated figure it finds no solution (and takes seconds to say so); the heat of a smooth
weighting does not need every vertex of a dense mesh, so it runs on the proxy and the weights come back by
interpolation. Weights carried this way are as smooth as the proxy's triangles, which at HEAT_VERTICES are
many times smaller than a limb.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ..mesh.weld import weld_coincident

__all__ = ["heat_proxy", "carried_weights", "HEAT_VERTICES", "PROXY_ABOVE", "CANDIDATES"]

# Meshes above PROXY_ABOVE vertices get their heat weights on a proxy of HEAT_VERTICES (a proxy at least
# halves the mesh: a light decimation saves little time and moves every vertex). Chosen by time alone:
# Blender's heat takes about 2 s at 20k vertices on this machine and grows faster than linearly (6-7 s
# on a 20k torus under load, bench/perf_blender.py --heat); the bending counts were not used to choose them.
HEAT_VERTICES = 20_000
PROXY_ABOVE = 2 * HEAT_VERTICES
CANDIDATES = 8        # proxy triangles (by nearest centroid) tried for each vertex's closest point
BLOCK = 1 << 15       # vertices per block of the closest-point search (bounds its memory)


def heat_proxy(vertices, triangles, target: int = HEAT_VERTICES) -> tuple[np.ndarray, np.ndarray]:
    """About ``target`` vertices (p, 3) float64 and their triangles (q, 3) int64 of the mesh's surface; the
    mesh itself (welded) when it has no more than ``target``. See the module docstring."""
    v, t = weld_coincident(np.asarray(vertices, np.float64), np.asarray(triangles, np.int64))
    t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])]
    used = np.unique(t)
    if len(used) <= target or len(t) < 8:
        return v, t
    import fast_simplification

    lo, hi = v[used].min(axis=0), v[used].max(axis=0)
    size = max(float((hi - lo).max()), 1e-300)
    faces = max(int(round(len(t) * target / len(used))), 4)
    pv, pt = fast_simplification.simplify((v - lo) / size, t, target_count=faces)
    pt = np.asarray(pt, np.int64).reshape(-1, 3)
    return np.asarray(pv, np.float64) * size + lo, pt


def carried_weights(vertices, proxy_vertices, proxy_triangles, proxy_weights) -> sp.csr_matrix:
    """(m, n) CSR: the proxy's (p, n) weights at each vertex's closest point on the proxy; see the module
    docstring."""
    v = np.asarray(vertices, np.float64)
    pv = np.asarray(proxy_vertices, np.float64)
    pt = np.asarray(proxy_triangles, np.int64)
    w = sp.csr_matrix(proxy_weights)
    if len(pt) == 0:
        raise ValueError("the proxy has no triangles to carry weights from")
    corners = pv[pt]                                               # (q, 3 corners, 3)
    k = min(CANDIDATES, len(pt))
    tree = cKDTree(corners.mean(axis=1))
    tri = np.empty((len(v), 3), np.int64)
    bary = np.empty((len(v), 3))
    for start in range(0, len(v), BLOCK):
        p = v[start:start + BLOCK]
        cand = tree.query(p, k=k)[1].reshape(len(p), k)
        b, d = closest_barycentric(p[:, None, :], corners[cand])     # (b, k, 3), (b, k)
        best = np.argmin(d, axis=1)
        rows = np.arange(len(p))
        tri[start:start + len(p)] = pt[cand[rows, best]]
        bary[start:start + len(p)] = b[rows, best]
    carry = sp.csr_matrix((bary.ravel(), tri.ravel(), np.arange(0, 3 * len(v) + 1, 3)), shape=(len(v), len(pv)))
    out = (carry @ w).tocsr()
    out.eliminate_zeros()
    return out


def closest_barycentric(p, corners):
    """Barycentric coordinates (..., 3) of the closest point to each ``p`` (..., 3) on its triangle ``corners``
    (..., 3, 3), and the squared distance (...,) to it. Coordinates are handled as separate x, y, z arrays:
    numpy's reductions over a last axis of 3 cost several times the arithmetic itself."""
    pc = [p[..., i] for i in range(3)]
    a, b, c = ([corners[..., k, i] for i in range(3)] for k in range(3))
    ab, ac, ap = _minus(b, a), _minus(c, a), _minus(pc, a)
    d00, d01, d11 = _dot(ab, ab), _dot(ab, ac), _dot(ac, ac)
    d20, d21 = _dot(ap, ab), _dot(ap, ac)
    den = d00 * d11 - d01 * d01
    safe = np.where(den > 1e-300, den, 1.0)
    s = (d11 * d20 - d01 * d21) / safe                             # the projection's weight of b
    r = (d00 * d21 - d01 * d20) / safe                             # ... of c
    inside = (den > 1e-300) & (s >= 0) & (r >= 0) & (s + r <= 1)
    best = np.stack([1.0 - s - r, s, r], axis=-1)
    off = [ap[i] - s * ab[i] - r * ac[i] for i in range(3)]
    dist = np.where(inside, _dot(off, off), np.inf)
    # Outside (or degenerate): the nearest point of the three edges, (i, j) with the share of j.
    pts = (a, b, c)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        e0 = pts[i]
        e = _minus(pts[j], e0)
        q = _minus(pc, e0)
        share = np.clip(_dot(q, e) / np.maximum(_dot(e, e), 1e-300), 0.0, 1.0)
        gap = [q[k] - share * e[k] for k in range(3)]
        d = _dot(gap, gap)
        better = d < dist
        best[..., i] = np.where(better, 1.0 - share, best[..., i])
        best[..., j] = np.where(better, share, best[..., j])
        best[..., 3 - i - j] = np.where(better, 0.0, best[..., 3 - i - j])
        dist = np.where(better, d, dist)
    return best, dist


def _minus(x, y):
    return [x[i] - y[i] for i in range(3)]


def _dot(x, y):
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]
