"""A rig from a Reeb skeleton: the bone layout of an armature and skinning weights from the bands.

``rig_layout(skeleton, bones_per_branch=3)`` -> :class:`RigLayout` (n bones);
``band_weights(skeleton, layout, vertices (m, 3))`` -> scipy.sparse CSR (m, n), rows summing to 1.

Bones
-----
The skeleton (pruned, see :mod:`.pruning`) is cut into *branches*: maximal paths whose inner nodes have
degree 2, between *key nodes* (the root, junctions, endpoints). Each branch becomes one chain of
``bones_per_branch`` bones of equal length along the branch's polyline (arc-length subdivision). Chains
point away from the root: a shortest-path tree from the root (Dijkstra over the edge lengths) orients
them. On a branch that closes a loop the tree arrives from both ends; the edge it never uses holds the
point farthest from the root along the graph, ``t = (len + d_b - d_a) / 2`` from its end ``a``, and the
branch becomes two chains, one from each end, that meet there: a loop never makes a cycle of parents.
A chain's first bone is parented to the last bone of the chain that arrives at its start (none at the
root); parent distances from the root strictly decrease, so parents form a forest.

Names say what a chain is: ``limb.NN.i`` ends at an endpoint, ``loop.NN.i`` is half of a loop,
``trunk.NN.i`` joins the root and junctions (NN the chain, i the bone from 1). Rolls are consistent along
a chain: each bone's z axis is one reference axis of its chain (the world axis least aligned with the
chain's start-to-tip direction) made perpendicular to the bone.

Weights
-------
Every vertex belongs to a node (``skeleton.vertex_node``: a component of a level band). A node's weight
goes to the bones around it: its arc-length position on its chain interpolated linearly between the
centres of the chain's bones (a chain's start node belongs to the chain that arrives there). Across
neighbouring bands the vertex weights are blended: a vertex of node a gets node b's weights in
proportion to ``t_b``, its projection onto the edge a-b as a fraction of the edge (clipped to [0, 1]),
and a's own by ``1 - max t``; at the level curve between two bands both sides give the same mix. All of it
is two sparse products, ``(m, k) @ (k, n)``. Vertices no triangle uses take their nearest node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from .kernels import flat_ranges
from .parameters import BONES_PER_BRANCH, DEFAULT_BONES_PER_BRANCH
from .skeleton import ReebSkeleton

__all__ = ["RigLayout", "rig_layout", "band_weights", "CHAIN_LIMB", "CHAIN_TRUNK", "CHAIN_LOOP"]

CHAIN_LIMB, CHAIN_TRUNK, CHAIN_LOOP = "limb", "trunk", "loop"
# Chains shorter than this share of the skeleton's extent get no bones (Blender deletes zero-length bones).
MIN_LENGTH = 1e-4


@dataclass
class RigLayout:
    """The bones of a rig, in the skeleton's (the mesh's) coordinates.

    heads, tails : (n, 3) bone ends; z_axes : (n, 3) unit bone z axes (the roll), perpendicular to each bone.
    parents : (n,) int64 parent bone, -1 for none; connected : (n,) bool, head at the parent's tail.
    names : n names ``<kind>.<chain>.<bone>``; chain : (n,) int64 chain of each bone.
    chain_kind : (c,) str; chain_start / chain_end : (c,) int64 skeleton nodes (-1: a loop's meeting point).
    node_bones : (k, n) CSR weight of each skeleton node on each bone (rows sum to 1).
    """

    heads: np.ndarray
    tails: np.ndarray
    z_axes: np.ndarray
    parents: np.ndarray
    connected: np.ndarray
    names: list
    chain: np.ndarray
    chain_kind: np.ndarray
    chain_start: np.ndarray
    chain_end: np.ndarray
    node_bones: sp.csr_matrix

    @property
    def n_bones(self) -> int:
        return len(self.heads)

    def chain_bones(self, c: int) -> np.ndarray:
        """Bones of chain ``c``, from its start to its tip."""
        return np.flatnonzero(self.chain == c)

    def chain_of_endpoint(self, node: int) -> int:
        """The chain whose tip is skeleton node ``node`` (an endpoint), or -1."""
        hit = np.flatnonzero(self.chain_end == node)
        return int(hit[0]) if len(hit) else -1


@dataclass
class _Chain:
    """One chain before its bones: skeleton nodes it owns, its polyline (q, 3) and arc positions (q,)."""

    kind: str
    start: int                # key node it starts at
    end: int                  # key node at its tip, -1 for a loop's meeting point
    points: np.ndarray        # (q, 3) polyline from start to tip
    nodes: np.ndarray         # skeleton node of each polyline point, -1 for the meeting point
    distance: float           # graph distance of its start from the root
    parent: int = -1          # chain arriving at its start, -1 at the root


def rig_layout(skeleton: ReebSkeleton, bones_per_branch: int = DEFAULT_BONES_PER_BRANCH) -> RigLayout:
    """The bones of ``skeleton`` (pruned); see the module docstring. ValueError if nothing is long enough."""
    n_per = BONES_PER_BRANCH.check(bones_per_branch, integer=True)
    pos = np.asarray(skeleton.positions, dtype=np.float64)
    extent = float(np.linalg.norm(pos.max(0) - pos.min(0))) if len(pos) else 0.0
    dist, pred = _tree_from_root(skeleton)
    chains = sorted(_chains(skeleton, dist, pred), key=lambda c: (c.distance, c.start, c.kind))
    chains = _linked(chains, [_length(c.points) > MIN_LENGTH * extent for c in chains])
    if not chains or extent == 0.0:
        raise ValueError("the skeleton has no branch long enough for a bone")
    return _bones(chains, n_per, skeleton.n_nodes, extent)


def _tree_from_root(skeleton: ReebSkeleton):
    """Graph distance (k,) of every node from the root and its predecessor (k,) in the shortest-path tree."""
    dist, pred = dijkstra(skeleton.adjacency(weighted=True), directed=False, indices=skeleton.root,
                          return_predecessors=True)
    return dist, pred


def _length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _branches(skeleton: ReebSkeleton) -> list[list[int]]:
    """Node paths between key nodes (root, degree != 2), each edge in exactly one."""
    k = skeleton.n_nodes
    neighbours: list[list[tuple[int, int]]] = [[] for _ in range(k)]
    for e, (a, b) in enumerate(skeleton.edges.tolist()):
        neighbours[a].append((b, e))
        neighbours[b].append((a, e))
    deg = skeleton.degree
    key = deg != 2
    key[skeleton.root] = True
    used = np.zeros(len(skeleton.edges), bool)
    out = []
    for start in np.flatnonzero(key).tolist():
        for nxt, e in neighbours[start]:
            if used[e]:
                continue
            used[e] = True
            path = [start, nxt]
            while not key[path[-1]]:
                nxt, e = next((n, f) for n, f in neighbours[path[-1]] if not used[f])
                used[e] = True
                path.append(nxt)
            out.append(path)
    return out


def _chains(skeleton: ReebSkeleton, dist: np.ndarray, pred: np.ndarray) -> list[_Chain]:
    """Each branch as one chain pointing away from the root, or as two chains meeting on a loop."""
    pos = skeleton.positions
    deg = skeleton.degree
    root = skeleton.root
    out = []
    for path in _branches(skeleton):
        path = np.asarray(path)
        if not np.isfinite(dist[path]).all():
            continue  # not connected to the root (a skeleton never has such a node)
        forward = pred[path[1:]] == path[:-1]
        backward = pred[path[:-1]] == path[1:]
        if forward.all() or backward.all():
            if backward.all():
                path = path[::-1]
            tip = int(path[-1])
            kind = CHAIN_LIMB if deg[tip] == 1 and tip != root else CHAIN_TRUNK
            out.append(_Chain(kind, int(path[0]), tip, pos[path], path, float(dist[path[0]])))
            continue
        j = int(np.argmin(forward))  # the one edge the tree never uses: (path[j], path[j + 1])
        a, b = int(path[j]), int(path[j + 1])
        length = float(np.linalg.norm(pos[b] - pos[a]))
        t = 0.5 if length == 0 else float(np.clip((length + dist[b] - dist[a]) / (2 * length), 0.0, 1.0))
        meet = pos[a] + t * (pos[b] - pos[a])
        for half in (path[: j + 1], path[j + 1:][::-1]):
            points = np.concatenate([pos[half], meet[None]])
            nodes = np.concatenate([half, [-1]])
            out.append(_Chain(CHAIN_LOOP, int(half[0]), -1, points, nodes, float(dist[half[0]])))
    return out


def _linked(chains: list[_Chain], keep: list[bool]) -> list[_Chain]:
    """The kept chains, each with its parent: the chain whose tip is its start. A chain dropped for being
    too short hands its children to the chain it would have hung from."""
    arriving: dict[int, int] = {}
    for i, c in enumerate(chains):
        if c.end >= 0:
            arriving.setdefault(c.end, i)
    new_index = np.cumsum(keep) - 1
    out = []
    for i, c in enumerate(chains):
        if not keep[i]:
            continue
        parent = arriving.get(c.start, -1)
        while parent >= 0 and not keep[parent]:
            parent = arriving.get(chains[parent].start, -1)
        c.parent = int(new_index[parent]) if parent >= 0 else -1
        out.append(c)
    return out


def _bones(chains: list[_Chain], n_per: int, n_nodes: int, extent: float) -> RigLayout:
    """Subdivide every chain evenly into bones; names, parents, rolls and node weights."""
    heads, tails, zs, parents, connected, names, chain_of = [], [], [], [], [], [], []
    last_bone = []
    rows, cols, vals = [], [], []
    for ci, c in enumerate(chains):
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c.points, axis=0), axis=1))])
        n = int(max(1, min(n_per, s[-1] // (MIN_LENGTH * extent))))
        ends = np.stack([np.interp(np.linspace(0.0, s[-1], n + 1), s, c.points[:, i]) for i in range(3)], 1)
        first = len(heads)
        heads.extend(ends[:-1])
        tails.extend(ends[1:])
        zs.extend(_rolls(ends))
        parent_bone = last_bone[c.parent] if c.parent >= 0 else -1
        parents.extend([parent_bone] + list(range(first, first + n - 1)))
        connected.extend([parent_bone >= 0] + [True] * (n - 1))
        names.extend(f"{c.kind}.{ci:02d}.{b + 1}" for b in range(n))
        chain_of.extend([ci] * n)
        last_bone.append(first + n - 1)
        r, b, w = _node_bone_weights(c, s, n, first)
        rows.append(r), cols.append(b), vals.append(w)
    n_bones = len(heads)
    weights = _complete_rows(sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                           shape=(n_nodes, n_bones)).tocsr(), chains, last_bone)
    return RigLayout(
        heads=np.asarray(heads), tails=np.asarray(tails), z_axes=np.asarray(zs),
        parents=np.asarray(parents, dtype=np.int64), connected=np.asarray(connected, bool), names=names,
        chain=np.asarray(chain_of, dtype=np.int64), chain_kind=np.array([c.kind for c in chains]),
        chain_start=np.array([c.start for c in chains], dtype=np.int64),
        chain_end=np.array([c.end for c in chains], dtype=np.int64), node_bones=weights)


def _rolls(ends: np.ndarray) -> np.ndarray:
    """(n, 3) z axis of each bone between ``ends`` (n + 1, 3): the chain's reference axis, made perpendicular."""
    d = np.diff(ends, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u = ends[-1] - ends[0]
    u = u / np.linalg.norm(u) if np.linalg.norm(u) > 0 else d[0]
    ref = np.eye(3)[int(np.argmin(np.abs(u)))]
    z = ref - (d @ ref)[:, None] * d
    norm = np.linalg.norm(z, axis=1)
    # A bone along the reference axis: any axis perpendicular to it, the next one least aligned.
    for i in np.flatnonzero(norm < 1e-6):
        alt = np.eye(3)[int(np.argsort(np.abs(d[i]))[1])]
        z[i] = alt - (d[i] @ alt) * d[i]
        norm[i] = np.linalg.norm(z[i])
    return z / norm[:, None]


def _node_bone_weights(c: _Chain, s: np.ndarray, n: int, first: int):
    """(nodes, bones, weights) of the chain's nodes (its start excluded) between its bones' centres."""
    own = np.flatnonzero(c.nodes >= 0)
    own = own[own > 0]  # the start belongs to the chain arriving there (or, at the root, see _complete_rows)
    x = s[own] / s[-1] * n - 0.5                       # position in bone-centre units
    lo = np.clip(np.floor(x), 0, n - 1).astype(np.int64)
    hi = np.minimum(lo + 1, n - 1)
    frac = np.clip(x - lo, 0.0, 1.0)
    frac[hi == lo] = 0.0
    nodes = np.repeat(c.nodes[own], 2)
    bones = first + np.stack([lo, hi], 1).ravel()
    weights = np.stack([1.0 - frac, frac], 1).ravel()
    keep = weights > 0
    return nodes[keep], bones[keep], weights[keep]


def _complete_rows(weights: sp.csr_matrix, chains: list[_Chain], last_bone: list[int]) -> sp.csr_matrix:
    """Nodes no chain gave a weight to (the start of a loop half whose arriving chain was dropped, the
    root) take the first bone of a chain starting there, else the last bone of a chain ending there."""
    weights.sum_duplicates()
    missing = np.flatnonzero(np.diff(weights.indptr) == 0)
    if len(missing) == 0:
        return weights
    fill = {}
    for ci, c in enumerate(chains):
        first = last_bone[ci - 1] + 1 if ci else 0
        fill.setdefault(c.start, first)
    for ci, c in enumerate(chains):
        if c.end >= 0:
            fill.setdefault(c.end, last_bone[ci])
    rows = [n for n in missing.tolist() if n in fill]
    extra = sp.csr_matrix((np.ones(len(rows)), (rows, [fill[n] for n in rows])), shape=weights.shape)
    return (weights + extra).tocsr()


def band_weights(skeleton: ReebSkeleton, layout: RigLayout, vertices) -> sp.csr_matrix:
    """(m, n_bones) CSR skinning weights, every row summing to 1; see the module docstring."""
    v = np.asarray(vertices, dtype=np.float64)
    m = len(v)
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
    blend = _band_blend(skeleton, node, v)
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


def _band_blend(skeleton: ReebSkeleton, node: np.ndarray, v: np.ndarray) -> sp.csr_matrix:
    """(m, k) CSR: each vertex's share of its own node and of the neighbouring nodes (bands)."""
    m, k = len(v), skeleton.n_nodes
    adj = skeleton.adjacency()
    pos = skeleton.positions
    # Per adjacency slot (a -> b): t = v . e / |e|^2 - pos[a] . e / |e|^2, with e = pos[b] - pos[a].
    slot_node = np.repeat(np.arange(k), np.diff(adj.indptr))
    edge = pos[adj.indices] - pos[slot_node]
    edge /= np.maximum(np.einsum("ij,ij->i", edge, edge), 1e-300)[:, None]
    offset = np.einsum("ij,ij->i", pos[slot_node], edge)
    count = np.diff(adj.indptr)[node]
    owner, slot = flat_ranges(adj.indptr[node], count)   # one pair per vertex and neighbour, by vertex
    t = np.einsum("ij,ij->i", v[owner], edge[slot]) - offset[slot]
    np.clip(t, 0.0, 1.0, out=t)
    most = np.zeros(m)
    has = count > 0
    if len(t):
        most[has] = np.maximum.reduceat(t, (np.cumsum(count) - count)[has])
    # Row by row, the vertex's own node, then its neighbours: pair p lands at p + owner[p] + 1.
    indptr = np.concatenate([[0], np.cumsum(count + 1)])
    cols = np.empty(indptr[-1], dtype=np.int64)
    vals = np.empty(indptr[-1])
    cols[indptr[:-1]], vals[indptr[:-1]] = node, 1.0 - most
    where = np.arange(len(t)) + owner + 1
    cols[where], vals[where] = adj.indices[slot], t
    return sp.csr_matrix((vals, cols, indptr), shape=(m, k))
