"""Extrinsic channel of the fused descriptor: how the surface sits in space, for rigid and man-made
shapes (cups, tables, chairs), invariant to rotation, translation and scale.

* spherical-harmonic energies, after Kazhdan, Funkhouser & Rusinkiewicz (2003): the surface about its
  mean, scaled by its mean radius, is binned into concentric shells; each shell's function on the
  sphere is expanded in spherical harmonics and only the energy of each degree l is kept (a rotation
  leaves it unchanged). (SHELLS * (LMAX + 1),), unit norm; compared with the L2 distance
  (:func:`sh_distances`).
* the D2 shape distribution of Osada et al. (2002): the histogram of distances between pairs of
  surface points, divided by their mean. (D2_BINS,), sums to 1; compared with the L1 distance
  (:func:`d2_distances`).

Both are measured on the same weighted points of the surface, where a fixed lattice of lines crosses
it (:func:`~.surface_points.lattice_crossings`, about :data:`_SAMPLES` of them): the same surface gives
the same points however it is triangulated, ordered or stored, so a quad cut along either diagonal,
an n-gon triangulated by any method and a file that lists its faces in another order give the same
numbers (random samples drawn per triangle moved D2 by 0.04 between Blender's exports of one
cylinder). :func:`extrinsic_channels` computes both; D2 pairs each point with the next
:data:`_D2_PARTNERS` in the order of the points' keys (random in space, the same for every
triangulation), so a point that a small change of the surface adds or drops changes few pairs.
Degenerate input (no area) gives NaN, which the fused distance treats as "no information" for the
channel.
"""

from __future__ import annotations

import numpy as np

from .surface_points import lattice_crossings

__all__ = ["extrinsic_channels", "sh_distances", "d2_distances", "SHELLS", "LMAX", "D2_BINS"]

SHELLS = 8
LMAX = 8
D2_BINS = 32
_SAMPLES = 12_288
_D2_PARTNERS = 16
_MAX_RADIUS = 2.5       # shells cover radii up to this many mean radii
_D2_MAX_RATIO = 3.0


def extrinsic_channels(v, t, area=None) -> tuple[np.ndarray, np.ndarray]:
    """(SH energies, D2 histogram) of the surface, from its lattice crossings; see the module docstring."""
    crossings = lattice_crossings(v, t, _SAMPLES, area=area)
    if crossings is None:
        return np.full(SHELLS * (LMAX + 1), np.nan), np.full(D2_BINS, np.nan)
    return _sh_of_points(*crossings), _d2_of_points(*crossings)


def _sh_of_points(p, w) -> np.ndarray:
    """Energies per shell and degree of the weighted points ``p`` (P, 3): the harmonics evaluated at
    each point (no grid on the sphere, whose cells a turn of the axes would not map onto cells)."""
    total = w.sum()
    p = p - (p * w[:, None]).sum(axis=0) / total
    r = np.linalg.norm(p, axis=1)
    scale = (r * w).sum() / total
    if not scale > 0:
        return np.full(SHELLS * (LMAX + 1), np.nan)
    shell = np.minimum((r / (scale * _MAX_RADIUS) * SHELLS).astype(np.int64), SHELLS - 1)
    # The points shell by shell (a stable order), so each shell's coefficients are one reduction over a
    # contiguous run of each harmonic's row: sums in the points' order, the same on any thread count
    # (no BLAS), and no (SHELLS, P) indicator multiplied through mostly zeros.
    order = np.argsort(shell, kind="stable")
    starts = np.searchsorted(shell[order], np.arange(SHELLS))
    present = np.flatnonzero(np.diff(np.r_[starts, len(p)]) > 0)
    degrees, harmonics = _real_harmonics(p[order], r[order])               # (K,), (K, P)
    harmonics *= (w[order] / total)[None, :]
    coefficients = np.zeros((SHELLS, len(degrees)))
    coefficients[present] = np.add.reduceat(harmonics, starts[present], axis=1).T     # (SHELLS, K)
    energy = np.zeros((SHELLS, LMAX + 1))
    np.add.at(energy.T, degrees, (coefficients ** 2).T)
    feats = np.sqrt(energy)
    return feats.ravel() / np.linalg.norm(feats)


def _real_harmonics(p, r):
    """(degree of each row ((LMAX + 1)^2,), ((LMAX + 1)^2, P) real orthonormal spherical harmonics at
    the directions of ``p`` (P, 3) of lengths ``r``): P̄_l^m(cos θ) and √2 P̄_l^m(cos θ) (cos mφ, sin mφ);
    a degree's energy, the sum of their squared coefficients, is that of the complex ones. One row per
    harmonic, written in place (a column per harmonic of a (P, K) array is a strided write)."""
    cos_t = np.clip(np.where(r > 0, p[:, 2] / np.maximum(r, 1e-300), 1.0), -1.0, 1.0)
    rho = np.hypot(p[:, 0], p[:, 1])
    cos_p = np.where(rho > 0, p[:, 0] / np.maximum(rho, 1e-300), 1.0)
    sin_p = np.where(rho > 0, p[:, 1] / np.maximum(rho, 1e-300), 0.0)
    waves = [(np.ones_like(cos_p), np.zeros_like(cos_p)), (cos_p, sin_p)]
    for _ in range(2, LMAX + 1):           # cos and sin of m φ by the angle-sum recurrence
        c, s = waves[-1]
        waves.append((c * cos_p - s * sin_p, s * cos_p + c * sin_p))
    out = np.empty(((LMAX + 1) ** 2, len(p)))
    degrees = np.empty(len(out), np.int64)
    row = 0
    for m, l, legendre in _normalized_legendre(cos_t):
        if m == 0:
            out[row] = legendre
            degrees[row] = l
            row += 1
        else:
            scaled = np.sqrt(2.0) * legendre
            np.multiply(scaled, waves[m][0], out=out[row])
            np.multiply(scaled, waves[m][1], out=out[row + 1])
            degrees[row:row + 2] = l
            row += 2
    return degrees, out


def _normalized_legendre(x):
    """(m, l, P̄_l^m(x)) for 0 <= m <= l <= LMAX: associated Legendre functions normalised so that
    P̄_l^m(cos θ) e^{imφ} are orthonormal on the sphere (the standard stable recurrences)."""
    s = np.sqrt(np.maximum(1.0 - x * x, 0.0))
    diagonal = np.full_like(x, 1.0 / np.sqrt(4 * np.pi))
    for m in range(LMAX + 1):
        if m > 0:
            diagonal = -np.sqrt((2 * m + 1) / (2 * m)) * s * diagonal
        before, current = None, diagonal
        yield m, m, current
        for l in range(m + 1, LMAX + 1):
            a = np.sqrt((4 * l * l - 1) / (l * l - m * m))
            if before is None:
                following = a * x * current
            else:
                b = np.sqrt(((l - 1) ** 2 - m * m) / (4 * (l - 1) ** 2 - 1))
                following = a * (x * current - b * before)
            before, current = current, following
            yield m, l, current


def _d2_of_points(p, w) -> np.ndarray:
    # Each point with the next _D2_PARTNERS in key order (cyclic), each pair weighing both weights.
    if len(p) < 2:
        return np.full(D2_BINS, np.nan)
    partners = min(_D2_PARTNERS, len(p) - 1)
    d, pw = _next_partners(p, w, partners)
    mean = (d * pw).sum() / pw.sum()
    if not mean > 0:
        return np.full(D2_BINS, np.nan)
    h, _ = np.histogram(d / mean, bins=D2_BINS, range=(0.0, _D2_MAX_RATIO), weights=pw)
    return h / h.sum()


def _next_partners(p, w, partners: int):
    """(distances, weight products), each (partners * P,): every point of ``p`` (P, 3) with each of the
    next ``partners`` in order (cyclic), partner by partner; ``np.linalg.norm(p - np.roll(p, -k, axis=0),
    axis=1)`` and ``w * np.roll(w, -k)`` for k = 1..partners, concatenated, without a roll per partner."""
    n = len(p)
    after = np.concatenate([p, p[:partners]])                   # point i + k at row i + k, wrapped
    w_after = np.concatenate([w, w[:partners]])
    x = np.empty((partners, n, 3))
    for k in range(1, partners + 1):
        np.subtract(p, after[k:k + n], out=x[k - 1])
    x *= x
    d = np.sqrt(x[:, :, 0] + x[:, :, 1] + x[:, :, 2]).ravel()      # the sum norm takes, in its order
    pw = np.empty((partners, n))
    for k in range(1, partners + 1):
        np.multiply(w, w_after[k:k + n], out=pw[k - 1])
    return d, pw.ravel()


def sh_distances(rows, query) -> np.ndarray:
    """L2 distance of every SH row of ``rows`` (N, S) to ``query`` (S,) -> (N,) float64, in the rows' dtype."""
    rows = np.asarray(rows)
    return np.linalg.norm(rows - np.asarray(query, dtype=rows.dtype)[None], axis=1).astype(np.float64)


def d2_distances(rows, query) -> np.ndarray:
    """L1 distance of every D2 histogram of ``rows`` (N, B) to ``query`` (B,) -> (N,) float64."""
    rows = np.asarray(rows)
    return np.abs(rows - np.asarray(query, dtype=rows.dtype)[None]).sum(axis=1).astype(np.float64)
