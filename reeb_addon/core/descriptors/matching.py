"""Endpoint correspondence and Reeb graph path dissimilarity (Algorithm 2, Eqs. 14-15).

Every function takes endpoint feature arrays (n, 3) as made by
:func:`~.features.endpoint_features` (or descriptors holding them).

``endpoint_dissimilarity(fa (n1, 3), fb (n2, 3))`` -> (n1, n2): Φ of Eq. 14,
the Euclidean distance between feature vectors.

``dissimilarity(a, b, method)``:

* ``"paper"``: Algorithm 2 then Eq. 15. Algorithm 2 walks the endpoints of
  ``a`` in order (the canonical order of ``endpoint_features``) and gives each
  the closest endpoint of ``b`` still free, until one side runs out. Eq. 15
  as printed sums Φ over *all* pairs (i, j), which ignores the
  correspondence just computed and gives D(G, G) > 0; we read it as the sum
  over corresponding pairs, the only reading under which Algorithm 2 matters
  and D(G, G) = 0. Like the algorithm, it is not symmetric, and endpoints
  left without a partner cost nothing, so it favours graphs with few
  endpoints; the indexing of Section 4.1 (similar endpoint counts first)
  is what keeps that in check. One case the paper leaves undefined: a graph
  with no endpoints (a torus, say) against one with endpoints has an empty
  correspondence, and Eq. 15 would give D = 0 against every shape. Here each
  endpoint of the other graph then costs ‖f‖, its distance to the zero
  feature vector (the unmatched cost of ``"optimal"``), so two graphs
  without endpoints are at D = 0 and one with endpoints is not.
* ``"optimal"``: the minimum-cost one-to-one correspondence
  (``scipy.optimize.linear_sum_assignment``) where an endpoint left without a
  partner costs its distance to the zero feature vector, ‖f_i‖. Since
  Φ(i, j) <= ‖f_i‖ + ‖f_j‖ it always pairs min(n1, n2) endpoints; it is
  symmetric, zero exactly for equal feature sets, and obeys the triangle
  inequality (a partial-matching distance with a common null point).

Batch forms (:func:`paper_dissimilarities`, :func:`optimal_dissimilarities`)
take one query and a stack of library feature arrays with the *same*
endpoint count (G, n2, 3) and return (G,), vectorised over G.
"""

from __future__ import annotations

from itertools import permutations
import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..parameters import PAPER_METHOD

__all__ = [
    "ENDPOINT_METHODS",
    "feature_array",
    "endpoint_dissimilarity",
    "endpoint_correspondence",
    "dissimilarity",
    "paper_dissimilarities",
    "optimal_dissimilarities",
    "rounding_to_zero",
]

# The methods that compare endpoint features; core.search.index.METHODS adds "fused".
ENDPOINT_METHODS = ("paper", "optimal")

# Up to this many injections, the optimal batch form enumerates them all.
_ENUMERATE_MAX = 720
# Elements of the (chunk, injections, n) array the enumeration builds at once.
_ENUMERATE_CHUNK = 1 << 22
_ROUNDING = 64 * np.finfo(np.float64).eps     # a sum's rounding, relative to its terms' size


def feature_array(x) -> np.ndarray:
    """The (n, 3) float64 endpoint features of ``x``: a descriptor, or an array of that shape
    (an empty array of any shape is a graph without endpoints)."""
    f = np.asarray(getattr(x, "features", x), dtype=np.float64)
    if f.size == 0:
        return f.reshape(0, 3)
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"endpoint features must have shape (n, 3), got {f.shape}")
    return f


def _check_method(method: str) -> None:
    if method not in ENDPOINT_METHODS:
        raise ValueError(f"unknown method {method!r}; use one of {', '.join(ENDPOINT_METHODS)}")


def endpoint_dissimilarity(fa, fb) -> np.ndarray:
    """Φ of Eq. 14 for every pair: (n1, 3), (n2, 3) -> (n1, n2)."""
    fa, fb = feature_array(fa), feature_array(fb)
    return np.linalg.norm(fa[:, None, :] - fb[None, :, :], axis=2)


def endpoint_correspondence(a, b, method: str = PAPER_METHOD) -> np.ndarray:
    """Corresponding endpoint pairs (p, 2) as row indices into a's and b's features."""
    _check_method(method)
    phi = endpoint_dissimilarity(a, b)
    n1, n2 = phi.shape
    if n1 == 0 or n2 == 0:
        return np.zeros((0, 2), np.int64)
    if method == "optimal":
        rows, cols = linear_sum_assignment(phi - _norms(a)[:, None] - _norms(b)[None, :])
        return np.stack([rows, cols], 1).astype(np.int64)
    free = np.ones(n2, bool)
    pairs = []
    for i in range(min(n1, n2)):
        j = int(np.argmin(np.where(free, phi[i], np.inf)))
        pairs.append((i, j))
        free[j] = False
    return np.array(pairs, np.int64)


def _norms(x) -> np.ndarray:
    return np.linalg.norm(feature_array(x), axis=1)


def dissimilarity(a, b, method: str = PAPER_METHOD) -> float:
    """D(G, G') between two descriptors or feature arrays; see the module docstring."""
    _check_method(method)
    batch = paper_dissimilarities if method == "paper" else optimal_dissimilarities
    return float(batch(feature_array(a), feature_array(b)[None])[0])


def paper_dissimilarities(query, stack) -> np.ndarray:
    """Algorithm 2 + Eq. 15 of one query (n1, 3) against (G, n2, 3) -> (G,)."""
    q = feature_array(query)
    s = np.asarray(stack, dtype=np.float64)
    g, n2 = s.shape[0], s.shape[1]
    total = np.zeros(g)
    if g == 0 or (len(q) == 0 and n2 == 0):
        return total
    if len(q) == 0 or n2 == 0:
        # Nothing to correspond: every endpoint of the other side stays unmatched (module docstring).
        return np.linalg.norm(s, axis=2).sum(axis=1) if n2 else np.full(g, np.linalg.norm(q, axis=1).sum())
    phi = np.linalg.norm(q[None, :, None, :] - s[:, None, :, :], axis=3)  # (G, n1, n2)
    taken = np.zeros((g, n2), bool)
    rows = np.arange(g)
    for i in range(min(len(q), n2)):
        cost = np.where(taken, np.inf, phi[:, i, :])
        j = cost.argmin(axis=1)
        total += cost[rows, j]
        taken[rows, j] = True
    return total


def optimal_dissimilarities(query, stack) -> np.ndarray:
    """The "optimal" D of one query (n1, d) against (G, n2, d) -> (G,); or of G queries (G, n1, d),
    one per row of the stack, pair by pair.

    Any row width d: the fused descriptor's path profiles are matched the same way.
    """
    s = np.asarray(stack, dtype=np.float64)
    q = np.asarray(getattr(query, "features", query), dtype=np.float64)
    g, n2 = s.shape[0], s.shape[1]
    q = q if q.ndim == 3 else q.reshape(1, -1, s.shape[2])       # (1 or G, n1, d)
    qn = np.linalg.norm(q, axis=2)
    sn = np.linalg.norm(s, axis=2) if n2 else np.zeros((g, 0))
    base = qn.sum(axis=1) + sn.sum(axis=1)
    n1 = q.shape[1]
    if n1 == 0 or n2 == 0 or g == 0:
        return np.broadcast_to(base, (g,)).copy()
    gain = np.linalg.norm(q[:, :, None, :] - s[:, None, :, :], axis=3) - qn[:, :, None] - sn[:, None, :]
    small, large = min(n1, n2), max(n1, n2)
    if math.perm(large, small) <= _ENUMERATE_MAX:
        # Every injection of the smaller side into the larger, a chunk of G at a time.
        perms = np.array(list(permutations(range(large), small)))      # (P, small)
        fixed = np.arange(small)[None, :]
        rows, cols = (fixed, perms) if n1 <= n2 else (perms, fixed)
        out = np.empty(g)
        step = max(1, _ENUMERATE_CHUNK // (len(perms) * small))
        for lo in range(0, g, step):
            picked = gain[lo:lo + step][:, rows, cols]                     # (chunk, P, small)
            out[lo:lo + step] = base[lo:lo + step] + picked.sum(axis=2).min(axis=1)
        return rounding_to_zero(out, base)
    out = np.empty(g)
    for k in range(g):
        r, c = linear_sum_assignment(gain[k])
        out[k] = base[k] + gain[k][r, c].sum()
    return rounding_to_zero(out, base)


def rounding_to_zero(cost: np.ndarray, unmatched: np.ndarray) -> np.ndarray:
    """(G,) ``cost`` with what is rounding of 0 made 0: an assignment's cost is ``unmatched`` (the norms'
    sum) plus savings that cancel it exactly when the two sides are the same rows, and the sums come out at
    +-1e-14 in an order that depends on the path taken (enumeration, Hungarian, the search's subset
    programme). Made exactly 0 (and never below), exact duplicates tie at 0 on every path and are ordered by
    position, as a full scan orders them."""
    cost = np.asarray(cost, dtype=np.float64)
    return np.where(cost <= _ROUNDING * np.asarray(unmatched, dtype=np.float64), 0.0, cost)
