"""Leave-one-set-out: does re-ranking by diffusion on a neighbourhood graph (core/search/rerank.py) help, with
which k, λ and α, and is the graph of the query's own results as good as the library's?

    .venv/bin/python bench/rerank_sets.py [--per-class 10] [--poses 9] [--real-poses 9] [--depth 40]

The three sets of bench/retrieval.py (descriptors cached there), every shape querying all the others; the
query's best RERANK_DEPTH results (``--depth``) are re-ordered, as the search does, and the rest follow in their fused
order. Two graphs, same affinity rule, diffusion and d*:

* **results** (what the add-on does): each result's k nearest among the query's results, from their
  (M, M) fused D (core/search/rerank.py's ``rerank``);
* **library** (the earlier design, kept here for comparison only): each result's k nearest among the
  whole set without the query (the set's graph keeps GRAPH_K + 1 neighbours per shape, and for query i
  each list has i removed and keeps its first GRAPH_K: what the library's exact graph would be without i).

Each (k, λ, α) of the grid, and re-ranking off, is scored per set (mean of NN, FT and mAP); for each
held-out set the choice with the best mean score on the *other two* is reported on the held-out one.
"""

from __future__ import annotations

import itertools
import os
import sys
from typing import NamedTuple

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from reeb_addon.core.parameters import RERANK_ALPHA, RERANK_DEPTH, RERANK_NEIGHBOURS, RERANK_WEIGHT  # noqa: E402
from reeb_addon.core.search.rerank import diffused_order, rerank  # noqa: E402

K_GRID = (3, 5, 10, 20)
WEIGHT_GRID = (0.05, 0.1, 0.3)
ALPHA_GRID = (0.5, 0.9, 0.99)
OFF = None
GRAPH_K = int(RERANK_NEIGHBOURS.maximum)      # neighbours per shape of the library graph: the largest k
VARIANTS = ("results", "library")


class NeighbourGraph(NamedTuple):
    """positions (N, K) of each shape's nearest others (-1: none), distances (N, K) (inf: none)."""

    positions: np.ndarray
    distances: np.ndarray


def whole_set_graph(dist: np.ndarray, width: int = GRAPH_K + 1) -> NeighbourGraph:
    """Every shape's ``width`` nearest others in the (N, N) fused matrix ``dist``, ties by position."""
    n = len(dist)
    d = np.where(np.eye(n, dtype=bool), np.inf, dist)
    order = np.lexsort((np.broadcast_to(np.arange(n), d.shape), d), axis=-1)[:, :width]
    near = np.take_along_axis(d, order, 1)
    pos = np.where(np.isfinite(near), order, -1)
    if width > n - 1:                                    # a set smaller than the graph: padded
        pos = np.pad(pos, ((0, 0), (0, width - pos.shape[1])), constant_values=-1)
        near = np.pad(near, ((0, 0), (0, width - near.shape[1])), constant_values=np.inf)
    return NeighbourGraph(pos, near)


def graph_without(graph: NeighbourGraph, i: int) -> NeighbourGraph:
    """The graph of the set without shape i: i taken out of every list, each list's first GRAPH_K kept."""
    keep = graph.positions != i
    idx = np.argsort(~keep, axis=1, kind="stable")[:, :GRAPH_K]
    pos = np.take_along_axis(graph.positions, idx, 1)
    near = np.take_along_axis(graph.distances, idx, 1)
    gone = ~np.take_along_axis(keep, idx, 1)
    return NeighbourGraph(np.where(gone, -1, pos), np.where(gone, np.inf, near))


def library_rerank(pos, d, graph: NeighbourGraph, k: int, weight: float, alpha: float) -> list:
    """core/search/rerank.py's rule with each result's k nearest taken from the library ``graph``."""
    first = np.lexsort((pos, d))
    pos, d = np.asarray(pos)[first], np.asarray(d)[first]
    m = len(pos)
    near, near_d = graph.positions[pos, :k], graph.distances[pos, :k]
    sorted_pos, sorted_rank = np.sort(pos), np.argsort(pos, kind="stable")
    where = np.minimum(np.searchsorted(sorted_pos, near), m - 1)
    hit = (near >= 0) & (sorted_pos[where] == near)
    edges = np.zeros((m, m))
    rows = np.repeat(np.arange(m)[:, None], k, axis=1)
    edges[rows[hit], sorted_rank[where][hit]] = np.exp(-near_d[hit])
    edges = np.where((edges > 0) & (edges.T > 0), edges, 0.0)
    to_query = np.where((np.arange(m) < k) & (d <= near_d[:, k - 1]), np.exp(-d), 0.0)
    affinity = np.zeros((m + 1, m + 1))
    affinity[1:, 1:], affinity[0, 1:], affinity[1:, 0] = edges, to_query, to_query
    return diffused_order(pos, d, affinity, weight, alpha)


def reranked_orders(dist: np.ndarray, k: int, weight: float, alpha: float, variant: str = "results",
                    graph: NeighbourGraph | None = None) -> np.ndarray:
    """(N, N-1) leave-one-out order of the others for every query, its best RERANK_DEPTH re-ranked."""
    n = len(dist)
    if variant == "library" and graph is None:
        graph = whole_set_graph(dist)
    out = np.empty((n, n - 1), np.int64)
    for i in range(n):
        row = dist[i].copy()
        row[i] = np.inf
        order = np.lexsort((np.arange(n), row))
        order = order[order != i]
        top = order[:RERANK_DEPTH]
        if variant == "library":
            again = library_rerank(top, row[top], graph_without(graph, i), k, weight, alpha)
        else:
            again = rerank(top, row[top], dist[np.ix_(top, top)], k, weight, alpha)
        out[i] = np.r_[[p for p, _ in again], order[RERANK_DEPTH:]]
    return out


def grid():
    return [OFF] + list(itertools.product(K_GRID, WEIGHT_GRID, ALPHA_GRID))


def _label(choice) -> str:
    return "off" if choice is OFF else f"k {choice[0]}, λ {choice[1]}, α {choice[2]}"


def leave_one_set_out(sets) -> dict:
    """{held-out set: the (k, λ, α) or OFF chosen on the others for the results' graph}; prints the tables
    of both graphs."""
    from retrieval import fused_matrix, rankings

    choices = grid()
    scores = {v: {} for v in VARIANTS}
    for name, d in sets.items():
        dist = fused_matrix(d["mats"], d["scales"])
        graph, off = whole_set_graph(dist), _score_order(rankings(dist), d["labels"])
        for v in VARIANTS:
            scores[v][name] = np.array([off if c is OFF else _score_order(
                reranked_orders(dist, *c, variant=v, graph=graph), d["labels"]) for c in choices])
    chosen = {v: _print_folds(v, scores[v], choices, sets) for v in VARIANTS}
    print("\nScore per set of every choice (results' graph / library graph):\n")
    print("| choice | " + " | ".join(sets) + " |")
    print("|---|" + "--:|" * len(sets))
    for j, c in enumerate(choices):
        print(f"| {_label(c)} | " + " | ".join(
            f"{scores['results'][n][j]:.3f} / {scores['library'][n][j]:.3f}" for n in sets) + " |")
    return chosen["results"]


def _print_folds(variant: str, scores: dict, choices: list, sets) -> dict:
    print(f"\n**Re-ranking on the {variant} graph, leave one set out** (score: mean of NN, FT, mAP; k in "
          f"{K_GRID}, λ in {WEIGHT_GRID}, α in {ALPHA_GRID}, or off; the default is k "
          f"{int(RERANK_NEIGHBOURS.default)}, λ {RERANK_WEIGHT.default}, α {RERANK_ALPHA.default})\n")
    print("| held-out set | chosen on the others | their score there | held-out score, chosen | "
          "held-out score, off | held-out score, default k and λ |")
    print("|---|---|--:|--:|--:|--:|")
    default = choices.index((int(RERANK_NEIGHBOURS.default), RERANK_WEIGHT.default, RERANK_ALPHA.default))
    chosen = {}
    for held in sets:
        train = np.mean([scores[n] for n in sets if n != held], axis=0)
        best = int(np.argmax(train))
        chosen[held] = choices[best]
        print(f"| {held} | {_label(choices[best])} | {train[best]:.3f} | {scores[held][best]:.3f} | "
              f"{scores[held][0]:.3f} | {scores[held][default]:.3f} |")
    return chosen


def _score_order(order, labels) -> float:
    from retrieval import measures

    m = measures(order, labels)
    return (m["NN"] + m["FT"] + m["mAP"]) / 3


def main():
    global RERANK_DEPTH
    from retrieval import load_sets, set_arguments

    if "--depth" in sys.argv:                  # not one of the sets' options (retrieval.set_arguments)
        at = sys.argv.index("--depth")
        RERANK_DEPTH = int(sys.argv[at + 1])
        del sys.argv[at:at + 2]
    print(f"Re-ranking each query's best {RERANK_DEPTH}.")
    leave_one_set_out(load_sets(set_arguments(__doc__)))


if __name__ == "__main__":
    main()
