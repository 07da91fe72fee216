"""Extrinsic channel of the fused descriptor: how the surface sits in space, for rigid and man-made
shapes (cups, tables, chairs), invariant to rotation, translation and scale.

* **SH energy** - after Kazhdan, Funkhouser & Rusinkiewicz
  (2003): surface samples about their mean, scaled by their mean radius, are
  binned into concentric shells; each shell's function on the sphere is
  expanded in spherical harmonics and only the energy of each degree l is
  kept (a rotation leaves it unchanged). (SHELLS * (LMAX + 1),), unit norm;
  compared with the L2 distance (:func:`sh_distances`).
* **D2** - the D2 shape distribution of Osada et al. (2002): the
  histogram of distances between random pairs of surface points, divided by
  their mean. (D2_BINS,), sums to 1; compared with the L1 distance (:func:`d2_distances`).

Both sample the surface area-uniformly (:func:`surface_samples`) in a way that
needs no order: each triangle draws its own share of the samples from a hash of
its corners' positions, so the same surface gives the same numbers however a
file ordered its faces, their corners or its vertices, and an index built twice
holds the same bytes. :func:`extrinsic_channels` computes both from one set of
samples (SH from all of them, D2 from each sample and the next in the samples' hash order).
Degenerate input (no area) gives NaN, which the fused distance treats as "no
information" for the channel.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.special import sph_harm_y

from ..mesh.kernels import flat_ranges, triangle_areas
from ..mesh.weld import COARSE_CELLS, frame_hashes, mix_bits

__all__ = ["surface_samples", "extrinsic_channels", "sh_distances", "d2_distances", "SHELLS", "LMAX", "D2_BINS"]

SHELLS = 8
LMAX = 8
D2_BINS = 32
_SAMPLES = 32_768
_GRID = (24, 48)
_MAX_RADIUS = 2.5       # shells cover radii up to this many mean radii
_D2_MAX_RATIO = 3.0
_SEED = 20120101
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)     # 2^64 / golden ratio: consecutive sample numbers far apart


def surface_samples(v, t, n: int, seed: int = _SEED, area=None) -> np.ndarray:
    """(about n, 3) points distributed area-uniformly over the surface, or None without area.

    Triangle i of area a_i draws ``floor(n a_i / A + u_i)`` samples (randomised rounding: the
    expected count is n a_i / A, the total n within a few √n), with u_i uniform from a hash of its
    corners' positions (a sum of :func:`~..mesh.weld.frame_hashes`, so any order of the corners gives
    it); sample j of the triangle sits at barycentric coordinates from a hash of (triangle, j),
    its corners taken in the order of their hashes. The points come sorted by their own hash.
    Nothing depends on the order of the triangles, their corners or the vertices, and no pass
    over the faces sorts anything. ``area``: the (F,) triangle areas when the caller has them already.
    """
    v = np.asarray(v, dtype=np.float64)
    t = np.asarray(t, dtype=np.int64).reshape(-1, 3)
    area = triangle_areas(v, t) if area is None else area
    total = area.sum()
    if not (total > 0 and np.isfinite(total)):
        return None
    salt = mix_bits(np.array([seed], dtype=np.uint64))[0]
    vertex_hash = frame_hashes(v, COARSE_CELLS)     # a carrier's rounding re-draws few triangles
    corner_hash = [vertex_hash[t[:, i]] for i in range(3)]
    triangle_hash = (corner_hash[0] + corner_hash[1] + corner_hash[2]) ^ salt      # wraps: a symmetric sum
    count = np.floor(area * (n / total) + _unit_floats(mix_bits(triangle_hash))).astype(np.int64)
    drawn = np.flatnonzero(count > 0)
    owner, j = flat_ranges(np.zeros(len(drawn), np.int64), count[drawn])
    sample_hash = mix_bits(triangle_hash[drawn][owner] + (j.astype(np.uint64) + np.uint64(1)) * _GOLDEN)
    r1 = np.sqrt(_unit_floats(sample_hash))
    r2 = _unit_floats(mix_bits(sample_hash))
    corners = _by_hash(t[drawn], np.stack([h[drawn] for h in corner_hash], 1))[owner]
    a, b, c = v[corners[:, 0]], v[corners[:, 1]], v[corners[:, 2]]
    points = (1 - r1)[:, None] * a + (r1 * (1 - r2))[:, None] * b + (r1 * r2)[:, None] * c
    return points[np.argsort(sample_hash)] if len(points) else None


def _by_hash(t: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The rows of ``t`` (s, 3), each in increasing order of its ``h`` (s, 3): a three-element sorting network."""
    t, h = t.copy(), h.copy()
    for i, j in ((0, 1), (1, 2), (0, 1)):
        swap = h[:, i] > h[:, j]
        t[swap, i], t[swap, j] = t[swap, j], t[swap, i]
        h[swap, i], h[swap, j] = h[swap, j], h[swap, i]
    return t


def _unit_floats(h: np.ndarray) -> np.ndarray:
    """Uniform floats in [0, 1) from the top 53 bits of 64-bit hashes."""
    return (h >> np.uint64(11)).astype(np.float64) * 2.0 ** -53


@lru_cache(maxsize=1)
def _basis():
    """Conjugate harmonics times the cell's solid angle on the (theta, phi) grid: [(2l + 1, *GRID)]."""
    th = (np.arange(_GRID[0]) + 0.5) * np.pi / _GRID[0]
    ph = (np.arange(_GRID[1]) + 0.5) * 2 * np.pi / _GRID[1]
    theta, phi = np.meshgrid(th, ph, indexing="ij")
    w = np.sin(theta) * (np.pi / _GRID[0]) * (2 * np.pi / _GRID[1])
    return [np.stack([np.conj(sph_harm_y(l, m, theta, phi)) * w for m in range(-l, l + 1)])
            for l in range(LMAX + 1)]


def extrinsic_channels(v, t, area=None) -> tuple[np.ndarray, np.ndarray]:
    """(SH energies, D2 histogram) from one set of about _SAMPLES surface samples (the pairs of D2:
    each sample and the next in the samples' hash order, which is unrelated to where they are)."""
    points = surface_samples(v, t, _SAMPLES, area=area)
    return _sh_of_points(points), _d2_of_points(points)


def _sh_of_points(p) -> np.ndarray:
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
    f = f.reshape((SHELLS,) + _GRID) / len(p)
    # A bin's value is a density on the sphere: divide by the bin's solid angle.
    th = (np.arange(_GRID[0]) + 0.5) * np.pi / _GRID[0]
    f = f / np.sin(th)[None, :, None]
    feats = np.empty((SHELLS, LMAX + 1))
    for l, y in enumerate(_basis()):
        coef = np.tensordot(f, y, axes=([1, 2], [1, 2]))        # (shells, 2l + 1)
        feats[:, l] = np.sqrt((np.abs(coef) ** 2).sum(axis=1))
    return feats.ravel() / np.linalg.norm(feats)


def _d2_of_points(p) -> np.ndarray:
    # Each sample with the next in hash order (cyclic): a random partner, and a sample that a carrier's
    # rounding adds or drops changes two pairs. Pairing the two halves shifted every pair of the second
    # half: fused D 0.04 between a mesh and its .obj (coordinates to 6 decimals), a class's spread.
    if p is None or len(p) < 2:
        return np.full(D2_BINS, np.nan)
    d = np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1)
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
