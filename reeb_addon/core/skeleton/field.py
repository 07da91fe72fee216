"""Normalized mixture distance on mesh vertices (Mohamed & Ben Hamza 2012, Eqs. 4-13).

``mixture_distance(vertices)`` takes ``vertices`` (m, 3) and returns a
:class:`MixtureField` holding the normalized field (m,) in [0, 1], the
centroid ``c`` (3,), the mixture weight ``lam`` and the affine matrix ``A``
(3, 3).

* ``c`` is the exact centre of the minimal enclosing sphere of the vertices
  (Section 3: "the centroid c ... is the center of the minimal enclosing
  sphere"), see :func:`minimal_enclosing_sphere`.
* ``A = m (Vcᵀ Vc)⁻¹`` (Eq. 7). The paper calls ``A`` "the covariance
  matrix"; it is the *inverse* of the second-moment matrix about ``c``, which
  is what makes ``‖p - c‖²_A`` a Mahalanobis distance.
* ``d = λ e + (1 - λ) a`` (Eq. 8) with ``e`` the squared Euclidean and ``a``
  the squared affine distance to ``c``, normalized by Eq. 13.

Where this departs from the paper, and why
------------------------------------------
Scale. Eq. 13 is claimed to make the field scale invariant, but ``e`` grows
as s² under scaling by s while ``a`` does not change, so for a fixed λ the
*mix* changes with scale, and the λ of Section 5,
``max_i e_i / (e_i + a_i)``, tends to 1 for large objects and to 0 for small
ones. The default (``paper=False``) therefore measures ``e`` in units of the
mean squared radius: ``e = 3 ‖p - c‖² / mean_i ‖p_i - c‖²``. Both terms then
have mean exactly 3 over the vertices (``mean a = trace(A Vcᵀ Vc) / m = 3``),
so λ keeps its meaning as the weight of the Euclidean term, and the field,
λ and everything built on it are invariant to rotation, translation and
uniform scale. ``paper=True`` uses the raw squared distance, as printed.

Degenerate input. For planar or collinear vertex sets ``Vcᵀ Vc`` is singular
and the paper's ``A`` does not exist. We use the Moore-Penrose
pseudo-inverse with a relative cut-off, i.e. the Mahalanobis distance within
the affine hull of the vertices (the only directions the data spans), which
is the limit of the 3-D definition as the shape is flattened. A field whose
range is below round-off (a perfect sphere, where ``e`` and ``a`` are both
constant) is reported as the constant 0 instead of amplified rounding noise.
"""

from __future__ import annotations

from dataclasses import dataclass
import itertools

import numpy as np

__all__ = ["MixtureField", "mixture_distance", "minimal_enclosing_sphere", "validate_vertices"]

# Relative field range below which the field is treated as constant.
_FLAT_FIELD = 1e-9
# Singular values below this fraction of the largest count as zero in A's pseudo-inverse.
_RANK_TOL = 1e-9
# Rounds of the outer loop of the enclosing-sphere solver (it needs 1-4 in practice).
_MAX_ROUNDS = 64
# Vertices per block in the passes that are done a cache-sized block at a time.
_BLOCK = 1 << 15


@dataclass(frozen=True)
class MixtureField:
    """Result of :func:`mixture_distance`.

    values : (m,) float64 in [0, 1], the normalized mixture distance (Eq. 13).
    centroid : (3,) centre of the minimal enclosing sphere, in input units.
    radius : radius of that sphere, in input units.
    lam : the mixture weight λ of the Euclidean term (Eq. 8).
    affine : (3, 3) the matrix ``A`` of Eq. 7, in input units.
    euclidean_scale : the factor applied to ‖p - c‖² (1 in paper mode).
    rank : rank of ``Vcᵀ Vc`` (3 for a solid shape, 2 planar, 1 collinear).
    """

    values: np.ndarray
    centroid: np.ndarray
    radius: float
    lam: float
    affine: np.ndarray
    euclidean_scale: float
    rank: int
    raw_min: float
    raw_max: float

    def evaluate(self, points: np.ndarray) -> np.ndarray:
        """The same normalized field at other points (k, 3) -> (k,), clipped to [0, 1]."""
        p = np.asarray(points, dtype=np.float64) - self.centroid
        e = np.einsum("ij,ij->i", p, p) * self.euclidean_scale
        a = np.einsum("ij,jk,ik->i", p, self.affine, p)
        raw = self.lam * e + (1.0 - self.lam) * a
        span = self.raw_max - self.raw_min
        if span <= 0.0:
            return np.zeros(len(p))
        return np.clip((raw - self.raw_min) / span, 0.0, 1.0)


def validate_vertices(vertices) -> np.ndarray:
    """Return ``vertices`` as a C-contiguous (m, 3) float64 array or raise ValueError."""
    v = np.asarray(vertices)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"vertices must have shape (m, 3), got {v.shape}")
    if v.dtype.kind not in "fiu":
        raise ValueError(f"vertices must be numeric, got dtype {v.dtype}")
    v = np.ascontiguousarray(v, dtype=np.float64)
    if len(v) < 4:
        raise ValueError(f"need at least 4 vertices, got {len(v)}")
    # min/max propagate NaN and reach ±inf: a cheap test for the whole array.
    if not (np.isfinite(v.min()) and np.isfinite(v.max())):
        bad = int((~np.isfinite(v).all(axis=1)).sum())
        raise ValueError(f"{bad} vertices have NaN or infinite coordinates")
    return v


def mixture_distance(vertices, lam: float | None = None, *, paper: bool = False) -> MixtureField:
    """Normalized mixture distance of Eqs. 8 and 13 on ``vertices`` (m, 3).

    ``lam`` is the weight of the Euclidean term in [0, 1]; ``None`` picks it
    from the data as in Section 5: ``λ = max_i e_i / (e_i + a_i)``.
    ``paper=True`` reproduces the printed formulas (scale-dependent λ and
    field, see the module docstring).

    Raises ValueError for fewer than 4 vertices, non-finite coordinates, or
    vertices that all coincide.
    """
    return field_of_checked(validate_vertices(vertices), lam, paper)


def field_of_checked(v: np.ndarray, lam: float | None = None, paper: bool = False) -> MixtureField:
    """:func:`mixture_distance` of vertices already checked by :func:`validate_vertices`."""
    if lam is not None and not (0.0 <= float(lam) <= 1.0):
        raise ValueError(f"lam must lie in [0, 1], got {lam}")
    m = len(v)
    # Coordinates as rows of a (3, m) array: per-axis arithmetic on contiguous
    # rows is several times faster than (m, 3) broadcasting on large meshes.
    x = np.ascontiguousarray(v.T)

    # Work in a unit box: the same arithmetic at 1e-8 and 1e8 scale.
    lo, hi = x.min(axis=1), x.max(axis=1)
    extent = float((hi - lo).max())
    if not extent > 0.0:
        raise ValueError("all vertices coincide: the mixture distance is undefined")
    offset = (lo + hi) * 0.5
    x -= offset[:, None]
    x *= 1.0 / extent

    centre, r2, e = _enclosing_sphere(x)
    radius = float(np.sqrt(r2))
    x -= centre[:, None]
    affine, rank, whiten = _affine_matrix(x @ x.T, m)
    if paper:
        # Raw squared distance in input units (e scales with extent²).
        scale = extent * extent
    else:
        scale = 3.0 / float(e.mean())
    e *= scale
    a = _squared_row_norms(whiten.T, x)
    if lam is None:
        lam = _data_lambda(e, a)
    lam = float(lam)
    values, dmin, dmax = _normalized_mix(e, a, lam)
    if values is None:
        values = np.zeros(m)

    # Report c, r, A in the caller's units.
    affine_in = affine / (extent * extent)
    scale_in = scale / (extent * extent)
    return MixtureField(
        values=values,
        centroid=centre * extent + offset,
        radius=radius * extent,
        lam=lam,
        affine=affine_in,
        euclidean_scale=scale_in,
        rank=rank,
        raw_min=dmin,
        raw_max=dmax,
    )


def _affine_matrix(second_moment: np.ndarray, m: int):
    """A = m (Vcᵀ Vc)⁻¹ (pseudo-inverse when singular), its rank, and W with A = W Wᵀ."""
    w, q = np.linalg.eigh(second_moment)
    keep = w > _RANK_TOL * w.max()
    inv = np.where(keep, m / np.where(keep, w, 1.0), 0.0)
    whiten = q * np.sqrt(inv)
    return whiten @ whiten.T, int(keep.sum()), whiten


def _squared_row_norms(w: np.ndarray, x: np.ndarray, block: int = _BLOCK) -> np.ndarray:
    """‖w x_i‖² for the columns x_i of ``x`` (3, m) -> (m,), a cache-sized block at a time."""
    out = np.empty(x.shape[1])
    for s in range(0, x.shape[1], block):
        y = w @ x[:, s:s + block]
        y *= y
        o = out[s:s + block]
        np.add(y[0], y[1], out=o)
        o += y[2]
    return out


def _data_lambda(e: np.ndarray, a: np.ndarray, block: int = _BLOCK) -> float:
    """Section 5: λ = max_i e_i / (e_i + a_i), over vertices away from c."""
    away = 1e-12 * (float(e.max()) + float(a.max()))
    best = 0.0
    ratio = np.empty(min(block, len(e)))
    for s in range(0, len(e), block):
        eb = e[s:s + block]
        total = eb + a[s:s + block]
        r = ratio[:len(eb)]
        r.fill(0.0)
        np.divide(eb, total, out=r, where=total > away)
        best = max(best, float(r.max()))
    return best


def _normalized_mix(e: np.ndarray, a: np.ndarray, lam: float, block: int = _BLOCK):
    """Eq. 8 then Eq. 13, in place of ``e`` (``a`` is overwritten): (values, raw min, raw max).

    ``values`` is None when the raw range is below round-off (a constant field).
    """
    dmin, dmax = np.inf, -np.inf
    for s in range(0, len(e), block):
        raw, ab = e[s:s + block], a[s:s + block]
        raw *= lam
        ab *= 1.0 - lam
        raw += ab
        dmin, dmax = min(dmin, float(raw.min())), max(dmax, float(raw.max()))
    span = dmax - dmin
    if span <= _FLAT_FIELD * max(abs(dmax), abs(dmin), np.finfo(float).tiny):
        return None, dmin, dmin
    e -= dmin
    e *= 1.0 / span
    return e, dmin, dmax


# --- Minimal enclosing sphere ------------------------------------------------------------


def minimal_enclosing_sphere(points, *, tol: float = 1e-12) -> tuple[np.ndarray, float]:
    """Exact minimal enclosing sphere of ``points`` (m, 3) -> (centre (3,), radius).

    Welzl-type with a vectorised outer loop: solve exactly (Welzl's recursion)
    for a small support set S, find the points farthest outside that sphere in
    one numpy pass over all points, and repeat with S = the sphere's basis (the
    <= 4 points that fix it) plus those points. The radius grows strictly at
    each round (the minimal sphere of the basis is unique and misses the new
    points), so it ends, and it ends only when every point lies inside (up to
    ``tol`` relative to the radius): the result is the minimal sphere of all
    points, not a bound. S starts from the extremes of 13 directions and is
    first grown on about 8k evenly spaced points, so the passes over all the
    points are few (1-3 on meshes).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        raise ValueError("minimal enclosing sphere of no points")
    centre, r2, _ = _enclosing_sphere(np.ascontiguousarray(p.T), tol)
    return centre, float(np.sqrt(r2))


# Seed directions: axes, face and body diagonals.
_SEED_DIRS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if d > (0, 0, 0)], dtype=np.float64)
# The solver first runs on about this many evenly spaced points: a cheap, nearly
# right support set, so the passes over all points are few.
_SAMPLE = 8192


def _enclosing_sphere(x: np.ndarray, tol: float = 1e-12):
    """Exact sphere of the points whose coordinates are the rows of ``x`` (3, m).

    Returns (centre, r², (m,) squared distance of every point to the centre).
    """
    step = max(1, x.shape[1] // _SAMPLE)
    sample = np.ascontiguousarray(x[:, ::step])
    proj = _SEED_DIRS @ sample                              # (13, sample)
    seed = np.unique(np.concatenate([proj.argmin(axis=1), proj.argmax(axis=1)]))
    support = sample[:, seed].T
    if step > 1:
        support = _grow_support(sample, support, tol)[0]
    _, centre, r2, d2 = _grow_support(x, support, tol)
    return centre, r2, d2


def _grow_support(x: np.ndarray, support: np.ndarray, tol: float):
    """The outer loop over the points (3, m): solve on ``support`` (k, 3), add the points
    farthest outside, repeat. Returns (support, centre, r², (m,) squared distances to the centre).
    """
    rng = np.random.default_rng(0)
    d2 = np.empty(x.shape[1])
    tmp = np.empty_like(d2)
    for _ in range(_MAX_ROUNDS):
        centre, r2, basis = _welzl(support[rng.permutation(len(support))])
        np.subtract(x[0], centre[0], out=d2)
        d2 *= d2
        for c, o in zip(x[1:], centre[1:]):
            np.subtract(c, o, out=tmp)
            tmp *= tmp
            d2 += tmp
        outside = np.flatnonzero(d2 > r2 * (1.0 + tol) + tol * tol)
        if len(outside) == 0:
            return support, centre, r2, d2
        # The basis keeps the sphere; the points farthest out grow it (strictly).
        worst = outside[np.argsort(d2[outside])[-8:]]
        support = np.concatenate([basis, x[:, worst].T])
    # Only reachable when round-off defeats the exact solver: stay enclosing.
    return support, centre, float(d2.max()), d2


def _welzl(points: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """Welzl's recursion on a small point set (k, 3) -> (centre, r², basis (<= 4, 3)),
    the basis being the points on the sphere that fix it.

    On Python floats: the sets are tiny, and numpy's per-call cost on 3-vectors was most of the
    field's time on a 50k-vertex mesh.
    """
    pts = [tuple(p) for p in points.tolist()]

    def mini(n, boundary):
        if boundary:
            centre, r2 = _circumsphere(boundary)
            basis = boundary
        else:
            centre, r2, basis = pts[0], 0.0, pts[:1]
        if len(boundary) == 4:
            return centre, r2, basis
        for i in range(n):
            x, y, z = pts[i]
            dx, dy, dz = x - centre[0], y - centre[1], z - centre[2]
            if dx * dx + dy * dy + dz * dz > r2 * (1.0 + 1e-12) + 1e-24:
                centre, r2, basis = mini(i, boundary + [pts[i]])
        return centre, r2, basis

    centre, r2, basis = mini(len(pts), [])
    return np.array(centre, dtype=np.float64), r2, np.array(basis, dtype=np.float64)


def _circumsphere(b: list) -> tuple[tuple, float]:
    """Smallest sphere with all of the 1-4 points ``b`` (tuples) on its surface: (centre, r²).

    The centre is p0 + Σ c_i d_i with d_i = b_i - p0 and G c = diag(G) / 2 for the Gram
    matrix G = d dᵀ, solved in closed form.
    """
    x0, y0, z0 = b[0]
    if len(b) == 1:
        return b[0], 0.0
    d = [(x - x0, y - y0, z - z0) for x, y, z in b[1:]]
    g = [[u[0] * w[0] + u[1] * w[1] + u[2] * w[2] for w in d] for u in d]
    coef = None
    if len(d) == 1:
        coef = (0.5,)
    elif len(d) == 2:
        (a, c), (_, e) = g
        det = a * e - c * c
        if abs(det) > 1e-10 * a * e:
            r0, r1 = 0.5 * a, 0.5 * e
            coef = ((r0 * e - c * r1) / det, (a * r1 - r0 * c) / det)
    else:
        # G is symmetric: its inverse is the cofactor matrix over det.
        (a, c, f), (_, e, h), (_, _, i) = g
        c00, c01, c02 = e * i - h * h, f * h - c * i, c * h - f * e
        c11, c12, c22 = a * i - f * f, c * f - a * h, a * e - c * c
        det = a * c00 + c * c01 + f * c02
        if abs(det) > 1e-10 * a * e * i:
            r0, r1, r2 = 0.5 * a, 0.5 * e, 0.5 * i
            coef = ((c00 * r0 + c01 * r1 + c02 * r2) / det,
                    (c01 * r0 + c11 * r1 + c12 * r2) / det,
                    (c02 * r0 + c12 * r1 + c22 * r2) / det)
    if coef is None:
        # Affinely dependent boundary points (collinear/coplanar): least squares gives the
        # centre within their affine hull.
        gram = np.array(g)
        coef = np.linalg.lstsq(gram, 0.5 * np.diag(gram), rcond=None)[0].tolist()
    cx, cy, cz = x0, y0, z0
    for c_i, (dx, dy, dz) in zip(coef, d):
        cx += c_i * dx
        cy += c_i * dy
        cz += c_i * dz
    r2 = 0.0
    for x, y, z in b:
        dx, dy, dz = x - cx, y - cy, z - cz
        r2 = max(r2, dx * dx + dy * dy + dz * dz)
    return (cx, cy, cz), r2
