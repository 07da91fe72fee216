"""The channels of the fused descriptor, computed for one mesh (see :mod:`..search.fusion` for their distances).

``shape_channels(vertices (m, 3), triangles (F, 3), resolution, prune_threshold)``
-> :class:`ShapeChannels`:

* ``profiles`` (n, PROFILE_SIZE): the Reeb-path profile of each endpoint
  (:mod:`.path_profiles`) of the pruned skeleton of the *intrinsic* field
  (:mod:`.intrinsic_field`: biharmonic distance on the spectrum's proxy, from
  the spectrum's eigenpairs), in its canonical endpoint order; n is that
  skeleton's endpoint count, not the paper's (the descriptor's ``features``);
* ``spectrum`` (SPECTRUM_SIZE,): the normalized Laplace–Beltrami eigenvalues
  (:mod:`.spectrum`); NaN where the surface has none;
* ``sh`` (SHELLS * (LMAX + 1),) and ``d2`` (D2_BINS,): the extrinsic
  distribution of the surface (:mod:`.extrinsic`);
* ``hks`` (HKS_SIZE,): heat-kernel-signature histograms from the spectrum's
  own eigenpairs (:mod:`.heat_kernel`); NaN where the surface has none, and in
  descriptors of version 2, which did not have it.

Every array is float64 and checked finite where it must be (profiles); the
spectrum and the extrinsic ones may be NaN for a surface without area.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .extrinsic import D2_BINS, LMAX, SHELLS, extrinsic_channels
from ..mesh.kernels import triangle_areas
from .heat_kernel import HKS_SIZE, heat_kernel_histograms
from .intrinsic_field import intrinsic_profiles
from .path_profiles import PROFILE_SIZE
from .spectrum import SPECTRUM_SIZE, laplace_eigenpairs, normalized_spectrum

__all__ = ["ShapeChannels", "shape_channels", "CHANNEL_SIZES", "VECTOR_CHANNELS"]

# (profile width, spectrum, sh, d2, hks): the layout of the binary form.
CHANNEL_SIZES = (PROFILE_SIZE, SPECTRUM_SIZE, SHELLS * (LMAX + 1), D2_BINS, HKS_SIZE)
VECTOR_CHANNELS = ("spectrum", "sh", "d2", "hks")     # the per-shape row, in this order


@dataclass(frozen=True)
class ShapeChannels:
    profiles: np.ndarray
    spectrum: np.ndarray
    sh: np.ndarray
    d2: np.ndarray
    hks: np.ndarray

    def checked(self) -> "ShapeChannels":
        sizes = (self.profiles.shape[1:],) + tuple(len(getattr(self, name)) for name in VECTOR_CHANNELS)
        want = ((CHANNEL_SIZES[0],),) + CHANNEL_SIZES[1:]
        if sizes != want:
            raise ValueError(f"descriptor channels have sizes {sizes}, expected {want}")
        if not np.isfinite(self.profiles).all():
            raise ValueError("descriptor path profiles must be finite")
        for name in VECTOR_CHANNELS:
            x = getattr(self, name)
            if np.isinf(x).any() or (x[np.isfinite(x)] < 0).any():
                raise ValueError(f"descriptor channel {name} holds values out of range")
        return self

    def vector(self) -> np.ndarray:
        """spectrum | sh | d2 | hks as one (k + S + B + H,) row (what the index stores per shape)."""
        return np.concatenate([getattr(self, name) for name in VECTOR_CHANNELS])


def shape_channels(vertices, triangles, resolution, prune_threshold, areas=None) -> ShapeChannels:
    """The channels of one mesh (its paths' skeleton with ``resolution`` bands and ``prune_threshold``);
    see the module docstring.

    ``areas``: the (F,) triangle areas, when the caller has them (``analyse`` does, from its mesh
    arrays): the three surface channels then share them instead of computing them three times.
    """
    if areas is None:
        areas = triangle_areas(np.asarray(vertices, dtype=np.float64), np.asarray(triangles).reshape(-1, 3))
    # Neither depends on the order of the faces: the crossings need none, the proxy puts its own in order.
    # One after the other: on a worker thread the crossings' many mid-sized numpy steps hold the GIL
    # between calls and stall the proxy's (ab_core.py at 50k: the torus 1.26x the release before with
    # the worker, 0.88x without; genus-2 1.03x, 1.00x), and QEM holds the GIL throughout anyway.
    sh, d2 = extrinsic_channels(vertices, triangles, areas)
    pairs = laplace_eigenpairs(vertices, triangles, area=float(areas.sum()))
    return ShapeChannels(
        profiles=intrinsic_profiles(pairs, resolution, prune_threshold),
        spectrum=normalized_spectrum(pairs),
        sh=sh,
        d2=d2,
        hks=heat_kernel_histograms(pairs),
    )
