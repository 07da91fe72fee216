"""Endpoint features of a skeleton (Section 4.3.1).

``endpoint_features(skeleton)`` returns an (n_endpoints, 3) float64 array with,
for each endpoint ``v_i`` (a node of degree 1 that is not the root):

0. relative node area ``a_i``: the area the node carries / the mesh area;
1. relative node path ``dv_i = Σ_k dist(v_i, v_k) / Σ_k dist(c, v_k)``;
2. relative centroid path ``dc_i = dist(c, v_i) / Σ_k dist(c, v_k)``;

where ``dist`` is the Dijkstra shortest path on the skeleton with Euclidean
edge lengths and ``c`` the root node. All three are ratios of areas or of
lengths, so they are invariant to rotation, translation and scale.

Rows are in a canonical order (``dc`` descending, then ``a``, then ``dv``),
not in node order, so the same shape meshed or numbered differently gives the
same array; Algorithm 2, which walks the endpoints in order, is then
well-defined. With one endpoint ``dv = 0``; with none the array is (0, 3).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import dijkstra

from ..skeleton.reeb import ReebSkeleton

__all__ = ["endpoint_features", "FEATURE_NAMES"]

FEATURE_NAMES = ("relative_node_area", "relative_node_path", "relative_centroid_path")


def endpoint_features(skeleton: ReebSkeleton, *, return_nodes: bool = False):
    """(n, 3) features of Section 4.3.1; with ``return_nodes`` also the (n,) endpoint node ids."""
    ends = skeleton.endpoints
    if len(ends) == 0:
        empty = np.zeros((0, 3))
        return (empty, ends) if return_nodes else empty
    total_area = float(skeleton.area.sum())
    sources = np.concatenate([[skeleton.root], ends])
    dist = dijkstra(skeleton.adjacency(weighted=True), directed=False, indices=sources)
    to_ends = dist[:, ends]
    # Unreachable endpoints cannot occur (the root joins every part); guard anyway.
    to_ends = np.where(np.isfinite(to_ends), to_ends, 0.0)
    from_root = to_ends[0]
    root_sum = float(from_root.sum())
    if root_sum <= 0.0:
        root_sum = 1.0
    a = skeleton.area[ends] / total_area if total_area > 0 else np.zeros(len(ends))
    dv = to_ends[1:].sum(axis=1) / root_sum
    dc = from_root / root_sum
    feats = np.stack([a, dv, dc], axis=1)
    order = np.lexsort((feats[:, 1], feats[:, 0], -feats[:, 2]))
    feats = feats[order]
    return (feats, ends[order]) if return_nodes else feats
