"""Points of a surface that do not depend on how it is cut into triangles: where a cubic lattice of
lines crosses it (the extrinsic channels' samples, :mod:`.extrinsic`).

``lattice_crossings(vertices (m, 3), triangles (F, 3), n)`` -> ``(points (P, 3), weights (P,))``
or None for a surface without area: P is about ``n``, in an order that is random in space and the
same for every triangulation, listing and turn of the axes.

Lines run along each of the three axes through the points ``c + (i + 1/2) h`` of the other two,
with c the mean of the vertices the triangles use and h chosen so that about n crossings are made
(``h = sqrt(1.5 A / n)``: a line along axis a crosses an element of area dA with normal n_hat
``|n_a| dA / h^2`` times on average, and ``Σ_a |n_a|`` is about 1.5 over directions). A crossing
along axis a weighs ``|n_a|``: over the three axes the weights of a patch then sum to
``Σ_a n_a^2 dA / h^2 = dA / h^2``, an area-uniform measure.

Why a lattice and not random samples: a random sample is drawn per triangle, so a quad cut along the
other diagonal, an n-gon triangulated otherwise or a mesh with its faces listed in another order
gives other points (fused D up to 0.035 between Blender's exports of one cylinder). The crossings of
a fixed set of lines with a fixed surface are the same points however the surface is triangulated:
each row of the lattice is scanned across each triangle's projection with half-open rules (a row
counts where ``w_lo <= w < w_hi``, a point where ``u_a <= u < u_b``) and each edge's crossing is
computed from its two vertices in the order of their indices, so a point on an edge two triangles
share is counted exactly once, by the same arithmetic on both sides. The lattice is symmetric about
c under the 48 rotations and reflections of the axes, so a Y-up export (a 90 degree turn) gives the
same points turned.

The order: by a hash of each crossing's position in lattice units (its line, and its place along
the line to half the spacing, so an OBJ's 6 decimals or another diagonal move few), its coordinates' absolute values
sorted (:func:`~..mesh.weld.axis_symmetric_hashes`: a turned copy's crossings hash alike), ties by a
hash that sees the axes (points a mirror of the mesh maps onto each other), then by position, never by
the triangle.
"""

from __future__ import annotations

import numpy as np

from ..mesh.kernels import corners_apart, flat_ranges, triangle_areas
from ..mesh.weld import axis_symmetric_hashes, mix_bits

__all__ = ["lattice_crossings"]

# Crossings per unit of h^2 of area, averaged over directions: E[|n_x| + |n_y| + |n_z|] = 1.5.
_CROSSINGS_PER_AREA = 1.5
# A crossing's place along its line, to 1/(2 _KEY_STEPS) of the lattice spacing, names it in its key:
# coarse, so a surface moved a little (a non-planar quad cut along its other diagonal) keeps its keys.
_KEY_STEPS = 1
_AXIS_KEYS = (np.uint64(0x632BE59BD9B4E019), np.uint64(0xD6E8FEB86659FD93), np.uint64(0xA0761D6478BD642F))
_ROW_MULTIPLIER = np.uint64(0x9E3779B97F4A7C15)     # 2^64 / golden ratio: neighbouring rows far apart
# Rows crossed (summed over triangles) per crossing and triangle at most: a surface far thinner than
# it is long (needles, slivers spanning the mesh) would otherwise cross rows without end, at no area.
_ROW_BUDGET = 16


def lattice_crossings(vertices, triangles, n: int, area=None):
    """(points (P, 3), weights (P,)) where the lattice crosses the surface, in the order of their keys;
    see the module docstring. ``area``: the (F,) triangle areas when the caller has them.
    """
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles).reshape(-1, 3)
    if t.dtype not in (np.int32, np.int64):
        t = t.astype(np.int64)
    area = triangle_areas(v, t) if area is None else area
    total = float(area.sum())
    if not (total > 0 and np.isfinite(total)):
        return None
    used = np.zeros(len(v), bool)
    used[t.ravel()] = True
    h = np.sqrt(_CROSSINGS_PER_AREA * total / n)
    inside = v if used.all() else v[used]
    centre = np.array([inside[:, i].mean() for i in range(3)])     # by column: axis 0 of (m, 3) is slow
    corners = [np.ascontiguousarray(t[:, i]) for i in range(3)]
    budget = _ROW_BUDGET * (n + len(t))
    while True:
        g = [(v[:, i] - centre[i]) / h - 0.5 for i in range(3)]       # lattice lines at integer coordinates
        # The first row at or above each vertex, per coordinate: a triangle crosses rows of a
        # coordinate where its corners' differ (most triangles of a fine mesh cross none).
        above = [np.ceil(x).astype(np.int32) for x in g]
        apart = corners_apart(above, corners)
        parts = [_axis_crossings(g, above, apart, corners, a, budget) for a in range(3)]
        over = max((p for p in parts if not isinstance(p, tuple)), default=None)
        if over is None:
            break
        h *= 1.5 * over / budget                # a surface of slivers much longer than it is wide
    parts = [p for p in parts if len(p[0])]
    if not parts:
        return None
    points, weights, keys, ties = (np.concatenate(x) for x in zip(*parts))
    # Last, the exact place: two crossings of one line within half a spacing share both keys, and
    # their order must not be the triangles'.
    order = _key_order(keys, ties, points)
    return (points[order] + 0.5) * h + centre, weights[order]


def _key_order(keys, ties, points):
    """``np.lexsort((points[:, 0], points[:, 1], points[:, 2], ties, keys))``, the points looked at only
    where both keys tie (crossings of one line within half a spacing: a few in a thousand)."""
    order = np.lexsort((ties, keys))
    k, t = keys[order], ties[order]
    tied = np.flatnonzero((k[1:] == k[:-1]) & (t[1:] == t[:-1]))
    if len(tied):
        at = np.unique(np.r_[tied, tied + 1])          # positions in runs of equal keys, ascending
        rows = order[at]
        p = points[rows]
        order[at] = rows[np.lexsort((p[:, 0], p[:, 1], p[:, 2], t[at], k[at]))]
    return order


def _axis_crossings(g, above, apart, corners, a: int, budget: int):
    """Crossings of the lines along axis ``a`` (lattice units; ``g`` the vertices' three coordinates,
    ``above`` the first row at or above each, ``apart`` the triangles' bit sets of the coordinates in
    which their corners' rows differ, :func:`~..mesh.kernels.corners_apart`): points (q, 3), weights
    (q,), and their keys (q,) and tie keys (q,) (see the module docstring); or, where the triangles that
    cross both a row and a column cross more than ``budget`` rows in all, that number (the caller
    spaces the lattice wider)."""
    pa, qa = (a + 1) % 3, (a + 2) % 3
    u, w = g[pa], g[qa]
    # A triangle crosses a line of this axis only if it crosses a row (its corners' rows differ) and
    # a column: where all its corners share a column strip (k - 1, k], so does its span.
    both = np.uint8((1 << pa) | (1 << qa))
    hit = np.flatnonzero((apart & both) == both)
    r0, r1, r2 = (np.take(above[qa], c[hit]) for c in corners)
    first = np.minimum(np.minimum(r0, r1), r2)
    rows = np.maximum(np.maximum(r0, r1), r2) - first
    crossed = int(rows.sum(dtype=np.int64))
    if crossed > budget:
        return crossed
    tri = np.stack([c[hit] for c in corners], 1)
    tri, row, lo, hi = _row_spans(u, w, tri, first, rows, r0, r1, r2)
    start = np.ceil(lo)
    count = np.ceil(hi) - start
    ok = np.isfinite(count) & (count > 0)      # a triangle seen edge-on spans nothing
    inner, col = flat_ranges(start[ok].astype(np.int64), count[ok].astype(np.int64))
    tri = tri[ok][inner]
    row = row[ok][inner]
    # The triangle's plane gives the crossing's coordinate along the axis (normals only where it crosses).
    nrm, p0 = _unit_normals(g, tri)
    # A triangle without area (a repeated or collinear corner) has no normal and crosses no line, but its
    # span can round to one column: without this its crossing came out NaN, and so did SH and D2.
    edge_on = nrm[a] == 0
    if edge_on.any():
        keep = ~edge_on
        tri, row, col = tri[keep], row[keep], col[keep]
        nrm, p0 = [x[keep] for x in nrm], [x[keep] for x in p0]
    along = p0[a] - (nrm[pa] * (col - p0[pa]) + nrm[qa] * (row - p0[qa])) / nrm[a]
    points = np.empty((len(tri), 3))
    points[:, a], points[:, pa], points[:, qa] = along, col, row
    cells = np.rint((points + 0.5) * (2 * _KEY_STEPS)).astype(np.int64)    # half-integers land on integers
    ties = mix_bits(mix_bits(col.astype(np.uint64) ^ _AXIS_KEYS[a]) + row.astype(np.uint64) * _ROW_MULTIPLIER
                    + mix_bits(cells[:, a].astype(np.uint64)))
    return points, np.abs(nrm[a]), axis_symmetric_hashes(cells), ties


def _unit_normals(g, tri):
    """The unit normals of the triangles ``tri`` (s, 3) of the points whose coordinates are ``g`` (three
    (m,) arrays), and their first corners: two lists of three (s,) arrays, one per coordinate."""
    p0 = [x[tri[:, 0]] for x in g]
    u = [x[tri[:, 1]] - x0 for x, x0 in zip(g, p0)]
    v = [x[tri[:, 2]] - x0 for x, x0 in zip(g, p0)]
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    length = np.maximum(np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1e-300)
    return [x / length for x in n], p0


def _row_spans(u, w, tri, first, rows, r0, r1, r2):
    """(tri, row, lo, hi): each row that each triangle of ``tri`` (s, 3) crosses (from ``first``,
    ``rows`` many; ``r0``, ``r1``, ``r2`` the first row at or above each corner), the triangle
    repeated per row, and where the row enters and leaves its projection (:func:`_row_span`).

    Most triangles of a fine mesh cross one row, through the two edges at the corner alone on its
    side: those get the two edges' crossings only (:func:`_edge_crossing`, the same arithmetic as
    :func:`_row_span`'s, so the same numbers); the rest go through :func:`_row_span`.
    """
    single = rows == 1
    one = np.flatnonzero(single)
    many = np.flatnonzero(~single)
    t1 = tri[one]
    lone = _lone_corner(r0[one], r1[one], r2[one])
    pick = np.arange(len(one))
    alone = t1[pick, lone]
    row1 = first[one].astype(np.float64)
    at1 = _edge_crossing(u, w, alone, t1[pick, (lone + 1) % 3], row1)
    at2 = _edge_crossing(u, w, alone, t1[pick, (lone + 2) % 3], row1)
    if len(many) == 0:
        return t1, row1, np.minimum(at1, at2), np.maximum(at1, at2)
    owner, row = flat_ranges(first[many], rows[many])
    tn = tri[many][owner]
    row = row.astype(np.float64)
    lo, hi = _row_span(u, w, tn, row)
    return (np.concatenate([t1, tn]), np.concatenate([row1, row]),
            np.concatenate([np.minimum(at1, at2), lo]), np.concatenate([np.maximum(at1, at2), hi]))


def _lone_corner(r0, r1, r2):
    """(s,) which corner of a triangle crossing one row is alone on its side of it (``r0``, ``r1``,
    ``r2``: the first row at or above each corner, two of them equal)."""
    return np.where(r0 == r1, 2, np.where(r1 == r2, 0, 1))


def _edge_crossing(u, w, a, b, row):
    """(s,) where row ``row`` (s,) crosses the edges from vertices ``a`` to ``b`` (s,), which it does
    cross: from the two ends in the order of their indices, as :func:`_row_span` computes it."""
    i, j = np.minimum(a, b), np.maximum(a, b)
    wi = w[i]
    ui = u[i]
    return ui + (row - wi) * ((u[j] - ui) / (w[j] - wi))


def _row_span(u, w, tri, row):
    """(lo, hi) of each triangle ``tri`` (s, 3) on lattice row ``row`` (s,): where the row enters and
    leaves its projection (±inf where no edge crosses the row). Each edge's crossing is computed
    from its ends in the order of their indices, so two triangles sharing it compute the same number."""
    lo = np.full(len(tri), np.inf)
    hi = np.full(len(tri), -np.inf)
    for x, y in ((0, 1), (1, 2), (2, 0)):
        i, j = np.minimum(tri[:, x], tri[:, y]), np.maximum(tri[:, x], tri[:, y])
        wi, wj = w[i], w[j]
        crosses = (np.minimum(wi, wj) <= row) & (row < np.maximum(wi, wj))
        with np.errstate(invalid="ignore", divide="ignore"):
            at = u[i] + (row - wi) * ((u[j] - u[i]) / (wj - wi))
        lo = np.where(crosses, np.minimum(lo, at), lo)
        hi = np.where(crosses, np.maximum(hi, at), hi)
    return lo, hi
