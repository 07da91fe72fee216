"""A rig from a Reeb skeleton, its bones: the layout of an armature along the pruned skeleton.

``rig_layout(skeleton, bones_per_branch=3)`` -> :class:`RigLayout` (n bones), from which
:mod:`.weights` takes its skinning weights. ``layout.node_chain()`` (k,) and ``layout.chains_below(c)``
say which chain each band belongs to and which chains bend with chain c (bending c moves the vertices
of their bands only: tested).

Bones
-----
The skeleton (pruned, see :mod:`..skeleton.pruning`) is cut into *branches*: maximal paths whose inner nodes have
degree 2, between *key nodes* (the root, junctions, endpoints). Each branch becomes one chain of
``bones_per_branch`` bones along the branch's polyline, jointed where it bends (see Joints). Chains
point away from the root: a shortest-path tree from the root (Dijkstra over the edge lengths) orients
them. On a branch that closes a loop the tree arrives from both ends; the edge it never uses holds the
point farthest from the root along the graph, ``t = (len + d_b - d_a) / 2`` from its end ``a``, and the
branch becomes two chains, one from each end, that meet there: a loop never makes a cycle of parents.
A chain's first bone is parented to the last bone of the chain that arrives at its start, or to the root
bone; parent distances from the root strictly decrease, so the bones form one tree under the root bone.

Names say what a chain is: ``limb.NN.i`` ends at an endpoint, ``loop.NN.i`` is half of a loop,
``trunk.NN.i`` joins the root and junctions (NN the chain, i the bone from 1; ``.L``/``.R`` after it for
a mirrored pair). Bone collections (``layout.collection_names()``): one per chain, named as its bones
without the bone number (``limb.03.L``, ``limb.03.R``), and ``Body`` for the root and body bones. Rolls are consistent along
a chain: each bone's z axis is one reference axis of its chain made perpendicular to the bone: up (+z),
or the front (-y) for a chain within 30 degrees of vertical (a spine, a leg).

The body bone (bone 1) sits at the skeleton's root, half as long as the shortest bone hanging from it,
pointing (of the axes and diagonals) farthest from all of them; chains that hang from no other chain
hang from it. Its parent, the root bone (bone 0), lies on the floor (the mesh's lowest z) under it,
pointing +y, and deforms nothing: moving it moves everything. Chains shorter than
``min_chain_fraction`` of the skeleton's size get no bones.

Joints
------
A chain's joints go where its polyline bends (an elbow, a knee), not at equal arc lengths, found as
Douglas & Peucker (1973) simplify a line: the polyline point farthest from the chord of its span (first the
whole chain) becomes a joint when it lies more than BEND_DEVIATION of the chord's length from it, and its
span is split there; again, up to ``bones_per_branch - 1`` joints, none nearer than BEND_GAP of a bone's
even length to another or to an end (one band centre a few percent off the axis is no bend). The other joints
split the spans between bends evenly, each span one bone at least and the rest by length (largest
remainder). A straight chain keeps its equal bones. Node weights interpolate between the bones' centres.

Mirror: with ``mirror`` on, chains whose bone ends mirrored across the plane x = the mesh's centre (the
object's local X, as Blender's X-Axis Mirror) lie within MIRROR_TOLERANCE of another chain's are a pair:
both are made exactly mirrored (their average), named ``limb.NN.i.L`` (the +x one) and ``limb.NN.i.R``
with one NN, the right one's rolls the mirror of the left's; a chain that is its own mirror image lies on
the plane. A loop's halves never pair (they must keep meeting).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from ..parameters import (BONES_PER_BRANCH, DEFAULT_BONES_PER_BRANCH, DEFAULT_MIN_CHAIN_FRACTION, DEFAULT_RIG_MIRROR,
                          MIN_CHAIN_FRACTION)
from ..skeleton.reeb import ReebSkeleton

__all__ = ["RigLayout", "rig_layout", "CHAIN_LIMB", "CHAIN_TRUNK", "CHAIN_LOOP", "MIN_LENGTH"]

CHAIN_LIMB, CHAIN_TRUNK, CHAIN_LOOP = "limb", "trunk", "loop"
ROOT_BONE = "root"            # at the floor, deforms nothing: moves the whole rig
BODY_BONE = "body"            # at the skeleton's root: chains that hang from no other hang from it
BODY_COLLECTION = "Body"      # the bone collection of the root and body bones (each chain has its own)
ROOT_LENGTH = 0.1             # the root bone's length, a share of the skeleton's extent
# Two chains pair across the mirror plane when their bone ends, mirrored, lie this close (a share of the extent).
MIRROR_TOLERANCE = 0.05
# Chains shorter than this share of the skeleton's extent get no bones (Blender deletes zero-length bones).
MIN_LENGTH = 1e-4
# Joints at bends (see "Joints"): a bend is a polyline point farther than BEND_DEVIATION of its span's chord
# from that chord (an apex that far from the middle of its base turns the line by 2 atan(2 * 0.1), 23 degrees),
# no joint nearer than BEND_GAP of a bone's even length to another or to an end. Set a priori from what the
# words mean (a joint is where the limb visibly turns; a bone no shorter than half its share), not fitted to
# any mesh or to the bending bench.
BEND_DEVIATION = 0.1
BEND_GAP = 0.5


@dataclass
class RigLayout:
    """The bones of a rig, in the skeleton's (the mesh's) coordinates.

    heads, tails : (n, 3) bone ends; z_axes : (n, 3) unit bone z axes (the roll), perpendicular to each bone.
    parents : (n,) int64 parent bone, -1 for none; connected : (n,) bool, head at the parent's tail.
    names : n names ``<kind>.<chain>.<bone>``; chain : (n,) int64 chain of each bone.
    chain_kind : (c,) str; chain_start / chain_end : (c,) int64 skeleton nodes (-1: a loop's meeting point).
    node_bones : (k, n) CSR weight of each skeleton node on each bone (rows sum to 1, or empty for nodes
    of chains too short for bones); node_distance : (k,) graph distance of each node from the root.
    Bone 0 is the root bone at the floor (deforms nothing), bone 1 the body bone at the skeleton's root
    (chain -1 both); every chain that hangs from no other hangs from the body bone. deform : (n,) bool.
    chain_side : (c,) ".L", ".R" or ""; chain_partner : (c,) the chain's mirror twin (itself on the plane,
    -1 for none).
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
    node_distance: np.ndarray
    deform: np.ndarray
    chain_side: np.ndarray
    chain_partner: np.ndarray

    @property
    def n_bones(self) -> int:
        return len(self.heads)

    def deform_names(self) -> list:
        """Names of the bones that deform (every bone but the root): one vertex group each."""
        return [name for name, d in zip(self.names, self.deform) if d]

    def collection_names(self) -> list:
        """Each bone's bone collection: ``BODY_COLLECTION`` for the root and body bones, else its chain's name,
        its bones' without the bone number (``limb.03.L`` for ``limb.03.2.L``: a mirrored pair's two match)."""
        out = []
        for name, c in zip(self.names, self.chain.tolist()):
            if c < 0:
                out.append(BODY_COLLECTION)
                continue
            kind, number = name.split(".")[:2]
            out.append(f"{kind}.{number}{self.chain_side[c]}")
        return out

    def chain_bones(self, c: int) -> np.ndarray:
        """Bones of chain ``c``, from its start to its tip."""
        return np.flatnonzero(self.chain == c)

    def node_chain(self) -> np.ndarray:
        """(k,) the chain each skeleton node weights most (a chain's start: the chain arriving there),
        -1 for the root bone's nodes and nodes of no bone."""
        out = self.chain[np.asarray(self.node_bones.argmax(axis=1)).ravel()]
        out[np.diff(self.node_bones.indptr) == 0] = -1
        return out

    def chains_below(self, c: int) -> np.ndarray:
        """Chain ``c`` and every chain hanging from it, sorted."""
        first = np.searchsorted(self.chain, np.arange(len(self.chain_kind)))     # bones are chain by chain
        parent = self.chain[self.parents[first]]
        below = {int(c)}
        for d in np.argsort(first).tolist():   # parents come before their children
            if int(parent[d]) in below:
                below.add(d)
        return np.array(sorted(below), dtype=np.int64)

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


def rig_layout(skeleton: ReebSkeleton, bones_per_branch: int = DEFAULT_BONES_PER_BRANCH,
               min_chain_fraction: float = DEFAULT_MIN_CHAIN_FRACTION, mirror: bool = DEFAULT_RIG_MIRROR,
               points=None) -> RigLayout:
    """The bones of ``skeleton`` (pruned); see the module docstring. ``points`` (m, 3): the mesh, whose
    lowest point and centre place the floor and the mirror plane (the skeleton's nodes when None).
    ValueError if nothing is long enough."""
    n_per = BONES_PER_BRANCH.check(bones_per_branch, integer=True)
    min_fraction = MIN_CHAIN_FRACTION.check(min_chain_fraction)
    pos = np.asarray(skeleton.positions, dtype=np.float64)
    extent = float(np.linalg.norm(pos.max(0) - pos.min(0))) if len(pos) else 0.0
    dist, pred = _tree_from_root(skeleton)
    chains = sorted(_chains(skeleton, dist, pred), key=lambda c: (c.distance, c.start, c.kind))
    chains = _linked(chains, [_length(c.points) > max(MIN_LENGTH, min_fraction) * extent for c in chains])
    if not chains or extent == 0.0:
        raise ValueError("the skeleton has no branch long enough for a bone")
    mesh = pos if points is None or not len(points) else np.asarray(points, dtype=np.float64)
    centre = 0.5 * (mesh.min(0) + mesh.max(0))
    return _bones(chains, n_per, dist, pos[skeleton.root], extent, float(mesh[:, 2].min()),
                  float(centre[0]) if mirror else None)


def _tree_from_root(skeleton: ReebSkeleton):
    """Graph distance (k,) of every node from the root and its predecessor (k,) in the shortest-path tree."""
    e = skeleton.edges
    pos = skeleton.positions
    # Edge lengths, never 0 (a stored zero would read as "no edge"); both directions in one CSR.
    w = np.maximum(np.linalg.norm(pos[e[:, 0]] - pos[e[:, 1]], axis=1), np.finfo(float).tiny)
    k = skeleton.n_nodes
    graph = sp.csr_matrix((np.concatenate([w, w]), (np.concatenate([e[:, 0], e[:, 1]]),
                                                   np.concatenate([e[:, 1], e[:, 0]]))), shape=(k, k))
    dist, pred = dijkstra(graph, directed=True, indices=skeleton.root, return_predecessors=True)
    return dist, pred


def _length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _branches(skeleton: ReebSkeleton) -> list[list[int]]:
    """Node paths between key nodes (root, degree != 2), each edge in exactly one."""
    indptr, nodes, edge_ids = (a.tolist() for a in skeleton.neighbours())
    neighbours = [list(zip(nodes[i:j], edge_ids[i:j])) for i, j in zip(indptr, indptr[1:])]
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


@dataclass
class _Polylines:
    """Every chain's polyline end to end: points (P, 3), the chain of each point (P,), arc length along
    its chain (P,), and each chain's length (c,), first point (c,) and bone count (c,)."""

    points: np.ndarray
    chain: np.ndarray
    arc: np.ndarray
    length: np.ndarray
    first: np.ndarray
    n: np.ndarray

    @classmethod
    def of(cls, chains: list[_Chain], n_per: int, extent: float) -> "_Polylines":
        points = np.concatenate([c.points for c in chains])
        count = np.array([len(c.points) for c in chains])
        first = np.cumsum(count) - count
        chain = np.repeat(np.arange(len(chains)), count)
        step = np.linalg.norm(np.diff(points, axis=0), axis=1)
        step = np.concatenate([[0.0], step])
        step[first] = 0.0                                   # no step from one chain into the next
        cum = np.cumsum(step)
        arc = cum - cum[first][chain]
        length = arc[first + count - 1]
        n = np.maximum(1, np.minimum(n_per, length // (MIN_LENGTH * extent))).astype(np.int64)
        return cls(points, chain, arc, length, first, n)

    def _along(self, owner: np.ndarray, arc: np.ndarray) -> np.ndarray:
        """(len(arc), 3) the points at arc lengths ``arc`` along the chains ``owner``."""
        # One increasing coordinate over all chains (each shifted past the previous), so one interp.
        shift = np.cumsum(self.length + 1.0) - (self.length + 1.0)
        x = self.arc + shift[self.chain]
        target = shift[owner] + np.clip(arc, 0.0, self.length[owner])
        return np.stack([np.interp(target, x, self.points[:, i]) for i in range(3)], 1)

    def joint_arcs(self) -> np.ndarray:
        """(sum(n + 1),) arc length of each bone end, chain after chain: see "Joints" in the module docstring."""
        out = []
        for c, (length, n) in enumerate(zip(self.length.tolist(), self.n.tolist())):
            out.append(_joints(self, c, length, n))
        return np.concatenate(out)

    def bone_ends(self) -> tuple[np.ndarray, np.ndarray]:
        """(sum(n + 1), 3) bone ends, chain after chain (joints at the bends, see :meth:`joint_arcs`), and the
        chain of each."""
        owner = np.repeat(np.arange(len(self.n)), self.n + 1)
        return self._along(owner, self.joint_arcs()), owner

    def even_ends(self) -> np.ndarray:
        """(sum(n + 1), 3) ends of each chain cut into n bones of equal arc length (what a pair's two sides
        are compared by: a bend just past the joint rule on one side only moves its joints, not its shape)."""
        owner = np.repeat(np.arange(len(self.n)), self.n + 1)
        within = np.arange(len(owner)) - np.repeat(np.cumsum(self.n + 1) - (self.n + 1), self.n + 1)
        return self._along(owner, self.length[owner] * within / self.n[owner])


def _joints(lines: "_Polylines", c: int, length: float, n: int) -> np.ndarray:
    """(n + 1,) arc lengths of chain ``c``'s bone ends: its bends first, then even splits between them."""
    if n < 2:
        return np.array([0.0, length])
    at = lines.chain == c
    points, arc = lines.points[at], lines.arc[at]
    gap = BEND_GAP * length / n                       # no joint nearer than this to another or an end
    bends = []
    for _ in range(n - 1):
        cuts = np.array([0.0] + sorted(bends) + [length])
        span = np.clip(np.searchsorted(cuts, arc, side="right") - 1, 0, len(cuts) - 2)
        ends = lines._along(np.full(len(cuts), c), cuts)
        pa, chord = ends[span], ends[span + 1] - ends[span]
        size = np.linalg.norm(chord, axis=1)
        off = points - pa
        t = np.einsum("ij,ij->i", off, chord) / np.maximum(size * size, 1e-300)
        deviation = np.linalg.norm(off - t[:, None] * chord, axis=1) / np.maximum(size, 1e-300)
        deviation[(arc < cuts[span] + gap) | (arc > cuts[span + 1] - gap)] = -1.0
        best = int(np.argmax(deviation))
        if deviation[best] < BEND_DEVIATION:
            break
        bends.append(float(arc[best]))
    cuts = np.array([0.0] + sorted(bends) + [length])
    # The other joints split the spans between bends evenly: one bone each, the rest by largest remainder.
    span = np.diff(cuts)
    count = np.ones(len(span), np.int64)
    share = span / length * n - 1.0
    extra = n - len(span)
    if extra > 0:
        base = np.floor(np.maximum(share, 0.0) * extra / max(np.maximum(share, 0.0).sum(), 1e-300)).astype(np.int64)
        count += base
        rest = extra - int(base.sum())
        count[np.argsort(-(span / count), kind="stable")[:rest]] += 1
    return np.concatenate([np.linspace(a, b, k, endpoint=False) for a, b, k in zip(cuts[:-1], cuts[1:], count)]
                          + [[length]])


def _bones(chains: list[_Chain], n_per: int, dist: np.ndarray, root_pos: np.ndarray, extent: float, floor: float,
           mirror_x: float | None) -> RigLayout:
    """The root bone at the floor, the body bone, then every chain subdivided evenly into bones (paired
    across the mirror plane x = ``mirror_x`` when it is given); names, parents, rolls, node weights."""
    lines = _Polylines.of(chains, n_per, extent)
    ends, owner = lines.bone_ends()
    begin = np.cumsum(lines.n + 1) - (lines.n + 1)          # each chain's first bone end
    chain_parent = np.array([c.parent for c in chains])
    # A chain is joined to its parent chain (connected) when that chain ends where it starts.
    joined = np.array([c.parent >= 0 and chains[c.parent].end == c.start for c in chains])
    kinds = np.array([c.kind for c in chains])
    partner, side = (_mirror_pairs(lines.even_ends(), owner, lines.n, mirror_x, MIRROR_TOLERANCE * extent,
                                   kinds != CHAIN_LOOP)
                     if mirror_x is not None else (np.full(len(chains), -1), np.full(len(chains), "")))
    if (partner >= 0).any():
        rows = np.flatnonzero(partner[owner] >= 0)
        twin = begin[partner[owner[rows]]] + rows - begin[owner[rows]]
        ends = ends.copy()
        ends[rows] = 0.5 * (ends[rows] + _reflect(ends[twin], mirror_x))
        for c in np.flatnonzero(joined).tolist():          # parents come first: heads at their tails
            ends[begin[c]] = ends[begin[chain_parent[c]] + lines.n[chain_parent[c]]]
    is_tip = np.zeros(len(owner), bool)
    is_tip[np.cumsum(lines.n + 1) - 1] = True
    heads, tails = ends[~is_tip], ends[np.roll(~is_tip, 1)]
    chain = owner[~is_tip]
    first = 2 + np.cumsum(lines.n) - lines.n                # bone index of each chain's first bone (0, 1: root, body)
    last = first + lines.n - 1
    parents = np.arange(len(chain)) + 1                      # bone b + 2's predecessor is bone b + 1
    starts_chain = np.zeros(len(chain), bool)
    starts_chain[first - 2] = True
    parents[starts_chain] = np.where(chain_parent >= 0, last[np.maximum(chain_parent, 0)], 1)
    d = tails - heads
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    z = _rolls(d, lines.points[lines.first + np.array([len(c.points) for c in chains]) - 1]
               - lines.points[lines.first], chain)
    right = np.flatnonzero(side[chain] == ".R")             # a right bone's roll mirrors its left twin's
    if len(right):
        bone_begin = np.cumsum(lines.n) - lines.n
        z[right] = _reflect(z[bone_begin[partner[chain[right]]] + right - bone_begin[chain[right]]], 0.0)
    symmetric = bool((partner >= 0).any())
    if symmetric:
        root_pos = np.array([mirror_x, root_pos[1], root_pos[2]])
    hanging = starts_chain & (parents == 1)
    body = _root_bone(root_pos, heads[hanging], tails[hanging], in_plane=symmetric)
    root = np.array([[body[0, 0], body[0, 1], floor], [body[0, 0], body[0, 1] + ROOT_LENGTH * extent, floor],
                     [0.0, 0.0, 1.0]])
    number = np.where((partner >= 0), np.minimum(partner, np.arange(len(chains))), np.arange(len(chains)))
    names = [ROOT_BONE, BODY_BONE] + [f"{c.kind}.{number[ci]:02d}.{b + 1}{side[ci]}" for ci, c in enumerate(chains)
                                      for b in range(lines.n[ci])]
    return RigLayout(
        heads=np.concatenate([root[:1], body[:1], heads]), tails=np.concatenate([root[1:2], body[1:2], tails]),
        z_axes=np.concatenate([root[2:], body[2:], z]), parents=np.concatenate([[-1, 0], parents]).astype(np.int64),
        connected=np.concatenate([[False, False], ~starts_chain | joined[chain]]), names=names,
        chain=np.concatenate([[-1, -1], chain]).astype(np.int64), chain_kind=np.array([c.kind for c in chains]),
        chain_start=np.array([c.start for c in chains], dtype=np.int64),
        chain_end=np.array([c.end for c in chains], dtype=np.int64),
        node_bones=_node_bones(chains, lines, first, len(dist)), node_distance=dist,
        deform=np.arange(len(names)) != 0, chain_side=side, chain_partner=partner)


def _reflect(p: np.ndarray, x0: float) -> np.ndarray:
    """Points (or, x0 = 0, directions) mirrored across the plane x = x0."""
    out = np.array(p, dtype=np.float64)
    out[..., 0] = 2.0 * x0 - out[..., 0]
    return out


def _mirror_pairs(ends: np.ndarray, owner: np.ndarray, n: np.ndarray, x0: float, tol: float, may: np.ndarray):
    """(c,) the partner of each chain: the chain of as many bones whose bone ends, mirrored across x = x0,
    lie within ``tol`` of its own (itself: a chain on the plane; -1: none), closest pairs first; and (c,)
    its side: ".L" (the +x one of a pair, Blender's convention), ".R", or "" (on the plane, or unpaired).
    Only chains where ``may`` (c,) pair (not a loop's halves: their tips must stay at their meeting point)."""
    partner = np.full(len(n), -1)
    begin = np.cumsum(n + 1) - (n + 1)
    mirrored = _reflect(ends, x0)
    for count in np.unique(n).tolist():
        ids = np.flatnonzero((n == count) & may)
        idx = begin[ids][:, None] + np.arange(count + 1)
        gap = np.linalg.norm(ends[idx][:, None] - mirrored[idx][None], axis=3).max(axis=2)
        gap = np.maximum(gap, gap.T)
        for flat in np.argsort(gap, axis=None).tolist():
            a, b = divmod(flat, len(ids))
            if gap[a, b] > tol:
                break
            if partner[ids[a]] < 0 and partner[ids[b]] < 0:
                partner[ids[a]], partner[ids[b]] = ids[b], ids[a]
    mean_x = np.bincount(owner, ends[:, 0]) / (n + 1)
    paired = (partner >= 0) & (partner != np.arange(len(n)))
    left = mean_x > np.where(paired, mean_x[np.maximum(partner, 0)], np.inf)
    left |= paired & (mean_x == mean_x[np.maximum(partner, 0)]) & (np.arange(len(n)) < partner)
    side = np.where(paired, np.where(left, ".L", ".R"), "")
    return partner, side


def _node_bones(chains: list[_Chain], lines: _Polylines, first: np.ndarray, n_nodes: int) -> sp.csr_matrix:
    """(k, n_bones) weight of each node: its arc position on its chain, interpolated between the centres
    of the chain's bones; a chain's start belongs to the chain arriving there, or to the root bone."""
    nodes = np.concatenate([c.nodes for c in chains])
    own = nodes >= 0
    own[lines.first] = False
    c = lines.chain[own]
    n = lines.n[c]
    x = _bone_centre_units(lines, c, lines.arc[own])              # position in bone-centre units
    lo = np.clip(np.floor(x), 0, n - 1).astype(np.int64)
    hi = np.minimum(lo + 1, n - 1)
    frac = np.where(hi == lo, 0.0, np.clip(x - lo, 0.0, 1.0))
    starts = np.unique([ch.start for ch in chains if ch.parent < 0])
    rows = np.concatenate([np.repeat(nodes[own], 2), starts])
    cols = np.concatenate([(first[c][:, None] + np.stack([lo, hi], 1)).ravel(), np.ones(len(starts), np.int64)])
    vals = np.concatenate([np.stack([1.0 - frac, frac], 1).ravel(), np.ones(len(starts))])
    keep = vals > 0
    return sp.coo_matrix((vals[keep], (rows[keep], cols[keep])), shape=(n_nodes, 2 + int(lines.n.sum()))).tocsr()


def _bone_centre_units(lines: _Polylines, c: np.ndarray, arc: np.ndarray) -> np.ndarray:
    """Each arc position on chain ``c`` as a position among its bones' centres: 0 at the first bone's centre,
    1 at the second's, linear between them (-0.5 at the chain's start, n - 0.5 at its tip)."""
    ends = lines.joint_arcs()
    begin = np.cumsum(lines.n + 1) - (lines.n + 1)
    out = np.empty(len(arc))
    for ci in np.unique(c).tolist():
        at = c == ci
        e = ends[begin[ci]:begin[ci] + lines.n[ci] + 1]
        centres = 0.5 * (e[:-1] + e[1:])
        knots = np.concatenate([[e[0]], centres, [e[-1]]])
        units = np.concatenate([[-0.5], np.arange(len(centres), dtype=np.float64), [len(centres) - 0.5]])
        out[at] = np.interp(arc[at], knots, units)
    return out


# Directions a root bone may take: the axes, then the cube's diagonals (+z first: Blender's up).
_ROOT_DIRECTIONS = np.concatenate([[[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]],
                                   np.array(list(np.ndindex(2, 2, 2))) * 2 - 1]) / np.array(
    [1.0] * 6 + [3 ** 0.5] * 8)[:, None]


def _root_bone(root_pos: np.ndarray, heads: np.ndarray, tails: np.ndarray, in_plane: bool = False) -> np.ndarray:
    """(3, 3): head, tail and z axis of the body bone: at the skeleton's root, half as long as the shortest
    bone hanging from it, in the direction (of a fixed few; ``in_plane``: of those in the mirror plane)
    farthest in angle from every one of them."""
    d = tails - heads
    length = 0.5 * float(np.linalg.norm(d, axis=1).min())
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    options = _ROOT_DIRECTIONS[_ROOT_DIRECTIONS[:, 0] == 0] if in_plane else _ROOT_DIRECTIONS
    direction = options[int(np.argmin((options @ d.T).max(axis=1)))]
    z = _rolls(direction[None], direction[None], np.zeros(1, np.int64))[0]
    return np.stack([root_pos, root_pos + length * direction, z])


def _rolls(d: np.ndarray, span: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """(n, 3) z axis of each bone of unit direction ``d`` (n, 3): its chain's reference axis (chosen from the
    chain's start-to-tip ``span`` (c, 3)), made perpendicular to the bone."""
    u = span / np.maximum(np.linalg.norm(span, axis=1, keepdims=True), 1e-300)
    # Up (+z), or the front (-y) for a chain within 30 degrees of vertical: no near-ties to flip on.
    ref = np.where((np.abs(u[:, 2]) < np.cos(np.radians(30)))[:, None], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0])[chain]
    z = ref - np.einsum("ij,ij->i", d, ref)[:, None] * d
    norm = np.linalg.norm(z, axis=1)
    # A bone along the reference axis: the axis next least aligned with it.
    for i in np.flatnonzero(norm < 1e-6):
        alt = np.eye(3)[int(np.argsort(np.abs(d[i]))[1])]
        z[i] = alt - (d[i] @ alt) * d[i]
        norm[i] = np.linalg.norm(z[i])
    return z / norm[:, None]
