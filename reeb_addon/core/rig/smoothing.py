"""Skinning weights smoothed along the surface: one implicit diffusion step, scale- and resolution-free.

``smoothed_weights(vertices (m, 3), triangles (F, 3), weights (m, n), tau)`` -> scipy.sparse CSR (m, n), rows
summing to 1 (a row the weights left empty takes its neighbours' by the diffusion).

Equation
--------
What a rigger does after *Automatic Weights* is *Weight Paint ▸ Smooth*: it lowers the weights' gradients at
the joints, and a steep gradient is what stretches (or folds) edges when a limb turns. Here the smoothing is one
backward-Euler step of the heat equation on the surface, for every bone's column at once,

    (M + t C) W' = M W,

M the (m, m) diagonal mixed Voronoi area of each vertex (Meyer et al. 2002) and C the (m, m) cotangent stiffness
(both from :mod:`.heat`, the ones of our bone heat), on the mesh normalised to a unit largest extent, with
``t = tau * A``, A the total area of that unit-size mesh: t C has the units of M, so tau is a share of the
surface's area and the step is the same at any object size and any resolution (a finer mesh of the same surface
has the same M and C as operators). The diffusion runs along the surface only: parts that touch in space (a hand
beside a thigh) exchange nothing. One sparse factorisation (SuperLU, symmetric mode: M + t C is symmetric
positive definite) serves every column. Each column keeps its total mass (Σ M W' = Σ M W), and rows summing to 1
stay so (C annihilates constants); then Blender's weight limit (:func:`.heat.weight_limit`: under 0.025 dropped,
a ramp up to 0.05, continuous, so a dropped tail leaves no step for a turned limb to tear) and rows scaled to sum
1.

**Scaled by the bones** (``bone_lengths``, an experiment of issue 26, not the default: docs/BENCHMARKS.md, "Bending",
"A diffusion length per bone"): instead of one t for the whole surface, each edge's conductance is kappa times the
squared bone length L^2 there,

    (M + kappa C_L) W' = M W,    (C_L)_ij = C_ij * 2 / (1/L_i^2 + 1/L_j^2),    1/L_i^2 = Σ_k w_ik / L_k^2 / Σ_k w_ik,

so a joint's blend is about sqrt(kappa) times the bones meeting there: a finger's short, a leg's long (the harmonic
mean leans to the shorter bone). A bone of infinite length (the body stub at the skeleton's root) has no say: its
vertices take the other bones' length, or the longest where it is alone. Still symmetric positive definite, one
factorisation for every column, rows summing to 1 kept, the same at any object size (L is taken at the unit size).

Vertices at one position are welded first (a soup diffuses as its surface); a vertex no triangle uses is not
diffused, only limited and scaled as every row.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..mesh.weld import weld_coincident
from .heat import cotangent_matrix, vertex_areas, weight_limit

__all__ = ["smoothed_weights", "bone_scaled_stiffness"]

_AREA_EPS = 1e-12   # a vertex's area floor, relative to the mean (a vertex of slivers only still has a row)


def smoothed_weights(vertices, triangles, weights, tau: float, bone_lengths=None) -> sp.csr_matrix:
    """(m, n) CSR: ``weights`` (m, n, dense or sparse) after one implicit diffusion step, Blender's weight limit,
    rows scaled to sum 1. Without ``bone_lengths``: the step ``tau`` (a share of the surface's area; 0:
    ``weights`` as they are) everywhere. With ``bone_lengths`` (n,) (each column's bone length, in the units of
    ``vertices``): ``tau`` is kappa, the step at each vertex kappa times the square of the bones' length there
    (:func:`bone_scaled_stiffness`). See the module docstring."""
    w = weights.toarray() if sp.issparse(weights) else np.array(weights, np.float64)
    w = np.asarray(w, np.float64)
    if not np.isfinite(w).all():
        raise ValueError("weights to smooth must be finite (a NaN would spread over its whole part)")
    if tau <= 0 or w.size == 0:
        return sp.csr_matrix(w)           # off: the weights as they are (the limit is not idempotent)
    welded, tris, back = weld_coincident(np.asarray(vertices, np.float64),
                                         np.asarray(triangles, np.int64).reshape(-1, 3), return_inverse=True)
    tris = tris[(tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 2] != tris[:, 0])]
    if len(tris) == 0:
        return sp.csr_matrix(w)
    v = unit_size(welded, tris)
    mass = vertex_areas(v, tris)
    used = np.zeros(len(v), bool)
    used[tris.ravel()] = True
    mass = np.where(used, np.maximum(mass, _AREA_EPS * mass[used].mean()), 1.0)
    t = tau * float(mass[used].sum())
    # The welded vertex's weights: the mean of the vertices at its position (they agree for any weighting
    # of positions; a soup's copies may not).
    count = np.bincount(back, minlength=len(v)).astype(np.float64)
    source = np.stack([np.bincount(back, weights=w[:, j], minlength=len(v)) for j in range(w.shape[1])], 1)
    source /= np.maximum(count, 1.0)[:, None]
    stiffness = cotangent_matrix(v, tris)
    if bone_lengths is None:
        stiffness = t * stiffness
    else:
        size = float(np.ptp(welded[np.unique(tris)], axis=0).max()) or 1.0
        stiffness = tau * bone_scaled_stiffness(stiffness, source, np.asarray(bone_lengths, np.float64) / size)
    system = (sp.diags(mass) + stiffness).tocsc()
    lu = splu(system, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    out = lu.solve(np.ascontiguousarray(mass[:, None] * source))
    return _limited(out[back])


def bone_scaled_stiffness(stiffness, weights, lengths) -> sp.csr_matrix:
    """(m, m) ``stiffness`` (a cotangent stiffness, rows summing to 0) with each edge ij's conductance scaled by
    the squared bone length at it: ``L_i^2``, the weighted harmonic mean of the squared ``lengths`` (n,) of the
    bones by vertex i's ``weights`` (m, n) row (bones of infinite length left out; a row of those only takes the
    longest finite one), and the edge's the harmonic mean of its two ends'. The harmonic mean leans to the shorter
    bone at a joint, so a finger's blend stays a finger's; rows still sum to 0 (constants, so rows summing to 1,
    are kept) and the matrix stays symmetric."""
    lengths = np.asarray(lengths, np.float64)
    has_say = np.isfinite(lengths)
    inverse = np.where(has_say, 1.0 / np.maximum(np.where(has_say, lengths, 1.0), 1e-9) ** 2, 0.0)
    total = weights[:, has_say].sum(axis=1)
    per_vertex = (weights @ inverse) / np.where(total > 0, total, 1.0)
    loosest = inverse[has_say].min() if has_say.any() else 1.0
    per_vertex = np.where(total > 0, np.maximum(per_vertex, 1e-300), loosest)   # no bone with a say: the longest
    off = sp.triu(stiffness, k=1).tocoo()
    conductance = 2.0 / (per_vertex[off.row] + per_vertex[off.col])
    scaled = sp.coo_matrix((off.data * conductance, (off.row, off.col)), shape=stiffness.shape).tocsr()
    scaled = scaled + scaled.T
    return (scaled - sp.diags(np.asarray(scaled.sum(axis=1)).ravel())).tocsr()


def unit_size(v, t) -> np.ndarray:
    """(m, 3) ``v`` translated and scaled so the used vertices' largest extent is 1."""
    used = v[np.unique(t)]
    size = float(np.ptp(used, axis=0).max())
    return (v - used.min(axis=0)) / (size if size > 0 else 1.0)


def _limited(w) -> sp.csr_matrix:
    """(m, n) CSR: ``w`` under Blender's weight limit, rows scaled to sum 1; a row the limit empties keeps its
    largest weight."""
    w = np.where(w > 0.0, w, 0.0)
    top = w.max(axis=1, keepdims=True) if w.size else w
    kept = weight_limit(w)
    kept = np.where((kept.sum(axis=1, keepdims=True) > 0) | (w < top), kept, w)
    total = kept.sum(axis=1)
    return sp.csr_matrix(kept / np.where(total > 0, total, 1.0)[:, None])
