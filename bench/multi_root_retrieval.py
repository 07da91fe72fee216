"""Retrieval with several roots for the paths field (issue 30 item 3; bench/multi_root.py), brute force.

    .venv/bin/python bench/multi_root_retrieval.py [--sets gen mixed] [--choices 0.1:4:0.1 ...] [--per-class 10]

The library's search cannot take a least-over-hypotheses paths distance without a new index layout, so
this measures it by brute force on whole sets (bench/sets.py's ``gen`` and the hard sets): every shape
described again with its wells recorded (the descriptors are today's, checked to the byte against
their deepest well), the all-pairs channel distances as bench/retrieval.py computes them, and then the
same rankings twice: with today's paths matrix and with the least paths distance over the pairs of the
two shapes' profile sets (δ:H:separation, each choice of ``--choices``). Everything else is the same
code and the same numbers: the library's local scales and each query's agreement weights are those of
the one-root table (a real implementation would take them from the new paths distances too). Prints
NN / FT / ST / mAP for the paths channel alone, the fused default (local scales, agreement weights) and
the fused default re-ranked (core/search/rerank.py, default k, λ, α), one root and several (with
``--own-scales`` also with the paths' local scales and the agreement weights taken again, by one rule
both ways, from each way's own full rows), the wells
per shape (mean, largest), and the time of the all-pairs paths distances each way (the same code: one
root is one set per shape).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import dataset  # noqa: E402
import hard_sets  # noqa: E402
import multi_root  # noqa: E402
import rerank_grid  # noqa: E402
from sets import channel_matrices, fused_matrix, measures, query_weights, rankings  # noqa: E402
from reeb_addon.core import describe  # noqa: E402
from reeb_addon.core.parameters import RERANK_ALPHA, RERANK_NEIGHBOURS, RERANK_WEIGHT  # noqa: E402
from reeb_addon.core.search.fusion import FusedTable  # noqa: E402


def _choice(text: str) -> tuple:
    d, h, s = text.split(":")
    return float(d), int(h), float(s)


def described_with_wells(shapes, chosen):
    """([descriptor], [Wells]) of ``shapes``, the wells for the depths / counts / separations of ``chosen``."""
    depths = tuple(sorted({d for d, _, _ in chosen}))
    separations = tuple(sorted({s for _, _, s in chosen}))
    saved = multi_root.DEPTHS, multi_root.SEPARATIONS, multi_root.MOST_WELLS
    multi_root.DEPTHS, multi_root.SEPARATIONS = depths, separations
    multi_root.MOST_WELLS = max(h for _, h, _ in chosen)
    try:
        descs, wells = [], []
        for _, v, t in shapes:
            with multi_root.capturing() as found:
                descs.append(describe(v, t))
            wells.append(found[-1])
        return descs, wells
    finally:
        multi_root.DEPTHS, multi_root.SEPARATIONS, multi_root.MOST_WELLS = saved


def least_paths_matrix(descs, wells, choice) -> np.ndarray:
    """(N, N) the least paths distance over the pairs of profile sets (a shape with fewer sets than the
    most repeats its first: the least is unchanged; a shape whose wells are None has today's one)."""
    sets = [w.sets(*choice) if w is not None else [d.channels.profiles] for d, w in zip(descs, wells)]
    most = max(len(s) for s in sets)
    tables = [FusedTable.from_descriptors([multi_root.with_profiles(d, s[i] if i < len(s) else s[0])
                                           for d, s in zip(descs, sets)]) for i in range(most)]
    everyone = np.arange(len(descs))
    out = np.full((len(descs), len(descs)), np.inf)
    for q, (d, s) in enumerate(zip(descs, sets)):
        for profiles in s:
            query = tables[0]._query(multi_root.with_profiles(d, profiles))
            for table in tables:
                out[q] = np.minimum(out[q], table._path_distances(query, everyone))
    return out


def own_scales_and_weights(mats, scales, weights):
    """(scales, weights) with the paths' local scale and every query's agreement weights taken again from
    the full rows of ``mats`` (the k-th positive paths distance, floored as the library floors it; the
    agreement of every channel's k nearest among all shapes), the same rule for one root and several."""
    from reeb_addon.core.search.agreement import agreement_weights
    from reeb_addon.core.search.fusion import _FLOORS, CHANNELS, PAIR_SCALES, WEIGHTS, kth_positive_rows

    out = scales.copy()
    paths = kth_positive_rows(mats["paths"])
    j = CHANNELS.index("paths")
    out[:, j] = np.where(np.isnan(paths), PAIR_SCALES["paths"], np.maximum(paths, _FLOORS["paths"]))
    agree = [agreement_weights({c: mats[c][q] for c in CHANNELS}) for q in range(len(scales))]
    return out, np.array([[WEIGHTS[c] * a[c] for c in CHANNELS] for a in agree])


def _rows(mats, scales, weights, labels) -> dict:
    fused = fused_matrix(mats, scales, weights)
    default = (int(RERANK_NEIGHBOURS.default), RERANK_WEIGHT.default, RERANK_ALPHA.default)
    orders = {"paths alone": rankings(np.where(np.isfinite(mats["paths"]), mats["paths"], np.inf)),
              "fused default": rankings(fused),
              "fused default, re-ranked": rerank_grid.reranked_orders(fused, *default,
                                                                      among=fused_matrix(mats, scales))}
    return {name: measures(order, labels) for name, order in orders.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sets", nargs="+", default=["gen", "mixed"], choices=["gen", "hard-pose", "mixed"])
    ap.add_argument("--choices", nargs="+", type=_choice, default=[(0.1, 4, 0.1)],
                    help="δ:H:separation (default: 0.1:4:0.1, chosen on the storage bench's choice set)")
    ap.add_argument("--per-class", type=int, default=10)
    ap.add_argument("--own-scales", action="store_true",
                    help="also rank with the paths' local scales and the agreement weights taken again from each "
                         "way's own full rows (the same rule both ways)")
    args = ap.parse_args()
    makers = {"gen": lambda: dataset.make(args.per_class), "hard-pose": hard_sets.make_pose_only,
              "mixed": hard_sets.make_mixed}
    for name in args.sets:
        shapes = makers[name]()
        labels = np.array([c for c, _, _ in shapes])
        t0 = time.perf_counter()
        descs, wells = described_with_wells(shapes, args.choices)
        print(f"\n**{name}**: {len(labels)} shapes in {len(set(labels))} classes (described in "
              f"{time.perf_counter() - t0:.0f} s)\n", flush=True)
        mats, scales = channel_matrices(descs)
        weights = query_weights(descs)
        print("| roots | method | NN | FT | ST | mAP |\n|---|---|--:|--:|--:|--:|")
        seconds = {}
        for label, choice in [("one (today)", None)] + [(f"δ {c[0]}, H {c[1]}, sep {c[2]}", c) for c in args.choices]:
            t0 = time.perf_counter()
            least = least_paths_matrix(descs, [None] * len(descs) if choice is None else wells, choice)
            seconds[label] = time.perf_counter() - t0
            if choice is None:   # the same code with one set per shape is the table's own paths matrix
                assert np.array_equal(least, mats["paths"]), "one root differs from the table's paths"
            m = mats if choice is None else dict(mats, paths=least)
            for method, r in _rows(m, scales, weights, labels).items():
                print(f"| {label} | {method} | " + " | ".join(f"{r[k]:.3f}" for k in ("NN", "FT", "ST", "mAP")) + " |")
            if args.own_scales:
                for method, r in _rows(m, *own_scales_and_weights(m, scales, weights), labels).items():
                    print(f"| {label} | {method}, scales and weights from its own rows | " +
                          " | ".join(f"{r[k]:.3f}" for k in ("NN", "FT", "ST", "mAP")) + " |")
            if choice is not None:
                counts = np.array([1 if w is None else w.count(*choice) for w in wells])
                print(f"| {label} | wells per shape | mean {counts.mean():.2f} | largest {counts.max()} | "
                      f"one well: {(counts == 1).mean():.0%} | |", flush=True)
        print("\nall-pairs paths distances, same code: " + ", ".join(f"{k} {1000 * v:.0f} ms" for k, v in seconds.items()))


if __name__ == "__main__":
    main()
