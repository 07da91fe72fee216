"""Re-ranking of the fused search's best results by diffusion on the library's own neighbourhood graph.

Diffusion on a k-reciprocal nearest-neighbour graph (the survey of Donoser & Bischof, "Diffusion
processes for retrieval revisited", CVPR 2013; the closed form of Zhou, Weston, Gretton, Bousquet &
Schölkopf, "Ranking on data manifolds", NIPS 2004; k-reciprocal edges as in Zhong, Zheng, Cao & Li,
CVPR 2017), on the fused dissimilarity D of :mod:`.fusion`.

**The graph** (:func:`library_graph`, stored in the index and refreshed with it): every library
shape x's :data:`GRAPH_K` nearest other shapes N(x) by D, as :class:`NeighbourGraph` ``positions``
(N, K) int64 (-1 past the library's end) and ``distances`` (N, K) float (inf there), nearest first
(ties by position). N_k(x) is its first k, r_k(x) the distance of its k-th.

**A query** q with its best M results x_1..x_M by D (:func:`rerank`; M = RERANK_DEPTH, at least the
number asked for), k = RERANK_NEIGHBOURS:

* affinities A ((M + 1) x (M + 1), q first) on k-reciprocal edges only::

      A[x, y] = exp(-D(x, y))   if y ∈ N_k(x) and x ∈ N_k(y)                 (both results)
      A[q, x] = exp(-D(q, x))   if x is among q's k best and D(q, x) <= r_k(x)

  D is in units of the library's local scales (about 1 at the 5th neighbour), so no scale is fitted;
* the diffusion from the query (Zhou et al. Eq. 3, α = RERANK_ALPHA)::

      W = Deg^-1/2 A Deg^-1/2,    f = (1 − α) (I − α W)^-1 e_q,    s(x) = f(x) / max_y f(y)

* the re-ranked distance, λ = RERANK_WEIGHT::

      d*(q, x) = (1 − λ) (1 − s(x)) + λ D(q, x)

The M results are re-ordered by (d*, D, position), so ties are deterministic. Shapes of one class
that are far from the query but joined to it by a chain of mutual near neighbours receive its mass;
a clump of another class that happens to be near the query, but has its own neighbours nearer than
the query, receives none: the library's structure, which one pairwise distance cannot see. A query
costs one (M + 1)-square solve on top of the search; the graph costs about N searches' worth of
vector work when the index is packed (O(N²): under a minute at 10k shapes), so libraries of more than
GRAPH_MAX_SHAPES get no graph and are not re-ranked.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .fusion import CHANNELS, _block_distances, combine_rows
from .parameters import RERANK_ALPHA, RERANK_NEIGHBOURS, RERANK_WEIGHT
from .path_profiles import LOOP_COST

__all__ = ["GRAPH_K", "GRAPH_MAX_SHAPES", "NeighbourGraph", "library_graph", "neighbour_graph", "rerank", "empty_graph"]

GRAPH_K = int(RERANK_NEIGHBOURS.maximum)    # neighbours stored per shape: the largest k a query may use
GRAPH_CANDIDATES = 4 * GRAPH_K              # exact distances per shape while the graph is built
# The graph costs O(N²) vector work (about a minute at 10k shapes): a larger library gets none, and its
# queries are not re-ranked (their D as the search found it).
GRAPH_MAX_SHAPES = 20_000


class NeighbourGraph(NamedTuple):
    """positions (N, K) int64 of each shape's nearest others (-1: none), distances (N, K) (inf: none)."""

    positions: np.ndarray
    distances: np.ndarray


def empty_graph(n: int, k: int = GRAPH_K) -> NeighbourGraph:
    return NeighbourGraph(np.full((n, k), -1, np.int64), np.full((n, k), np.inf))


def neighbour_graph(table) -> NeighbourGraph | None:
    """The graph of a :class:`~.fusion.FusedTable`: the one it was given (read from the index), else
    :func:`library_graph` computed once and kept on the table; None past GRAPH_MAX_SHAPES."""
    if table.graph is None and len(table) <= GRAPH_MAX_SHAPES:
        table.graph = library_graph(table)
    return table.graph


def library_graph(table, k: int = GRAPH_K) -> NeighbourGraph:
    """The k nearest other shapes of every shape of a :class:`~.fusion.FusedTable` by fused D.

    A block of shapes at a time: every vector channel against the whole library in one pass, the paths
    at their lower bound (so the combined bound is <= D), then the exact D for each shape's
    :data:`GRAPH_CANDIDATES` candidates of smallest bound, the k nearest of which are kept: exact in
    libraries of at most GRAPH_CANDIDATES + 1 shapes, and wherever the bound ranks the true neighbours
    among the candidates (the paths' lower bound, like their local scale in :mod:`.fusion`, bounds the
    cost: an exact search per shape would cost a query each).
    """
    n = len(table)
    graph = empty_graph(n, k)
    width = min(k, n - 1)
    if width < 1:
        return graph
    pick = min(n - 1, GRAPH_CANDIDATES)
    block = max(1, min(256, (1 << 20) // n))
    for lo in range(0, n, block):
        rows = np.arange(lo, min(n, lo + block))
        cand, dist = _block_neighbours(table, rows, pick)
        order = np.lexsort((cand, dist), axis=-1)[:, :width]
        graph.positions[rows, :width] = np.take_along_axis(cand, order, 1)
        graph.distances[rows, :width] = np.take_along_axis(dist, order, 1)
    graph.positions[~np.isfinite(graph.distances)] = -1
    return graph


def _block_neighbours(table, rows: np.ndarray, pick: int):
    """(candidates (B, pick) of smallest bound, their exact D (B, pick))."""
    scales = table.scales
    fixed = {c: _block_distances(c, col[rows], col) for c, col in table.columns.items()}
    fixed["paths"] = np.abs(table.profile_norm[rows, None] - table.profile_norm[None, :]) + \
        LOOP_COST * np.abs(table.loops[rows, None] - table.loops[None, :])
    pair = {c: np.sqrt(scales[rows, j][:, None] * scales[None, :, j]) for j, c in enumerate(CHANNELS)}
    bound = combine_rows(fixed, pair, table.weights)
    bound = np.where(np.isfinite(bound), bound, np.inf)
    bound[np.arange(len(rows)), rows] = np.inf                      # a shape is not its own neighbour
    cand = np.argsort(bound, axis=1, kind="stable")[:, :pick] if pick >= bound.shape[1] - 1 else \
        np.argpartition(bound, pick, axis=1)[:, :pick]
    fixed["paths"] = table._paired_path_distances(np.repeat(rows, pick), cand.ravel()).reshape(cand.shape)
    exact = combine_rows({c: np.take_along_axis(d, cand, 1) if c != "paths" else d for c, d in fixed.items()},
                         {c: np.take_along_axis(s, cand, 1) for c, s in pair.items()}, table.weights)
    return cand, np.where(np.isfinite(exact) & (cand != rows[:, None]), exact, np.inf)


def rerank(positions, distances, graph: NeighbourGraph, k: int = int(RERANK_NEIGHBOURS.default),
           weight: float = RERANK_WEIGHT.default, alpha: float = RERANK_ALPHA) -> list:
    """The results ``positions`` (M,) at fused D ``distances`` (M,) of one query, re-ordered by d*
    (module docstring) -> [(position, d*)], best first; ``graph``: the library's, without the query."""
    pos = np.asarray(positions, dtype=np.int64)
    d = np.asarray(distances, dtype=np.float64)
    if len(pos) == 0:
        return []
    first = np.lexsort((pos, d))
    pos, d = pos[first], d[first]
    k = min(int(RERANK_NEIGHBOURS.check(k, integer=True)), graph.positions.shape[1])
    weight = RERANK_WEIGHT.check(weight)
    if not 0.0 <= alpha < 1.0:
        raise ValueError(f"the diffusion's alpha must be in [0, 1), got {alpha!r}")
    affinity = _affinities(pos, d, graph, k)
    reach = _diffusion(affinity, alpha)[1:]
    share = reach / reach.max() if reach.max() > 0 else reach
    with np.errstate(invalid="ignore"):
        star = (1.0 - weight) * (1.0 - share) + weight * d
    star = np.where(np.isfinite(d), star, np.inf)
    order = np.lexsort((pos, d, star))
    return [(int(pos[i]), float(star[i])) for i in order]


def _affinities(pos: np.ndarray, d: np.ndarray, graph: NeighbourGraph, k: int) -> np.ndarray:
    """(M + 1, M + 1) symmetric affinities exp(-D) of the k-reciprocal edges among the query (row 0) and
    its results: x–y where each is among the other's k nearest in the library graph, q–x where x is among
    the query's k best and D(q, x) <= r_k(x)."""
    m = len(pos)
    near, near_d = graph.positions[pos, :k], graph.distances[pos, :k]
    where = np.searchsorted(np.sort(pos), near)
    sorted_rank = np.argsort(pos, kind="stable")
    hit = (near >= 0) & (np.sort(pos)[np.minimum(where, m - 1)] == near)
    column = sorted_rank[np.minimum(where, m - 1)]
    edges = np.zeros((m, m))
    rows = np.repeat(np.arange(m)[:, None], k, axis=1)
    edges[rows[hit], column[hit]] = np.exp(-near_d[hit])
    edges = np.where((edges > 0) & (edges.T > 0), edges, 0.0)          # reciprocal only
    to_query = np.where((np.arange(m) < k) & (d <= near_d[:, k - 1]), np.exp(-d), 0.0)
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
