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

Vertices at one position are welded first (a soup diffuses as its surface); a vertex no triangle uses is not
diffused, only limited and scaled as every row.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..mesh.weld import weld_coincident
from .heat import cotangent_matrix, vertex_areas, weight_limit

__all__ = ["smoothed_weights"]

_AREA_EPS = 1e-12   # a vertex's area floor, relative to the mean (a vertex of slivers only still has a row)


def smoothed_weights(vertices, triangles, weights, tau: float) -> sp.csr_matrix:
    """(m, n) CSR: ``weights`` (m, n, dense or sparse) after one implicit diffusion step of ``tau`` (a share
    of the surface's area; 0: ``weights`` as they are), Blender's weight limit, rows scaled to sum 1. See the module
    docstring."""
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
    system = (sp.diags(mass) + t * cotangent_matrix(v, tris)).tocsc()
    lu = splu(system, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    out = lu.solve(np.ascontiguousarray(mass[:, None] * source))
    return _limited(out[back])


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
