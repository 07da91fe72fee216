"""Exact top-k by branch and bound, shared by the ``"optimal"`` and ``"fused"`` searches.

``top_k_by_bound(bound (N,), exact, k)``: ``bound[i]`` is a lower bound of entry
i's distance and ``exact(indices (c,)) -> (c,)`` its true distance. Entries are
evaluated in order of their bound, a chunk at a time, until no remaining bound
can beat the k-th best found; returns (indices (e,), distances (e,)) of every
entry evaluated, from which the caller takes its k best. The result is the
same as evaluating every entry. ``exact`` may return inf for an entry it can
prove is not among the k best.

``top_k_by_two_bounds(bound (N,), tighter, exact, k)``: the same with a second, dearer and tighter
bound ``tighter(indices (c,)) -> (c,)`` (bound <= tighter <= exact), as the fused search has (the
paths channel's sums' differences, its rows' nearest partners, its assignment):

1. the entries whose cheap bound is at most the k-th best D so far get their tighter bound, all at
   once (at most ``block`` of them at a time, the smallest first; before k are solved, the ``first``
   smallest; the cheap bound's order is sorted once, past those first);
2. of those not yet solved, the ``batch`` of smallest tighter bound (before k are solved, as many as
   are missing, if more) are solved exactly and the k-th best updated; an entry whose tighter bound
   exceeds it is dropped, for good (the k-th only falls);
3. back to 1 while an entry without its tighter bound may still be at or below the k-th best.

So the assignments are solved in order of the tighter bound over every entry that could need one,
not chunk by chunk in order of the cheap one. An entry whose bound is NaN (no channel to compare)
is never evaluated (its distance is NaN too).
"""

from __future__ import annotations

import numpy as np

__all__ = ["top_k_by_bound", "top_k_by_two_bounds"]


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


def _smallest(values: np.ndarray, m: int) -> np.ndarray:
    """Indices of the ``m`` smallest of ``values``, in increasing order (ties by index)."""
    if m < len(values):
        part = np.argpartition(values, m - 1)[:m]
        return part[np.lexsort((part, values[part]))]
    return np.lexsort((np.arange(len(values)), values))


def top_k_by_two_bounds(bound: np.ndarray, tighter, exact, k: int, first: int = 1024, block: int = 8192,
                        batch: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """See the module docstring -> (indices (e,), distances (e,)) of every entry solved."""
    bound = np.asarray(bound, dtype=np.float64)
    finite = np.flatnonzero(bound <= np.inf)
    # The entries in order of the cheap bound, in two steps: the ``first`` smallest; once they are
    # through, every other entry at or below the k-th best then (it only falls), sorted once.
    queue = finite[_smallest(bound[finite], min(first, len(finite)))] if len(finite) else finite
    whole = len(queue) == len(finite)
    at = 0                                  # queue[:at] have their tighter bound
    waiting, waiting_tight = np.zeros(0, np.int64), np.zeros(0)
    best = np.full(k, np.inf)              # the k smallest finite D solved so far
    found, dist = [], []
    while True:
        kth = best[-1]
        if at == len(queue) and not whole:
            rest = np.flatnonzero(bound <= kth)
            rest = rest[~np.isin(rest, queue, assume_unique=True)]
            queue = np.concatenate([queue, rest[np.lexsort((rest, bound[rest]))]])
            whole = True
        new = queue[at:at + block]
        new = new[:np.searchsorted(bound[new], kth, side="right")]          # sorted: those <= kth
        at = at + len(new) if len(new) == min(block, len(queue) - at) else len(queue)
        if len(new):
            waiting = np.concatenate([waiting, new])
            waiting_tight = np.concatenate([waiting_tight, np.asarray(tighter(new), dtype=np.float64)])
        keep = waiting_tight <= kth
        waiting, waiting_tight = waiting[keep], waiting_tight[keep]
        if len(waiting) == 0:
            if at == len(queue) and whole:
                break
            continue
        # Until k are solved, just enough for a k-th best; then a batch at a time.
        size = batch if kth < np.inf else max(batch, k - int(np.isfinite(best).sum()))
        picked = _smallest(waiting_tight, min(size, len(waiting)))
        solve = waiting[picked]
        d = np.asarray(exact(solve), dtype=np.float64)
        found.append(solve)
        dist.append(d)
        rest_mask = np.ones(len(waiting), bool)
        rest_mask[picked] = False
        waiting, waiting_tight = waiting[rest_mask], waiting_tight[rest_mask]
        best = np.sort(np.concatenate([best, d[np.isfinite(d)]]))[:k]
    if not found:
        return np.zeros(0, np.int64), np.zeros(0)
    return np.concatenate(found), np.concatenate(dist)
