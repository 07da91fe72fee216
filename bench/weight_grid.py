"""The fused method's weights scored on the sets of bench/sets.py: every weight vector of WEIGHT_GRID, the
choice for each set made on the other two, and the local scale's neighbour rank k; see
bench/fusion_weights.py, which prints it, and bench/retrieval.py, which reports the choice."""

from __future__ import annotations

import itertools
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from sets import fused_matrix, measures, rankings  # noqa: E402
from reeb_addon.core.search.fusion import CHANNELS, WEIGHTS, kth_positive  # noqa: E402

WEIGHT_GRID = (0.0, 1.0, 2.0)


def score(dist, labels) -> float:
    m = measures(rankings(dist), labels)
    return (m["NN"] + m["FT"] + m["mAP"]) / 3


def grid_scores(sets) -> tuple[list, dict]:
    """The grid's weight vectors, and {set: (V,) score of each}."""
    grid = [w for w in itertools.product(WEIGHT_GRID, repeat=len(CHANNELS)) if any(w)]
    scores = {name: np.array([score(fused_matrix(d["mats"], d["scales"], dict(zip(CHANNELS, w))), d["labels"])
                              for w in grid]) for name, d in sets.items()}
    return grid, scores


def leave_one_set_out(sets) -> dict:
    """{held-out set: weights chosen on the others}; prints the table."""
    grid, scores = grid_scores(sets)
    equal = grid.index(tuple(WEIGHTS[c] for c in CHANNELS))
    print("\n**Leave one set out** (score: mean of NN, FT, mAP; weights on the grid "
          f"{WEIGHT_GRID} per channel, order {', '.join(CHANNELS)})\n")
    print("| held-out set | weights chosen on the others | their score there | held-out score, chosen | "
          "held-out score, equal weights | best single channel there |")
    print("|---|---|--:|--:|--:|---|")
    chosen = {}
    for held in sets:
        others = [n for n in sets if n != held]
        train = np.mean([scores[n] for n in others], axis=0)
        best = int(np.argmax(train))
        chosen[held] = dict(zip(CHANNELS, grid[best]))
        singles = {c: scores[held][grid.index(tuple(float(x == c) for x in CHANNELS))] for c in CHANNELS}
        top = max(singles, key=singles.get)
        print(f"| {held} | {grid[best]} | {train[best]:.3f} | {scores[held][best]:.3f} | "
              f"{scores[held][equal]:.3f} | {top} {singles[top]:.3f} |")
    print("\nEqual weights, score per set for the neighbour rank k of the local scale (k = 5 is the default):\n")
    print("| k | " + " | ".join(sets) + " |")
    print("|--:|" + "--:|" * len(sets))
    for k in (3, 5, 10):
        row = []
        for d in sets.values():
            scales = np.array([[kth_positive(d["mats"][c][i], k) for c in CHANNELS] for i in range(len(d["labels"]))])
            row.append(score(fused_matrix(d["mats"], scales), d["labels"]))
        print(f"| {k} | " + " | ".join(f"{x:.3f}" for x in row) + " |")
    return chosen
