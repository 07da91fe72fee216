"""The tuned part of the search: the few passes whose speed decides a fused query's, behind names that
say what they compute (the search's counterpart of :mod:`..mesh.kernels`).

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

from ..mesh.kernels import flat_ranges

__all__ = ["assignment_bounds_of_entries"]

_EPS = np.finfo(np.float64).eps
# The rounding of ‖r‖² + ‖q‖² − 2 r·q over P = 17 terms is below (2P + 4) eps (‖r‖² + ‖q‖²): 64 covers it.
_SQUARE_SLACK = 64 * _EPS
# The bound is lowered by this share of Σ‖q‖ + Σ‖r‖, the sum the exact assignment's rounding scales with.
_SUM_SLACK = 1e-12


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
