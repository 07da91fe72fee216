"""The tuned part of the search: the few passes whose speed decides a fused query's, behind names that
say what they compute (the search's counterpart of :mod:`..mesh.kernels`).

* :func:`rows_summed_by_entry`, :func:`assignment_sum_bounds` - the paths channel's cheap lower bound
  of every entry from what the table keeps of it (its rows' norms summed, its rows summed): one pass
  over N rows;
* :func:`assignment_costs_of_entries` - the paths channel's exact distance (without its loop term) of a
  few entries of any endpoint counts in one pass, by a dynamic programme over subsets of the query's
  rows, where :func:`~..descriptors.path_profiles.profile_distances` takes a pass per endpoint count
  (each enumerating up to 720 injections or solving one assignment per entry): about a third of the
  time for the 5-50 entries a fused query solves at once (bench/perf_search.py);
* :func:`paired_assignment_costs` - the same for pairs of entries (a re-ranked query's results among
  themselves), one pass per smaller side's count instead of one per pair of counts;
* :func:`assignment_bounds_of_entries` - the paths channel's tight lower bound (each endpoint row pays
  at least the cheaper of its nearest partner and its own norm, the bound of
  :func:`~..descriptors.path_profiles.assignment_lower_bounds`) of many table entries in one pass over
  their flat profile rows, whatever their endpoint counts: the query's rows against the entries' rows
  as one (R, n) matrix product, then per-entry minima and sums by segments. The one-group-at-a-time
  form costs a Python round per endpoint count and a (G, n1, n2, P) difference array per group; at
  10,000 shapes the fused query computed the bound for about a third of the table, and that was
  about half of its time (bench/perf_search.py, docs/BENCHMARKS.md).

The distances are taken as ‖r‖² + ‖q‖² − 2 r·q in float64 with the rounding of that sum taken off
before the square root, and the bound less a share of the rows' norms far above the rounding of the
assignment's own sums, so what is returned never exceeds the exact distance as the search computes it
(the bound only prunes; the results stay the exact ones).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..descriptors.matching import rounding_to_zero
from ..mesh.kernels import flat_ranges, l2_to_row

__all__ = ["rows_summed_by_entry", "assignment_sum_bounds", "assignment_bounds_of_entries", "assignment_costs_of_entries",
           "paired_assignment_costs", "SUBSET_ROWS", "SUBSET_ENTRIES", "SUBSET_PAIRS"]

_EPS = np.finfo(np.float64).eps
# The rounding of ‖r‖² + ‖q‖² − 2 r·q over P = 17 terms is below (2P + 4) eps (‖r‖² + ‖q‖²): 64 covers it.
_SQUARE_SLACK = 64 * _EPS
# Where the exact assignment goes by the subset programme: up to this many query rows (2^n subsets per
# entry) and this many entries at once. Past them the per-count passes of profile_distances are faster
# (timed on the bench's synthetic rows: 16-256 entries, 3-9 query rows; up to 6 rows those passes
# enumerate up to 720 injections per entry, from 7 they are mostly linear_sum_assignment).
SUBSET_ROWS = 6
SUBSET_ENTRIES = 256
# Pairs of entries at once in paired_assignment_costs: a re-ranked query's 40-50 results give 780-1,225;
# 4,096 keeps the (rows, 6, pairs) arrays of one pass to a few MB (set by that size, not by a timing).
SUBSET_PAIRS = 4096
_FLOAT32_EPS = float(np.finfo(np.float32).eps)
# The bound is lowered by this share of Σ‖q‖ + Σ‖r‖, the sum the exact assignment's rounding scales with.
_SUM_SLACK = 1e-12


def rows_summed_by_entry(rows: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(N, P) Σ of each entry's rows (``rows`` (Σ counts, P), entry i's ``counts[i]`` in a run; zeros
    for an entry without rows), in ``rows``' float dtype: one sparse (N, Σ counts) x (Σ counts, P)
    product, which at a million entries takes about a third of ``np.add.reduceat``'s time."""
    indptr = np.concatenate([[0], np.cumsum(counts)])
    owner = sp.csr_matrix((np.ones(len(rows), rows.dtype), np.arange(len(rows)), indptr), shape=(len(counts), len(rows)))
    return np.asarray(owner @ rows)


def assignment_sum_bounds(query: np.ndarray, norm_sums: np.ndarray, row_sums: np.ndarray,
                          counts: np.ndarray) -> np.ndarray:
    """Lower bounds (N,) of the minimum-cost assignment with a miss cost of the query's rows ``query``
    (n1, P) against N entries of ``counts`` (N,) rows, from each entry's Σ_j ‖r_j‖ ``norm_sums`` (N,)
    and Σ_j r_j ``row_sums`` (N, P) (float32, :func:`rows_summed_by_entry`): the larger of
    |Σ‖q‖ − Σ‖r‖| and ‖Σq − Σr‖. Both by the triangle inequality: a pair costs ‖q_i − r_j‖ >=
    |‖q_i‖ − ‖r_j‖| and a miss ‖q_i − 0‖, so any assignment costs at least |Σ f(q_i) − Σ f(r_j)| for
    f = ‖·‖ and, summing the vectors, ‖Σ (q_i − r_j) + Σ q_miss − Σ r_miss‖. Less the float32 rounding of
    the sums and norms: (n1 + counts + 2P) float32 epsilons of Σ‖q‖ + Σ‖r‖."""
    q = np.asarray(query, dtype=np.float64).reshape(-1, row_sums.shape[1])
    q_norm = np.sqrt(np.einsum("ij,ij->i", q, q)).sum()
    by_norms = np.abs(norm_sums - q_norm)
    by_sums = l2_to_row(row_sums, q.sum(axis=0).astype(row_sums.dtype))
    rounding = (len(q) + counts + 2 * q.shape[1]) * _FLOAT32_EPS * (q_norm + norm_sums)
    return np.maximum(np.maximum(by_norms, by_sums) - rounding, 0.0)


def assignment_bounds_of_entries(query: np.ndarray, rows: np.ndarray, starts: np.ndarray, counts: np.ndarray,
                                 entries: np.ndarray) -> np.ndarray:
    """Lower bounds (E,) of the minimum-cost assignment with a miss cost (the paths channel without its
    loop term) of the query's rows ``query`` (n1, P) against each entry of ``entries`` (E,), whose rows
    are ``rows[starts[e]:starts[e] + counts[e]]`` (``rows`` (Σ counts, P), any float dtype): the larger of
    Σ_i min(min_j ‖q_i − r_j‖, ‖q_i‖) and Σ_j min(min_i ‖q_i − r_j‖, ‖r_j‖), as
    :func:`~..descriptors.path_profiles.assignment_lower_bounds` gives it group by group."""
    entries = np.asarray(entries, dtype=np.int64)
    q = np.asarray(query, dtype=np.float64).reshape(-1, rows.shape[1])
    n = counts[entries]
    owner, flat = flat_ranges(starts[entries], n)
    r = np.take(rows, flat, axis=0).astype(np.float64)
    q_sq, r_sq = np.einsum("ij,ij->i", q, q), np.einsum("ij,ij->i", r, r)
    q_norm, r_norm = np.sqrt(q_sq), np.sqrt(r_sq)
    # (n1, R): the query's rows down, so the minimum over them is a few whole-row passes.
    square = np.add.outer(q_sq * (1.0 - _SQUARE_SLACK), r_sq * (1.0 - _SQUARE_SLACK))
    square -= (2.0 * q) @ r.T
    apart = np.sqrt(np.maximum(square, 0.0, out=square), out=square)          # each <= its distance
    row_pays = np.minimum(apart.min(axis=0), r_norm) if len(q) else r_norm
    rows_side = np.bincount(owner, weights=row_pays, minlength=len(entries))
    # The query's side: per entry, each query row's nearest among the entry's rows (an entry without
    # rows has none, so each query row pays its norm there).
    nearest = np.full((len(q), len(entries)), np.inf)
    have = np.flatnonzero(n > 0)
    if len(have) and len(q):
        nearest[:, have] = np.minimum.reduceat(apart, (np.cumsum(n) - n)[have], axis=1)
    query_side = np.minimum(nearest, q_norm[:, None]).sum(axis=0)
    slack = _SUM_SLACK * (q_norm.sum() + np.bincount(owner, weights=r_norm, minlength=len(entries)))
    return np.maximum(np.maximum(query_side, rows_side) - slack, 0.0)


def assignment_costs_of_entries(query: np.ndarray, rows: np.ndarray, starts: np.ndarray, counts: np.ndarray,
                                entries: np.ndarray) -> np.ndarray:
    """The minimum-cost assignment with a miss cost (the paths channel without its loop term, as
    :func:`~..descriptors.matching.optimal_dissimilarities` gives it one endpoint count at a time) of
    the query's rows ``query`` (n1, P) against each entry of ``entries`` (E,) (rows as in
    :func:`assignment_bounds_of_entries`), every endpoint count in one pass: a dynamic programme over
    the subsets S of the query's rows, the entries' rows taken one at a time (an entry with fewer rows
    than the longest is padded with rows that save nothing)::

        cost_j(S) = min(cost_{j-1}(S), min_{i in S} cost_{j-1}(S - {i}) + g(i, j)),   cost_0 = [0, inf, ...]

    with g(i, j) = ‖q_i − r_j‖ − ‖q_i‖ − ‖r_j‖ <= 0 what pairing q_i with r_j saves over leaving both
    unmatched; the distance is Σ‖q‖ + Σ‖r‖ + min_S cost(S). 2^n1 subsets: for ``n1`` <= :data:`SUBSET_ROWS`."""
    entries = np.asarray(entries, dtype=np.int64)
    q = np.asarray(query, dtype=np.float64).reshape(-1, rows.shape[1])
    if len(q) > SUBSET_ROWS:
        raise ValueError(f"the subset programme takes at most {SUBSET_ROWS} query rows, not {len(q)}")
    n = counts[entries]
    owner, flat = flat_ranges(starts[entries], n)
    r = np.take(rows, flat, axis=0).astype(np.float64)
    q_norm, r_norm = np.linalg.norm(q, axis=1), np.linalg.norm(r, axis=1)
    unmatched = q_norm.sum() + np.bincount(owner, weights=r_norm, minlength=len(entries))
    longest = int(n.max()) if len(n) else 0
    if len(q) == 0 or longest == 0:
        return unmatched
    saves = np.linalg.norm(q[:, None, :] - r[None, :, :], axis=2) - q_norm[:, None] - r_norm[None, :]   # (n1, R)
    # (longest, n1, E): row j of every entry, zero past its count.
    padded = np.zeros((longest, len(q), len(entries)))
    padded[np.arange(len(r)) - (np.cumsum(n) - n)[owner], :, owner] = saves.T
    return rounding_to_zero(unmatched + _subset_programme(padded), unmatched)


def paired_assignment_costs(rows: np.ndarray, starts: np.ndarray, counts: np.ndarray, first: np.ndarray,
                            second: np.ndarray) -> np.ndarray:
    """The minimum-cost assignment with a miss cost of each pair of entries (first[i], second[i]) -> (M,)
    (rows as in :func:`assignment_bounds_of_entries`): the programme of :func:`assignment_costs_of_entries`
    over the subsets of each pair's side with fewer rows, one pass per that side's count (at most
    :data:`SUBSET_ROWS`; raises past it), where the per-count passes take one per pair of counts."""
    first, second = np.asarray(first, dtype=np.int64), np.asarray(second, dtype=np.int64)
    swap = counts[first] > counts[second]
    small, large = np.where(swap, second, first), np.where(swap, first, second)
    if len(small) and counts[small].max() > SUBSET_ROWS:
        raise ValueError(f"the subset programme takes pairs with at most {SUBSET_ROWS} rows on one side")
    out = np.empty(len(first))
    for s in np.unique(counts[small]):
        at = np.flatnonzero(counts[small] == s)
        a = np.take(rows, starts[small[at]][:, None] + np.arange(s), axis=0).astype(np.float64)    # (G, s, P)
        n = counts[large[at]]
        owner, flat = flat_ranges(starts[large[at]], n)
        b = np.take(rows, flat, axis=0).astype(np.float64)                                         # (R, P)
        a_norm, b_norm = np.linalg.norm(a, axis=2), np.linalg.norm(b, axis=1)
        unmatched = a_norm.sum(axis=1) + np.bincount(owner, weights=b_norm, minlength=len(at))
        if s == 0 or len(b) == 0:
            out[at] = unmatched
            continue
        saves = np.linalg.norm(a[owner] - b[:, None, :], axis=2) - a_norm[owner] - b_norm[:, None]   # (R, s)
        padded = np.zeros((int(n.max()), s, len(at)))
        padded[np.arange(len(b)) - (np.cumsum(n) - n)[owner], :, owner] = saves
        out[at] = rounding_to_zero(unmatched + _subset_programme(padded), unmatched)
    return out


def _subset_programme(padded: np.ndarray) -> np.ndarray:
    """min_S cost(S) (E,) of the programme of :func:`assignment_costs_of_entries`, from what pairing
    saves, ``padded`` (L, n, E): [j, i, e] for row i of the subset side and row j of the other side of
    entry e (0 past that side's rows)."""
    steps, n, width = padded.shape
    cost = np.full((2 ** n, width), np.inf)
    cost[0] = 0.0
    for j in range(steps):
        before = cost.copy()
        for i in range(n):
            # The subsets with row i (bit i set) against the same subsets without it.
            low, high = 2 ** i, 2 ** (n - 1 - i)
            now, was = cost.reshape(high, 2, low, -1), before.reshape(high, 2, low, -1)
            np.minimum(now[:, 1], was[:, 0] + padded[j, i], out=now[:, 1])
    return cost.min(axis=0)
