"""A rig from a Reeb skeleton, its skinning weights from the level bands (the fallback of Blender's heat).

``band_weights(skeleton, layout, vertices (m, 3), field (m,))`` -> scipy.sparse CSR (m, n), rows summing to 1;
``layout`` is the :class:`~.bones.RigLayout` of the same skeleton.

Weights
-------
Every vertex belongs to a node (``skeleton.vertex_node``: a component of a level band). A node's weight
goes to the bones around it: its arc-length position on its chain interpolated linearly between the
centres of the chain's bones; a chain's start node belongs to the chain that arrives there, or to the
root bone. Across neighbouring bands the weights are blended towards the root: a vertex of node a with
field value f takes ``s_b = clip(1 - |f - L_ab| / w_a, 0, 1)`` of the weights of each upstream neighbour
b (nearer the root), with L_ab the level of the curve between a and b and w_a the width of a's band, and
``1 - max s`` of a's own. At the level curve that is all of b's, which is what b's own vertices have: the
weights are continuous across bands (the bands are cut exactly, so the curve is exactly there), and a
junction's band never moves with the limbs hanging from it. All of it is two sparse products,
``(m, k) @ (k, n)``. Vertices no triangle uses take their nearest node.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..mesh.kernels import flat_ranges
from ..skeleton.reeb import NODE_JOINT, ReebSkeleton
from .bones import RigLayout

__all__ = ["band_weights"]


def band_weights(skeleton: ReebSkeleton, layout: RigLayout, vertices, field) -> sp.csr_matrix:
    """(m, n_bones) CSR skinning weights, every row summing to 1, from the skeleton's bands:
    ``vertices`` (m, 3) and ``field`` (m,) the values the skeleton was sliced by; see the module docstring."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(field.values if hasattr(field, "values") else field, dtype=np.float64)
    m = len(v)
    if f.shape != (m,):
        raise ValueError(f"the field has shape {f.shape}, the mesh {m} vertices")
    node = np.asarray(skeleton.vertex_node, dtype=np.int64)
    if node.shape != (m,):
        raise ValueError(f"the skeleton has {len(node)} vertex nodes, the mesh {m} vertices")
    pos = skeleton.positions
    node_bones = _nodes_with_weights(layout.node_bones, pos, layout)
    weighted = np.flatnonzero(np.diff(node_bones.indptr) > 0)
    loose = node < 0
    if loose.any():
        from scipy.spatial import cKDTree

        node = node.copy()
        node[loose] = weighted[cKDTree(pos[weighted]).query(v[loose])[1]]
    blend = _band_blend(skeleton, node, f, layout.node_distance)
    w = (blend @ node_bones).tocsr()
    w.eliminate_zeros()
    sums = np.add.reduceat(w.data, w.indptr[:-1]) if w.nnz else np.zeros(m)
    w.data /= np.repeat(sums, np.diff(w.indptr))
    return w


def _nodes_with_weights(node_bones: sp.csr_matrix, pos: np.ndarray, layout: RigLayout) -> sp.csr_matrix:
    """``node_bones`` with every node that has none given its nearest bone (by distance to the segment)."""
    empty = np.flatnonzero(np.diff(node_bones.indptr) == 0)
    if len(empty) == 0:
        return node_bones
    p = pos[empty][:, None, :]
    h, d = layout.heads[None], (layout.tails - layout.heads)[None]
    t = np.clip(((p - h) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0.0, 1.0)
    near = np.argmin(np.linalg.norm(h + t[..., None] * d - p, axis=-1), axis=1)
    extra = sp.csr_matrix((np.ones(len(empty)), (empty, near)), shape=node_bones.shape)
    return (node_bones + extra).tocsr()


def _band_blend(skeleton: ReebSkeleton, node: np.ndarray, f: np.ndarray, dist: np.ndarray) -> sp.csr_matrix:
    """(m, k) CSR: each vertex's share of its own node and of its node's upstream neighbours (bands)."""
    m, k = len(f), skeleton.n_nodes
    adj = skeleton.adjacency().tocoo()
    up = dist[adj.col] < dist[adj.row]                 # slots a -> b towards the root only
    a_of, b_of = adj.row[up], adj.col[up]
    order = np.argsort(a_of, kind="stable")
    a_of, b_of = a_of[order], b_of[order]
    indptr_up = np.concatenate([[0], np.cumsum(np.bincount(a_of, minlength=k))])
    # Per slot: the level of the curve between a and b, and the width of a's band.
    levels, band = skeleton.levels, skeleton.band
    ka, kb = band[a_of], band[b_of]
    inside = (ka >= 0) & (ka < len(levels) - 1)
    ka_safe = np.where(inside, ka, 0)
    curve = np.where(skeleton.kind[b_of] == NODE_JOINT, levels[np.clip(kb, 0, len(levels) - 1)],
                     np.where(kb > ka, levels[ka_safe + 1], levels[ka_safe]))
    width = np.where(inside, levels[ka_safe + 1] - levels[ka_safe], np.inf)
    count = np.diff(indptr_up)[node]
    owner, slot = flat_ranges(indptr_up[node], count)   # one pair per vertex and upstream neighbour, by vertex
    # All of b's weight at the level curve, none at the far side of a's band.
    share = np.clip(1.0 - np.abs(f[owner] - curve[slot]) / width[slot], 0.0, 1.0)
    most = np.zeros(m)
    has = count > 0
    if len(share):
        most[has] = np.maximum.reduceat(share, (np.cumsum(count) - count)[has])
    # Row by row, the vertex's own node, then its upstream neighbours: pair p lands at p + owner[p] + 1.
    indptr = np.concatenate([[0], np.cumsum(count + 1)])
    cols = np.empty(indptr[-1], dtype=np.int64)
    vals = np.empty(indptr[-1])
    cols[indptr[:-1]], vals[indptr[:-1]] = node, 1.0 - most
    where = np.arange(len(share)) + owner + 1
    cols[where], vals[where] = b_of[slot], share
    return sp.csr_matrix((vals, cols, indptr), shape=(m, k))
