"""Test and demo meshes made from numpy alone: (vertices (m, 3), triangles (F, 3)).

* parametric: :func:`torus`, :func:`uv_sphere` (closed, manifold, exact vertex counts);
* implicit: :func:`implicit_mesh` polygonises a signed distance function with
  marching tetrahedra (Kuhn's six tetrahedra per cube, shared edge vertices,
  so the result is a closed manifold wherever the surface is), and the
  families built on it: :func:`genus_surface`, :func:`handle_in_one_band`,
  :func:`figure` (articulated bodies), :func:`hand`, :func:`tube`, and rigid,
  man-made ones: :func:`revolved` (cups, vases, glasses, lamps), :func:`boxes`
  (tables, chairs), :func:`spring`, :func:`bearing`;
* perturbations: :func:`add_noise` (Section 5.1's model p + σN),
  :func:`random_similarity` (rotation, translation, scale).
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = [
    "torus", "uv_sphere", "implicit_mesh", "genus_surface", "handle_in_one_band", "figure", "hand",
    "tube", "revolved", "boxes", "spring", "bearing", "add_noise", "random_similarity", "random_rotation",
]


def torus(major: float = 1.0, minor: float = 0.35, nu: int = 100, nv: int = 100):
    """Closed torus around z, nu x nv vertices."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    w = np.linspace(0, 2 * np.pi, nv, endpoint=False)
    uu, ww = np.meshgrid(u, w, indexing="ij")
    r = major + minor * np.cos(ww)
    verts = np.stack([r * np.cos(uu), r * np.sin(uu), minor * np.sin(ww)], -1).reshape(-1, 3)
    return verts, _grid_faces(nu, nv, wrap_u=True, wrap_v=True)


def uv_sphere(radius: float = 1.0, nu: int = 64, nv: int = 32, squash=(1.0, 1.0, 1.0)):
    """Closed UV sphere (poles are single vertices), optionally scaled per axis."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    th = np.linspace(0, np.pi, nv + 1)[1:-1]
    uu, tt = np.meshgrid(u, th, indexing="ij")
    ring = np.stack([np.sin(tt) * np.cos(uu), np.sin(tt) * np.sin(uu), np.cos(tt)], -1).reshape(-1, 3)
    verts = np.concatenate([ring, [[0, 0, 1], [0, 0, -1]]]) * radius * np.asarray(squash)
    faces = [_grid_faces(nu, nv - 1, wrap_u=True, wrap_v=False)]
    n_top, n_bot = len(ring), len(ring) + 1
    i = np.arange(nu)
    top = i * (nv - 1)
    bot = i * (nv - 1) + (nv - 2)
    faces.append(np.stack([np.full(nu, n_top), top[(i + 1) % nu], top], 1))
    faces.append(np.stack([np.full(nu, n_bot), bot, bot[(i + 1) % nu]], 1))
    return verts, np.concatenate(faces).astype(np.int64)


def _grid_faces(nu, nv, wrap_u, wrap_v):
    iu = np.arange(nu if wrap_u else nu - 1)
    iv = np.arange(nv if wrap_v else nv - 1)
    a, b = np.meshgrid(iu, iv, indexing="ij")
    p00 = a * nv + b
    p10 = ((a + 1) % nu) * nv + b
    p11 = ((a + 1) % nu) * nv + (b + 1) % nv
    p01 = a * nv + (b + 1) % nv
    return np.concatenate([np.stack([p00, p10, p11], -1).reshape(-1, 3),
                           np.stack([p00, p11, p01], -1).reshape(-1, 3)]).astype(np.int64)


# --- signed distance functions ------------------------------------------------------------


def sd_sphere(p, centre, radius):
    return np.linalg.norm(p - np.asarray(centre, float), axis=-1) - radius


def sd_capsule(p, a, b, radius):
    a, b = np.asarray(a, float), np.asarray(b, float)
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - a - t[..., None] * ab, axis=-1) - radius


def sd_torus(p, centre, normal, major, minor):
    q = p - np.asarray(centre, float)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    h = q @ n
    rad = np.linalg.norm(q - h[..., None] * n, axis=-1)
    return np.hypot(rad - major, h) - minor


def sd_box(p, centre, half):
    """Axis-aligned box of half-extents ``half`` (3,) at ``centre``."""
    q = np.abs(p - np.asarray(centre, float)) - np.asarray(half, float)
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def sd_revolved(p, profile, thickness):
    """A shell of ``thickness`` around the polyline ``profile`` (k, 2) of (radius, z), revolved about z."""
    q = np.stack([np.hypot(p[..., 0], p[..., 1]), p[..., 2]], -1)
    prof = np.asarray(profile, float)
    d = np.full(q.shape[:-1], np.inf)
    for a, b in zip(prof[:-1], prof[1:]):
        ab = b - a
        t = np.clip(((q - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(q - a - t[..., None] * ab, axis=-1))
    return d - thickness


def smooth_union(ds, k=0.05):
    """Polynomial smooth minimum of several distance arrays (k = blend radius)."""
    d = ds[0]
    for e in ds[1:]:
        h = np.clip(0.5 + 0.5 * (e - d) / k, 0.0, 1.0)
        d = e * (1 - h) + d * h - k * h * (1 - h)
    return d


# --- marching tetrahedra ------------------------------------------------------------------

_CUBE = np.array(list(itertools.product((0, 1), repeat=3)))[:, ::-1]  # corner i -> (x, y, z) bits of i
_KUHN = [[0, 1 << a, (1 << a) | (1 << b), 7] for a, b, _ in itertools.permutations(range(3))]
_TET_EDGES = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]


def _tet_table():
    """Per sign pattern (bit i = corner i inside): list of triangles as tet-edge indices."""
    edge_of = {frozenset(e): k for k, e in enumerate(_TET_EDGES)}
    table = []
    for mask in range(16):
        inside = [i for i in range(4) if mask >> i & 1]
        outside = [i for i in range(4) if not mask >> i & 1]
        if len(inside) in (0, 4):
            table.append([])
        elif len(inside) in (1, 3):
            lone = inside[0] if len(inside) == 1 else outside[0]
            others = [i for i in range(4) if i != lone]
            table.append([[edge_of[frozenset((lone, o))] for o in others]])
        else:
            i, j = inside
            k, l = outside
            quad = [edge_of[frozenset(e)] for e in ((i, k), (j, k), (j, l), (i, l))]
            table.append([[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]])
    return table


_TABLE = _tet_table()


def implicit_mesh(sdf, lo, hi, spacing: float):
    """Polygonise {sdf < 0} in the box [lo, hi] with cubes of side ``spacing``.

    ``sdf`` maps (..., 3) points to (...) values. Returns (vertices, triangles)
    oriented with normals pointing out (along the gradient).
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    n = np.maximum(np.ceil((hi - lo) / spacing).astype(int) + 1, 2)
    axes = [lo[i] + spacing * np.arange(n[i]) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    val = sdf(grid.reshape(-1, 3)).reshape(tuple(n))
    # Keep values off zero so no vertex sits exactly on the surface.
    val = np.where(np.abs(val) < 1e-9 * spacing, 1e-9 * spacing, val)
    nx, ny, nz = n
    base = np.stack(np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), np.arange(nz - 1), indexing="ij"), -1).reshape(-1, 3)
    lin = lambda ijk: (ijk[..., 0] * ny + ijk[..., 1]) * nz + ijk[..., 2]
    flat = val.ravel()
    # Only cubes the surface passes through.
    corner_vals = np.stack([flat[lin(base + _CUBE[c])] for c in range(8)], 1)
    busy = (corner_vals.min(1) < 0) & (corner_vals.max(1) > 0)
    base = base[busy]
    edge_keys = []
    for tet in _KUHN:
        corners = np.stack([base + _CUBE[c] for c in tet], 1)           # (C, 4, 3)
        cv = flat[lin(corners)]                                          # (C, 4)
        mask = (cv < 0).astype(int) @ (1 << np.arange(4))
        for pattern in range(1, 15):
            sel = np.flatnonzero(mask == pattern)
            if len(sel) == 0:
                continue
            for tri in _TABLE[pattern]:
                keys = []
                for e in tri:
                    i, j = _TET_EDGES[e]
                    a, b = corners[sel, i], corners[sel, j]
                    lo_pt = np.minimum(a, b)
                    d = np.abs(b - a) @ np.array([1, 2, 4])             # edge direction id 1..7
                    keys.append(lin(lo_pt) * 8 + d)
                edge_keys.append(np.stack(keys, 1))
    keys = np.concatenate(edge_keys)
    uniq, inv = np.unique(keys.ravel(), return_inverse=True)
    tri = inv.reshape(-1, 3)
    p_lin, d = uniq // 8, uniq % 8
    pa = np.stack(np.unravel_index(p_lin, tuple(n)), 1)
    step = np.stack([(d >> 0) & 1, (d >> 1) & 1, (d >> 2) & 1], 1)
    pb = pa + step
    va, vb = flat[lin(pa)], flat[lin(pb)]
    t = va / (va - vb)
    xa, xb = lo + pa * spacing, lo + pb * spacing
    verts = xa + t[:, None] * (xb - xa)
    # Orient along the gradient (inside -> outside), estimated by finite differences.
    cen = verts[tri].mean(1)
    h = 0.25 * spacing
    grad = np.stack([sdf(cen + h * e) - sdf(cen - h * e) for e in np.eye(3)], 1)
    nrm = np.cross(verts[tri[:, 1]] - verts[tri[:, 0]], verts[tri[:, 2]] - verts[tri[:, 0]])
    flip = np.einsum("ij,ij->i", nrm, grad) < 0
    tri[flip] = tri[flip][:, ::-1]
    return verts, tri.astype(np.int64)


# --- shape families -----------------------------------------------------------------------


def genus_surface(genus: int, spacing: float = 0.04, hole: float = 0.45, tube_r: float = 0.22):
    """A row of ``genus`` fused rings: a closed surface of that genus (genus 0 = a sphere)."""
    if genus == 0:
        return implicit_mesh(lambda p: sd_sphere(p, (0, 0, 0), 1.0), (-1.2,) * 3, (1.2,) * 3, spacing)
    pitch = 2 * hole + tube_r
    xs = (np.arange(genus) - (genus - 1) / 2) * pitch

    def sdf(p):
        return np.minimum.reduce([sd_torus(p, (x, 0, 0), (0, 0, 1), hole + tube_r / 2, tube_r) for x in xs])

    ext = xs.max() + hole + 2 * tube_r + 0.1
    box = hole + 2 * tube_r + 0.1
    return implicit_mesh(sdf, (-ext, -box, -tube_r - 0.1), (ext, box, tube_r + 0.1), spacing)


def handle_in_one_band(spacing: float = 0.015):
    """Genus 2: a torus with a long spike, and a small ring fused to the spike near the centroid.

    The spike pulls the centre of the enclosing sphere onto the spike, where
    the field is lowest and flattest, so the whole ring lies in the first
    band and plain R-band slicing loses its loop.
    """

    def sdf(p):
        body = np.minimum(sd_torus(p, (0, 0, 0), (0, 0, 1), 1.0, 0.22), sd_capsule(p, (1.1, 0, 0), (3.6, 0, 0), 0.15))
        return np.minimum(body, sd_torus(p, (1.35, 0.24, 0), (0, 0, 1), 0.09, 0.045))

    return implicit_mesh(sdf, (-1.35, -1.35, -0.35), (3.85, 1.35, 0.35), spacing)


def figure(limbs: int = 4, pose: float = 0.0, spacing: float = 0.05, seed: int | None = None,
           limb_length: float = 1.0, body=(1.0, 0.45, 0.4), articulation: float = 0.0):
    """An articulated body: an ellipsoid-ish torso with a head and ``limbs`` two-segment limbs.

    ``pose`` in [0, 1] bends every knee/elbow (0 straight, 1 about 90 degrees);
    ``seed`` jitters joint angles a little, for members of one family;
    ``articulation`` (0-1, with a seed) swings each limb and bends each knee on
    its own, so members of a family differ in pose, not only in detail.
    """
    rng = np.random.default_rng(seed)
    bx, by, bz = body
    parts = []
    angles = np.linspace(0, 2 * np.pi, limbs, endpoint=False) + np.pi / limbs
    bend = pose * np.pi / 2
    for k, ang in enumerate(angles):
        jit = rng.normal(0, 0.08, 3) if seed is not None else np.zeros(3)
        root = np.array([bx * 0.8 * np.cos(ang), by * 0.8 * np.sin(ang), -0.1])
        if articulation and seed is not None:
            ang = ang + rng.normal(0, 0.35 * articulation)
            bend = pose * np.pi / 2 * rng.uniform(1 - 0.8 * articulation, 1 + 0.6 * articulation)
        out = np.array([np.cos(ang), np.sin(ang), 0.0])
        knee = root + limb_length * 0.55 * (out + np.array([0, 0, -0.6]) + jit)
        down = np.array([0, 0, -1.0])
        lower = np.cos(bend) * down + np.sin(bend) * out
        foot = knee + limb_length * 0.55 * (lower + jit * 0.5)
        parts.append((root, knee, 0.13))
        parts.append((knee, foot, 0.11))
    head_c = np.array([bx + 0.35, 0, 0.35])

    def sdf(p):
        torso = np.linalg.norm(p / np.array([bx, by, bz]), axis=-1) - 1.0
        torso = torso * min(body)
        ds = [torso, sd_sphere(p, head_c, 0.32), sd_capsule(p, (bx * 0.8, 0, 0.1), head_c, 0.14)]
        ds += [sd_capsule(p, a, b, r) for a, b, r in parts]
        return smooth_union(ds, 0.08)

    pts = np.concatenate([np.array([a for a, _, _ in parts] + [b for _, b, _ in parts]), [head_c]])
    lo = np.minimum(pts.min(0), -np.array(body)) - 0.45
    hi = np.maximum(pts.max(0), np.array(body)) + 0.45
    return implicit_mesh(sdf, lo, hi, spacing)


def hand(fingers: int = 5, spread: float = 0.25, curl: float = 0.0, spacing: float = 0.035, seed=None):
    """A palm with ``fingers`` fingers fanned by ``spread`` radians, curled by ``curl`` in [0, 1]."""
    rng = np.random.default_rng(seed)
    segs = []
    for k in range(fingers):
        ang = (k - (fingers - 1) / 2) * spread + (rng.normal(0, 0.04) if seed is not None else 0.0)
        base = np.array([0.45 * np.sin(ang), 0.5 * np.cos(ang), 0.0])
        d1 = np.array([np.sin(ang), np.cos(ang), 0.0])
        length = 0.7 if 0 < k < fingers - 1 else 0.5
        mid = base + length * 0.55 * d1
        d2 = np.cos(curl * 1.2) * d1 + np.sin(curl * 1.2) * np.array([0, 0, -1.0])
        tip = mid + length * 0.5 * d2
        segs += [(base, mid, 0.085), (mid, tip, 0.075)]

    def sdf(p):
        palm = np.linalg.norm(p / np.array([0.55, 0.6, 0.22]), axis=-1) - 1.0
        ds = [palm * 0.22, sd_capsule(p, (0, -0.5, 0), (0, -1.1, 0), 0.2)]
        ds += [sd_capsule(p, a, b, r) for a, b, r in segs]
        return smooth_union(ds, 0.05)

    pts = np.array([x for s in segs for x in s[:2]] + [[0, -1.1, 0]])
    return implicit_mesh(sdf, pts.min(0) - 0.35, pts.max(0) + 0.35, spacing)


def revolved(profile, thickness: float = 0.05, spacing: float = 0.04, extra=()):
    """A surface of revolution (cup, vase, glass, lamp shade): the shell around ``profile`` (k, 2) of
    (radius, z), united with the signed distance functions ``extra``."""
    prof = np.asarray(profile, float)
    r, z = prof[:, 0].max() + thickness + 0.1, (prof[:, 1].min() - thickness - 0.1, prof[:, 1].max() + thickness + 0.1)

    def sdf(p):
        return np.minimum.reduce([sd_revolved(p, prof, thickness)] + [f(p) for f in extra])

    return implicit_mesh(sdf, (-r - 0.5, -r - 0.1, z[0] - 0.1), (r + 0.5, r + 0.1, z[1] + 0.1), spacing)


def boxes(parts, spacing: float = 0.04):
    """A union of boxes [(centre (3,), half-extents (3,))]: tables, chairs, shelves."""
    parts = [(np.asarray(c, float), np.asarray(h, float)) for c, h in parts]
    lo = np.min([c - h for c, h in parts], axis=0) - 0.1
    hi = np.max([c + h for c, h in parts], axis=0) + 0.1

    def sdf(p):
        return np.minimum.reduce([sd_box(p, c, h) for c, h in parts])

    return implicit_mesh(sdf, lo, hi, spacing)


def spring(turns: float = 4.0, radius: float = 0.5, pitch: float = 0.35, wire: float = 0.08,
           spacing: float = 0.03):
    """A helical coil of ``turns`` turns."""
    s = np.linspace(0.0, 2 * np.pi * turns, int(12 * turns) + 1)
    pts = np.stack([radius * np.cos(s), radius * np.sin(s), pitch * s / (2 * np.pi)], 1)
    return tube(pts, wire, spacing)


def bearing(balls: int = 8, radius: float = 1.0, ball: float = 0.16, ring: float = 0.07,
            spacing: float = 0.03):
    """Two rings with ``balls`` balls between them, touching both (one surface of high genus)."""
    centres = [(radius * np.cos(a), radius * np.sin(a), 0.0)
               for a in np.linspace(0, 2 * np.pi, balls, endpoint=False)]

    def sdf(p):
        rings = np.minimum(sd_torus(p, (0, 0, 0), (0, 0, 1), radius + ball + 0.5 * ring, ring),
                           sd_torus(p, (0, 0, 0), (0, 0, 1), radius - ball - 0.5 * ring, ring))
        return np.minimum(rings, np.minimum.reduce([sd_sphere(p, c, ball * 1.08) for c in centres]))

    ext = radius + ball + 2 * ring + 0.1
    return implicit_mesh(sdf, (-ext, -ext, -ball - 0.1), (ext, ext, ball + 0.1), spacing)


def tube(points, radius: float = 0.15, spacing: float = 0.04):
    """A closed tube (capsule chain) along a polyline (k, 3)."""
    pts = np.asarray(points, float)

    def sdf(p):
        return np.minimum.reduce([sd_capsule(p, pts[i], pts[i + 1], radius) for i in range(len(pts) - 1)])

    return implicit_mesh(sdf, pts.min(0) - radius - 0.1, pts.max(0) + radius + 0.1, spacing)


# --- perturbations ------------------------------------------------------------------------


def random_rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def random_similarity(vertices, rng, scale_range=(1e-3, 1e3)):
    """Random rotation, translation and log-uniform scale of ``vertices`` (m, 3)."""
    rot = random_rotation(rng)
    s = float(np.exp(rng.uniform(np.log(scale_range[0]), np.log(scale_range[1]))))
    t = rng.normal(size=3) * 10 * s
    return (np.asarray(vertices) @ rot.T) * s + t


def add_noise(vertices, triangles, sigma_factor: float, rng):
    """Section 5.1: p + σN with σ = ``sigma_factor`` x the mean edge length.

    (The paper's σ = 3.5 min(max‖p_i - p_j‖) is ambiguous; a multiple of the
    edge length is the reading that keeps the surface a surface.)
    """
    v = np.asarray(vertices, float)
    t = np.asarray(triangles)
    e = np.linalg.norm(v[t] - v[np.roll(t, 1, axis=1)], axis=2).mean()
    return v + rng.normal(size=v.shape) * sigma_factor * e
