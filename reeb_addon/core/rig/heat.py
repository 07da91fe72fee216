"""Bone heat skinning weights (Baran & Popović 2007), scale-invariant by construction.

``bone_heat(vertices (m, 3), triangles (F, 3), heads (n, 3), tails (n, 3), progress=None)`` -> scipy.sparse CSR
(m, n), rows summing to 1: bone j's weight at every vertex.

Equation
--------
For each bone j, ``(-Δ + H) w_j = H p_j`` (Baran & Popović 2007, eq. 1): Δ the cotangent Laplacian weighted by
vertex area, H diagonal with ``H_i = k_i c / d_i²`` where d_i is vertex i's distance to its nearest bone, k_i the
number of bones that are nearest within a relative DISTANCE_TOLERANCE *and visible* from i, c = HEAT_WEIGHT, and
``p_j,i = 1 / k_i`` for those bones (0 for the others). The constants follow Blender's implementation (facts read
from its meshlaplacian.cc; this code is our own): row i of -Δ is ``Σ_j (cot α_ij + cot β_ij) (w_i - w_j) / (8 A_i)``
with A_i the mixed Voronoi area (Meyer et al. 2002), a bone's distance is the Euclidean one divided by
``(1 + cos θ + 0.001) / 2``, θ the angle between the vertex normal and the direction from the bone to the vertex
(a bone behind the surface is farther), and weights under WEIGHT_FLOOR are dropped, ramping up to WEIGHT_RAMP.
Multiplied by 8 A_i, each system is the symmetric ``(C + diag(8 A H)) w_j = 8 A H p_j`` (C the cotangent
matrix): one sparse LU factorisation (``scipy.sparse.linalg.splu``, symmetric mode: the system is symmetric positive
definite wherever a part of the mesh has a heat source) serves every bone, a solve per bone.

**Changed from Blender's:** everything is computed on the mesh normalised to a unit largest extent, and the one
absolute constant (the floor on d_i) is a fraction of that extent, so the weights are the same at any object
size (Blender's solver fails on small objects: CGAL's man at one unit). C has no scale, A ~ L² and H ~ 1/L², so
``8 A H`` has none either: the normalisation only makes the floating point identical. Also ours: vertices at one
position are welded first (a soup heats as its surface), a connected part where no vertex sees a bone is heated
without visibility, vertices no triangle uses take their nearest bone,
and the symmetric system is solved directly (Blender solves its unsymmetric rows by least squares).

Visibility
----------
Baran & Popović count a bone for a vertex only if the segment from the vertex to the bone's nearest point stays
inside the mesh; as Blender does, a segment is blocked when it crosses a triangle facing against it (it enters
the mesh again, so it left it). Without it, a vertex of a torso touching an arm would be heated by the arm's
bone. Blender casts rays through a bounding volume hierarchy; here the candidate triangles come from ball
queries of a k-d tree of triangle centroids along the segment, and each (segment, triangle) pair is one
vectorised Möller-Trumbore test (:func:`segments_blocked`). A connected part of the mesh where no vertex sees a
bone is heated without visibility (else it has no solution).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

from ..mesh.kernels import flat_ranges
from ..mesh.weld import weld_coincident

__all__ = ["bone_heat", "segments_blocked", "weight_limit", "HEAT_WEIGHT", "DISTANCE_TOLERANCE"]

# Blender's constants (meshlaplacian.cc), kept so the two heats agree; none was fitted to any mesh.
HEAT_WEIGHT = 1.0            # c of H_i = c / d_i²
DISTANCE_TOLERANCE = 1e-4    # bones within d_i (1 + this) are all nearest
WEIGHT_FLOOR, WEIGHT_RAMP = 0.025, 0.05   # weights under FLOOR dropped, ramped from 0 to RAMP below RAMP
LIMIT = True                 # bone_heat's default for ``limit`` (Blender's weight limit; off: Baran & Popović's)
# Blender floors d_i at 1e-4 units; ours is that at Blender's size for our heat proxy, 8 units (HEAT_SIZE).
MIN_DISTANCE = 1e-4 / 8.0    # in units of the largest extent
BLOCK = 1 << 14              # vertices per block of the vertex-to-bone distances (bounds memory)
PAIRS = 1 << 20              # (segment, triangle) pairs per block of the crossing tests
REACH_CLASS = 1.5            # triangles grouped by reach in steps of this factor (bounds each search radius)
RAY_MARGIN = 1e-5            # the segment's ends moved in by this fraction (it starts on its own triangles)


def bone_heat(vertices, triangles, heads, tails, progress=None, limit: bool | None = None) -> sp.csr_matrix:
    """(m, n) CSR bone heat weights of the mesh on the bones ``heads`` -> ``tails`` (n, 3), rows summing to 1;
    ``progress(done, total)`` is called after each bone's solve. ``limit`` (default LIMIT): Blender's weight limit
    (weights under WEIGHT_FLOOR dropped, ramped up to WEIGHT_RAMP); off, every weight the solve gives (rows
    dense where the solve reaches). See the module docstring."""
    # Vertices at one position are one vertex: a soup heats as its welded surface (else each triangle alone).
    welded, tris, back = weld_coincident(np.asarray(vertices, np.float64),
                                         np.asarray(triangles, np.int64).reshape(-1, 3), return_inverse=True)
    v, t, heads, tails = _normalised(welded, tris, heads, tails)
    if len(heads) == 0:
        raise ValueError("no bones to weight")
    diag, share, nearest = heat_sources(v, t, heads, tails)
    system = (cotangent_matrix(v, t) + sp.diags(diag)).tocsc()
    # Symmetric positive definite: diagonal pivots on a symmetric ordering (SuperLU's partial pivoting would
    # search off the diagonal: 13 s instead of 0.3 s on CGAL's bear).
    lu = splu(system, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    out = np.empty((len(v), len(heads)))
    for j in range(len(heads)):
        out[:, j] = lu.solve(diag * share[:, j])
        if progress is not None:
            progress(j + 1, len(heads))
    return _limited_rows(out, nearest, LIMIT if limit is None else limit)[back]


def heat_sources(v, t, heads, tails):
    """The heat's sources: (m,) diagonal ``8 A_i H_i``, (m, n) shares ``p_j,i`` and (m, n) bool nearest bones
    (visibility aside). A vertex no triangle uses gets its own row: diagonal 1, its nearest bones' shares."""
    m = len(v)
    dist, nearest, closest = nearest_bones(v, vertex_normals(v, t), heads, tails)
    seen = _visibility_where_solvable(visible(v, t, closest, nearest), nearest, t, m)
    count = seen.sum(axis=1)
    h = np.where(count > 0, count * HEAT_WEIGHT / np.maximum(dist, MIN_DISTANCE) ** 2, 0.0)
    used = np.zeros(m, bool)
    used[t.ravel()] = True
    diag = np.where(used, 8.0 * vertex_areas(v, t) * h, 1.0)
    share = np.where(count[:, None] > 0, seen / np.maximum(count, 1)[:, None], 0.0)
    share[~used] = nearest[~used]
    return diag, share, nearest


def _normalised(vertices, triangles, heads, tails):
    """The mesh and bones translated and scaled so the used vertices' largest extent is 1."""
    v = np.asarray(vertices, np.float64)
    t = np.asarray(triangles, np.int64).reshape(-1, 3)
    t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])]
    used = v[np.unique(t)] if len(t) else v
    lo = used.min(axis=0) if len(used) else np.zeros(3)
    size = float(np.ptp(used, axis=0).max()) if len(used) else 1.0
    size = size if size > 0 else 1.0
    scale = lambda x: (np.asarray(x, np.float64).reshape(-1, 3) - lo) / size   # noqa: E731
    return scale(v), t, scale(heads), scale(tails)


_SLIVER = 1e-12     # |sin| of a corner's angle below which its triangle counts as flat


def cotangent_matrix(v, t) -> sp.csr_matrix:
    """(m, m) symmetric C with ``C_ij = -Σ cot`` of the angles opposite edge ij (each triangle's cotangent
    times 2 / the number of triangles on the edge, as Blender does for non-manifold edges), rows summing to 0."""
    m = len(v)
    cots = []
    for k in range(3):                    # the angle at corner k, opposite edge (k+1, k+2)
        a, b, c = v[t[:, k]], v[t[:, (k + 1) % 3]], v[t[:, (k + 2) % 3]]
        e1, e2 = b - a, c - a
        cross = np.linalg.norm(np.cross(e1, e2), axis=1)
        # A sliver (collinear corners) has no angle to speak of: its cotangent counts 0, as in Blender,
        # not the 1e296 a division by its rounding error would give (a singular or meaningless solve).
        flat = cross <= _SLIVER * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
        cots.append(np.where(flat, 0.0, (e1 * e2).sum(axis=1) / np.where(flat, 1.0, cross)))
    i = np.concatenate([t[:, 1], t[:, 2], t[:, 0]])
    j = np.concatenate([t[:, 2], t[:, 0], t[:, 1]])
    cot = np.concatenate(cots)
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    key = lo * m + hi
    _, edge, per_edge = np.unique(key, return_inverse=True, return_counts=True)
    w = cot * 2.0 / per_edge[edge]
    off = sp.coo_matrix((np.concatenate([-w, -w]), (np.concatenate([lo, hi]), np.concatenate([hi, lo]))),
                        shape=(m, m)).tocsr()
    return (off - sp.diags(np.asarray(off.sum(axis=1)).ravel())).tocsr()


def vertex_areas(v, t) -> np.ndarray:
    """(m,) mixed Voronoi area of each vertex (Meyer et al. 2002): a triangle's Voronoi parts, or for an obtuse
    triangle half its area to the obtuse corner and a quarter to each other."""
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    sq = [((b - c) ** 2).sum(1), ((c - a) ** 2).sum(1), ((a - b) ** 2).sum(1)]   # opposite corners 0, 1, 2
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    cot = [(sq[(k + 1) % 3] + sq[(k + 2) % 3] - sq[k]) / np.maximum(4.0 * area, 1e-300) for k in range(3)]
    voronoi = np.stack([(sq[(k + 1) % 3] * cot[(k + 1) % 3] + sq[(k + 2) % 3] * cot[(k + 2) % 3]) / 8.0
                        for k in range(3)], axis=1)
    obtuse = np.stack([np.asarray(c_ < 0) for c_ in cot], axis=1)     # cot < 0: the angle at k is obtuse
    any_obtuse = obtuse.any(axis=1)
    share = np.where(obtuse, 0.5, 0.25) * area[:, None]
    parts = np.where(any_obtuse[:, None], share, voronoi)
    return np.bincount(t.ravel(), weights=parts.ravel(), minlength=len(v))


def vertex_normals(v, t) -> np.ndarray:
    """(m, 3) unit vertex normals: the sum of the unit normals of the triangles around each vertex."""
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    fn /= np.maximum(np.linalg.norm(fn, axis=1), 1e-300)[:, None]
    out = np.zeros_like(v)
    for k in range(3):
        np.add.at(out, t[:, k], fn)
    return out / np.maximum(np.linalg.norm(out, axis=1), 1e-300)[:, None]


def nearest_bones(v, normals, heads, tails):
    """Per vertex: the distance d_i to its nearest bone (normal-weighted, see the module docstring), the (m, n)
    bool mask of the bones within DISTANCE_TOLERANCE of it, and (m, n, 3) each bone's nearest point."""
    m, n = len(v), len(heads)
    seg = tails - heads
    length2 = np.maximum((seg * seg).sum(axis=1), 1e-300)
    dist = np.empty(m)
    near = np.empty((m, n), bool)
    closest = np.empty((m, n, 3))
    for start in range(0, m, BLOCK):
        p = v[start:start + BLOCK, None, :]
        s = np.clip(((p - heads[None]) * seg[None]).sum(-1) / length2, 0.0, 1.0)
        q = heads[None] + s[..., None] * seg[None]
        gap = p - q
        euclid = np.linalg.norm(gap, axis=-1)
        cosine = (gap * normals[start:start + BLOCK, None, :]).sum(-1) / np.maximum(euclid, 1e-300)
        d = euclid / (0.5 * (cosine + 1.001))
        lowest = d.min(axis=1)
        dist[start:start + BLOCK] = lowest
        near[start:start + BLOCK] = d <= lowest[:, None] * (1.0 + DISTANCE_TOLERANCE)
        closest[start:start + BLOCK] = q
    return dist, near, closest


def visible(v, t, closest, near) -> np.ndarray:
    """(m, n) bool: the bones of ``near`` each vertex sees, the segment from the vertex to the bone's nearest
    point crossing no triangle that faces against it (:func:`segments_blocked`)."""
    vi, bj = np.nonzero(near)
    out = np.zeros_like(near)
    out[vi, bj] = ~segments_blocked(v, t, v[vi], closest[vi, bj])
    return out


def segments_blocked(v, t, starts, ends) -> np.ndarray:
    """(k,) bool: whether each segment ``starts`` -> ``ends`` (k, 3) crosses a triangle whose normal points
    against it (it enters the mesh: it left it before), its ends moved in by RAY_MARGIN of its length.

    Candidates: points every median edge length along each segment; a triangle the segment crosses has its
    centroid within half a step plus its own reach (centroid to farthest corner) of one of them. Triangles are
    grouped by reach (classes REACH_CLASS apart), each group a k-d tree of centroids searched with its own
    radius (``sparse_distance_matrix``: all pairs at once). Then a vectorised Möller-Trumbore test per
    (segment, triangle) pair, in blocks of PAIRS."""
    from scipy.spatial import cKDTree

    starts, ends = np.asarray(starts, np.float64), np.asarray(ends, np.float64)
    k = len(starts)
    blocked = np.zeros(k, bool)
    if k == 0 or len(t) == 0:
        return blocked
    corners = v[t]
    centre = corners.mean(axis=1)
    reach = np.linalg.norm(corners - centre[:, None], axis=-1).max(axis=1)
    step = max(float(np.median(np.linalg.norm(corners[:, 1] - corners[:, 0], axis=1))), 1e-12)
    length = np.linalg.norm(ends - starts, axis=1)
    count = np.ceil(length / step).astype(np.int64) + 1
    seg, idx = flat_ranges(np.zeros(k, np.int64), count)
    f = idx / np.maximum(count[seg] - 1, 1)
    points = cKDTree(starts[seg] + f[:, None] * (ends[seg] - starts[seg]))
    typical = max(float(np.median(reach)), 1e-300)
    group = np.maximum(np.ceil(np.log(np.maximum(reach, 1e-300) / typical) / np.log(REACH_CLASS)), 0).astype(np.int64)
    pairs = []
    for g in np.unique(group):
        members = np.flatnonzero(group == g)
        near = points.sparse_distance_matrix(cKDTree(centre[members]), 0.5 * step + float(reach[members].max()),
                                             output_type="ndarray")
        pairs.append(np.unique(seg[near["i"]] * len(t) + members[near["j"]]))
    pairs = np.unique(np.concatenate(pairs))
    for first in range(0, len(pairs), PAIRS):
        p = pairs[first:first + PAIRS]
        s_id, t_id = p // len(t), p % len(t)
        hit = _crosses_entering(starts[s_id], ends[s_id], corners[t_id])
        blocked[s_id[hit]] = True
    return blocked


def _crosses_entering(a, b, tri) -> np.ndarray:
    """(q,) bool: segment a -> b (q, 3) (its ends moved in by RAY_MARGIN) crosses triangle ``tri`` (q, 3, 3)
    whose unit normal points against the segment's direction by more than RAY_MARGIN (Möller & Trumbore 1997)."""
    d = b - a
    a = a + RAY_MARGIN * d
    d = d * (1.0 - 2.0 * RAY_MARGIN)
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    pv = np.cross(d, e2)
    det = (e1 * pv).sum(axis=1)
    ok = np.abs(det) > 1e-300
    inv = 1.0 / np.where(ok, det, 1.0)
    tv = a - tri[:, 0]
    u = (tv * pv).sum(axis=1) * inv
    qv = np.cross(tv, e1)
    w = (d * qv).sum(axis=1) * inv
    s = (e2 * qv).sum(axis=1) * inv
    n = np.cross(e1, e2)
    facing = (n * d).sum(axis=1) < -RAY_MARGIN * np.linalg.norm(n, axis=1) * np.linalg.norm(d, axis=1)
    return ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (s >= 0) & (s <= 1) & facing


def _visibility_where_solvable(seen, near, t, m) -> np.ndarray:
    """``seen``, with the nearest bones counted without visibility in every connected part of the mesh where no
    vertex sees one (a part with no heat source has no solution)."""
    adj = sp.coo_matrix((np.ones(3 * len(t)), (t.ravel(), np.roll(t, 1, axis=1).ravel())), shape=(m, m))
    parts, label = connected_components(adj, directed=False)
    lit = np.bincount(label, weights=seen.any(axis=1).astype(np.float64), minlength=parts) > 0
    dark = ~lit[label]
    if dark.any():
        seen = seen.copy()
        seen[dark] = near[dark]
    return seen


def weight_limit(w) -> np.ndarray:
    """``w`` (any shape) under Blender's weight limit: under WEIGHT_FLOOR 0, from WEIGHT_FLOOR to WEIGHT_RAMP a ramp
    from 0 to WEIGHT_RAMP (continuous), above it unchanged."""
    return np.where(w < WEIGHT_FLOOR, 0.0,
                    np.where(w < WEIGHT_RAMP, (w - WEIGHT_FLOOR) / (WEIGHT_RAMP - WEIGHT_FLOOR) * WEIGHT_RAMP, w))


def _limited_rows(w, near, limit: bool) -> sp.csr_matrix:
    """(m, n) CSR: with ``limit`` Blender's weight limit (under WEIGHT_FLOOR dropped, a ramp up to WEIGHT_RAMP),
    without it only what the solver's rounding leaves below 0 dropped; rows scaled to sum 1; a row left empty
    takes its nearest bones."""
    if limit:
        w = weight_limit(w)
    else:
        w = np.where(w > 1e-12, w, 0.0)
    total = w.sum(axis=1)
    empty = total <= 0
    w[empty] = near[empty]
    total = w.sum(axis=1)
    return sp.csr_matrix(w / total[:, None])
