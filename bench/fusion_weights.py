"""How the fused method's scales and weights were chosen (reeb_addon/core/fusion.py).

    .venv-bench/bin/python bench/fusion_weights.py [--per-class 20] [--poses 9]

1. Both generated sets of bench/dataset.py are described (every channel).
2. Per channel, the distance matrix over each set; the channel's typical value
   τ_c is the median of its off-diagonal distances on the 21-class set.
3. Leave-one-out retrieval (every shape queries all others) for every weight
   vector on a grid (each weight in WEIGHT_GRID, not all zero); the score of a
   vector is the mean of NN, FT and mAP over both sets. Prints the best
   vectors, the per-channel scores and the chosen one. The chosen weights are
   the best vector rounded to the grid; nothing is tuned per query.

The distance matrices are cached in ``<out>/fusion_channels.npz`` (plain
arrays, read back with ``allow_pickle=False``); ``--fresh`` recomputes them.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import dataset  # noqa: E402
from reeb_addon.core import describe  # noqa: E402
from reeb_addon.core.fusion import CHANNELS, FusedTable, combine_rows  # noqa: E402
from retrieval import measures, rankings  # noqa: E402

WEIGHT_GRID = (0.0, 0.5, 1.0, 2.0, 3.0)


def channel_matrices(shapes):
    descs = [describe(v, t) for _, v, t in shapes]
    table = FusedTable.from_descriptors(descs)
    rows = [table.channel_rows(d) for d in descs]
    return {c: np.array([r[c] for r in rows]) for c in CHANNELS}


def load_or_make(path, fresh, per_class, poses):
    if os.path.exists(path) and not fresh:
        data = np.load(path, allow_pickle=False)
        return {k: data[k] for k in data.files}
    out = {}
    for name, shapes in (("gen", dataset.make(per_class)), ("pose", dataset.make_poses(poses))):
        t0 = time.perf_counter()
        mats = channel_matrices(shapes)
        print(f"{name}: {len(shapes)} shapes described and compared in {time.perf_counter() - t0:.0f} s")
        for c, m in mats.items():
            out[f"{name}_{c}"] = m
        out[f"{name}_labels"] = np.array([c for c, _, _ in shapes])
    np.savez(path, **out)
    return out


def score(dist, labels):
    m, _ = measures(rankings(dist), labels)
    return m


def fused(mats, prefix, weights, typical):
    d = combine_rows({c: mats[f"{prefix}_{c}"] for c in CHANNELS}, weights, typical)
    return np.where(np.isfinite(d), d, np.inf)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-class", type=int, default=20)
    ap.add_argument("--poses", type=int, default=9)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "out"))
    ap.add_argument("--fresh", action="store_true")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    mats = load_or_make(os.path.join(args.out, "fusion_channels.npz"), args.fresh, args.per_class, args.poses)
    n = len(mats["gen_labels"])
    off = ~np.eye(n, dtype=bool)
    typical = {c: float(np.nanmedian(mats[f"gen_{c}"][off])) for c in CHANNELS}
    print("typical values (median off-diagonal distance, 21-class set):",
          ", ".join(f"{c} {v:.4g}" for c, v in typical.items()))
    sets = (("gen", mats["gen_labels"]), ("pose", mats["pose_labels"]))
    print("| channel alone | set | NN | FT | ST | mAP |")
    print("|---|---|--:|--:|--:|--:|")
    for c in CHANNELS:
        w = {x: float(x == c) for x in CHANNELS}
        for name, labels in sets:
            m = score(fused(mats, name, w, typical), labels)
            print(f"| {c} | {name} | {m['NN']:.3f} | {m['FT']:.3f} | {m['ST']:.3f} | {m['mAP']:.3f} |")
    results = []
    for combo in itertools.product(WEIGHT_GRID, repeat=len(CHANNELS)):
        if not any(combo):
            continue
        w = dict(zip(CHANNELS, combo))
        per_set = [score(fused(mats, name, w, typical), labels) for name, labels in sets]
        objective = np.mean([(m["NN"] + m["FT"] + m["mAP"]) / 3 for m in per_set])
        results.append((objective, combo, per_set))
    results.sort(key=lambda r: -r[0])
    print("best weight vectors (paths, spectrum, sh, d2): objective; gen NN/FT/mAP; pose NN/FT/mAP")
    for objective, combo, per_set in results[:10]:
        print(f"  {combo}: {objective:.4f}; " + "; ".join(
            f"{m['NN']:.3f}/{m['FT']:.3f}/{m['mAP']:.3f}" for m in per_set))
    print("chosen:", dict(zip(CHANNELS, results[0][1])))


if __name__ == "__main__":
    main()
