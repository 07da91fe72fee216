"""Reeb-path channel of the fused descriptor: a profile of each endpoint's path to the root.

The paper's three numbers per endpoint (Section 4.3.1) say where a limb ends,
not how long or how thick it is, or where it branches. Here every endpoint of
the pruned skeleton gets the shortest path to the root (Dijkstra, Euclidean
edge lengths, as in Section 4.3.1) and, along it, sampled where the field has
dropped by the fractions 0, 1/K, ..., (K-1)/K of its drop from the endpoint
to the root (a band node's field is its band's middle level, a joint node's
its level, the root's 0):

* the area carried so far: the area of the path's nodes from the endpoint up
  to that point, over the surface area (a limb's thickness is its slope);
* the length of the path so far (Euclidean, between node positions), in
  units of √(surface area);

plus the endpoint's field value times ``field_length``, the length the
field's range stands for: 1 + 2K numbers (:data:`PROFILE_SIZE`), all ratios
of areas and lengths, so invariant to rotation, translation and scale. The
descriptor builds the skeleton on the intrinsic biharmonic field
(:mod:`.intrinsic_field`, which gives ``field_length``), so the samples and
the first K + 1 numbers are intrinsic: a bent limb keeps its endpoint and
them; only the node polyline's length bends a little with it (descriptor
version 4; version 3 sampled the distance to the centroid in space along the
paper's field, at fractions of the arc length).

``path_profiles(skeleton, endpoint_nodes, field_length)`` -> (n, PROFILE_SIZE), one row per
endpoint in the order given (the canonical order of
:func:`~.features.endpoint_features`). Two shapes are compared as the
``"optimal"`` method compares endpoint features: the minimum-cost assignment
of rows, an unmatched row costing its norm, plus the difference in loop count
(:data:`LOOP_COST` each): :func:`profile_distances`, for one shape against many.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import dijkstra

from .matching import optimal_dissimilarities
from ..skeleton.reeb import NODE_BAND, ReebSkeleton

__all__ = ["path_profiles", "profile_distances", "assignment_lower_bounds", "PROFILE_SAMPLES", "PROFILE_SIZE",
           "LOOP_COST"]

PROFILE_SAMPLES = 8
PROFILE_SIZE = 1 + 2 * PROFILE_SAMPLES
# What one loop more or less adds to the profile distance (about one unmatched short limb).
LOOP_COST = 0.5


def path_profiles(skeleton: ReebSkeleton, endpoint_nodes, field_length: float) -> np.ndarray:
    """(n, PROFILE_SIZE) profiles of the endpoints' paths to the root; see the module docstring.

    ``field_length``: the length the skeleton's field range [0, 1] stands for, in units of √(surface area).
    """
    ends = np.asarray(endpoint_nodes, dtype=np.int64)
    out = np.zeros((len(ends), PROFILE_SIZE))
    total = float(skeleton.area.sum())
    if len(ends) == 0 or not total > 0:
        return out
    unit = np.sqrt(total)
    _, pred = dijkstra(skeleton.adjacency(weighted=True), directed=False, indices=skeleton.root,
                       return_predecessors=True)
    level = node_levels(skeleton)
    fractions = np.arange(PROFILE_SAMPLES) / PROFILE_SAMPLES
    for row, end in enumerate(ends):
        path = _path_to_root(pred, int(end), skeleton.root)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(skeleton.positions[path], axis=0), axis=1))])
        drop = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(level[path])))])
        # Samples at fractions of the field's drop from the endpoint to the root (of the arc where it has none).
        along = drop / drop[-1] if drop[-1] > 0 else arc / max(arc[-1], 1e-300)
        out[row, 0] = level[end] * field_length
        out[row, 1:1 + PROFILE_SAMPLES] = np.interp(fractions, along, np.cumsum(skeleton.area[path]) / total)
        out[row, 1 + PROFILE_SAMPLES:] = np.interp(fractions, along, arc / unit)
    return out


def node_levels(skeleton: ReebSkeleton) -> np.ndarray:
    """(k,) the field at each node: a band node's band middle, a joint node's level, the root's the lower
    level of the lowest band it joins (0 where the field's least value is 0: the drop to the root is then
    half a band, as it is where that least value is above 0, the intrinsic field's off-surface centre)."""
    levels = skeleton.levels
    band = np.clip(skeleton.band, 0, len(levels) - 2)
    out = np.where(skeleton.kind == NODE_BAND, 0.5 * (levels[band] + levels[band + 1]),
                   levels[np.clip(skeleton.band, 0, len(levels) - 1)])
    e, root = skeleton.edges, skeleton.root
    joined = np.concatenate([e[e[:, 0] == root, 1], e[e[:, 1] == root, 0]])
    out[root] = levels[np.clip(skeleton.band[joined], 0, len(levels) - 1)].min() if len(joined) else 0.0
    return out


def _path_to_root(pred: np.ndarray, node: int, root: int) -> np.ndarray:
    path = [node]
    while node != root and pred[node] >= 0:
        node = int(pred[node])
        path.append(node)
    return np.array(path, dtype=np.int64)


def profile_distances(query, stack, query_loops, loops) -> np.ndarray:
    """Distances of one shape's profiles ``query`` (n1, P) to G shapes with n2 endpoints each,
    ``stack`` (G, n2, P): the minimum-cost assignment of rows (an unmatched row costs its norm),
    plus LOOP_COST per loop of difference (``loops`` (G,)) -> (G,). With G queries (G, n1, P) and
    ``query_loops`` (G,), pair by pair."""
    return optimal_dissimilarities(query, stack) + LOOP_COST * np.abs(np.asarray(loops) - np.asarray(query_loops))


def assignment_lower_bounds(q: np.ndarray, stack: np.ndarray) -> np.ndarray:
    """Lower bounds (G,) of the minimum-cost assignment with a miss cost (the "optimal" D, and the path
    channel without its loop term) of rows ``q`` (n1, d) against ``stack`` (G, n2, d): each row of either
    side pays at least the cheaper of its nearest partner and its own norm (the miss cost)."""
    qn = np.linalg.norm(q, axis=1)
    g, n = stack.shape[:2]
    if n == 0 or len(q) == 0:
        sn = np.linalg.norm(stack, axis=2).sum(axis=1) if n else np.zeros(g)
        return qn.sum() + sn
    phi = np.linalg.norm(q[None, :, None, :] - stack[:, None, :, :], axis=3)
    lb_q = np.minimum(phi.min(axis=2), qn[None, :]).sum(axis=1)
    lb_s = np.minimum(phi.min(axis=1), np.linalg.norm(stack, axis=2)).sum(axis=1)
    return np.maximum(lb_q, lb_s)
