"""Re-ranking of the fused search's best results by diffusion on the neighbourhood graph of those results.

Diffusion on a k-reciprocal nearest-neighbour graph (the survey of Donoser & Bischof, "Diffusion
processes for retrieval revisited", CVPR 2013; the closed form of Zhou, Weston, Gretton, Bousquet &
Schölkopf, "Ranking on data manifolds", NIPS 2004; k-reciprocal edges as in Zhong, Zheng, Cao & Li,
CVPR 2017), on the fused dissimilarity D of :mod:`.fusion`.

**A query** q with its best M results x_1..x_M by D (:func:`rerank`; M = RERANK_DEPTH, at least the
number asked for), k = RERANK_NEIGHBOURS:

* the results' own graph (:func:`result_distances`): the (M, M) fused D among them (each channel's
  distances of the M rows, the paths' assignments of the M(M − 1)/2 pairs, divided by the pairs' local
  scales as in the search, with the table's fixed weights: each pair's own agreement weights would cost
  a pass over the library per result); N_k(x) the k nearest other results of x, r_k(x) the distance of its k-th.
  Nothing is stored in the index, and the cost does not grow with the library;
* affinities A ((M + 1) x (M + 1), q first) on k-reciprocal edges only::

      A[x, y] = exp(-D(x, y))   if y ∈ N_k(x) and x ∈ N_k(y)
      A[q, x] = exp(-D(q, x))   if x is among q's k best and D(q, x) <= r_k(x)

  D is in units of the library's local scales (about 1 at the 5th neighbour), so no scale is fitted;
* the diffusion from the query (Zhou et al. Eq. 3, α = RERANK_ALPHA)::

      W = Deg^-1/2 A Deg^-1/2,    f = (1 − α) (I − α W)^-1 e_q,    s(x) = f(x) / max_y f(y)

* the re-ranked distance, λ = RERANK_WEIGHT::

      d*(q, x) = (1 − λ) (1 − s(x)) + λ D(q, x)

The M results are re-ordered by (d*, D, position), so ties are deterministic. Results of one class
that are far from the query but joined to it by a chain of mutual near neighbours receive its mass;
a clump of another class that happens to be near the query, but has its own members nearer than
the query, receives none. A query costs the M-square distances and one (M + 1)-square solve on top
of the search.
"""

from __future__ import annotations

import numpy as np

from .fusion import CHANNELS, block_distances, combine_rows
from ..parameters import RERANK_ALPHA, RERANK_NEIGHBOURS, RERANK_WEIGHT

__all__ = ["rerank", "result_distances", "diffused_order"]


def result_distances(table, positions) -> np.ndarray:
    """(M, M) fused D among the entries ``positions`` (M,) of a :class:`~.fusion.FusedTable` (inf on
    the diagonal and where no channel is shared), exact: vector channels by one pairwise pass, the
    paths' assignment once per unordered pair."""
    pos = np.asarray(positions, dtype=np.int64)
    m = len(pos)
    fixed = {c: block_distances(c, col[pos], col[pos]) for c, col in table.columns.items()}
    first, second = np.triu_indices(m, 1)
    paths = np.zeros((m, m))
    paths[first, second] = table.paired_path_distances(pos[first], pos[second])
    fixed["paths"] = paths + paths.T
    scales = table.scales[pos]
    pair = {c: np.sqrt(scales[:, j][:, None] * scales[None, :, j]) for j, c in enumerate(CHANNELS)}
    out = combine_rows(fixed, pair, table.weights)
    out = np.where(np.isfinite(out), out, np.inf)
    np.fill_diagonal(out, np.inf)
    return out


def rerank(positions, distances, among, k: int = int(RERANK_NEIGHBOURS.default),
           weight: float = RERANK_WEIGHT.default, alpha: float = RERANK_ALPHA.default) -> list:
    """The results ``positions`` (M,) at fused D ``distances`` (M,) of one query, re-ordered by d*
    (module docstring) -> [(position, d*)], best first; ``among`` (M, M): their D to each other, in the
    order given (:func:`result_distances`)."""
    pos = np.asarray(positions, dtype=np.int64)
    d = np.asarray(distances, dtype=np.float64)
    if len(pos) == 0:
        return []
    first = np.lexsort((pos, d))
    pos, d = pos[first], d[first]
    among = np.array(np.asarray(among, dtype=np.float64)[np.ix_(first, first)])
    np.fill_diagonal(among, np.inf)               # a result is not its own neighbour, whatever the caller passed
    k = int(RERANK_NEIGHBOURS.check(k, integer=True))
    return diffused_order(pos, d, _affinities(d, among, k), weight, alpha)


def diffused_order(pos: np.ndarray, d: np.ndarray, affinity: np.ndarray, weight: float, alpha: float) -> list:
    """[(position, d*)] of results sorted by (D, position), ``affinity`` (M + 1, M + 1) with the query
    first, ordered by (d*, D, position)."""
    weight = RERANK_WEIGHT.check(weight)
    alpha = RERANK_ALPHA.check(alpha)
    reach = _diffusion(affinity, alpha)[1:]
    share = reach / reach.max() if reach.max() > 0 else reach
    with np.errstate(invalid="ignore"):
        star = (1.0 - weight) * (1.0 - share) + weight * d
    star = np.where(np.isfinite(d), star, np.inf)
    order = np.lexsort((pos, d, star))
    return [(int(pos[i]), float(star[i])) for i in order]


def _affinities(d: np.ndarray, among: np.ndarray, k: int) -> np.ndarray:
    """(M + 1, M + 1) symmetric affinities exp(-D) of the k-reciprocal edges among the query (row 0) and
    its results, each result's k nearest taken among the results (ties by rank)."""
    m = len(d)
    width = min(k, m - 1)
    near = np.lexsort((np.broadcast_to(np.arange(m), among.shape), among), axis=-1)[:, :width]
    near_d = np.take_along_axis(among, near, 1)
    edges = np.zeros((m, m))
    rows = np.repeat(np.arange(m), width)
    ok = np.isfinite(near_d.ravel())
    edges[rows[ok], near.ravel()[ok]] = np.exp(-near_d.ravel()[ok])
    edges = np.where((edges > 0) & (edges.T > 0), edges, 0.0)          # reciprocal only
    kth = near_d[:, -1] if width == k else np.full(m, np.inf)           # fewer than k others: no limit
    to_query = np.where((np.arange(m) < k) & (d <= kth) & np.isfinite(d), np.exp(-d), 0.0)
    out = np.zeros((m + 1, m + 1))
    out[1:, 1:], out[0, 1:], out[1:, 0] = edges, to_query, to_query
    return out


def _diffusion(affinity: np.ndarray, alpha: float) -> np.ndarray:
    """f = (1 − α)(I − α W)^-1 e_q with W = Deg^-1/2 A Deg^-1/2 (Zhou et al. 2004), q the first row."""
    degree = affinity.sum(axis=1)
    inv = np.where(degree > 0, 1.0 / np.sqrt(np.where(degree > 0, degree, 1.0)), 0.0)
    w = affinity * inv[:, None] * inv[None, :]
    start = np.zeros(len(affinity))
    start[0] = 1.0
    return (1.0 - alpha) * np.linalg.solve(np.eye(len(affinity)) - alpha * w, start)
