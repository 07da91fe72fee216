"""Reeb skeleton of a triangle mesh under a scalar field (Algorithm 1 of the paper).

``reeb_skeleton(vertices (m, 3), triangles (F, 3), field, resolution=22)``
returns a :class:`ReebSkeleton`: one node per connected component of each
level band ``f⁻¹[L_k, L_{k+1})`` (at the mean of its points), edges between
components of adjacent bands that share a level curve, and a root node at the
centroid ``c`` joined to the first band, as in Algorithm 1.

How the bands are cut, exactly
------------------------------
The field is linear on each triangle, so a band is a region of the surface,
not a set of vertices. Restricting the mesh to the vertices of a band (the
naive reading of Algorithm 1) drops every part of a band that no vertex falls
in: on a coarse mesh, an edge whose ends lie two or more bands apart crosses
the bands in between, and those crossings hold the band together. Here every
such edge gets one *piece* per band it passes through, and inside a triangle
the pieces of its three edges that share a band are joined (a triangle meets
a band in one convex polygon). With pieces, the band components are those of
the piecewise-linear surface, whatever the mesh resolution. On a fine mesh no
edge spans two bands and the cost is that of one ``connected_components``
over the same-band mesh edges.

The graph whose components these are has one out-edge per triangle corner, so
it is never built edge by edge: inside one band each corner points to the
next (the triangle's cycle t0 -> t1 -> t2 -> t0, a per-mesh array); in a
triangle that spans bands the two ends of its one same-band side point to each
other and any other corner to itself. Every edge then lies on a cycle, so
scipy's undirected traversal can walk it without a transpose (see
:func:`weak_components`). Per slicing only the spanning triangles' entries
change; the two halves of the triangles give two CSR indices, sorted side by
side on two threads.

Adjacent components are joined through *level curves*: the crossings of a cut
level, chained through the triangles that cross it. Two components can share
several level curves (a loop that crosses one level twice); collapsing them to
one edge would drop that loop, so each such curve becomes a joint node at its
centroid.

Loops that a band hides
-----------------------
On a closed surface the graph of band components is a tree plus one cycle per
handle, *unless* a whole handle fits inside one band (its component then has
genus > 0). Per band, that hidden genus is ``(2 n_k - B_k - χ_k) / 2`` with
``n_k`` components, ``B_k`` level curves on its boundary and Euler
characteristic ``χ_k`` (the lower-star sum of PL Morse theory). When a closed
part of the mesh has fewer skeleton loops than handles (genus from
``V - E + F``), the bands that hide genus get extra cuts, between consecutive
saddle values of the field in them (a handle shows once a cut separates its
two saddles), and the skeleton is rebuilt, until the loops are all there (at
most ``max_refinements`` rounds).
``refine_loops=False`` keeps the paper's R equal bands.

Work per mesh, and the second core
----------------------------------
:class:`MeshArrays` holds what every slicing of one mesh shares: the triangles
in local order, their corner columns and half-edge heads, the triangle areas
and the per-vertex sums they feed. :func:`~.descriptor.analyse` builds it on a
worker thread while the field is computed, and the areas go on while the first
slicing starts, until its component sums need them (see :mod:`.threads`; numpy
and scipy free the GIL in the long loops that dominate both). Results do not
depend on the number of threads.

Mesh parts and the root
-----------------------
Loose parts, open boundaries, non-manifold edges and degenerate triangles need
no special case: components are taken over whatever the triangles connect.
The root is joined to one node per loose part, the part's component in its
lowest band (largest area on ties), so the skeleton is connected and its cycle
rank counts handles, not parts. Vertices used by no triangle belong to no
node (``vertex_node == -1``).
"""

from __future__ import annotations

from dataclasses import dataclass, field as dc_field
from functools import cached_property
import threading

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

try:  # scipy's own traversal, without the float64 copy and transpose of the public wrapper
    from scipy.sparse._sparsetools import coo_tocsr as _coo_tocsr
    from scipy.sparse.csgraph._traversal import _connected_components_undirected
except ImportError:  # pragma: no cover - a scipy that moved them; the public path is used
    _coo_tocsr = _connected_components_undirected = None

from .field import MixtureField, minimal_enclosing_sphere, validate_vertices
from .threads import in_background

__all__ = ["MeshArrays", "ReebSkeleton", "reeb_skeleton", "validate_triangles", "NODE_BAND", "NODE_JOINT", "NODE_ROOT"]

NODE_BAND = 0   # a connected component of a level band
NODE_JOINT = 1  # a level curve shared with another curve between the same two components
NODE_ROOT = 2   # the centroid c

# Sizes from which work is shared with a second thread (below them the thread's start and its
# GIL hand-overs cost more than it saves): edges per CSR index, triangles for MeshArrays.
_PARALLEL_EDGES = 1 << 18
_PARALLEL_TRIANGLES = 1 << 17
# Triangles per chunk of the area computation that two threads share.
_AREA_CHUNK = 1 << 17
# Most cut levels one refinement adds inside one band.
_MAX_CUTS_PER_BAND = 16


@dataclass
class ReebSkeleton:
    """A skeletal Reeb graph.

    positions : (k, 3) node positions, in the mesh's units.
    edges : (e, 2) int64 node pairs, each with ``edges[:, 0] < edges[:, 1]``.
    band : (k,) int64 band index of each node (``-1`` for the root).
    area : (k,) surface area carried by each node (sums to the mesh area).
    kind : (k,) int8, ``NODE_BAND`` / ``NODE_JOINT`` / ``NODE_ROOT``.
    root : index of the root node.
    vertex_node : (m,) int64 node of each vertex, ``-1`` for unreferenced vertices.
    levels : (b + 1,) band boundaries in field units, ``levels[0] = 0``, ``levels[-1] = 1``.
    resolution : the requested number of equal bands R.
    """

    positions: np.ndarray
    edges: np.ndarray
    band: np.ndarray
    area: np.ndarray
    kind: np.ndarray
    root: int
    vertex_node: np.ndarray
    levels: np.ndarray
    resolution: int
    refinements: int = 0
    meta: dict = dc_field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        return len(self.positions)

    @property
    def degree(self) -> np.ndarray:
        return np.bincount(self.edges.ravel(), minlength=self.n_nodes)

    @property
    def endpoints(self) -> np.ndarray:
        """Nodes joined by exactly one edge, the root excepted (Section 4), ascending."""
        deg = self.degree
        ends = np.flatnonzero(deg == 1)
        return ends[ends != self.root]

    @property
    def junctions(self) -> np.ndarray:
        return np.flatnonzero(self.degree >= 3)

    @property
    def n_components(self) -> int:
        return weak_components(self.n_nodes, self.edges[:, 0], self.edges[:, 1])[0]

    @property
    def n_loops(self) -> int:
        """Cycle rank: edges - nodes + connected components."""
        return len(self.edges) - self.n_nodes + self.n_components

    def branches(self) -> list[np.ndarray]:
        """The edges as maximal chains: node paths whose inner nodes have degree 2.

        Every edge is in exactly one chain; chains run between nodes of degree
        != 2 (or around a cycle of degree-2 nodes). A curve with one spline per
        chain draws the skeleton with no edge twice.
        """
        k = self.n_nodes
        neighbours: list[list[int]] = [[] for _ in range(k)]
        for e, (a, b) in enumerate(self.edges.tolist()):
            neighbours[a].append((b, e))
            neighbours[b].append((a, e))
        used = np.zeros(len(self.edges), bool)
        deg = self.degree
        chains = []

        def walk(start, nxt, e):
            path = [start, nxt]
            used[e] = True
            while deg[path[-1]] == 2 and path[-1] != start:
                here = path[-1]
                step = [(n, f) for n, f in neighbours[here] if not used[f]]
                if not step:
                    break
                n, f = step[0]
                used[f] = True
                path.append(n)
            return np.array(path)

        for start in np.flatnonzero(deg != 2).tolist():
            for n, e in neighbours[start]:
                if not used[e]:
                    chains.append(walk(start, n, e))
        for e in np.flatnonzero(~used).tolist():  # cycles made of degree-2 nodes only
            if not used[e]:
                a, b = self.edges[e]
                chains.append(walk(int(a), int(b), e))
        return chains

    def adjacency(self, weighted: bool = False) -> sp.csr_matrix:
        """Symmetric (k, k) adjacency; with ``weighted`` the Euclidean edge lengths."""
        k = self.n_nodes
        if weighted:
            w = np.linalg.norm(self.positions[self.edges[:, 0]] - self.positions[self.edges[:, 1]], axis=1)
            # A zero weight would read as "no edge" in a sparse matrix.
            w = np.maximum(w, np.finfo(float).tiny)
        else:
            w = np.ones(len(self.edges))
        a = sp.coo_matrix((w, (self.edges[:, 0], self.edges[:, 1])), shape=(k, k)).tocsr()
        return (a + a.T).tocsr()


def validate_triangles(triangles, n_vertices: int) -> np.ndarray:
    """Return ``triangles`` as an (F, 3) int array indexing ``n_vertices`` vertices, or raise ValueError."""
    t = np.asarray(triangles)
    if t.size == 0:
        raise ValueError("the mesh has no triangles")
    if t.ndim != 2 or t.shape[1] != 3:
        raise ValueError(f"triangles must have shape (F, 3), got {t.shape}")
    if t.dtype.kind not in "iu":
        if t.dtype.kind == "f" and np.isfinite(t).all() and (t == np.round(t)).all():
            t = t.astype(np.int64)
        else:
            raise ValueError(f"triangles must hold integer vertex indices, got dtype {t.dtype}")
    lo, hi = int(t.min()), int(t.max())
    if lo < 0 or hi >= n_vertices:
        raise ValueError(
            f"triangles index vertices {lo}..{hi} but the mesh has {n_vertices} vertices (valid: 0..{n_vertices - 1})"
        )
    dtype = np.int32 if n_vertices < 2**31 - 1 else np.int64
    return np.ascontiguousarray(t, dtype=dtype)


def reeb_skeleton(
    vertices,
    triangles,
    field,
    resolution: int = 22,
    *,
    centroid=None,
    refine_loops: bool = True,
    max_refinements: int = 6,
) -> ReebSkeleton:
    """Skeletal Reeb graph of Algorithm 1 (see the module docstring).

    vertices : (m, 3); triangles : (F, 3) vertex indices;
    field : a :class:`MixtureField` or (m,) values in [0, 1];
    centroid : root position (3,); defaults to the field's centroid, or the
    centre of the minimal enclosing sphere when ``field`` is a plain array.
    """
    v = validate_vertices(vertices)
    tri = validate_triangles(triangles, len(v))
    if isinstance(field, MixtureField):
        values = field.values
        if centroid is None:
            centroid = field.centroid
    else:
        values = field
    f = np.asarray(values, dtype=np.float64)
    if f.shape != (len(v),):
        raise ValueError(f"field must have one value per vertex ({len(v)}), got shape {f.shape}")
    if not np.isfinite(f).all():
        raise ValueError("field holds NaN or infinite values")
    f = np.clip(f, 0.0, 1.0)
    resolution = int(resolution)
    if resolution < 1:
        raise ValueError(f"resolution must be at least 1, got {resolution}")
    if centroid is None:
        centroid = minimal_enclosing_sphere(v)[0]
    centroid = np.asarray(centroid, dtype=np.float64).reshape(3)
    return skeleton_of_checked(v, tri, f, centroid, resolution, refine_loops, max_refinements)


def skeleton_of_checked(v, tri, f, centroid, resolution, refine_loops=True, max_refinements=6,
                        *, mesh: MeshArrays | None = None) -> ReebSkeleton:
    """:func:`reeb_skeleton` on arrays already checked by it (or by :func:`~.descriptor.analyse`):
    v (m, 3) float64, tri (F, 3) int32 in range, f (m,) in [0, 1], centroid (3,).
    ``mesh`` is ``MeshArrays(v, tri)`` when the caller made it already (it does not depend on f)."""
    if mesh is None:
        mesh = MeshArrays(v, tri)
    mesh.f = f
    levels = np.linspace(0.0, 1.0, resolution + 1)
    rounds = 0
    while True:
        graph = _band_graph(mesh, levels, uniform=rounds == 0)
        if not refine_loops or rounds >= max_refinements:
            break
        cuts = _cuts_for_hidden_loops(mesh, graph, levels)
        if len(cuts) == 0:
            break
        levels = np.unique(np.concatenate([levels, cuts]))
        rounds += 1
    return _assemble(mesh, graph, levels, centroid, resolution, rounds)


# --- internals -----------------------------------------------------------------------------


# Triangle reordering (see _in_local_order): vertices per block, the least triangle count worth it,
# and the share of consecutive triangles jumping between blocks above which it pays.
_LOCAL_BLOCK_BITS = 10
_LOCAL_MIN_TRIANGLES = 1 << 17
_LOCAL_MAX_JUMPS = 0.4


def _in_local_order(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """(``tri`` with its rows in order of first corner // 1024 (stable), that order (F,) int32)
    when its order jumps around; ``(tri, None)`` when it does not.

    Triangles listed in an order unrelated to their vertices' (common in real files: 20-94 % of the
    consecutive triangles of the CGAL demo meshes jump between blocks of 1/128 of their vertices)
    make every per-triangle gather and the CSR's counting sort miss cache; one counting sort by
    block puts them near each other. It pays only on badly ordered meshes: at 1M, with the
    reordering on the second thread, -7 % on a shuffled torus (100 % jumps), even at 36 % jumps,
    +5-15 % at 3-10 % (the genus-2 bench mesh, a torus with 5 % of its triangles moved). Meshes
    under 40 % jumps in three sampled runs of 32k triangles are returned as they are. The
    skeleton has no per-triangle output, so the order is invisible outside.
    """
    n = len(tri)
    if n < _LOCAL_MIN_TRIANGLES:
        return tri, None
    run = 1 << 15
    jumps = sum(np.count_nonzero(np.diff(tri[s:s + run, 0] >> _LOCAL_BLOCK_BITS))
                for s in (0, (n - run) // 2, n - run)) / (3 * run)
    if jumps < _LOCAL_MAX_JUMPS:
        return tri, None
    key = (tri[:, 0] >> _LOCAL_BLOCK_BITS).astype(np.int32)
    _, order = _grouped(key, int(key.max()) + 1, np.arange(n, dtype=np.int32))
    return np.take(tri, order, axis=0), order


def _grouped(keys: np.ndarray, n_groups: int, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stable counting sort: (indptr (n_groups + 1,), ``values`` in order of ``keys``), int32.

    keys, values : (e,) int32, keys in [0, n_groups). Group g is
    ``values[indptr[g]:indptr[g + 1]]`` - a CSR index when the values are column numbers.
    One O(e + n_groups) pass (scipy's ``coo_tocsr``, which frees the GIL), no comparison sort.
    """
    e = len(keys)
    if _coo_tocsr is None:  # see the import
        indptr = np.concatenate([[0], np.cumsum(np.bincount(keys, minlength=n_groups))]).astype(np.int32)
        return indptr, values[np.argsort(keys, kind="stable")].astype(np.int32)
    indptr = np.empty(n_groups + 1, np.int32)
    out = np.empty(e, np.int32)
    # coo_tocsr also moves a data array; int8 keeps that traffic small.
    _coo_tocsr(n_groups, n_groups, e, keys, values, np.zeros(e, np.int8), indptr, out, np.empty(e, np.int8))
    return indptr, out


class MeshArrays:
    """Arrays of one mesh that every slicing shares, whatever the field: computed once.

    ``MeshArrays(v (m, 3) float64, tri (F, 3) int32)`` takes checked arrays and holds the
    triangles in local order (``tri``), their corner columns ``t0``, ``t1``, ``t2`` (F,), the
    heads of their half-edges t0->t1, t1->t2, t2->t0 (``tri_next``, (F, 3)), the vertices no
    triangle uses (``unused``), the triangle areas (:meth:`areas_of`) and the (m,) area of the
    triangles whose first corner each vertex is (``first_corner_area``, after
    :meth:`finish_areas`). None of it needs the field, so :func:`~.descriptor.analyse` makes it
    with ``deferred=True`` and builds it with :meth:`build_beside` while the field is computed.
    ``f`` is set to the field of the slicing at hand.
    """

    def __init__(self, v: np.ndarray, tri: np.ndarray, *, deferred: bool = False):
        if 3 * len(tri) >= 2**31 - 1 or len(v) >= 2**31 - 1:
            raise ValueError(f"meshes over 715M triangles or 2^31 vertices are not supported "
                             f"(got {len(tri)} triangles, {len(v)} vertices)")
        self.v, self.m, self.f = v, len(v), None
        self._given = tri
        self.first_corner_area = None
        if not deferred:
            self.build_beside(lambda: None)

    def build_beside(self, fn, *args):
        """Build the arrays on a second thread while ``fn(*args)`` runs on this one; return its value.

        The second core puts the triangles in order, then computes triangle areas a chunk at a
        time; this thread takes chunks too if ``fn`` ends before the topology. This returns once
        ``fn`` and the topology are done: the areas are needed only when a slicing sums its
        components, so they go on beside its first steps, and :meth:`finish_areas` (called
        then) takes whatever chunks are left on this thread too.
        """
        given = self._given
        self._area = np.empty(len(given))
        self._chunks = iter(range(0, len(given), _AREA_CHUNK))  # next() on it is atomic under the GIL
        self._areas_left = None
        topology, topology_built = threading.Event(), []

        def second_core():
            try:
                self._build_topology()
                topology_built.append(True)
            finally:
                topology.set()
            self._compute_areas()

        if len(given) < _PARALLEL_TRIANGLES:  # a thread's start and its GIL hand-offs cost more
            second_core()
            return fn(*args)
        self._areas_left = in_background(second_core)
        try:
            value = fn(*args)
        except BaseException:
            self._areas_left.exception()  # let the worker finish with these arrays; report fn's error
            raise
        # Areas need no topology: take chunks while the worker is still on it (a reordering).
        while not topology.is_set() and self._compute_areas(one=True):
            pass
        topology.wait()
        if not topology_built:
            self._areas_left.result()  # raises the worker's error
        return value

    def _compute_areas(self, one: bool = False) -> bool:
        """Areas of the chunks not taken yet (of one chunk with ``one``); False if none was left."""
        took = False
        for s in self._chunks:
            _triangle_areas(self.v, self._given[s:s + _AREA_CHUNK], out=self._area[s:s + _AREA_CHUNK])
            took = True
            if one:
                break
        return took

    def finish_areas(self) -> None:
        """Compute the areas not done yet (on this thread too), then the per-vertex sums; once."""
        if self.first_corner_area is not None:
            return
        self._compute_areas()
        if self._areas_left is not None:
            self._areas_left.result()
        # In the given order: sums do not care, and nothing waits for the new order.
        first = self.t0 if self._order is None else self._given[:, 0]
        self.first_corner_area = np.bincount(first, weights=self._area, minlength=self.m)

    def _build_topology(self) -> None:
        tri, self._order = _in_local_order(self._given)
        self.tri = tri
        # Corner columns in intp: numpy converts any other index type on every gather.
        self.t0, self.t1, self.t2 = (tri[:, i].astype(np.intp) for i in range(3))
        # The flat corner array shifted by one, wrapped in each triangle.
        flat = tri.ravel()
        nxt = np.empty_like(flat)
        nxt[:-1] = flat[1:]
        nxt[2::3] = flat[::3]
        self.tri_next = nxt.reshape(-1, 3)
        # The (data, indptr) of a matrix with one entry per vertex row (see _band_graph's sums).
        self.one_per_vertex = np.ones(self.m), np.arange(self.m + 1, dtype=np.int32)
        used = np.zeros(self.m, bool)
        for t in (self.t0, self.t1, self.t2):
            used[t] = True
        self.unused = np.flatnonzero(~used)

    def areas_of(self, triangles: np.ndarray) -> np.ndarray:
        """Areas of ``triangles`` (k,), indices into ``tri``."""
        self.finish_areas()
        return self._area[triangles if self._order is None else self._order[triangles]]

    @cached_property
    def referenced(self) -> np.ndarray:
        mask = np.ones(self.m, bool)
        mask[self.unused] = False
        return mask

    @property
    def hu(self) -> np.ndarray:
        """(3F,) tail of every directed half-edge (interior edges appear twice)."""
        return self.tri.ravel()

    @property
    def hv(self) -> np.ndarray:
        """(3F,) head of every directed half-edge, matching :attr:`hu`."""
        return self.tri_next.ravel()


def _triangle_areas(v: np.ndarray, tri: np.ndarray, out: np.ndarray | None = None, block: int = 1 << 14) -> np.ndarray:
    """(F,) areas of the triangles ``tri`` (F, 3) of ``v`` (m, 3), a cache-sized block at a time."""
    if out is None:
        out = np.empty(len(tri))
    for s in range(0, len(tri), block):
        corner = tri[s:s + block].T.astype(np.intp)
        p0 = np.take(v, corner[0], axis=0)
        u = np.take(v, corner[1], axis=0)
        w = np.take(v, corner[2], axis=0)
        u -= p0
        w -= p0
        ux, uy, uz = u.T
        wx, wy, wz = w.T
        cx = uy * wz
        cx -= uz * wy
        cy = uz * wx
        cy -= ux * wz
        cz = ux * wy
        cz -= uy * wx
        cx *= cx
        cy *= cy
        cz *= cz
        cx += cy
        cx += cz
        np.sqrt(cx, out=out[s:s + block])
    out *= 0.5
    return out


@dataclass
class _BandGraph:
    band: np.ndarray          # (m,) band of each vertex
    n_bands: int
    labels: np.ndarray        # (m + pieces,) component of each vertex / piece, -1 if unused
    n_comp: int
    comp_band: np.ndarray     # (n_comp,)
    comp_vertices: np.ndarray  # (n_comp,) vertex count
    comp_vertex_sum: np.ndarray  # (n_comp, 3) sum of the vertex positions
    comp_area: np.ndarray     # (n_comp,) surface area (spanning triangles: a third per corner)
    piece_pos: np.ndarray     # (pieces, 3)
    curve_lower: np.ndarray   # (curves,) component below each level curve
    curve_upper: np.ndarray   # (curves,) component above
    curve_level: np.ndarray   # (curves,) index j of the cut level L_j it lies on
    curve_shared: np.ndarray  # (curves,) bool: another curve joins the same two components
    shared_pos: np.ndarray    # (shared curves, 3) centroid of each shared curve
    parts: tuple | None = None  # (count, part of each component), see _component_parts


def weak_components(n: int, rows: np.ndarray, cols: np.ndarray, *, returns: bool = False,
                    also: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[int, np.ndarray]:
    """Connected components of the graph on ``n`` nodes with edges ``rows[i] -> cols[i]``, directions ignored.

    rows, cols : (e,) int node indices. Returns (count, (n,) int32 labels).
    ``returns=True`` promises that every edge u -> v has a path back from v to
    u (each edge lies on a directed cycle or comes with its reverse); reaching
    is then symmetric, so the components are the sets reached along the edges
    as given, and one CSR index suffices. ``also`` is a second (rows, cols)
    edge list (under the same promise, which then holds for the union); the
    traversal walks two CSR indices, so it needs no concatenation.

    Builds the CSR index arrays with one counting sort each (side by side on two
    threads when both lists are long: the sort frees the GIL) and runs scipy's
    undirected traversal on them directly: about half the time of
    ``connected_components(csr_matrix(...))`` on a mesh, which converts the
    data to float64 and transposes the matrix first.
    """
    if also is not None and (not returns or _connected_components_undirected is None):
        rows, cols, also = np.concatenate([rows, also[0]]), np.concatenate([cols, also[1]]), None
    e = len(rows)
    if _connected_components_undirected is None or n >= 2**31 - 1 or e >= 2**31 - 1:
        g = sp.csr_matrix((np.ones(e, np.int8), (rows, cols)), shape=(n, n))
        count, labels = connected_components(g, directed=True, connection="weak")
        return int(count), labels.astype(np.int32, copy=False)
    if returns:
        pairs = [(rows, cols), also if also is not None else (rows[:0], cols[:0])]
    else:
        pairs = [(rows, cols), (cols, rows)]
    pairs = [(np.ascontiguousarray(a, dtype=np.int32), np.ascontiguousarray(b, dtype=np.int32)) for a, b in pairs]
    if min(len(a) for a, _ in pairs) >= _PARALLEL_EDGES:
        first = in_background(_grouped, pairs[0][0], n, pairs[0][1])  # the counting sort frees the GIL
        second = _grouped(pairs[1][0], n, pairs[1][1])
        first = first.result()
    else:
        first, second = (_grouped(a, n, b) for a, b in pairs)
    labels = np.empty(n, np.int32)
    count = _connected_components_undirected(first[1], first[0], second[1], second[0], labels)
    return int(count), labels


def _ranges(starts: np.ndarray, counts: np.ndarray):
    """Flatten the integer ranges [s, s + c): (owner index, value) per element."""
    counts = counts.astype(np.int64)
    owner = np.repeat(np.arange(len(counts)), counts)
    first = np.cumsum(counts) - counts
    value = starts.astype(np.int64)[owner] + (np.arange(int(counts.sum())) - first[owner])
    return owner, value


def _band_of(f: np.ndarray, levels: np.ndarray, uniform: bool) -> np.ndarray:
    nb = len(levels) - 1
    if uniform:
        band = (f * nb).astype(np.int32)
    else:
        band = (np.searchsorted(levels, f, side="right") - 1).astype(np.int32)
    np.minimum(band, nb - 1, out=band)
    return band


def _crossing_point(v, f, x, y, level):
    """Point on edge x-y where the linear field equals ``level``."""
    fx, fy = f[x], f[y]
    t = np.clip((level - fx) / np.where(fy != fx, fy - fx, 1.0), 0.0, 1.0)
    return v[x] + t[:, None] * (v[y] - v[x])


def _band_graph(mesh: MeshArrays, levels: np.ndarray, uniform: bool) -> _BandGraph:
    v, f, m = mesh.v, mesh.f, mesh.m
    band = _band_of(f, levels, uniform)
    b0 = np.take(band, mesh.t0)
    within = b0 == np.take(band, mesh.t1)
    within &= b0 == np.take(band, mesh.t2)
    del b0
    # Graph edges: in every triangle each corner points to one neighbour, so that every edge
    # lies on a directed cycle (weak_components' `returns`). Inside one band that is the
    # triangle's cycle t0 -> t1 -> t2 -> t0 (the per-mesh tri_next); a triangle that spans
    # bands joins its one same-band side both ways, and a corner with no same-band neighbour
    # points to itself. Only the few spanning triangles' entries change.
    spanning = np.flatnonzero(~within)
    del within
    tri = mesh.tri[spanning]
    corners = [tri[:, i] for i in range(3)]
    bands = [band[t] for t in corners]
    s01, s12, s20 = bands[0] == bands[1], bands[1] == bands[2], bands[2] == bands[0]
    x0, x1, x2 = corners
    heads = mesh.tri_next.copy()
    heads[spanning, 0] = np.where(s01, x1, np.where(s20, x2, x0))
    heads[spanning, 1] = np.where(s01, x0, np.where(s12, x2, x1))
    heads[spanning, 2] = np.where(s12, x1, np.where(s20, x0, x2))
    del s01, s12, s20
    rows, cols = [], []

    # Triangles spanning bands, vertices sorted by band: a (p) <= b (r) <= c (q).
    bands = [x.astype(np.int64) for x in bands]
    # A three-element sorting network; strict comparisons keep ties in order (stable).
    for i, j in ((0, 1), (1, 2), (0, 1)):
        swap = bands[i] > bands[j]
        for x in (corners, bands):
            x[i], x[j] = np.where(swap, x[j], x[i]), np.where(swap, x[i], x[j])
    a, b, c = corners
    p, r, q = bands
    # The edges that span bands, each once, lower-band end first (the sort puts it first in
    # every triangle of the edge), and the id of each triangle side a-c, a-b, b-c among them
    # (0 where a side lies inside one band: it is never read there).
    a64 = a.astype(np.int64) * m
    side_key = np.stack([a64 + c, a64 + b, b.astype(np.int64) * m + c])
    side_crosses = np.stack([p != q, p != r, r != q])
    ekey, inverse = np.unique(side_key[side_crosses], return_inverse=True)
    side_edge = np.zeros(side_key.shape, np.int64)
    side_edge[side_crosses] = inverse
    e_ac, e_ab, e_bc = side_edge
    del a64, side_key, side_crosses, side_edge
    ex, ey = ekey // m, ekey % m
    elo, ehi = band[ex].astype(np.int64), band[ey].astype(np.int64)

    # Pieces: one node per band strictly inside a long edge's span.
    inner = np.maximum(ehi - elo - 1, 0)
    piece_off = np.cumsum(inner) - inner
    n_pieces = int(inner.sum())
    p_owner, p_band = _ranges(elo + 1, inner)
    piece_pos = _crossing_point(v, f, ex[p_owner], ey[p_owner], 0.5 * (levels[p_band] + levels[p_band + 1]))

    def piece_node(eid, lo_end, hi_end, k):
        """Graph node holding the part in band k of edge ``eid`` (lo_end -> hi_end): a vertex or a piece."""
        node = np.where(band[lo_end] == k, lo_end, hi_end).astype(np.int64)
        inside = (k > band[lo_end]) & (k < band[hi_end])
        if inside.any():
            node[inside] = m + piece_off[eid[inside]] + (k[inside] - band[lo_end][inside] - 1)
        return node

    # Edge lists in the corners' int32 whenever it holds the pieces too (no 64-bit copy of every edge).
    node_dtype = mesh.tri.dtype if m + n_pieces < 2**31 - 1 else np.int64
    if n_pieces:
        # Inside one band a triangle's pieces are one convex polygon: join them.
        long_tri = np.flatnonzero(q - p >= 2)
        for lo_b, hi_b, x, y, e_xy in ((p, r, a, b, e_ab), (r, q, b, c, e_bc)):
            owner, k = _ranges(lo_b[long_tri], (hi_b - lo_b + 1)[long_tri])
            t = long_tri[owner]
            u = piece_node(e_ac[t], a[t], c[t], k).astype(node_dtype)
            w = piece_node(e_xy[t], x[t], y[t], k).astype(node_dtype)
            rows += [u, w]
            cols += [w, u]
    # Two halves of the triangles, two CSR indices (sorted side by side); pieces with the second.
    tails, heads = mesh.tri.ravel(), heads.ravel()
    half = 3 * (len(mesh.tri) // 2)
    second = tails[half:], heads[half:]
    if rows:
        second = np.concatenate([second[0], *rows]), np.concatenate([second[1], *cols])
    _, raw = weak_components(m + n_pieces, tails[:half], heads[:half], returns=True, also=second)
    del heads, second

    if len(mesh.unused) == 0:
        labels = raw.astype(np.int64)
        n_comp = int(raw.max()) + 1
    else:
        # Unused vertices are singletons of the graph: drop them, renumber the rest.
        keep = np.ones(raw.max() + 1, bool)
        keep[raw[mesh.unused]] = False
        renumber = np.cumsum(keep) - 1
        labels = renumber[raw]
        labels[mesh.unused] = -1
        n_comp = int(keep.sum())
    vlab = labels[:m]
    # Unused vertices go to an extra component n_comp, dropped from the sums.
    key = raw[:m] if len(mesh.unused) == 0 else np.where(vlab >= 0, vlab, n_comp).astype(np.int32)
    comp_band = np.zeros(n_comp + 1, np.int64)
    comp_band[key] = band
    comp_band = comp_band[:n_comp]
    if n_pieces:
        comp_band[labels[m:]] = p_band
    # Per component, the sums of the vertices' x, y, z and first-corner areas: a sparse product
    # scatters whole rows in one pass (bincount would take one pass per column).
    ones, rows_ptr = mesh.one_per_vertex
    member = sp.csr_matrix((ones, key, rows_ptr), shape=(m, n_comp + 1)).T
    vertex_sum = (member @ v)[:n_comp]
    comp_vertices = np.bincount(key, minlength=n_comp + 1)[:n_comp]
    # A triangle inside one band lies in one component (its first corner's); spanning ones
    # give a third per corner.
    mesh.finish_areas()
    comp_area = (member @ mesh.first_corner_area)[:n_comp]
    span_area = mesh.areas_of(spanning)
    comp_area -= np.bincount(vlab[tri[:, 0]], weights=span_area, minlength=n_comp)
    comp_area += np.bincount(vlab[tri].ravel(), weights=np.repeat(span_area / 3.0, 3), minlength=n_comp)

    # Level curves: crossings of cut L_j by edges, chained inside triangles.
    ncross = ehi - elo
    c_off = np.cumsum(ncross) - ncross
    c_owner, c_level = _ranges(elo + 1, ncross)

    # Each triangle crossing L_j meets it on its long edge a-c and on a-b (j <= r) or b-c (j > r).
    owner, j = _ranges(p + 1, q - p)
    other = np.where(j <= r[owner], e_ab[owner], e_bc[owner])
    n_cross = len(c_owner)
    n_curves, curve_of = weak_components(
        n_cross, c_off[e_ac[owner]] + (j - elo[e_ac[owner]] - 1), c_off[other] + (j - elo[other] - 1))
    rep = np.full(n_curves, -1, np.int64)
    rep[curve_of[::-1]] = np.arange(n_cross)[::-1]   # first crossing of each curve
    re = c_owner[rep]
    rj = c_level[rep]
    lower = labels[piece_node(re, ex[re], ey[re], rj - 1)]
    upper = labels[piece_node(re, ex[re], ey[re], rj)]
    # Curves that share both components with another curve become joint nodes.
    _, inv, mult = np.unique(lower * n_comp + upper, return_inverse=True, return_counts=True)
    shared = mult[inv] > 1
    shared_id = np.cumsum(shared) - 1
    on_shared = np.flatnonzero(shared[curve_of])
    sid = shared_id[curve_of[on_shared]]
    n_shared = int(shared.sum())
    cpos = _crossing_point(v, f, ex[c_owner[on_shared]], ey[c_owner[on_shared]], levels[c_level[on_shared]])
    counts = np.bincount(sid, minlength=n_shared).astype(np.float64)
    # float: bincount of nothing is an int array even with weights.
    shared_pos = np.stack([np.bincount(sid, weights=cpos[:, i], minlength=n_shared) for i in range(3)], 1).astype(float)
    shared_pos /= np.maximum(counts, 1.0)[:, None]

    return _BandGraph(
        band=band,
        n_bands=len(levels) - 1,
        labels=labels,
        n_comp=n_comp,
        comp_band=comp_band,
        comp_vertices=comp_vertices,
        comp_vertex_sum=vertex_sum,
        comp_area=comp_area,
        piece_pos=piece_pos,
        curve_lower=lower,
        curve_upper=upper,
        curve_level=rj,
        curve_shared=shared,
        shared_pos=shared_pos,
    )


def _component_parts(graph: _BandGraph) -> tuple[int, np.ndarray]:
    """Loose part of each band component (components joined by level curves); computed once."""
    if graph.parts is None:
        graph.parts = weak_components(graph.n_comp, graph.curve_lower, graph.curve_upper)
    return graph.parts


def _cuts_for_hidden_loops(mesh: MeshArrays, graph: _BandGraph, levels: np.ndarray) -> np.ndarray:
    """New cut levels inside the bands that hide handles of closed parts missing loops; may be empty."""
    n_parts, part = _component_parts(graph)
    # Multigraph cycle rank per part: curves - components + 1.
    loops = (np.bincount(part[graph.curve_lower], minlength=n_parts)
             - np.bincount(part, minlength=n_parts) + 1)
    # Cheap estimate first: on a closed surface E = 3F/2, so χ = V - F/2.
    nv = np.bincount(part, weights=graph.comp_vertices, minlength=n_parts)
    if n_parts == 1:
        vpart = tpart = None
        nf = np.array([len(mesh.tri)])
    else:
        vpart = np.full(mesh.m, -1, np.int64)
        vpart[mesh.referenced] = part[graph.labels[: mesh.m][mesh.referenced]]
        tpart = vpart[mesh.t0]
        nf = np.bincount(tpart, minlength=n_parts)
    genus_bound = 1.0 - (nv - 0.5 * nf) / 2.0
    suspects = np.flatnonzero(genus_bound > loops + 0.25)
    if len(suspects) == 0:
        return np.empty(0)
    if vpart is None:
        vpart = np.where(mesh.referenced, 0, -1)
        tpart = np.zeros(len(mesh.tri), np.int64)
    genus, closed = _part_genus(mesh, vpart, tpart, n_parts)
    missing = np.flatnonzero(closed & (genus > loops))
    if len(missing) == 0:
        return np.empty(0)

    # Hidden genus per band, over the parts that miss loops: (2 n_k - B_k - χ_k) / 2.
    nb = graph.n_bands
    in_missing = np.isin(part, missing)
    vmask = vpart >= 0
    vmask[vmask] = np.isin(vpart[vmask], missing)
    index = _lower_star_index(mesh, vmask)
    chi = np.bincount(graph.band, weights=index, minlength=nb)[:nb]
    n_k = np.bincount(graph.comp_band[in_missing], minlength=nb)
    lv = graph.curve_level[in_missing[graph.curve_lower]]
    b_k = np.bincount(lv, minlength=nb + 1)[:nb] + np.bincount(lv - 1, minlength=nb)[:nb]
    hidden = np.flatnonzero((2 * n_k - b_k - chi) / 2.0 > 0.25)
    # A handle shows once a cut separates its two saddles: cut between consecutive
    # saddle values of each such band (its middle if it has fewer than two).
    cuts = []
    saddle = index < 0
    for k in hidden:
        vals = np.unique(mesh.f[saddle & (graph.band == k)])
        if len(vals) < 2:
            cuts.append([0.5 * (levels[k] + levels[k + 1])])
            continue
        mids = 0.5 * (vals[1:] + vals[:-1])
        if len(mids) > _MAX_CUTS_PER_BAND:
            mids = np.quantile(mids, np.linspace(0, 1, _MAX_CUTS_PER_BAND))
        cuts.append(mids)
    return np.concatenate(cuts) if cuts else np.empty(0)


def _part_genus(mesh: MeshArrays, vpart, tpart, n_parts):
    """Genus and closedness of each part from V - E + F (exact edge count)."""
    lo = np.minimum(mesh.hu, mesh.hv).astype(np.int64)
    hi = np.maximum(mesh.hu, mesh.hv).astype(np.int64)
    keys, counts = np.unique(lo * mesh.m + hi, return_counts=True)
    epart = vpart[keys // mesh.m]
    open_or_fin = np.bincount(epart[counts != 2], minlength=n_parts) > 0
    nv = np.bincount(vpart[mesh.referenced], minlength=n_parts)
    ne = np.bincount(epart, minlength=n_parts)
    nf = np.bincount(tpart, minlength=n_parts)
    chi = nv - ne + nf
    return (2 - chi) // 2, ~open_or_fin


def _lower_star_index(mesh: MeshArrays, vmask: np.ndarray) -> np.ndarray:
    """PL critical index of each vertex, 1 - (lower edges) + (lower triangles), 0 outside ``vmask``.

    Vertices are ordered by (field, index) so that every simplex has one top
    vertex; summed over a band this is the band's Euler characteristic.
    """
    order = np.lexsort((np.arange(mesh.m), mesh.f))
    rank = np.empty(mesh.m, np.int64)
    rank[order] = np.arange(mesh.m)
    # Each edge of a closed surface appears as two half-edges: count halves.
    top_e = np.where(rank[mesh.hu] > rank[mesh.hv], mesh.hu, mesh.hv)
    top_t = mesh.tri[np.arange(len(mesh.tri)), rank[mesh.tri].argmax(axis=1)]
    w = 1.0 - 0.5 * np.bincount(top_e, minlength=mesh.m) + np.bincount(top_t, minlength=mesh.m)
    w[~vmask] = 0.0
    return w


def _assemble(mesh, graph: _BandGraph, levels, centroid, resolution, rounds) -> ReebSkeleton:
    m, n = mesh.m, graph.n_comp
    labels = graph.labels
    vlab = labels[:m]

    # Node position: mean of its vertices and pieces.
    count = graph.comp_vertices + np.bincount(labels[m:], minlength=n)
    pos = graph.comp_vertex_sum + np.stack(
        [np.bincount(labels[m:], weights=graph.piece_pos[:, i], minlength=n) for i in range(3)], 1)
    pos /= count[:, None]
    area = graph.comp_area

    # Edges: one per pair of components that share a level curve; pairs sharing
    # several curves get a joint node per curve so their loops survive.
    lo, up = graph.curve_lower, graph.curve_upper
    single = ~graph.curve_shared
    simple_pairs = np.stack([lo[single], up[single]], 1)
    multi = np.flatnonzero(graph.curve_shared)
    joint = n + np.arange(len(multi))
    joint_pairs = np.concatenate([np.stack([lo[multi], joint], 1), np.stack([up[multi], joint], 1)])
    k = n + len(multi)

    # Root: one edge to each loose part's lowest component.
    n_parts, part = _component_parts(graph)
    order = np.lexsort((-area[:n], graph.comp_band, part))
    first = np.ones(n, bool)
    first[1:] = part[order[1:]] != part[order[:-1]]
    anchors = order[first]
    root = k
    root_pairs = np.stack([anchors, np.full(len(anchors), root)], 1)

    edges = np.concatenate([simple_pairs, joint_pairs, root_pairs]).astype(np.int64)
    edges.sort(axis=1)
    positions = np.concatenate([pos, graph.shared_pos, centroid[None, :]])
    band = np.concatenate([graph.comp_band, graph.curve_level[multi], [-1]]).astype(np.int64)
    node_area = np.concatenate([area, np.zeros(len(multi)), [0.0]])
    kind = np.concatenate([np.full(n, NODE_BAND), np.full(len(multi), NODE_JOINT), [NODE_ROOT]]).astype(np.int8)
    return ReebSkeleton(
        positions=positions,
        edges=edges,
        band=band,
        area=node_area,
        kind=kind,
        root=int(root),
        vertex_node=vlab.astype(np.int64),
        levels=np.asarray(levels, dtype=np.float64),
        resolution=resolution,
        refinements=rounds,
        meta={"parts": int(n_parts)},
    )
