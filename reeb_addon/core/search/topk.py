"""Exact top-k by branch and bound, shared by the ``"optimal"`` and ``"fused"`` searches.

``top_k_by_bound(bound (N,), exact, k)``: ``bound[i]`` is a lower bound of entry
i's distance and ``exact(indices (c,)) -> (c,)`` its true distance. Entries are
evaluated in order of their bound, a chunk at a time, until no remaining bound
can beat the k-th best found; returns (indices (e,), distances (e,)) of every
entry evaluated, from which the caller takes its k best. The result is the
same as evaluating every entry. ``exact`` may return inf for an entry it can
prove is not among the k best (the fused search does, from a tighter bound).
"""

from __future__ import annotations

import numpy as np

__all__ = ["top_k_by_bound"]


def top_k_by_bound(bound: np.ndarray, exact, k: int, step: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """See the module docstring; ``step``: the least chunk size (at least 4k)."""
    order = np.argsort(bound, kind="stable")
    found, dist = [], []
    step = max(4 * k, step)
    for lo in range(0, len(order), step):
        if len(dist) >= k and bound[order[lo]] > np.partition(dist, k - 1)[k - 1]:
            break
        chunk = order[lo:lo + step]
        dist.extend(np.asarray(exact(chunk), dtype=np.float64).tolist())
        found.extend(chunk.tolist())
    return np.array(found, dtype=np.int64), np.array(dist)
