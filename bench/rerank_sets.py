"""Leave-one-set-out: does re-ranking by diffusion on the library's neighbourhood graph (core/rerank.py)
help, and with which k, λ and α?

    .venv/bin/python bench/rerank_sets.py [--per-class 10] [--poses 9] [--real-poses 9]

The three sets of bench/retrieval.py (descriptors cached there), every shape querying all the others. The
query's own entry is never in the graph that re-ranks it: the graph of the whole set keeps GRAPH_K + 1
neighbours per shape, and for query i each list has i removed and keeps its first GRAPH_K (what the
library graph would be without i: it is exact, so removing a shape only moves the others up). The query's
best RERANK_DEPTH results are re-ordered, as the search does; the rest follow in their fused order.
Each (k, λ, α) of the grid, and re-ranking off, is scored per set (mean of NN, FT and mAP); for each
held-out set the choice with the best mean score on the *other two* is reported on the held-out one.
"""

from __future__ import annotations

import itertools
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from reeb_addon.core.parameters import RERANK_ALPHA, RERANK_DEPTH, RERANK_NEIGHBOURS, RERANK_WEIGHT  # noqa: E402
from reeb_addon.core.rerank import GRAPH_K, NeighbourGraph, rerank  # noqa: E402

K_GRID = (3, 5, 10)
WEIGHT_GRID = (0.05, 0.1, 0.3)
ALPHA_GRID = (0.5, 0.9, 0.99)
OFF = None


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


def reranked_orders(dist: np.ndarray, k: int, weight: float, alpha: float,
                    graph: NeighbourGraph | None = None) -> np.ndarray:
    """(N, N-1) leave-one-out order of the others for every query, its best RERANK_DEPTH re-ranked."""
    n = len(dist)
    graph = whole_set_graph(dist) if graph is None else graph
    out = np.empty((n, n - 1), np.int64)
    for i in range(n):
        row = dist[i].copy()
        row[i] = np.inf
        order = np.lexsort((np.arange(n), row))
        order = order[order != i]
        top = order[:RERANK_DEPTH]
        again = [p for p, _ in rerank(top, row[top], graph_without(graph, i), k, weight, alpha)]
        out[i] = np.r_[again, order[RERANK_DEPTH:]]
    return out


def grid():
    return [OFF] + list(itertools.product(K_GRID, WEIGHT_GRID, ALPHA_GRID))


def _label(choice) -> str:
    return "off" if choice is OFF else f"k {choice[0]}, λ {choice[1]}, α {choice[2]}"


def leave_one_set_out(sets) -> dict:
    """{held-out set: the (k, λ, α) or OFF chosen on the others}; prints the tables."""
    from retrieval import fused_matrix, rankings

    choices = grid()
    scores = {}
    for name, d in sets.items():
        dist = fused_matrix(d["mats"], d["scales"])
        graph = whole_set_graph(dist)
        scores[name] = np.array([_score_order(rankings(dist), d["labels"]) if c is OFF else
                                 _score_order(reranked_orders(dist, *c, graph=graph), d["labels"]) for c in choices])
    print("\n**Re-ranking, leave one set out** (score: mean of NN, FT, mAP; k in "
          f"{K_GRID}, λ in {WEIGHT_GRID}, α in {ALPHA_GRID}, or off; the default is k "
          f"{int(RERANK_NEIGHBOURS.default)}, λ {RERANK_WEIGHT.default}, α {RERANK_ALPHA})\n")
    print("| held-out set | chosen on the others | their score there | held-out score, chosen | "
          "held-out score, off | held-out score, default k and λ |")
    print("|---|---|--:|--:|--:|--:|")
    default = choices.index((int(RERANK_NEIGHBOURS.default), RERANK_WEIGHT.default, RERANK_ALPHA))
    chosen = {}
    for held in sets:
        train = np.mean([scores[n] for n in sets if n != held], axis=0)
        best = int(np.argmax(train))
        chosen[held] = choices[best]
        print(f"| {held} | {_label(choices[best])} | {train[best]:.3f} | {scores[held][best]:.3f} | "
              f"{scores[held][0]:.3f} | {scores[held][default]:.3f} |")
    print("\nScore per set of every choice:\n")
    print("| choice | " + " | ".join(sets) + " |")
    print("|---|" + "--:|" * len(sets))
    for j, c in enumerate(choices):
        print(f"| {_label(c)} | " + " | ".join(f"{scores[n][j]:.3f}" for n in sets) + " |")
    return chosen


def _score_order(order, labels) -> float:
    from retrieval import measures

    m = measures(order, labels)
    return (m["NN"] + m["FT"] + m["mAP"]) / 3


def main():
    from retrieval import load_sets, set_arguments

    leave_one_set_out(load_sets(set_arguments(__doc__)))


if __name__ == "__main__":
    main()
