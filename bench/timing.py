"""The best of a few timed calls, as the benches take it; imports no bench."""

from __future__ import annotations

import time

import numpy as np


def timed(fn, repeat=3):
    """(the best seconds of ``repeat`` calls of ``fn``, the last call's result)."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def best_of(fn, repeat=5):
    """The best seconds of ``repeat`` calls of ``fn``."""
    return timed(fn, repeat)[0]
