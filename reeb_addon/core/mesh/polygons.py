"""Polygons into triangles that lie within them: fans for convex faces, ear clipping for concave ones (numpy only).

``triangulate_polygons(vertices (m, 3), corners (C,), sizes (P,))`` -> ``triangles (T, 3) int64``

``corners`` lists every polygon's vertex indices one polygon after the other
(polygon ``i`` is ``corners[starts[i]:starts[i] + sizes[i]]``, ``starts`` the
running sum of ``sizes``, as a mesh file or Blender's loops hold them); faces of
fewer than 3 corners carry no surface and give nothing. Triangles keep their
polygon's winding; ``T = sum(sizes - 2)`` over the polygons of 3 corners or more,
the convex polygons' triangles first (in polygon order), then the others'.

Triangles are taken as they are; a polygon of 4 or more corners is looked at in
its best-fit plane (the Newell normal: a non-planar quad has one too). A polygon
that turns the same way at every corner, by more than a rounding error, and
once around, is convex: it is fanned from its first corner, for all such
polygons at once. A quad with one corner that does not turn that way (a dart,
or a triangle with a corner on one edge) is cut along the diagonal from that
corner, which lies inside it, for all such quads at once. Any other polygon
(concave: an L, a star; or with several collinear corners, whose fan would hold
triangles of no area) is cut by ear clipping in that plane, polygon by polygon:
a fan of a concave polygon leaves the face and overlaps itself, so its
triangles' area is not the polygon's.
"""

from __future__ import annotations

import numpy as np

__all__ = ["triangulate_polygons", "fan_triangles"]

# |sin| of the turn at a corner below which it counts as straight (not strictly convex).
_STRAIGHT = 1e-9


def triangulate_polygons(vertices: np.ndarray, corners: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Triangles (T, 3) of polygons given by their corners and sizes; see the module docstring."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    corners = np.asarray(corners, dtype=np.int64).ravel()
    sizes = np.asarray(sizes, dtype=np.int64).ravel()
    if len(sizes) and (sizes == 3).all():
        return corners.reshape(-1, 3)                      # the common case: nothing to do
    starts = np.cumsum(sizes) - sizes
    big = sizes >= 4
    convex = np.ones(len(sizes), bool)
    dart_corner = np.full(len(sizes), -1, np.int64)      # a quad's one corner that does not turn, or -1
    if big.any():
        if len(corners) and (corners.min() < 0 or corners.max() >= len(v)):
            raise ValueError("a face refers to a vertex the file does not have")
        convex[big], dart_corner[big] = _convexity(v, corners, starts[big], sizes[big])
    fanned = fan_triangles(corners, starts[convex], sizes[convex])
    darts = np.flatnonzero(~convex & (dart_corner >= 0))
    concave = np.flatnonzero(~convex & (dart_corner < 0))
    if len(darts) == 0 and len(concave) == 0:
        return fanned
    split = _quads_from_corner(corners, starts[darts], dart_corner[darts])
    clipped = [corners[s:s + k][_ear_clip(_in_plane(v[corners[s:s + k]]))]
               for s, k in zip(starts[concave].tolist(), sizes[concave].tolist())]
    return np.concatenate([fanned, split] + clipped)


def fan_triangles(corners: np.ndarray, starts: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Triangles (sum(k - 2), 3) fanning each polygon from its first corner; faces with k < 3 dropped."""
    keep = sizes >= 3
    sizes, starts = sizes[keep], starts[keep]
    n_tris = sizes - 2
    total = int(n_tris.sum())
    if total == 0:
        return np.zeros((0, 3), np.int64)
    face_start = np.repeat(starts, n_tris)
    j = np.arange(total) - np.repeat(np.cumsum(n_tris) - n_tris, n_tris) + 1
    return np.stack([corners[face_start], corners[face_start + j], corners[face_start + j + 1]], axis=1)


def _quads_from_corner(corners, starts, corner) -> np.ndarray:
    """(2 Q, 3): quads (their first positions ``starts``) cut along the diagonal from local ``corner``."""
    at = [corners[starts + (corner + i) % 4] for i in range(4)]
    return np.concatenate([np.stack([at[0], at[1], at[2]], axis=1), np.stack([at[0], at[2], at[3]], axis=1)])


def _convexity(v, corners, starts, sizes):
    """For polygons of 4 or more corners: ((P,) bool, (P,) int64).

    The bool: the polygon turns the same way at every corner by more than ``_STRAIGHT``, once around
    (convex: a fan from any corner lies in it). The int: for a quad that turns that way at three corners
    only, the local index of the fourth (a reflex or straight corner: the diagonal from it lies inside the
    quad, and neither triangle is flat); -1 otherwise."""
    first = np.cumsum(sizes) - sizes                      # each polygon's first position in the flat arrays
    owner = np.repeat(np.arange(len(sizes)), sizes)
    within = np.arange(int(sizes.sum())) - first[owner]
    here = np.repeat(starts, sizes) + within
    origin = v[corners[starts]][owner]                    # about each polygon's first corner: less rounding
    p = v[corners[here]] - origin
    q = v[corners[here - within + (within + 1) % sizes[owner]]] - origin
    normal = np.add.reduceat(np.cross(p, q), first, axis=0)   # Newell's normal: twice the vector area
    length = np.linalg.norm(normal, axis=1)
    unit = normal / np.where(length > 0, length, 1.0)[:, None]
    edge = q - p                                          # edge j: corner j -> corner j + 1
    before = edge[first[owner] + (within - 1) % sizes[owner]]
    turn = np.einsum("ij,ij->i", np.cross(before, edge), unit[owner])
    scale = np.linalg.norm(before, axis=1) * np.linalg.norm(edge, axis=1)
    turns = turn > _STRAIGHT * scale
    ok = np.logical_and.reduceat(turns, first) & (length > 0)
    # Once around: the turning angles sum to 2 pi (a pentagram turns the same way at every corner, twice).
    angle = np.arctan2(np.maximum(turn, 0.0), np.einsum("ij,ij->i", before, edge))
    convex = ok & (np.add.reduceat(angle, first) < 3 * np.pi)
    # A quad with three turning corners is simple (a crossed quad turns two ways at two corners each).
    dart = (sizes == 4) & (np.add.reduceat(turns, first) == 3) & (length > 0)
    first_four = turns[first[:, None] + np.arange(4)]      # every polygon here has 4 corners or more
    corner = np.where(dart, np.argmin(first_four, axis=1), -1)
    return convex, corner


def _in_plane(points: np.ndarray) -> np.ndarray:
    """(k, 2) coordinates of a polygon's corners (k, 3) in its Newell plane, turning counter-clockwise."""
    p = points - points[0]
    normal = np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
    length = np.linalg.norm(normal)
    if length == 0:
        return p[:, :2]            # no area: any triangles have none either
    n = normal / length
    u = np.eye(3)[np.argmin(np.abs(n))]
    u = u - n * (u @ n)
    u /= np.linalg.norm(u)
    w = np.cross(n, u)
    return np.stack([p @ u, p @ w], axis=1)


def _ear_clip(p: np.ndarray) -> np.ndarray:
    """(k - 2, 3) local corner indices of a simple polygon (k, 2), counter-clockwise, cut ear by ear.

    An ear is a strictly convex corner whose triangle holds no other corner (on its edges included), so
    every triangle lies in the polygon; of the ears, the best-shaped is cut first. A polygon with no ear
    by these tests (rounding in a self-touching outline) gives its most convex corner."""
    remaining = list(range(len(p)))
    triangles = []
    while len(remaining) > 3:
        at = p[remaining]
        before, after = np.roll(at, 1, axis=0), np.roll(at, -1, axis=0)
        a, b = at - before, after - at
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        scale = np.hypot(*a.T) * np.hypot(*b.T)
        convex = cross > _STRAIGHT * scale
        reflex = np.flatnonzero(~convex)
        best, best_quality = None, -np.inf
        for j in np.flatnonzero(convex):
            others = reflex[(reflex != (j - 1) % len(at)) & (reflex != (j + 1) % len(at))]
            if len(others) and _inside(at[others], before[j], at[j], after[j]).any():
                continue
            quality = cross[j] / (scale[j] + np.sum((after[j] - before[j]) ** 2))   # ~ the smallest angle
            if quality > best_quality:
                best, best_quality = j, quality
        if best is None:
            best = int(np.argmax(cross / np.maximum(scale, 1e-300)))
        m = len(remaining)
        triangles.append((remaining[(best - 1) % m], remaining[best], remaining[(best + 1) % m]))
        del remaining[best]
    triangles.append(tuple(remaining))
    return np.array(triangles, dtype=np.int64).reshape(-1, 3)


def _inside(points, a, b, c) -> np.ndarray:
    """Which of ``points`` (n, 2) lie in the counter-clockwise triangle a, b, c or on its edges."""
    def side(p, q):
        return (q[0] - p[0]) * (points[:, 1] - p[1]) - (q[1] - p[1]) * (points[:, 0] - p[0])
    return (side(a, b) >= 0) & (side(b, c) >= 0) & (side(c, a) >= 0)
