"""Re-ranking scored on the sets of bench/sets.py: every (k, λ, α) of the grid, and off, on two graphs
(the query's results, the library's), and the choice for each set made on the other two; see
bench/rerank_sets.py, which prints it, and bench/retrieval.py, which reports the choice."""

from __future__ import annotations

import itertools
import os
import sys
from typing import NamedTuple

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from sets import fused_matrix, measures, rankings  # noqa: E402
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
                    graph: NeighbourGraph | None = None, depth: int = RERANK_DEPTH, among=None) -> np.ndarray:
    """(N, N-1) leave-one-out order of the others for every query, its best ``depth`` re-ranked.
    ``dist``: row i the D of query i (its own channel weights); ``among``: the D between results (the
    library's fixed weights, as core/search/rerank.py's result_distances), ``dist`` if not given."""
    n = len(dist)
    among = dist if among is None else among
    if variant == "library" and graph is None:
        graph = whole_set_graph(dist)
    out = np.empty((n, n - 1), np.int64)
    for i in range(n):
        row = dist[i].copy()
        row[i] = np.inf
        order = np.lexsort((np.arange(n), row))
        order = order[order != i]
        top = order[:depth]
        if variant == "library":
            again = library_rerank(top, row[top], graph_without(graph, i), k, weight, alpha)
        else:
            again = rerank(top, row[top], among[np.ix_(top, top)], k, weight, alpha)
        out[i] = np.r_[[p for p, _ in again], order[depth:]]
    return out


def grid():
    return [OFF] + list(itertools.product(K_GRID, WEIGHT_GRID, ALPHA_GRID))


def _label(choice) -> str:
    return "off" if choice is OFF else f"k {choice[0]}, λ {choice[1]}, α {choice[2]}"


def leave_one_set_out(sets, depth: int = RERANK_DEPTH) -> dict:
    """{held-out set: the (k, λ, α) or OFF chosen on the others for the results' graph}, each query's best
    ``depth`` re-ranked; prints the tables of both graphs."""
    choices = grid()
    scores = {v: {} for v in VARIANTS}
    for name, d in sets.items():
        # Each query's D with its own channel weights; among the results the library's equal weights.
        dist, among = fused_matrix(d["mats"], d["scales"], d["weights"]), fused_matrix(d["mats"], d["scales"])
        graph, off = whole_set_graph(among), _score_order(rankings(dist), d["labels"])
        for v in VARIANTS:
            scores[v][name] = np.array([off if c is OFF else _score_order(
                reranked_orders(dist, *c, variant=v, graph=graph, depth=depth, among=among), d["labels"])
                for c in choices])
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
    m = measures(order, labels)
    return (m["NN"] + m["FT"] + m["mAP"]) / 3
