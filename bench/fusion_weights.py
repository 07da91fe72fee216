"""Leave-one-set-out: are the fused method's equal weights beaten by weights chosen on other sets?

    .venv/bin/python bench/fusion_weights.py [--per-class 10] [--poses 9] [--real-poses 9]

The three sets of bench/retrieval.py (descriptors cached there). Per set, every
weight vector of the grid (each channel's weight in WEIGHT_GRID, not all zero)
is scored by leave-one-out retrieval with the library's local scales: the mean
of NN, FT and mAP. For each held-out set, the vector with the best mean score
on the *other two* sets is chosen and reported on the held-out one, next to
equal weights (the default, chosen on no set) and the best single channel.
Then the same for the neighbour rank k of the local scale (LOCAL_SCALE_K,
fixed at 5 in core/search/fusion.py a priori): shown, not chosen; here every σ,
the paths' too, is the exact k-th neighbour's distance from the full matrices
(the library's paths σ takes it among 12 candidates, see core/search/fusion.py).
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from reeb_addon.core.search.fusion import CHANNELS, WEIGHTS, kth_positive  # noqa: E402
from retrieval import fused_matrix, load_sets, measures, rankings  # noqa: E402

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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-class", type=int, default=10)
    ap.add_argument("--poses", type=int, default=9)
    ap.add_argument("--real-poses", type=int, default=9)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "out"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    leave_one_set_out(load_sets(args))


if __name__ == "__main__":
    main()
