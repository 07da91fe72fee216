"""Extrinsic channel of the fused descriptor: how the surface sits in space, for rigid and man-made
shapes (cups, tables, chairs), invariant to rotation, translation and scale.

* :func:`spherical_harmonic_energy` - after Kazhdan, Funkhouser & Rusinkiewicz
  (2003): surface samples about their mean, scaled by their mean radius, are
  binned into concentric shells; each shell's function on the sphere is
  expanded in spherical harmonics and only the energy of each degree l is
  kept (a rotation leaves it unchanged). (SHELLS * (LMAX + 1),), unit norm;
  compared with the L2 distance (:func:`sh_distances`).
* :func:`d2_histogram` - the D2 shape distribution of Osada et al. (2002): the
  histogram of distances between random pairs of surface points, divided by
  their mean. (D2_BINS,), sums to 1; compared with the L1 distance (:func:`d2_distances`).

Both sample the surface area-uniformly with a fixed seed, so the same mesh
always gives the same numbers (an index built twice holds the same bytes).
Degenerate input (no area) gives NaN, which the fused distance treats as "no
information" for the channel.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.special import sph_harm_y

from .kernels import triangle_areas

__all__ = ["surface_samples", "spherical_harmonic_energy", "d2_histogram", "sh_distances", "d2_distances", "SHELLS",
           "LMAX", "D2_BINS"]

SHELLS = 8
LMAX = 8
D2_BINS = 32
_SAMPLES = 32_768
_GRID = (24, 48)
_MAX_RADIUS = 2.5       # shells cover radii up to this many mean radii
_D2_MAX_RATIO = 3.0
_SEED = 20120101


def surface_samples(v, t, n: int, seed: int = _SEED, area=None) -> np.ndarray:
    """(n, 3) points uniformly distributed over the surface (area-weighted), or None without area.

    ``area``: the (F,) triangle areas when the caller has them already.
    """
    v = np.asarray(v, dtype=np.float64)
    t = np.asarray(t, dtype=np.int64).reshape(-1, 3)
    area = triangle_areas(v, t) if area is None else area
    total = area.sum()
    if not (total > 0 and np.isfinite(total)):
        return None
    rng = np.random.default_rng(seed)
    tri = np.searchsorted(np.cumsum(area), rng.random(n) * total, side="right").clip(0, len(t) - 1)
    r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
    a, b, c = v[t[tri, 0]], v[t[tri, 1]], v[t[tri, 2]]
    return (1 - r1)[:, None] * a + (r1 * (1 - r2))[:, None] * b + (r1 * r2)[:, None] * c


@lru_cache(maxsize=1)
def _basis():
    """Conjugate harmonics times the cell's solid angle on the (theta, phi) grid: [(2l + 1, *GRID)]."""
    th = (np.arange(_GRID[0]) + 0.5) * np.pi / _GRID[0]
    ph = (np.arange(_GRID[1]) + 0.5) * 2 * np.pi / _GRID[1]
    theta, phi = np.meshgrid(th, ph, indexing="ij")
    w = np.sin(theta) * (np.pi / _GRID[0]) * (2 * np.pi / _GRID[1])
    return [np.stack([np.conj(sph_harm_y(l, m, theta, phi)) * w for m in range(-l, l + 1)])
            for l in range(LMAX + 1)]


def spherical_harmonic_energy(v, t, samples: int = _SAMPLES, area=None) -> np.ndarray:
    """(SHELLS * (LMAX + 1),) energies per shell and degree; see the module docstring."""
    p = surface_samples(v, t, samples, area=area)
    if p is None:
        return np.full(SHELLS * (LMAX + 1), np.nan)
    p = p - p.mean(axis=0)
    r = np.linalg.norm(p, axis=1)
    scale = r.mean()
    if not scale > 0:
        return np.full(SHELLS * (LMAX + 1), np.nan)
    r = r / scale
    theta = np.arccos(np.clip(p[:, 2] / np.maximum(r * scale, 1e-300), -1, 1))
    phi = np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * np.pi)
    shell = np.minimum((r / _MAX_RADIUS * SHELLS).astype(int), SHELLS - 1)
    it = np.minimum((theta / np.pi * _GRID[0]).astype(int), _GRID[0] - 1)
    ip = np.minimum((phi / (2 * np.pi) * _GRID[1]).astype(int), _GRID[1] - 1)
    f = np.bincount((shell * _GRID[0] + it) * _GRID[1] + ip, minlength=SHELLS * _GRID[0] * _GRID[1])
    f = f.reshape((SHELLS,) + _GRID) / samples
    # A bin's value is a density on the sphere: divide by the bin's solid angle.
    th = (np.arange(_GRID[0]) + 0.5) * np.pi / _GRID[0]
    f = f / np.sin(th)[None, :, None]
    feats = np.empty((SHELLS, LMAX + 1))
    for l, y in enumerate(_basis()):
        coef = np.tensordot(f, y, axes=([1, 2], [1, 2]))        # (shells, 2l + 1)
        feats[:, l] = np.sqrt((np.abs(coef) ** 2).sum(axis=1))
    return feats.ravel() / np.linalg.norm(feats)


def d2_histogram(v, t, pairs: int = _SAMPLES // 2, area=None) -> np.ndarray:
    """(D2_BINS,) histogram of pair distances over their mean; see the module docstring."""
    p = surface_samples(v, t, 2 * pairs, seed=_SEED + 1, area=area)
    if p is None:
        return np.full(D2_BINS, np.nan)
    d = np.linalg.norm(p[:pairs] - p[pairs:], axis=1)
    mean = d.mean()
    if not mean > 0:
        return np.full(D2_BINS, np.nan)
    h, _ = np.histogram(d / mean, bins=D2_BINS, range=(0.0, _D2_MAX_RATIO))
    return h / max(h.sum(), 1)


def sh_distances(rows, query) -> np.ndarray:
    """L2 distance of every SH row of ``rows`` (N, S) to ``query`` (S,) -> (N,) float64, in the rows' dtype."""
    rows = np.asarray(rows)
    return np.linalg.norm(rows - np.asarray(query, dtype=rows.dtype)[None], axis=1).astype(np.float64)


def d2_distances(rows, query) -> np.ndarray:
    """L1 distance of every D2 histogram of ``rows`` (N, B) to ``query`` (B,) -> (N,) float64."""
    rows = np.asarray(rows)
    return np.abs(rows - np.asarray(query, dtype=rows.dtype)[None]).sum(axis=1).astype(np.float64)
