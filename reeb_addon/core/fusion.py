"""The fused dissimilarity: Reeb-path profiles + Laplace–Beltrami spectrum + extrinsic distribution.

Each channel of :mod:`.channels` has its own distance:

* ``paths`` - :func:`~.path_profiles.profile_distances`: the optimal assignment
  of endpoint profiles (an unmatched one costs its norm) plus the loop-count
  difference; the paper's idea with more than three numbers per endpoint;
* ``spectrum`` - :func:`~.spectrum.spectrum_distances`, mean |log ratio| of
  normalized eigenvalues: intrinsic, so nearly blind to pose;
* ``sh`` - L2 between spherical-harmonic energies, and ``d2`` - L1 between D2
  histograms: extrinsic, for rigid shapes.

``D = W · Σ_c w_c d_c / τ_c / Σ_c w_c`` over the channels both shapes have
(a NaN channel, e.g. the spectrum of a surface without area, is left out and
the weights of the others renormalized; W = Σ of all weights). ``τ_c``
(:data:`TYPICAL`) puts the channels on one scale: the median of the channel's
distance over all pairs of the bench's generated set, fixed in code, never
re-tuned per query. The weights (:data:`WEIGHTS`) are fixed in code too,
chosen by leave-one-out retrieval on the bench's sets (``bench/fusion_weights.py``
says how; README "Methods" gives the figures). D is symmetric, zero for equal
descriptors, and each channel is invariant to rotation, translation and scale.

:class:`FusedTable` holds N descriptors as arrays; :meth:`FusedTable.nearest`
is the exact top-k by branch and bound: every channel but ``paths`` is one
vectorised pass, ``paths`` has a cheap lower bound (|Σ‖p‖ − Σ‖q‖| by the
triangle inequality, plus the loop term) and exact assignments are computed
in order of the bound until no bound can beat the k-th best.
"""

from __future__ import annotations

import numpy as np

from .channels import CHANNEL_SIZES
from .kernels import rows_by_count
from .path_profiles import LOOP_COST, profile_distances
from .spectrum import spectrum_distances
from .topk import top_k_by_bound

__all__ = ["CHANNELS", "TYPICAL", "WEIGHTS", "combine_rows", "channel_distances", "fused_dissimilarity",
           "FusedTable"]

CHANNELS = ("paths", "spectrum", "sh", "d2")
# Median distance per channel over the pairs of the bench's 21-class set (bench/fusion_weights.py).
TYPICAL = {"paths": 4.998, "spectrum": 0.2585, "sh": 0.691, "d2": 0.2637}
# Leave-one-out on the bench's two sets (bench/fusion_weights.py, weights on the grid 0, 0.5, 1, 2, 3):
# the best vector was (0, 2, 3, 0) (mean of NN, FT, mAP over both sets 0.9845); this one scores 0.9841
# and keeps every channel in the sum: the generated classes differ in global shape, where the spectrum
# and SH suffice, while real libraries hold classes alike in outline and different in structure.
WEIGHTS = {"paths": 0.5, "spectrum": 2.0, "sh": 3.0, "d2": 0.5}


def _channels_of(d):
    c = getattr(d, "channels", None)
    if c is None:
        raise ValueError("the fused method needs descriptors with channels (describe(..., channels=True))")
    return c


def combine_rows(distances: dict, weights: dict = WEIGHTS, typical: dict = TYPICAL) -> np.ndarray:
    """The fused D of per-channel distances, any shape: ``{channel: array}`` -> array.

    NaN channels are left out and the other weights renormalized; NaN where no channel is left.
    The one place the channels are combined (the search, its bound, the benches).
    """
    total = sum(weights.values())
    part = wsum = 0.0
    for c in CHANNELS:
        d = np.asarray(distances[c], dtype=np.float64)
        ok = np.isfinite(d) & (weights[c] > 0)
        part = part + np.where(ok, weights[c] * np.where(ok, d, 0.0) / typical[c], 0.0)
        wsum = wsum + np.where(ok, weights[c], 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(wsum > 0, total * part / wsum, np.nan)


def channel_distances(a, b) -> dict:
    """{channel: distance} between two descriptors, as the search computes them (NaN: a channel missing)."""
    return {c: float(d[0]) for c, d in FusedTable.from_descriptors([b]).channel_rows(a).items()}


def fused_dissimilarity(a, b, weights: dict = WEIGHTS) -> float:
    """The fused D between two descriptors with channels, as the search computes it; see the module docstring."""
    return float(FusedTable.from_descriptors([b], weights).dissimilarities(a)[0])


class FusedTable:
    """N descriptors with channels packed for ranking by the fused D.

    spectrum (N, k), sh (N, S), d2 (N, B), loops (N,), profile_norm (N,) Σ‖row‖ of each
    shape's profiles, and the profiles grouped by endpoint count {n: (positions (G,), (G, n, P))}.
    The arrays are float32 (a million shapes then take about 1 GB, not 2).
    """

    def __init__(self, vectors, loops, counts, profiles, weights: dict = WEIGHTS):
        """From ``vectors`` (N, k + S + B) (spectrum | sh | d2, as :meth:`ShapeChannels.vector`),
        ``loops`` (N,), ``counts`` (N,) endpoints per entry, ``profiles`` (Σ counts, P)."""
        width, k, s, b = CHANNEL_SIZES
        vectors = np.asarray(vectors, dtype=np.float32).reshape(-1, k + s + b)
        profiles = np.asarray(profiles, dtype=np.float32).reshape(-1, width)
        self.counts = np.asarray(counts, dtype=np.int64)
        if (self.counts < 0).any() or self.counts.sum() != len(profiles) or len(self.counts) != len(vectors):
            raise ValueError("packed fused channels do not match their counts")
        self.weights = weights
        self.spectrum, self.sh, self.d2 = vectors[:, :k], vectors[:, k:k + s], vectors[:, k + s:]
        self.loops = np.asarray(loops, dtype=np.int64)
        owner = np.repeat(np.arange(len(self.counts)), self.counts)
        row_norm = np.sqrt(np.einsum("ij,ij->i", profiles, profiles))   # a third of linalg.norm's time here
        self.profile_norm = np.bincount(owner, weights=row_norm, minlength=len(self.counts))
        self.vectors, self.profiles = vectors, profiles
        self.groups = rows_by_count(self.counts, profiles)
        self.row_in_group = np.zeros(len(self.counts), np.int64)
        for pos, _ in self.groups.values():
            self.row_in_group[pos] = np.arange(len(pos))

    @classmethod
    def from_descriptors(cls, descriptors, weights: dict = WEIGHTS) -> "FusedTable":
        channels = [_channels_of(d) for d in descriptors]
        width = CHANNEL_SIZES[0]
        return cls(np.array([c.vector() for c in channels]).reshape(len(channels), -1),
                   [d.n_loops for d in descriptors], [len(c.profiles) for c in channels],
                   np.concatenate([c.profiles for c in channels]) if channels else np.zeros((0, width)), weights)

    def __len__(self) -> int:
        return len(self.loops)

    def _fixed_rows(self, query, at=slice(None)) -> dict:
        """{channel: distance} of the entries ``at`` for every channel but ``paths``, one vectorised pass each."""
        c = _channels_of(query)
        f32 = np.float32
        return {"spectrum": spectrum_distances(self.spectrum[at], c.spectrum),
                "sh": np.linalg.norm(self.sh[at] - c.sh.astype(f32)[None], axis=1).astype(np.float64),
                "d2": np.abs(self.d2[at] - c.d2.astype(f32)[None]).sum(axis=1).astype(np.float64)}

    def _path_distances(self, query, positions) -> np.ndarray:
        """Exact path-channel distances of the entries at ``positions`` (in that order)."""
        c = _channels_of(query)
        positions = np.asarray(positions, dtype=np.int64)
        out = np.empty(len(positions))
        counts = self.counts[positions]
        for n in np.unique(counts):
            idx = np.flatnonzero(counts == n)
            at = positions[idx]
            stack = self.groups[int(n)][1][self.row_in_group[at]]
            # The query in the table's float32 too, so a shape is at distance 0 from itself.
            out[idx] = profile_distances(c.profiles.astype(np.float32), stack, query.n_loops, self.loops[at])
        return out

    def channel_rows(self, query) -> dict:
        """{channel: (N,) distance of ``query`` to every entry}, every channel exact."""
        rows = self._fixed_rows(query)
        rows["paths"] = self._path_distances(query, np.arange(len(self)))
        return rows

    def dissimilarities(self, query) -> np.ndarray:
        """(N,) fused D of ``query`` against every entry."""
        return combine_rows(self.channel_rows(query), self.weights)

    def nearest(self, query, k: int, candidates=None):
        """The ``k`` (position, D) with the smallest fused D (among ``candidates``), exact; best first.

        The bound is the fused D with the paths channel at its lower bound (D grows with each channel).
        """
        c = _channels_of(query)
        pool = np.arange(len(self)) if candidates is None else np.asarray(candidates, dtype=np.int64)
        if len(pool) == 0 or k < 1:
            return []
        fixed = self._fixed_rows(query, pool)
        q = c.profiles.astype(np.float32)
        lower = np.abs(self.profile_norm[pool] - np.sqrt(np.einsum("ij,ij->i", q, q)).sum())
        lower += LOOP_COST * np.abs(self.loops[pool] - query.n_loops)
        bound = combine_rows({**fixed, "paths": lower}, self.weights)

        def exact(chunk):
            rows = {name: d[chunk] for name, d in fixed.items()}
            rows["paths"] = self._path_distances(query, pool[chunk])
            return combine_rows(rows, self.weights)

        found, dist = top_k_by_bound(bound, exact, k)
        best_pos = pool[found]
        top = np.lexsort((best_pos, dist))[:k]
        return [(int(best_pos[i]), float(dist[i])) for i in top]
