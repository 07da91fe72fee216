"""The band graph of one slicing: components of the level bands and the level curves between them
(the first half of Algorithm 1).

``band_graph(mesh, f (m,), levels (b + 1,), uniform)`` -> :class:`BandGraph`.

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
edge spans two bands and the cost is that of one connected-components pass
over the same-band mesh edges.

The graph whose components these are has one out-edge per triangle corner, so
it is never built edge by edge: inside one band each corner points to the
next (the triangle's cycle t0 -> t1 -> t2 -> t0, a per-mesh array); in a
triangle that spans bands the two ends of its one same-band side point to each
other and any other corner to itself. Every edge then lies on a cycle, so the
undirected traversal can walk it without a transpose
(:func:`~.kernels.weak_components`). Per slicing only the spanning triangles'
entries change; the two halves of the triangles give two CSR indices, sorted
side by side on two threads.

Adjacent components are joined through *level curves*: the crossings of a cut
level, chained through the triangles that cross it. Two components can share
several level curves (a loop that crosses one level twice); each such curve is
marked ``curve_shared``, and the skeleton gives it a joint node at its centroid.

The steps, in order: :func:`_spanning_triangles`, :func:`_corner_heads`,
:func:`_sorted_by_band`, :func:`_spanning_edges`, :func:`_pieces`,
:func:`_piece_joins`, :func:`_component_labels`, :func:`_component_sums`,
:func:`_level_curves`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..mesh.kernels import flat_ranges, weak_components
from .mesh_arrays import MeshArrays

__all__ = ["BandGraph", "band_graph", "component_parts"]


@dataclass
class BandGraph:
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
    parts: tuple | None = None  # (count, part of each component), see component_parts


@dataclass
class _Spanning:
    """The s triangles that span bands, corners sorted by band: a (p) <= b (r) <= c (q), each (s,)."""

    index: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    p: np.ndarray
    r: np.ndarray
    q: np.ndarray


@dataclass
class _Edges:
    """The n edges that span bands, lower-band end ``x`` first, each (n,); and the id of each
    spanning triangle's sides a-c, a-b, b-c among them, (s,) each (0 for a side inside one band)."""

    x: np.ndarray
    y: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    ac: np.ndarray
    ab: np.ndarray
    bc: np.ndarray


@dataclass
class _Pieces:
    """One node per band strictly inside a long edge's span: offset (n,) of each edge's first,
    count, and band (pieces,) and position (pieces, 3) of each."""

    offset: np.ndarray
    count: int
    band: np.ndarray
    pos: np.ndarray

    def node(self, band, m, eid, lo_end, hi_end, k):
        """Graph node holding the part in band k of edge ``eid`` (lo_end -> hi_end): a vertex or a piece."""
        node = np.where(band[lo_end] == k, lo_end, hi_end).astype(np.int64)
        inside = (k > band[lo_end]) & (k < band[hi_end])
        if inside.any():
            node[inside] = m + self.offset[eid[inside]] + (k[inside] - band[lo_end][inside] - 1)
        return node


def band_graph(mesh: MeshArrays, f: np.ndarray, levels: np.ndarray, uniform: bool) -> BandGraph:
    """Components of the bands [levels[k], levels[k+1]) of the field ``f`` (m,) on ``mesh``.

    ``uniform``: the levels are R equal bands (a faster band lookup).
    """
    band = _band_of(f, levels, uniform)
    spanning = _spanning_triangles(mesh, band)
    tri = mesh.tri[spanning]
    span = _sorted_by_band(spanning, tri, band)
    edges = _spanning_edges(span, band, mesh.m)
    pieces = _pieces(mesh.v, f, levels, edges)
    rows, cols = _piece_joins(span, edges, pieces, band, mesh.m, mesh.tri.dtype)
    raw, labels, n_comp = _component_labels(mesh, _corner_heads(mesh, band, spanning, tri), pieces.count,
                                            rows, cols)
    del rows, cols  # the graph's edges: (F, 3) and more, not needed past its components
    comp_band, comp_vertices, vertex_sum, comp_area = _component_sums(mesh, band, raw, labels, n_comp,
                                                                      pieces, spanning, tri)
    lower, upper, level, shared, shared_pos = _level_curves(mesh, f, levels, span, edges, pieces, band,
                                                            labels, n_comp)
    return BandGraph(band=band, n_bands=len(levels) - 1, labels=labels, n_comp=n_comp, comp_band=comp_band,
                     comp_vertices=comp_vertices, comp_vertex_sum=vertex_sum, comp_area=comp_area,
                     piece_pos=pieces.pos, curve_lower=lower, curve_upper=upper, curve_level=level,
                     curve_shared=shared, shared_pos=shared_pos)


def _band_of(f: np.ndarray, levels: np.ndarray, uniform: bool) -> np.ndarray:
    """(m,) int32 band of each vertex."""
    nb = len(levels) - 1
    if uniform:
        band = (f * nb).astype(np.int32)
    else:
        band = (np.searchsorted(levels, f, side="right") - 1).astype(np.int32)
    np.minimum(band, nb - 1, out=band)
    return band


def _crossing_point(v, f, x, y, level):
    """(n, 3) points on edges x-y (n,) where the linear field equals ``level``."""
    fx, fy = f[x], f[y]
    t = np.clip((level - fx) / np.where(fy != fx, fy - fx, 1.0), 0.0, 1.0)
    return v[x] + t[:, None] * (v[y] - v[x])


def _spanning_triangles(mesh: MeshArrays, band: np.ndarray) -> np.ndarray:
    """(s,) indices of the triangles whose corners are not all in one band."""
    b0 = np.take(band, mesh.t0)
    within = b0 == np.take(band, mesh.t1)
    within &= b0 == np.take(band, mesh.t2)
    return np.flatnonzero(~within)


def _corner_heads(mesh: MeshArrays, band, spanning, tri) -> np.ndarray:
    """(F, 3) head of each corner's one out-edge (see the module docstring).

    Inside one band, the triangle's cycle (the per-mesh ``tri_next``); a
    spanning triangle (``tri`` (s, 3)) joins its one same-band side both ways,
    and a corner with no same-band neighbour points to itself.
    """
    x0, x1, x2 = (tri[:, i] for i in range(3))
    b0, b1, b2 = (band[x] for x in (x0, x1, x2))
    s01, s12, s20 = b0 == b1, b1 == b2, b2 == b0
    heads = mesh.tri_next.copy()
    heads[spanning, 0] = np.where(s01, x1, np.where(s20, x2, x0))
    heads[spanning, 1] = np.where(s01, x0, np.where(s12, x2, x1))
    heads[spanning, 2] = np.where(s12, x1, np.where(s20, x0, x2))
    return heads


def _sorted_by_band(spanning, tri, band) -> _Spanning:
    """The spanning triangles (s, 3) with their corners sorted by band."""
    corners = [tri[:, i] for i in range(3)]
    bands = [band[t].astype(np.int64) for t in corners]
    # A three-element sorting network; strict comparisons keep ties in order (stable).
    for i, j in ((0, 1), (1, 2), (0, 1)):
        swap = bands[i] > bands[j]
        for x in (corners, bands):
            x[i], x[j] = np.where(swap, x[j], x[i]), np.where(swap, x[i], x[j])
    return _Spanning(spanning, *corners, *bands)


def _spanning_edges(span: _Spanning, band, m: int) -> _Edges:
    """The edges that span bands, each once (the sort put its lower-band end first in every triangle)."""
    a, b, c, p, r, q = span.a, span.b, span.c, span.p, span.r, span.q
    a64 = a.astype(np.int64) * m
    side_key = np.stack([a64 + c, a64 + b, b.astype(np.int64) * m + c])
    side_crosses = np.stack([p != q, p != r, r != q])
    ekey, inverse = np.unique(side_key[side_crosses], return_inverse=True)
    side_edge = np.zeros(side_key.shape, np.int64)
    side_edge[side_crosses] = inverse
    ex, ey = ekey // m, ekey % m
    return _Edges(ex, ey, band[ex].astype(np.int64), band[ey].astype(np.int64), *side_edge)


def _pieces(v, f, levels, edges: _Edges) -> _Pieces:
    """One piece per band strictly inside each long edge's span, at the crossing of the band's middle."""
    inner = np.maximum(edges.hi - edges.lo - 1, 0)
    owner, band = flat_ranges(edges.lo + 1, inner)
    pos = _crossing_point(v, f, edges.x[owner], edges.y[owner], 0.5 * (levels[band] + levels[band + 1]))
    return _Pieces(np.cumsum(inner) - inner, int(inner.sum()), band, pos)


def _piece_joins(span: _Spanning, edges: _Edges, pieces: _Pieces, band, m: int, dtype):
    """Graph edges (both ways) joining, inside each band, the pieces of a triangle's sides: lists of (k,) arrays."""
    rows, cols = [], []
    if not pieces.count:
        return rows, cols
    # Edge lists in the corners' int32 whenever it holds the pieces too (no 64-bit copy of every edge).
    node_dtype = dtype if m + pieces.count < 2**31 - 1 else np.int64
    a, b, c, p, r, q = span.a, span.b, span.c, span.p, span.r, span.q
    # Inside one band a triangle's pieces are one convex polygon: join them.
    long_tri = np.flatnonzero(q - p >= 2)
    for lo_b, hi_b, x, y, e_xy in ((p, r, a, b, edges.ab), (r, q, b, c, edges.bc)):
        owner, k = flat_ranges(lo_b[long_tri], (hi_b - lo_b + 1)[long_tri])
        t = long_tri[owner]
        u = pieces.node(band, m, edges.ac[t], a[t], c[t], k).astype(node_dtype)
        w = pieces.node(band, m, e_xy[t], x[t], y[t], k).astype(node_dtype)
        rows += [u, w]
        cols += [w, u]
    return rows, cols


def _component_labels(mesh: MeshArrays, heads, n_pieces: int, rows, cols):
    """(raw labels (m + pieces,) int32 over all nodes, labels (m + pieces,) int64 with unused
    vertices at -1 and the rest renumbered, component count)."""
    m = mesh.m
    # Two halves of the triangles, two CSR indices (sorted side by side); pieces with the second.
    tails, heads = mesh.tri.ravel(), heads.ravel()
    half = 3 * (len(mesh.tri) // 2)
    second = tails[half:], heads[half:]
    if rows:
        second = np.concatenate([second[0], *rows]), np.concatenate([second[1], *cols])
    _, raw = weak_components(m + n_pieces, tails[:half], heads[:half], returns=True, also=second)
    if len(mesh.unused) == 0:
        return raw, raw.astype(np.int64), int(raw.max()) + 1
    # Unused vertices are singletons of the graph: drop them, renumber the rest.
    keep = np.ones(raw.max() + 1, bool)
    keep[raw[mesh.unused]] = False
    renumber = np.cumsum(keep) - 1
    labels = renumber[raw]
    labels[mesh.unused] = -1
    return raw, labels, int(keep.sum())


def _component_sums(mesh: MeshArrays, band, raw, labels, n_comp: int, pieces: _Pieces, spanning, tri):
    """Per component (n_comp,): band, vertex count, vertex position sum (n_comp, 3), surface area."""
    m, v = mesh.m, mesh.v
    vlab = labels[:m]
    # Unused vertices go to an extra component n_comp, dropped from the sums.
    key = raw[:m] if len(mesh.unused) == 0 else np.where(vlab >= 0, vlab, n_comp).astype(np.int32)
    comp_band = np.zeros(n_comp + 1, np.int64)
    comp_band[key] = band
    comp_band = comp_band[:n_comp]
    if pieces.count:
        comp_band[labels[m:]] = pieces.band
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
    return comp_band, comp_vertices, vertex_sum, comp_area


def _level_curves(mesh: MeshArrays, f, levels, span: _Spanning, edges: _Edges, pieces: _Pieces, band,
                  labels, n_comp: int):
    """Level curves (crossings of cut L_j by edges, chained inside triangles), each (curves,):
    component below, component above, level index j, shared flag; and (shared, 3) centroids."""
    v, m = mesh.v, mesh.m
    ncross = edges.hi - edges.lo
    c_off = np.cumsum(ncross) - ncross
    c_owner, c_level = flat_ranges(edges.lo + 1, ncross)
    # Each triangle crossing L_j meets it on its long edge a-c and on a-b (j <= r) or b-c (j > r).
    owner, j = flat_ranges(span.p + 1, span.q - span.p)
    other = np.where(j <= span.r[owner], edges.ab[owner], edges.bc[owner])
    ac = edges.ac[owner]
    n_cross = len(c_owner)
    n_curves, curve_of = weak_components(n_cross, c_off[ac] + (j - edges.lo[ac] - 1),
                                         c_off[other] + (j - edges.lo[other] - 1))
    rep = np.full(n_curves, -1, np.int64)
    rep[curve_of[::-1]] = np.arange(n_cross)[::-1]   # first crossing of each curve
    re, rj = c_owner[rep], c_level[rep]
    lower = labels[pieces.node(band, m, re, edges.x[re], edges.y[re], rj - 1)]
    upper = labels[pieces.node(band, m, re, edges.x[re], edges.y[re], rj)]
    # Curves that share both components with another curve become joint nodes.
    _, inv, mult = np.unique(lower * n_comp + upper, return_inverse=True, return_counts=True)
    shared = mult[inv] > 1
    shared_id = np.cumsum(shared) - 1
    on_shared = np.flatnonzero(shared[curve_of])
    sid = shared_id[curve_of[on_shared]]
    n_shared = int(shared.sum())
    cpos = _crossing_point(v, f, edges.x[c_owner[on_shared]], edges.y[c_owner[on_shared]],
                           levels[c_level[on_shared]])
    counts = np.bincount(sid, minlength=n_shared).astype(np.float64)
    # float: bincount of nothing is an int array even with weights.
    shared_pos = np.stack([np.bincount(sid, weights=cpos[:, i], minlength=n_shared) for i in range(3)], 1).astype(float)
    shared_pos /= np.maximum(counts, 1.0)[:, None]
    return lower, upper, rj, shared, shared_pos


def component_parts(graph: BandGraph) -> tuple[int, np.ndarray]:
    """Loose part (n_comp,) of each band component (components joined by level curves); computed once."""
    if graph.parts is None:
        graph.parts = weak_components(graph.n_comp, graph.curve_lower, graph.curve_upper)
    return graph.parts
