"""The fused dissimilarity: Reeb-path profiles + Laplace–Beltrami spectrum + heat kernel + extrinsic
distribution, each on the scale of the library's own neighbourhoods.

Each channel of :mod:`..descriptors.channels` has its own distance d_c:

* ``paths`` - :func:`~..descriptors.path_profiles.profile_distances`: the optimal assignment
  of endpoint profiles (an unmatched one costs its norm) plus the loop-count
  difference; the paper's idea with more than three numbers per endpoint;
* ``spectrum`` - :func:`~..descriptors.spectrum.spectrum_distances`, mean |log ratio| of
  normalized eigenvalues, and ``hks`` - :func:`~..descriptors.heat_kernel.hks_distances`,
  L1 between heat-kernel-signature histograms: intrinsic, so nearly blind to pose;
* ``sh`` - L2 between spherical-harmonic energies, and ``d2`` - L1 between D2
  histograms: extrinsic, for rigid shapes.

**Local scaling** (no fitted scale or weight)::

    D(q, x) = Σ_c w_c(q) d_c(q, x) / sqrt(σ_c(q) σ_c(x))  /  Σ_c w_c(q)

over the channels both shapes have (a NaN channel, e.g. the spectrum of a
surface without area, is left out and the weights of the others
renormalized). w_c(q) is the query's own weight of channel c in this library,
from the agreement of the channels' neighbourhoods of it (:mod:`.agreement`;
what changed from the release before, which used equal weights, :data:`WEIGHTS`,
still the weights of a table made with ``adaptive=False``, of pairs and of
libraries of <= k shapes). It depends on the query only, so D of one query is a
positive combination of its channels and every bound below stays a bound. σ_c(x), a shape's
*local scale* in channel c, is its distance to its k-th nearest neighbour in
that channel (k = :data:`LOCAL_SCALE_K`) among the other shapes of the
library at a distance > 0 (so the shape itself and exact copies do not
count), and never below :data:`SCALE_FLOOR` of the channel's pair scale (near-copies do not make
a neighbourhood: a copy's D stays near 0 however many copies the library holds). For ``paths``, whose exact distance is an assignment, the k-th is
taken among the :data:`PATH_CANDIDATES` shapes of smallest lower bound (a
bounded cost; it can only be at or above the true k-th neighbour's).
:meth:`FusedTable.library_scales` computes σ for every shape, and
the index stores it (refreshed whenever the library changes). The query's σ
comes from its own distances to the library, computed by the search anyway.
A channel thus counts by how it orders the library around each shape, not by
its units: a channel in which a class is tight gets its say there. D is zero
for equal descriptors and each channel is invariant to rotation, translation
and scale; with fixed weights D is symmetric between library shapes, with each
query's weights it is that query's view (:func:`fused_dissimilarity` averages
both shapes' weights, so a comparison of two shapes stays symmetric).

Libraries of at most k shapes, and two descriptors compared alone
(:func:`fused_dissimilarity` without a library), have no neighbourhoods: σ is
then :data:`PAIR_SCALES`, the median pair distance of each channel on the
bench's generated 21-class set (the only fixed numbers left, used nowhere
else). Libraries of more than :data:`SCALE_REFERENCE` shapes take σ among
that many evenly spaced reference shapes (the cost is N x reference).

:class:`FusedTable` holds N descriptors as arrays; :meth:`FusedTable.nearest`
is the exact top-k by branch and bound: every channel but ``paths`` is one
vectorised pass; ``paths`` has a cheap lower bound from two numbers per entry
(the larger of |Σ‖p‖ − Σ‖q‖| and ‖Σp − Σq‖, both by the triangle inequality,
plus the loop term), a tighter one (each endpoint row's nearest partner or its
miss cost) and its exact assignment. With the query's weights D grows with the
paths distance, so a bound of it is a bound of D (:class:`PathsLine`);
:func:`~.topk.top_k_by_two_bounds` gives the tighter bound to every entry whose
cheap one is at most the k-th best so far and solves assignments in order of
the tighter bound until none can beat it. The passes that decide its speed are
in :mod:`.kernels`. The query's own scales are found the same way as the
library's (with the cheap norm-sum bound choosing the path candidates).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.spatial.distance import cdist

from ..descriptors.channels import CHANNEL_SIZES, VECTOR_CHANNELS
from ..descriptors.extrinsic import d2_distances, sh_distances
from ..descriptors.heat_kernel import HKS_TIMES, hks_distances
from ..mesh.kernels import l1_to_row, l2_to_row, rows_by_count
from ..descriptors.path_profiles import LOOP_COST, profile_distances
from ..descriptors.spectrum import spectrum_distances
from .agreement import agreement_weights, neighbourhoods
from .kernels import (SUBSET_ENTRIES, SUBSET_PAIRS, SUBSET_ROWS, assignment_bounds_of_entries,
                      assignment_costs_of_entries, assignment_sum_bounds, paired_assignment_costs,
                      rows_summed_by_entry)
from .topk import top_k_by_two_bounds

__all__ = ["CHANNELS", "WEIGHTS", "PAIR_SCALES", "SCALE_FLOOR", "LOCAL_SCALE_K", "SCALE_REFERENCE", "combine_rows",
           "channel_distances", "block_distances", "fused_dissimilarity", "FusedTable"]

CHANNELS = ("paths",) + VECTOR_CHANNELS
WEIGHTS = {c: 1.0 for c in CHANNELS}
LOCAL_SCALE_K = 5
SCALE_REFERENCE = 1024
PATH_CANDIDATES = 2 * (LOCAL_SCALE_K + 1)
# Median pair distance per channel on the bench's 21-class set (bench/retrieval.py, 10 per class), measured
# once: only for pairs and libraries of <= k shapes, never for a library search.
PAIR_SCALES = {"paths": 8.810, "spectrum": 0.256, "sh": 0.690, "d2": 0.262, "hks": 0.6465}
# A local scale is never below this share of the channel's pair scale. Among near-copies (one model's
# exports, LODs, variants) the k-th neighbour is itself a near-copy: dividing by its tiny distance blew
# a file's storage noise up to D 0.36-0.98 between exports of one cylinder. With the floor a copy's D is
# at most 1 / SCALE_FLOOR times its D on the pair scales, however crowded the library: the largest a
# Blender export moves the D on the pair scales (bench/storage_invariance.py, near-planar quads) is
# about 0.005, and 0.005 / 0.25 keeps a copy within 0.02.
SCALE_FLOOR = 0.25
_FLOORS = {c: SCALE_FLOOR * PAIR_SCALES[c] for c in PAIR_SCALES}
_DISTANCES = {"spectrum": spectrum_distances, "sh": sh_distances, "d2": d2_distances, "hks": hks_distances}


# What to do when the fused method meets a descriptor made without channels (or a bare feature array).
NEEDS_CHANNELS = ("the fused method (the default) needs {which} with channels: make them with analyse() or "
                  "describe(), which add them unless channels=False, or rank by an endpoint method "
                  "(method=\"paper\" or \"optimal\")")


def _channels_of(d):
    c = getattr(d, "channels", None)
    if c is None:
        raise ValueError(NEEDS_CHANNELS.format(which="descriptors"))
    return c


def combine_rows(distances: dict, scales: dict, weights: dict = WEIGHTS) -> np.ndarray:
    """The fused D of per-channel distances, any shape: ``{channel: array}``, each divided by
    ``scales[channel]`` (the geometric mean of both shapes' local scales, broadcastable) -> array.

    NaN channels are left out and the other weights renormalized; NaN where no channel is left.
    The one place the channels are combined (the search, its bound, the benches).
    """
    part, wsum = _weighted_sums(distances, scales, weights, CHANNELS)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(wsum > 0, part / wsum, np.nan)


def _weighted_sums(distances: dict, scales: dict, weights: dict, channels) -> tuple:
    """(Σ_c w_c d_c / σ_c, Σ_c w_c) over ``channels``, each term only where its channel is finite."""
    part = wsum = 0.0
    for c in channels:
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.asarray(distances[c], dtype=np.float64) / scales[c]
        ok = np.isfinite(d) & (weights[c] > 0)
        part = part + np.where(ok, weights[c] * np.where(ok, d, 0.0), 0.0)
        wsum = wsum + np.where(ok, weights[c], 0.0)
    return part, wsum


class PathsLine:
    """One query's fused D as a function of the paths channel, the other channels' rows fixed:
    D = (rest + slope · d_paths) / total per entry, the same sum as :func:`combine_rows` (rest: the
    weighted scaled fixed channels, slope: w_paths / σ_paths, total: the weights of the channels
    present), so a lower bound of d_paths gives one of D without a pass over every channel.
    :meth:`lower` takes off 1e-12 of it, more than the rounding between the two forms of the sum: the
    bounds prune, and the D of a result is always :func:`combine_rows`'."""

    _ROUNDING = 1.0 - 1e-12

    def __init__(self, fixed: dict, scales: dict, weights: dict):
        n = len(next(iter(fixed.values())))
        self.rest, present = _weighted_sums(fixed, scales, weights, [c for c in CHANNELS if c != "paths"])
        with np.errstate(invalid="ignore", divide="ignore"):
            slope = weights["paths"] / np.broadcast_to(np.asarray(scales["paths"], dtype=np.float64), (n,))
        paths_ok = np.isfinite(slope) & (weights["paths"] > 0)
        self.slope = np.where(paths_ok, slope, 0.0)
        self.total = present + np.where(paths_ok, weights["paths"], 0.0)

    def lower(self, paths: np.ndarray, at=slice(None)) -> np.ndarray:
        """Lower bounds of D of the entries ``at`` from lower bounds ``paths`` of their paths distances."""
        with np.errstate(invalid="ignore", divide="ignore"):
            d = (self.rest[at] + self.slope[at] * paths) / self.total[at]
        return np.where(self.total[at] > 0, d * self._ROUNDING, np.nan)


def kth_positive(values, k: int = LOCAL_SCALE_K) -> float:
    """The k-th smallest finite value > 0 of ``values`` (the largest when fewer; NaN if none)."""
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x) & (x > 0)]
    if len(x) == 0:
        return float("nan")
    k = min(k, len(x))
    return float(np.partition(x, k - 1)[k - 1])


def kth_positive_rows(d: np.ndarray, k: int = LOCAL_SCALE_K) -> np.ndarray:
    """:func:`kth_positive` of every row of ``d`` (N, M) -> (N,)."""
    d = np.where(np.isfinite(d) & (d > 0), d, np.inf)
    if d.shape[1] == 0:
        return np.full(len(d), np.nan)
    have = np.isfinite(d).sum(axis=1)
    kth = np.partition(d, min(k, d.shape[1]) - 1, axis=1)[:, min(k, d.shape[1]) - 1]
    largest = np.where(np.isfinite(d), d, -np.inf).max(axis=1)
    return np.where(have >= k, kth, np.where(have > 0, largest, np.nan))


def block_distances(channel: str, rows: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """(B, R) distances of ``rows`` (B, size) to ``ref`` (R, size) in a vector channel, as its own distance
    function gives them (:data:`_DISTANCES`), by scipy's compiled pairwise distances: sh is L2, d2 and hks
    L1, the spectrum L1 of the log eigenvalues over their count where every eigenvalue is there (a row
    with a missing one goes through the channel's own function)."""
    if channel == "sh":
        return cdist(rows, ref, "euclidean")
    if channel != "spectrum":
        total = cdist(rows, ref, "cityblock")
        return total / len(HKS_TIMES) if channel == "hks" else total
    with np.errstate(invalid="ignore", divide="ignore"):
        lr, lf = np.log(rows.astype(np.float64)), np.log(ref.astype(np.float64))
    out = cdist(np.nan_to_num(lr), np.nan_to_num(lf), "cityblock") / rows.shape[1]
    whole_r, whole_f = np.isfinite(lr).all(axis=1), np.isfinite(lf).all(axis=1)
    for b in np.flatnonzero(~whole_r):
        out[b] = spectrum_distances(ref, rows[b])
    if not whole_f.all():
        partial = np.flatnonzero(~whole_f)
        for b in np.flatnonzero(whole_r):
            out[b, partial] = spectrum_distances(ref[partial], rows[b])
    return out


class Query(NamedTuple):
    """One shape's channels as the table compares them (float32 like the table)."""

    vectors: dict
    profiles: np.ndarray
    loops: int


def channel_distances(a, b) -> dict:
    """{channel: distance} between two descriptors, as the search computes them (NaN: a channel missing)."""
    return {c: float(d[0]) for c, d in FusedTable.from_descriptors([b]).channel_rows(a).items()}


def fused_dissimilarity(a, b, library: "FusedTable | None" = None, weights: dict = WEIGHTS) -> float:
    """The fused D between two descriptors; σ from ``library`` (a FusedTable holding neither, or both:
    their local scales are taken from their distances to it) or :data:`PAIR_SCALES` without one."""
    rows = FusedTable.from_descriptors([b]).channel_rows(a)
    if library is None or len(library) <= LOCAL_SCALE_K:
        return float(combine_rows(rows, PAIR_SCALES, weights)[0])
    (sa, wa), (sb, wb) = library.query_profile(a), library.query_profile(b)
    # Both shapes' say of which channels to trust, averaged: D stays symmetric.
    both = {c: weights[c] * (wa[c] + wb[c]) / 2 for c in CHANNELS} if library.adaptive else weights
    return float(combine_rows(rows, {c: np.sqrt(sa[c] * sb[c]) for c in CHANNELS}, both)[0])


class FusedTable:
    """N descriptors with channels packed for ranking by the fused D.

    One (N, size) float32 array per vector channel (spectrum, sh, d2, hks), loops (N,),
    profile_norm (N,) Σ‖row‖ of each shape's profiles, the profiles grouped by endpoint count
    {n: (positions (G,), (G, n, P))}, and ``scales`` (N, len(CHANNELS)) the local scale σ of each
    shape per channel (given, e.g. read from the index, or computed on first use).
    The arrays are float32 (a million shapes then take about 1 GB, not 2).
    """

    def __init__(self, vectors, loops, counts, profiles, weights: dict = WEIGHTS, scales=None,
                 adaptive: bool = True):
        """From ``vectors`` (N, Σ sizes) (the vector channels side by side, as :meth:`ShapeChannels.vector`),
        ``loops`` (N,), ``counts`` (N,) endpoints per entry, ``profiles`` (Σ counts, P), ``scales`` (N, C).
        ``adaptive``: each query's channel weights are ``weights`` times its agreement weights
        (:mod:`.agreement`); without it ``weights`` alone (the fusion of the release before)."""
        width, sizes = CHANNEL_SIZES[0], CHANNEL_SIZES[1:]
        vectors = np.asarray(vectors, dtype=np.float32).reshape(-1, sum(sizes))
        profiles = np.asarray(profiles, dtype=np.float32).reshape(-1, width)
        self.counts = np.asarray(counts, dtype=np.int64)
        if (self.counts < 0).any() or self.counts.sum() != len(profiles) or len(self.counts) != len(vectors):
            raise ValueError("packed fused channels do not match their counts")
        self.weights, self.adaptive = weights, adaptive
        edges = np.cumsum((0,) + sizes)
        self.columns = {c: vectors[:, lo:hi] for c, lo, hi in zip(VECTOR_CHANNELS, edges[:-1], edges[1:])}
        self.loops = np.asarray(loops, dtype=np.int64)
        owner = np.repeat(np.arange(len(self.counts)), self.counts)
        row_norm = np.sqrt(np.einsum("ij,ij->i", profiles, profiles))   # a third of linalg.norm's time here
        self.profile_norm = np.bincount(owner, weights=row_norm, minlength=len(self.counts))
        self.vectors, self.profiles = vectors, profiles
        self.starts = np.cumsum(self.counts) - self.counts           # each entry's first row in ``profiles``
        self.groups = rows_by_count(self.counts, profiles)
        self.row_in_group = np.zeros(len(self.counts), np.int64)
        for pos, _ in self.groups.values():
            self.row_in_group[pos] = np.arange(len(pos))
        if scales is not None:
            scales = np.asarray(scales, dtype=np.float64).reshape(len(self.counts), len(CHANNELS))
        self._scales = scales
        self._logs = self._sums = None

    @classmethod
    def from_descriptors(cls, descriptors, weights: dict = WEIGHTS, adaptive: bool = True) -> "FusedTable":
        channels = [_channels_of(d) for d in descriptors]
        width = CHANNEL_SIZES[0]
        return cls(np.array([c.vector() for c in channels]).reshape(len(channels), -1),
                   [d.n_loops for d in descriptors], [len(c.profiles) for c in channels],
                   np.concatenate([c.profiles for c in channels]) if channels else np.zeros((0, width)), weights,
                   adaptive=adaptive)

    def __len__(self) -> int:
        return len(self.loops)

    # -- one query's distances ----------------------------------------------------------------

    def _query(self, query) -> Query:
        if isinstance(query, Query):
            return query
        c = _channels_of(query)
        # The query in the table's float32 too, so a shape is at distance 0 from itself.
        return Query({name: getattr(c, name).astype(np.float32) for name in VECTOR_CHANNELS},
                     c.profiles.astype(np.float32), int(query.n_loops))

    def _fixed_rows(self, q: Query, at=slice(None)) -> dict:
        """{channel: distance} of the entries ``at`` for every channel but ``paths``, one vectorised pass each:
        the distances of :data:`_DISTANCES`, the L1 and L2 ones a block of rows at a time, the spectrum's
        mean |log ratio| as the L1 of the table's log eigenvalues (computed once) where every eigenvalue of
        the query and of the entry is there, by the channel's own function elsewhere."""
        cols = {c: self.columns[c][at] for c in VECTOR_CHANNELS}
        out = {"sh": l2_to_row(cols["sh"], q.vectors["sh"]), "d2": l1_to_row(cols["d2"], q.vectors["d2"]),
               "hks": l1_to_row(cols["hks"], q.vectors["hks"]) / len(HKS_TIMES)}
        spectrum = q.vectors["spectrum"]
        with np.errstate(invalid="ignore", divide="ignore"):
            log_q = np.log(spectrum)
        if not np.isfinite(log_q).all():
            out["spectrum"] = spectrum_distances(cols["spectrum"], spectrum)
            return out
        logs, whole = self._log_spectrum()
        out["spectrum"] = l1_to_row(logs[at], log_q) / spectrum.shape[0]
        partial = np.flatnonzero(~whole[at])
        if len(partial):
            out["spectrum"][partial] = spectrum_distances(cols["spectrum"][partial], spectrum)
        return out

    def _log_spectrum(self) -> tuple[np.ndarray, np.ndarray]:
        """((N, k) float32 log eigenvalues, (N,) whether all are finite) of the table, made on first use."""
        if getattr(self, "_logs", None) is None:
            with np.errstate(invalid="ignore", divide="ignore"):
                logs = np.log(self.columns["spectrum"])
            whole = np.isfinite(logs).all(axis=1)
            self._logs = (np.where(whole[:, None], logs, 0).astype(np.float32), whole)
        return self._logs

    def _profile_sums(self) -> np.ndarray:
        """(N, P) float32 Σ of each entry's profile rows (zeros without rows), made on first use."""
        if getattr(self, "_sums", None) is None:
            self._sums = rows_summed_by_entry(self.profiles, self.counts)
        return self._sums

    def _pruning_path_bounds(self, q: Query, at=slice(None)) -> np.ndarray:
        """A lower bound of the path channel's distance of the entries ``at``, for pruning: the larger of
        :meth:`_path_bounds`' and the norm of the rows' sums' difference (kernels.assignment_sum_bounds),
        plus the loop term. (The scales' candidates stay those of :meth:`_path_bounds`.)"""
        lower = assignment_sum_bounds(q.profiles, self.profile_norm[at], self._profile_sums()[at], self.counts[at])
        return lower + LOOP_COST * np.abs(self.loops[at] - q.loops)

    def _path_bounds(self, q: Query, at=slice(None)) -> np.ndarray:
        lower = np.abs(self.profile_norm[at] - np.sqrt(np.einsum("ij,ij->i", q.profiles, q.profiles)).sum())
        return lower + LOOP_COST * np.abs(self.loops[at] - q.loops)

    def _path_distances(self, q: Query, positions, tight_bound: bool = False) -> np.ndarray:
        """Exact path-channel distances of the entries at ``positions`` (in that order); with
        ``tight_bound`` a lower bound of them instead (each row's nearest partner or its miss cost)."""
        positions = np.asarray(positions, dtype=np.int64)
        if tight_bound:       # every endpoint count in one pass (the tuned form of assignment_lower_bounds)
            return assignment_bounds_of_entries(q.profiles, self.profiles, self.starts, self.counts, positions) + \
                LOOP_COST * np.abs(self.loops[positions] - q.loops)
        if len(q.profiles) <= SUBSET_ROWS and len(positions) <= SUBSET_ENTRIES:   # a few: every count at once
            return assignment_costs_of_entries(q.profiles, self.profiles, self.starts, self.counts, positions) + \
                LOOP_COST * np.abs(self.loops[positions] - q.loops)
        out = np.empty(len(positions))
        counts = self.counts[positions]
        for n in np.unique(counts):
            idx = np.flatnonzero(counts == n)
            at = positions[idx]
            stack = self.groups[int(n)][1][self.row_in_group[at]]
            out[idx] = profile_distances(q.profiles, stack, q.loops, self.loops[at])
        return out

    def channel_rows(self, query) -> dict:
        """{channel: (N,) distance of ``query`` to every entry}, every channel exact."""
        q = self._query(query)
        rows = self._fixed_rows(q)
        rows["paths"] = self._path_distances(q, np.arange(len(self)))
        return rows

    # -- local scales -------------------------------------------------------------------------

    def _profile_against(self, q: Query, fixed: dict, pool: np.ndarray) -> tuple[dict, dict]:
        """({channel: σ}, {channel: weight}) of ``q`` among the entries ``pool`` (``fixed``: its
        vector-channel rows there)."""
        scales, rows = self._scales_and_rows(q, fixed, pool)
        if not self.adaptive:
            return scales, dict(self.weights)
        agree = agreement_weights(rows)
        return scales, {c: self.weights[c] * agree[c] for c in CHANNELS}

    def _scales_and_rows(self, q: Query, fixed: dict, pool: np.ndarray) -> tuple[dict, dict]:
        """({channel: σ}, {channel: (len(pool),) distances, inf where not computed}) of ``q`` among ``pool``."""
        out = {c: kth_positive(fixed[c]) for c in VECTOR_CHANNELS}
        # Paths: exact distances to the PATH_CANDIDATES entries of smallest lower bound only (a bounded
        # cost per shape; their k-th can only be at or above the true k-th neighbour's).
        bound = self._path_bounds(q, pool)
        near = np.argsort(bound, kind="stable")[:PATH_CANDIDATES]
        solve = near
        if self.adaptive:
            # The paths' neighbourhood for the agreement: its k nearest among the candidates above and the
            # other channels' k nearest, exact (a bounded cost; a path channel that disagrees puts its own
            # candidates first, one that agrees the others'). Both solved together.
            theirs = np.concatenate(list(neighbourhoods(fixed).values()) or [np.zeros(0, np.int64)])
            solve = np.union1d(near, theirs)
        paths = np.full(len(pool), np.inf)
        paths[solve] = self._path_distances(q, pool[solve])
        out["paths"] = kth_positive(paths[near])
        # No positive distance (a library of copies, or a channel the query lacks): the pair scale.
        scales = {c: PAIR_SCALES[c] if np.isnan(s) else max(s, _FLOORS[c]) for c, s in out.items()}
        return scales, {**fixed, "paths": paths}

    def reference_rows(self, query) -> tuple[dict, dict]:
        """({channel: σ}, {channel: (R,) distances to the reference shapes, inf where not computed}) of
        ``query``: what its weights are computed from (for the benches, which try other rules on them)."""
        q, pool = self._query(query), self._reference()
        return self._scales_and_rows(q, self._fixed_rows(q, pool), pool)

    def _reference(self) -> np.ndarray:
        n = len(self)
        return np.arange(n) if n <= SCALE_REFERENCE else np.linspace(0, n - 1, SCALE_REFERENCE).astype(np.int64)

    def query_profile(self, query, every_row: dict | None = None) -> tuple[dict, dict]:
        """({channel: σ}, {channel: weight}) of ``query`` in this library: its local scales and its
        channel weights (:mod:`.agreement` when the table is adaptive); :data:`PAIR_SCALES` and the
        table's fixed weights for a library of <= k shapes. ``every_row``: the query's vector-channel
        rows to every entry when the caller has them (the reference shapes' rows are taken from them, not
        computed twice)."""
        if len(self) <= LOCAL_SCALE_K:
            return dict(PAIR_SCALES), dict(self.weights)
        q, pool = self._query(query), self._reference()
        if every_row is None:
            return self._profile_against(q, self._fixed_rows(q, pool), pool)
        # The reference shapes' rows are among the caller's (each row's distance is computed alone, so
        # they are the same numbers).
        whole = len(pool) == len(self)
        return self._profile_against(q, every_row if whole else {c: d[pool] for c, d in every_row.items()}, pool)

    def query_scales(self, query) -> dict:
        """{channel: σ} of ``query`` in this library (:data:`PAIR_SCALES` for a library of <= k shapes)."""
        return self.query_profile(query)[0]

    def query_weights(self, query) -> dict:
        """{channel: weight} the fused D of ``query`` uses in this library (see :meth:`query_profile`)."""
        return self.query_profile(query)[1]

    @property
    def scales(self) -> np.ndarray:
        """(N, len(CHANNELS)) local scale of every entry, computed on first use unless given."""
        if self._scales is None:
            self._scales = self.library_scales()
        return self._scales

    def library_scales(self) -> np.ndarray:
        """(N, len(CHANNELS)) σ of every entry among the others (the reference shapes past SCALE_REFERENCE).

        The vector channels a block of entries at a time against every reference shape (one array
        pass per block); the paths, whose distance is an assignment, by :meth:`_path_scales`.
        """
        n = len(self)
        out = np.empty((n, len(CHANNELS)))
        if n <= LOCAL_SCALE_K:
            out[:] = [PAIR_SCALES[c] for c in CHANNELS]
            return out
        pool = self._reference()
        for j, c in enumerate(CHANNELS):
            if c != "paths":
                out[:, j] = self._block_scales(c, pool)
        out[:, CHANNELS.index("paths")] = self._path_scales(pool)
        fallback = np.array([PAIR_SCALES[c] for c in CHANNELS])
        floor = np.array([_FLOORS[c] for c in CHANNELS])
        return np.where(np.isnan(out), fallback[None, :], np.maximum(out, floor[None, :]))

    def _block_scales(self, channel: str, pool: np.ndarray, block: int = 64) -> np.ndarray:
        """(N,) the k-th positive distance of every entry to the entries ``pool`` in one vector channel."""
        col = self.columns[channel]
        ref = col[pool]
        out = np.empty(len(col))
        for lo in range(0, len(col), block):
            rows = col[lo:lo + block]
            d = block_distances(channel, rows, ref)
            out[lo:lo + block] = kth_positive_rows(d)
        return out

    def _path_scales(self, pool: np.ndarray, block: int = 2048) -> np.ndarray:
        """(N,) σ_paths of every entry, as :meth:`_scales_against` finds it for one, all entries at once:
        the lower bound against every reference shape a block of entries at a time, then the exact
        distances to each entry's PATH_CANDIDATES nearest by bound as pairs, grouped by endpoint counts."""
        n, pick = len(self), min(PATH_CANDIDATES, len(pool))
        near = np.empty((n, pick), np.int64)
        for lo in range(0, n, block):
            hi = min(n, lo + block)
            bound = np.abs(self.profile_norm[lo:hi, None] - self.profile_norm[None, pool]) + \
                LOOP_COST * np.abs(self.loops[lo:hi, None] - self.loops[None, pool])
            near[lo:hi] = pool[np.argsort(bound, axis=1, kind="stable")[:, :pick]]
        first = np.repeat(np.arange(n), pick)
        return kth_positive_rows(self.paired_path_distances(first, near.ravel()).reshape(n, pick))

    def paired_path_distances(self, first: np.ndarray, second: np.ndarray, chunk: int = 4096) -> np.ndarray:
        """Exact path-channel distances of the entry pairs (first[i], second[i]) -> (len(first),)."""
        first, second = np.asarray(first, dtype=np.int64), np.asarray(second, dtype=np.int64)
        out = np.empty(len(first))
        n1, n2 = self.counts[first], self.counts[second]
        if len(first) <= SUBSET_PAIRS:       # a few (a re-ranked query's results): one side of <= 6 rows at once
            few = np.flatnonzero(np.minimum(n1, n2) <= SUBSET_ROWS)
            out[few] = paired_assignment_costs(self.profiles, self.starts, self.counts, first[few], second[few]) + \
                LOOP_COST * np.abs(self.loops[first[few]] - self.loops[second[few]])
            rest = np.flatnonzero(np.minimum(n1, n2) > SUBSET_ROWS)
            out[rest] = self._paired_by_counts(first[rest], second[rest], chunk)
            return out
        return self._paired_by_counts(first, second, chunk)

    def _paired_by_counts(self, first: np.ndarray, second: np.ndarray, chunk: int) -> np.ndarray:
        """:meth:`paired_path_distances` one pair of endpoint counts at a time (profile_distances)."""
        out = np.empty(len(first))
        n1, n2 = self.counts[first], self.counts[second]
        order = np.lexsort((n2, n1))
        edges = np.flatnonzero(np.diff(n1[order]) | np.diff(n2[order])) + 1
        for same in np.split(order, edges):
            for lo in range(0, len(same), chunk):
                at = same[lo:lo + chunk]
                a, b = first[at], second[at]
                qa = self.groups[int(n1[at[0]])][1][self.row_in_group[a]]
                sb = self.groups[int(n2[at[0]])][1][self.row_in_group[b]]
                out[at] = profile_distances(qa, sb, self.loops[a], self.loops[b])
        return out

    def _pair_scales(self, query_scales: dict, at=slice(None)) -> dict:
        if len(self) <= LOCAL_SCALE_K:
            return dict(PAIR_SCALES)
        return {c: np.sqrt(query_scales[c] * self.scales[at, j]) for j, c in enumerate(CHANNELS)}

    # -- ranking ------------------------------------------------------------------------------

    def dissimilarities(self, query) -> np.ndarray:
        """(N,) fused D of ``query`` against every entry."""
        q = self._query(query)
        rows = self.channel_rows(q)
        scales, weights = self.query_profile(q, {c: rows[c] for c in VECTOR_CHANNELS})
        return combine_rows(rows, self._pair_scales(scales), weights)

    def nearest(self, query, k: int, candidates=None):
        """The ``k`` (position, D) with the smallest fused D (among ``candidates``), exact; best first.

        The bounds are the fused D with the paths channel at its cheap and at its tight lower bound (D
        grows with each channel); :func:`~.topk.top_k_by_two_bounds` (module docstring).
        """
        q = self._query(query)
        pool = np.arange(len(self)) if candidates is None else np.asarray(candidates, dtype=np.int64)
        if len(pool) == 0 or k < 1:
            return []
        at = slice(None) if candidates is None else pool      # the whole table: no copy of its columns
        fixed = self._fixed_rows(q, at)
        query_scales, weights = self.query_profile(q, fixed if candidates is None else None)
        scales = self._pair_scales(query_scales, at)
        # The query's weights are the same for every entry, so D grows with the paths channel (the others
        # fixed): its cheap lower bound, then its tighter one, give lower bounds of D.
        of_paths = PathsLine(fixed, scales, weights)
        bound = of_paths.lower(self._pruning_path_bounds(q, at))

        def tighter(entries):
            return of_paths.lower(self._path_distances(q, pool[entries], tight_bound=True), entries)

        def exact(entries):
            rows = {name: d[entries] for name, d in fixed.items()}
            rows["paths"] = self._path_distances(q, pool[entries])
            return combine_rows(rows, {c: np.broadcast_to(s, len(pool))[entries] for c, s in scales.items()}, weights)

        found, dist = top_k_by_two_bounds(bound, tighter, exact, k)
        keep = np.isfinite(dist)
        found, dist = found[keep], dist[keep]
        best_pos = pool[found]
        top = np.lexsort((best_pos, dist))[:k]
        return [(int(best_pos[i]), float(dist[i])) for i in top]
