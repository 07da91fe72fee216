"""Which channels to trust, per query: the fusion rules scored on every set of bench/sets.py, and the
agreement rule's constants (k, p, ε of core/search/agreement.py) chosen leave-one-set-out.

    .venv/bin/python bench/fusion_rules.py [--sets gen pose real-pose hard-pose mixed] [--out bench/out]

Rules, each a weight per query and channel on the local-scaled channels (core/search/fusion.py):

* ``equal``: the release before (equal weights);
* ``agreement k p ε``: core/search/agreement.py, each query's neighbourhoods among the reference shapes as
  the search finds them (:meth:`FusedTable.reference_rows`: every vector channel exact, the paths exact
  on the entries of smallest bound), on the grid :data:`K_GRID` x :data:`POWER_GRID` x :data:`FLOOR_GRID`;
* ``agreement, per library``: the mean of the library's shapes' agreement weights, the same for every
  query (a per-library rule), and ``per library x per query``, their product;
* ``drop-off p`` (Zheng et al., CVPR 2015, on distances): w_c(q) = (1 − σ_c(q) / median_r d_c(q, r))^p;
* the default agreement rule with the search's default re-ranking (core/search/rerank.py) on top.

Score: the mean of NN, FT and mAP (as bench/weight_grid.py). For each held-out set the agreement
constants are those of best mean score on the *other* sets; its figures there are printed beside the
default's (AGREEMENT_K, AGREEMENT_POWER, AGREEMENT_FLOOR) and the best single channel's.
"""

from __future__ import annotations

import itertools
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from rerank_grid import reranked_orders  # noqa: E402
from sets import fused_matrix, load_sets, measures, rankings, set_arguments, set_parser  # noqa: E402
from reeb_addon.core.parameters import RERANK_ALPHA, RERANK_NEIGHBOURS, RERANK_WEIGHT  # noqa: E402
from reeb_addon.core.search.agreement import (AGREEMENT_FLOOR, AGREEMENT_K, AGREEMENT_POWER,  # noqa: E402
                                               agreement_weights)
from reeb_addon.core.search.fusion import CHANNELS, FusedTable  # noqa: E402

K_GRID = (5, 10, 20)
POWER_GRID = (1.0, 2.0, 4.0)
FLOOR_GRID = (0.05, 0.2)
DEFAULT = (AGREEMENT_K, AGREEMENT_POWER, AGREEMENT_FLOOR)
RERANKED = "agreement (default) + re-ranking (default, on)"


def figures(dist, labels) -> dict:
    m = measures(rankings(dist), labels)
    return {**m, "score": (m["NN"] + m["FT"] + m["mAP"]) / 3}


def reference_rows(descs) -> list:
    """Each shape's {channel: (N,) distances} to the set as the search's weights see them."""
    table = FusedTable.from_descriptors(descs)
    return [table.reference_rows(d)[1] for d in descs]


def agreement_matrix(rows, k, power, floor) -> np.ndarray:
    """(N, C) agreement weights of every query."""
    return np.array([[w[c] for c in CHANNELS] for w in (agreement_weights(r, k, power, floor) for r in rows)])


def drop_off_matrix(mats, scales, power) -> np.ndarray:
    """(N, C) Zheng et al.'s drop-off weights on distances: (1 − σ / median)^p per query (the row's median
    over the other shapes, the whole set's exact distances)."""
    n = len(scales)
    out = np.zeros((n, len(CHANNELS)))
    for j, c in enumerate(CHANNELS):
        d = np.where(np.eye(n, dtype=bool), np.nan, mats[c])
        median = np.nanmedian(np.where(np.isfinite(d), d, np.nan), axis=1)
        out[:, j] = np.clip(1 - scales[:, j] / median, 0, 1) ** power
    return np.nan_to_num(out)


def rule_matrices(data) -> dict:
    """{rule name: (N, C) weights, or None for equal}; ``("agreement", k, p, ε)`` keys for the grid."""
    rows = reference_rows(data["descs"])
    out = {"equal": None}
    for k, p, e in itertools.product(K_GRID, POWER_GRID, FLOOR_GRID):
        out[("agreement", k, p, e)] = agreement_matrix(rows, k, p, e)
    per_query = out[("agreement", *DEFAULT)]
    library = np.broadcast_to(per_query.mean(axis=0), per_query.shape)
    out["agreement, per library"] = np.array(library)
    out["agreement, per library x per query"] = library * per_query
    for p in (1.0, 2.0):
        out[f"drop-off p {p:g}"] = drop_off_matrix(data["mats"], data["scales"], p)
    return out


def scored(sets) -> dict:
    """{set: {rule: figures}}, each single channel as ``"<channel> alone"``, and the default agreement
    rule re-ranked as the search does by default (core/search/rerank.py, its default k, λ, α; the D
    among the results with the library's equal weights) as ``RERANKED``."""
    out = {}
    for name, data in sets.items():
        labels, mats, scales = data["labels"], data["mats"], data["scales"]
        rules = rule_matrices(data)
        out[name] = {rule: figures(fused_matrix(mats, scales, *(() if w is None else (w,))), labels)
                     for rule, w in rules.items()}
        default = (int(RERANK_NEIGHBOURS.default), RERANK_WEIGHT.default, RERANK_ALPHA.default)
        order = reranked_orders(fused_matrix(mats, scales, rules[("agreement", *DEFAULT)]), *default,
                                among=fused_matrix(mats, scales))
        m = measures(order, labels)
        out[name][RERANKED] = {**m, "score": (m["NN"] + m["FT"] + m["mAP"]) / 3}
        for c in CHANNELS:
            out[name][f"{c} alone"] = figures(np.where(np.isfinite(mats[c]), mats[c], np.inf), labels)
    return out


def leave_one_set_out(scores) -> dict:
    """{held-out set: (k, p, ε) of best mean score on the other sets}."""
    grid = [key for key in next(iter(scores.values())) if isinstance(key, tuple)]
    chosen = {}
    for held in scores:
        others = [n for n in scores if n != held]
        train = [np.mean([scores[n][key]["score"] for n in others]) for key in grid]
        chosen[held] = grid[int(np.argmax(train))][1:]
    return chosen


def _fmt(m) -> str:
    return f"{m['NN']:.3f} / {m['FT']:.3f} / {m['mAP']:.3f}"


def main():
    args = set_arguments(set_parser(__doc__))
    sets = load_sets(args)
    scores = scored(sets)
    chosen = leave_one_set_out(scores)
    print("\n**Fusion rules per set** (NN / FT / mAP; the agreement rule with the default k "
          f"{DEFAULT[0]}, p {DEFAULT[1]:g}, ε {DEFAULT[2]:g}, and with k, p, ε chosen on the other sets)\n")
    print("| rule | " + " | ".join(scores) + " |")
    print("|---|" + "---|" * len(scores))
    named = [f"{c} alone" for c in CHANNELS] + ["equal", ("agreement", *DEFAULT), "agreement, per library",
                                                 "agreement, per library x per query", "drop-off p 1",
                                                 "drop-off p 2", RERANKED]
    for rule in named:
        label = "agreement (default)" if isinstance(rule, tuple) else rule
        print(f"| {label} | " + " | ".join(_fmt(scores[n][rule]) for n in scores) + " |")
    print("| agreement, k p ε chosen on the other sets | " +
          " | ".join(_fmt(scores[n][("agreement", *chosen[n])]) for n in scores) + " |")
    print("\n| held-out set | k, p, ε chosen on the others | best single channel (NN / FT) | "
          "chosen rule - best channel (NN, FT) | default rule - best channel (NN, FT) |")
    print("|---|---|---|--:|--:|")
    for n in scores:
        singles = {c: scores[n][f"{c} alone"] for c in CHANNELS}
        nn_best, ft_best = max(m["NN"] for m in singles.values()), max(m["FT"] for m in singles.values())
        top = max(singles, key=lambda c: singles[c]["score"])
        mine, dflt = scores[n][("agreement", *chosen[n])], scores[n][("agreement", *DEFAULT)]
        print(f"| {n} | {chosen[n][0]}, {chosen[n][1]:g}, {chosen[n][2]:g} | {top} {singles[top]['NN']:.3f} / "
              f"{singles[top]['FT']:.3f} | {mine['NN'] - nn_best:+.3f}, {mine['FT'] - ft_best:+.3f} | "
              f"{dflt['NN'] - nn_best:+.3f}, {dflt['FT'] - ft_best:+.3f} |")
    print("\nThe whole grid (score = mean of NN, FT, mAP):\n")
    print("| k | p | ε | " + " | ".join(scores) + " | mean |")
    print("|--:|--:|--:|" + "--:|" * (len(scores) + 1))
    for key in (k for k in next(iter(scores.values())) if isinstance(k, tuple)):
        row = [scores[n][key]["score"] for n in scores]
        print(f"| {key[1]} | {key[2]:g} | {key[3]:g} | " + " | ".join(f"{x:.3f}" for x in row) +
              f" | {np.mean(row):.3f} |")


if __name__ == "__main__":
    main()
