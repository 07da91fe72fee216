"""Pruning of non-salient skeleton branches (Section 4, "a pruning algorithm [35]").

``prune(skeleton, threshold)`` takes a :class:`~.reeb.ReebSkeleton` and
returns a new one without its non-salient endpoint branches.

The paper cites a pruning algorithm without giving a criterion. Ours keeps its
intent (drop the little branches that noise and small bumps add, so similar
shapes get the same endpoints) with a criterion that is invariant to
rotation, scale and remeshing: a *branch* is the path from an endpoint up to,
not including, the first node that is the root or has degree >= 3; it is
*non-salient* when the surface area its nodes carry is below
``threshold`` x the mesh area.

Branches are removed smallest first, one at a time, and re-measured after
every removal: when a junction loses a branch and becomes part of a longer
branch, that longer branch is judged whole, so a limb is never cut because a
speck of noise happened to sit on it. A removed branch's area and vertices go
to the node it hung from, so areas still sum to the mesh area and every
vertex still has a node. Loops are never removed (no node of a cycle is ever
on a branch), nor the root, and the last branch at the root stays, so a
skeleton never prunes to nothing.
"""

from __future__ import annotations

import heapq

import numpy as np

from ..parameters import DEFAULT_PRUNE_THRESHOLD
from .reeb import ReebSkeleton

__all__ = ["prune", "DEFAULT_PRUNE_THRESHOLD"]


def prune(skeleton: ReebSkeleton, threshold: float = DEFAULT_PRUNE_THRESHOLD) -> ReebSkeleton:
    """Remove endpoint branches carrying less than ``threshold`` of the area; see the module docstring."""
    threshold = float(threshold)
    if not np.isfinite(threshold) or threshold < 0:
        raise ValueError(f"prune threshold must be a finite number >= 0, got {threshold}")
    k = skeleton.n_nodes
    if threshold == 0 or k <= 2:
        return skeleton
    area = skeleton.area.astype(np.float64).copy()
    total = float(area.sum())
    limit = threshold * total
    root = skeleton.root
    indptr, nodes, _ = skeleton.neighbours()
    nodes = nodes.tolist()
    neighbours = [set(nodes[i:j]) for i, j in zip(indptr.tolist(), indptr[1:].tolist())]
    alive = np.ones(k, bool)
    parent_of = np.arange(k)  # where a removed node's vertices went

    def branch(end: int):
        """(nodes from the endpoint inward, attachment node, area), or None if not a branch."""
        nodes = [end]
        prev, cur = end, next(iter(neighbours[end]))
        while cur != root and len(neighbours[cur]) == 2:
            nodes.append(cur)
            prev, cur = cur, next(n for n in neighbours[cur] if n != prev)
            if cur == end:  # a lone cycle: not a branch
                return None
        return nodes, cur, float(area[nodes].sum())

    heap = []
    for end in range(k):
        if end != root and len(neighbours[end]) == 1:
            found = branch(end)
            if found is not None and found[2] < limit:
                heapq.heappush(heap, (found[2], end))
    while heap:
        _, end = heapq.heappop(heap)
        if not alive[end] or len(neighbours[end]) != 1:
            continue
        found = branch(end)
        if found is None:
            continue
        nodes, attach, weight = found
        if weight >= limit:
            continue
        if attach == root and len(neighbours[root]) <= 1:
            continue  # the last branch at the root
        for n in nodes:
            alive[n] = False
            parent_of[n] = attach
            for nb in neighbours[n]:
                neighbours[nb].discard(n)
            neighbours[n].clear()
        area[attach] += weight
        # The attachment may now end a longer branch: judge that one whole.
        if attach != root and len(neighbours[attach]) == 1:
            grown = branch(attach)
            if grown is not None and grown[2] < limit:
                heapq.heappush(heap, (grown[2], attach))
    if alive.all():
        return skeleton
    return _compact(skeleton, alive, parent_of, area)


def _compact(skeleton: ReebSkeleton, alive: np.ndarray, parent_of: np.ndarray, area: np.ndarray) -> ReebSkeleton:
    # Follow removal chains to a surviving node (a branch can hang from a removed one).
    target = parent_of.copy()
    while True:
        nxt = np.where(alive[target], target, parent_of[target])
        if np.array_equal(nxt, target):
            break
        target = nxt
    new_id = np.cumsum(alive) - 1
    keep_edge = alive[skeleton.edges].all(axis=1)
    edges = new_id[skeleton.edges[keep_edge]]
    vn = skeleton.vertex_node
    vertex_node = np.where(vn >= 0, new_id[target[np.maximum(vn, 0)]], -1)
    return ReebSkeleton(
        positions=skeleton.positions[alive],
        edges=edges,
        band=skeleton.band[alive],
        area=area[alive],
        kind=skeleton.kind[alive],
        root=int(new_id[skeleton.root]),
        vertex_node=vertex_node,
        levels=skeleton.levels,
        resolution=skeleton.resolution,
        refinements=skeleton.refinements,
        meta={**skeleton.meta, "pruned_nodes": int((~alive).sum())},
    )
