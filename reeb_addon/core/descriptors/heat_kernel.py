"""Heat-kernel channel of the fused descriptor: histograms of the heat kernel signature (HKS) of
Sun, Ovsjanikov & Guibas (2009), from the eigenpairs of :mod:`.spectrum`.

The HKS of a point x at time t is the heat left at x after time t when a unit
of heat starts there: ``h_t(x) = Σ_i exp(-λ_i t) φ_i(x)²`` over the eigenpairs
(λ_i, φ_i) of the Laplace–Beltrami operator, φ M-orthonormal. It is intrinsic
(a bent limb keeps it) and local at small t, global at large t.

**Scale** (the form used here, not Bronstein & Kokkinos' 2010 scale-invariant
one): the operator is that of the surface scaled to unit area, so λ and t
have no unit; and each time's signature is divided by its surface mean, the
heat trace ``Σ_i exp(-λ_i t)`` (Sun et al.'s scaled HKS), so the histogram
describes how heat is *distributed*, not how much there is.

**Times**: :data:`HKS_TIMES`, 5 log-spaced from ``4 ln 10 / λ_k`` to
``4 ln 10 / λ_1`` (Sun et al.'s range), with λ_i taken as Weyl's estimate
4π i of the unit-area surface and k = SPECTRUM_SIZE: the same times for
every shape, so signatures compare; fixed in code, not fitted to any set.

``heat_kernel_histograms(pairs)`` -> (HKS_SIZE,) = (len(HKS_TIMES) * HKS_BINS,):
per time, the area-weighted histogram of ``log(h_t / mean h_t)`` over
HKS_BINS bins on [-HKS_RANGE, HKS_RANGE] (values beyond go to the end bins,
each sample split linearly between its two nearest bin centres), summing to 1.
NaN without eigenpairs. ``hks_distances(rows (N, HKS_SIZE), query)`` -> (N,):
the L1 distance of the histograms, averaged over the times (in [0, 2]).
"""

from __future__ import annotations

import numpy as np

from .spectrum import SPECTRUM_SIZE, Eigenpairs

__all__ = ["heat_kernel_histograms", "hks_distances", "HKS_TIMES", "HKS_BINS", "HKS_RANGE", "HKS_SIZE"]

HKS_TIMES = np.geomspace(4 * np.log(10) / (4 * np.pi * SPECTRUM_SIZE), 4 * np.log(10) / (4 * np.pi), 5)
HKS_BINS = 16
HKS_RANGE = 2.0
HKS_SIZE = len(HKS_TIMES) * HKS_BINS


def heat_kernel_histograms(pairs: Eigenpairs | None) -> np.ndarray:
    """(HKS_SIZE,) scaled-HKS histograms, one block of HKS_BINS per time; see the module docstring."""
    if pairs is None or len(pairs.values) == 0:
        return np.full(HKS_SIZE, np.nan)
    decay = np.exp(-np.maximum(pairs.values, 0.0)[:, None] * HKS_TIMES[None, :])     # (c, T)
    # einsum's own loops, not BLAS: a BLAS product sums in an order that depends on its thread count,
    # and the index must hold the same bytes whichever machine or worker described the shape.
    hks = np.einsum("pc,ct->pt", pairs.vectors ** 2, decay)                           # (p, T)
    weight = pairs.mass / pairs.mass.sum()
    mean = np.einsum("p,pt->t", weight, hks)
    with np.errstate(divide="ignore", invalid="ignore"):
        logs = np.log(np.maximum(hks, 1e-300) / mean[None, :])
    # Each sample split between its two nearest bin centres: a histogram that does not jump.
    pos = np.clip((logs + HKS_RANGE) / (2 * HKS_RANGE) * HKS_BINS - 0.5, 0, HKS_BINS - 1)
    low = np.minimum(pos.astype(np.int64), HKS_BINS - 2)
    frac = pos - low
    block = np.arange(len(HKS_TIMES))[None, :] * HKS_BINS
    out = np.bincount((low + block).ravel(), weights=((1 - frac) * weight[:, None]).ravel(), minlength=HKS_SIZE)
    out += np.bincount((low + 1 + block).ravel(), weights=(frac * weight[:, None]).ravel(), minlength=HKS_SIZE)
    if not np.isfinite(out).all():
        return np.full(HKS_SIZE, np.nan)
    return out


def hks_distances(rows, query) -> np.ndarray:
    """L1 distance of the histograms of every row of ``rows`` (N, HKS_SIZE) to ``query``, averaged over
    the times -> (N,) float64 (NaN where either has none). Computed in the rows' dtype."""
    rows = np.asarray(rows)
    q = np.asarray(query, dtype=rows.dtype)
    return (np.abs(rows - q[None]).sum(axis=1) / len(HKS_TIMES)).astype(np.float64)
