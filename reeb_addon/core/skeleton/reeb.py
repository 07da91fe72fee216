"""Reeb skeleton of a triangle mesh under a scalar field (Algorithm 1 of the paper).

``reeb_skeleton(vertices (m, 3), triangles (F, 3), field, resolution=22)``
returns a :class:`ReebSkeleton`: one node per connected component of each
level band ``f⁻¹[L_k, L_{k+1})`` (at the mean of its points), edges between
components of adjacent bands that share a level curve, and a root node at the
centroid ``c`` joined to the first band, as in Algorithm 1.

Algorithm 1, step by step, and where each step lives:

1. the per-mesh arrays every slicing shares (:mod:`.mesh_arrays`, built on
   the second core beside the field by :mod:`.mesh_build`);
2. the band graph of R equal bands: components of each band, cut exactly
   through the triangles that span bands, and the level curves between them
   (:mod:`.band_graph`);
3. where a closed part has fewer loops than handles, extra cuts in the bands
   that hide them, and step 2 again (:mod:`.hidden_loops`);
4. the skeleton: a node per component at its centroid, an edge per shared
   level curve (a joint node where two components share several), and the
   root (:func:`_assemble`, here).

The kernels whose speed decides all this are in :mod:`.kernels` (the tuned part).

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

import numpy as np
import scipy.sparse as sp

from .band_graph import BandGraph, band_graph, component_parts
from .field import MixtureField, minimal_enclosing_sphere, validate_vertices
from .hidden_loops import cuts_for_hidden_loops
from ..mesh.kernels import grouped, weak_components
from .mesh_arrays import MeshArrays, validate_triangles
from .mesh_build import built_mesh_arrays
from ..parameters import DEFAULT_RESOLUTION, RESOLUTION

__all__ = ["ReebSkeleton", "reeb_skeleton", "validate_triangles", "NODE_BAND", "NODE_JOINT", "NODE_ROOT"]

NODE_BAND = 0   # a connected component of a level band
NODE_JOINT = 1  # a level curve shared with another curve between the same two components
NODE_ROOT = 2   # the centroid c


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

    def neighbours(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each node's neighbours and the edges to them, as CSR arrays ``(indptr (k + 1,), nodes, edge_ids)``.

        Node i's neighbours are ``nodes[indptr[i]:indptr[i + 1]]``, joined by the edges of the same slice
        of ``edge_ids`` (rows of :attr:`edges`), in edge order; two edges between the same nodes give
        that neighbour twice. One counting sort of the edges' ends, no loop.
        """
        ends = self.edges.ravel().astype(np.int32)               # edge j's two ends at 2j and 2j + 1
        indptr, at = grouped(ends, self.n_nodes, np.arange(len(ends), dtype=np.int32))
        return indptr, self.edges[:, ::-1].ravel()[at], at // 2

    def branches(self) -> list[np.ndarray]:
        """The edges as maximal chains: node paths whose inner nodes have degree 2.

        Every edge is in exactly one chain; chains run between nodes of degree
        != 2 (or around a cycle of degree-2 nodes). A curve with one spline per
        chain draws the skeleton with no edge twice.
        """
        indptr, nodes, edge_ids = (a.tolist() for a in self.neighbours())
        neighbours = [list(zip(nodes[i:j], edge_ids[i:j])) for i, j in zip(indptr, indptr[1:])]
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


def reeb_skeleton(
    vertices,
    triangles,
    field,
    resolution: int = DEFAULT_RESOLUTION,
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
    resolution = RESOLUTION.check(resolution, integer=True)
    if centroid is None:
        centroid = minimal_enclosing_sphere(v)[0]
    centroid = np.asarray(centroid, dtype=np.float64).reshape(3)
    return skeleton_of_checked(v, tri, f, centroid, resolution, refine_loops, max_refinements)


def skeleton_of_checked(v, tri, f, centroid, resolution, refine_loops=True, max_refinements=6,
                        *, mesh: MeshArrays | None = None) -> ReebSkeleton:
    """:func:`reeb_skeleton` on arrays already checked by it (or by :func:`~..descriptors.descriptor.analyse`):
    v (m, 3) float64, tri (F, 3) int32 in range, f (m,) in [0, 1], centroid (3,).
    ``mesh`` is the built :class:`~.mesh_arrays.MeshArrays` of (v, tri) when the caller made it
    already (it does not depend on f)."""
    if mesh is None:
        mesh = built_mesh_arrays(v, tri)
    levels = np.linspace(0.0, 1.0, resolution + 1)
    rounds = 0
    while True:
        graph = band_graph(mesh, f, levels, uniform=rounds == 0)
        if not refine_loops or rounds >= max_refinements:
            break
        cuts = cuts_for_hidden_loops(mesh, f, graph, levels)
        if len(cuts) == 0:
            break
        levels = np.unique(np.concatenate([levels, cuts]))
        rounds += 1
    return _assemble(mesh, graph, levels, centroid, resolution, rounds)



# --- step 4: the skeleton from the band graph -------------------------------------------------


def _assemble(mesh: MeshArrays, graph: BandGraph, levels, centroid, resolution, rounds) -> ReebSkeleton:
    """Step 4 of Algorithm 1: nodes at component centroids (k, 3), edges (e, 2), the root; see the module docstring."""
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
    n_parts, part = component_parts(graph)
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
