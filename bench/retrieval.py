"""Retrieval quality on the generated sets: the paper's method, the optimal one, the fused one, and
each channel of the fused descriptor alone (SH and D2 are the classic global descriptors).

    .venv-bench/bin/python bench/retrieval.py [--per-class 20] [--poses 9] [--out bench/out]

Two sets (bench/dataset.py): 21 classes of 20 (articulated, topological and
rigid man-made shapes), and pose families (9 characters in 9 poses each).
Every shape queries all others (leave-one-out). Prints nearest neighbour,
first tier, second tier, E-measure (32 retrieved), normalized DCG and mAP per
method and set, in one run, and plots the precision-recall curves of the
21-class set to ``<out>/precision_recall.png``. The Reeb endpoint methods rank
as Section 4.1 says: shapes within 2 endpoints of the query first, then the
rest, each by D; the fused method uses no endpoint index. The SH and D2 rows
are the core's own channels (reeb_addon/core/extrinsic.py), ranked alone.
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
from reeb_addon.core import describe, dissimilarity_matrix  # noqa: E402
from reeb_addon.core.fusion import CHANNELS, FusedTable, combine_rows  # noqa: E402


def rankings(dist: np.ndarray, first=None) -> np.ndarray:
    """(N, N-1) order of the others for each query: by ``first`` (bool, True first) then distance."""
    n = len(dist)
    out = np.empty((n, n - 1), np.int64)
    for i in range(n):
        key2 = dist[i].copy()
        key2[i] = np.inf
        keys = (key2,) if first is None else (key2, ~first[i])
        order = np.lexsort(keys)
        out[i] = order[order != i][: n - 1]
    return out


def measures(order: np.ndarray, labels: np.ndarray):
    n = len(labels)
    rel = labels[order] == labels[:, None]                   # (N, N-1)
    c = rel.sum(axis=1)                                       # relevant per query
    nn = rel[:, 0].mean()
    ft = np.mean([rel[i, : c[i]].sum() / c[i] for i in range(n)])
    st = np.mean([rel[i, : 2 * c[i]].sum() / c[i] for i in range(n)])
    p32 = rel[:, :32].sum(axis=1) / 32
    r32 = rel[:, :32].sum(axis=1) / c
    e = np.mean(np.where(p32 + r32 > 0, 2 * p32 * r32 / np.maximum(p32 + r32, 1e-12), 0))
    disc = np.r_[1.0, 1.0 / np.log2(np.arange(2, n))]
    dcg = (rel * disc).sum(axis=1) / np.array([disc[: k].sum() for k in c])
    hits = np.cumsum(rel, axis=1)
    prec = hits / np.arange(1, n)
    ap = (prec * rel).sum(axis=1) / c
    recall_levels = np.linspace(0.05, 1.0, 20)
    pr = []
    for i in range(n):
        rec = hits[i] / c[i]
        pr.append([prec[i][rec >= r].max() if (rec >= r).any() else 0.0 for r in recall_levels])
    return {"NN": nn, "FT": ft, "ST": st, "E": e, "DCG": dcg.mean(), "mAP": ap.mean()}, (recall_levels,
                                                                                        np.mean(pr, axis=0))


CHANNEL_NAMES = {"paths": "Reeb paths alone", "spectrum": "Laplace-Beltrami spectrum alone",
                 "sh": "SH energy (Kazhdan 2003) alone", "d2": "D2 (Osada 2002) alone"}


def _nan_last(dist):
    """A shape with no information for a channel ranks after every other."""
    return np.where(np.isfinite(dist), dist, np.inf)


def evaluate(shapes):
    """{method: (N, N-1) rankings}, seconds per descriptor, and the labels of one set."""
    labels = np.array([c for c, _, _ in shapes])
    t0 = time.perf_counter()
    descs = [describe(v, t) for _, v, t in shapes]
    seconds = (time.perf_counter() - t0) / len(shapes)
    table = FusedTable.from_descriptors(descs)
    rows = [table.channel_rows(d) for d in descs]
    mats = {c: np.array([r[c] for r in rows]) for c in CHANNELS}
    counts = np.array([d.n_endpoints for d in descs])
    indexed = np.abs(counts[:, None] - counts[None, :]) <= 2
    methods = {
        "RGPD, paper (Alg. 2)": rankings(dissimilarity_matrix(descs, "paper"), indexed),
        "RGPD, optimal": rankings(dissimilarity_matrix(descs, "optimal"), indexed),
        "fused (default)": rankings(_nan_last(combine_rows(mats))),
    }
    for c in CHANNELS:
        methods[CHANNEL_NAMES[c]] = rankings(_nan_last(mats[c]))
    return methods, seconds, labels


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-class", type=int, default=20)
    ap.add_argument("--poses", type=int, default=9)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "out"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    curves = {}
    for set_name, make in (("21 classes", lambda: dataset.make(args.per_class)),
                           ("pose families", lambda: dataset.make_poses(args.poses))):
        t0 = time.perf_counter()
        shapes = make()
        print(f"\n{set_name}: {len(shapes)} shapes in {len(set(c for c, _, _ in shapes))} classes, made in "
              f"{time.perf_counter() - t0:.0f} s; {np.mean([len(t) for _, _, t in shapes]):.0f} faces on average")
        methods, seconds, labels = evaluate(shapes)
        print(f"descriptor (every channel): {seconds:.3f} s/shape")
        print("| method | NN | FT | ST | E | DCG | mAP |")
        print("|---|--:|--:|--:|--:|--:|--:|")
        for name, order in methods.items():
            m, curve = measures(order, labels)
            if set_name == "21 classes":
                curves[name] = curve
            print(f"| {name} | " + " | ".join(f"{m[k]:.3f}" for k in ("NN", "FT", "ST", "E", "DCG", "mAP")) + " |")
        fused = methods["fused (default)"]
        print("nearest-neighbour rate per class (fused): " +
              ", ".join(f"{c} {(labels[fused[labels == c, 0]] == c).mean():.2f}" for c in dict.fromkeys(labels)))
        sys.stdout.flush()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=120)
    for name, (rec, prec) in curves.items():
        ax.plot(rec, prec, marker="o", ms=3, label=name, lw=2.5 if name.startswith("fused") else 1.2)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title("21 generated classes of 20 (leave-one-out)")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    path = os.path.join(args.out, "precision_recall.png")
    fig.savefig(path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
