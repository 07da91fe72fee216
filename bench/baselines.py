"""Two classic global shape descriptors, for comparison in bench/retrieval.py.

* :func:`d2` - the D2 shape distribution of Osada et al. (2002): the histogram
  of distances between random pairs of surface points, distances divided by
  their mean (scale invariance); compared with the L1 distance.
* :func:`spherical_harmonic` - a rotation-invariant spherical-harmonic
  descriptor after Kazhdan et al. (2003): surface samples about the centre of
  mass, scaled by their mean radius, are binned into concentric shells; each
  shell's function on the sphere is expanded in spherical harmonics and only
  the energy of each degree l is kept (invariant to rotation). Simplified from
  the paper's voxel grid and Gaussian-blurred distance transform to binned
  surface samples, which keeps the rotation invariance; compared with L2.
"""

from __future__ import annotations

import numpy as np
from scipy.special import sph_harm_y


def surface_samples(v, t, n, rng):
    """``n`` points uniformly distributed over the surface (area-weighted triangles)."""
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    tri = rng.choice(len(t), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    return (1 - s)[:, None] * a[tri] + (s * (1 - r2))[:, None] * b[tri] + (s * r2)[:, None] * c[tri]


def d2(v, t, rng, pairs=40_000, bins=64, max_ratio=3.0):
    p = surface_samples(v, t, 2 * pairs, rng)
    d = np.linalg.norm(p[:pairs] - p[pairs:], axis=1)
    h, _ = np.histogram(d / d.mean(), bins=bins, range=(0.0, max_ratio))
    return h / h.sum()


_GRID = (24, 48)
_LMAX = 12


def _basis():
    th = (np.arange(_GRID[0]) + 0.5) * np.pi / _GRID[0]
    ph = (np.arange(_GRID[1]) + 0.5) * 2 * np.pi / _GRID[1]
    TH, PH = np.meshgrid(th, ph, indexing="ij")
    w = np.sin(TH) * (np.pi / _GRID[0]) * (2 * np.pi / _GRID[1])
    ys = []
    for l in range(_LMAX + 1):
        ys.append(np.stack([np.conj(sph_harm_y(l, m, TH, PH)) * w for m in range(-l, l + 1)]))
    return ys


_BASIS = None


def spherical_harmonic(v, t, rng, samples=40_000, shells=12):
    global _BASIS
    if _BASIS is None:
        _BASIS = _basis()
    p = surface_samples(v, t, samples, rng)
    p = p - p.mean(axis=0)
    r = np.linalg.norm(p, axis=1)
    p = p / r.mean()
    r = r / r.mean()
    theta = np.arccos(np.clip(p[:, 2] / np.maximum(r, 1e-12), -1, 1))
    phi = np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * np.pi)
    shell = np.minimum((r / 2.5 * shells).astype(int), shells - 1)
    it = np.minimum((theta / np.pi * _GRID[0]).astype(int), _GRID[0] - 1)
    ip = np.minimum((phi / (2 * np.pi) * _GRID[1]).astype(int), _GRID[1] - 1)
    f = np.zeros((shells,) + _GRID)
    np.add.at(f, (shell, it, ip), 1.0)
    f /= samples
    # A bin's value is a density on the sphere: divide by the bin's solid angle.
    th = (np.arange(_GRID[0]) + 0.5) * np.pi / _GRID[0]
    f /= np.sin(th)[None, :, None]
    feats = np.empty((shells, _LMAX + 1))
    for l, y in enumerate(_BASIS):
        coef = np.tensordot(f, y, axes=([1, 2], [1, 2]))        # (shells, 2l + 1)
        feats[:, l] = np.sqrt((np.abs(coef) ** 2).sum(axis=1))
    return feats.ravel() / np.linalg.norm(feats)
