"""Retrieval quality on the generated 12-class set: the paper's method, the optimal one, D2 and SH.

    .venv-bench/bin/python bench/retrieval.py [--per-class 20] [--out bench/out]

Every shape queries all others (leave-one-out). Prints nearest neighbour,
first tier, second tier, E-measure (32 retrieved), normalized DCG and mAP per
method, and plots the precision-recall curves to ``<out>/precision_recall.png``.
The Reeb methods rank as Section 4.1 says: shapes within 2 endpoints of the
query first, then the rest, each by D.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import baselines  # noqa: E402
import dataset  # noqa: E402
from reeb_addon.core import describe, dissimilarity_matrix  # noqa: E402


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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-class", type=int, default=20)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "out"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    shapes = dataset.make(args.per_class)
    labels = np.array([c for c, _, _ in shapes])
    print(f"{len(shapes)} shapes in {len(set(labels))} classes, made in {time.perf_counter() - t0:.0f} s; "
          f"{np.mean([len(t) for _, _, t in shapes]):.0f} faces on average")
    rng = np.random.default_rng(1)
    t0 = time.perf_counter()
    descs = [describe(v, t) for _, v, t in shapes]
    t_reeb = time.perf_counter() - t0
    t0 = time.perf_counter()
    d2 = np.array([baselines.d2(v, t, rng) for _, v, t in shapes])
    t_d2 = time.perf_counter() - t0
    t0 = time.perf_counter()
    sh = np.array([baselines.spherical_harmonic(v, t, rng) for _, v, t in shapes])
    t_sh = time.perf_counter() - t0
    counts = np.array([d.n_endpoints for d in descs])
    indexed = np.abs(counts[:, None] - counts[None, :]) <= 2
    methods = {
        "RGPD, paper (Alg. 2)": rankings(dissimilarity_matrix(descs, "paper"), indexed),
        "RGPD, optimal": rankings(dissimilarity_matrix(descs, "optimal"), indexed),
        "D2 (Osada 2002)": rankings(np.abs(d2[:, None] - d2[None]).sum(axis=2)),
        "SH (Kazhdan 2003)": rankings(np.linalg.norm(sh[:, None] - sh[None], axis=2)),
    }
    times = {"RGPD, paper (Alg. 2)": t_reeb, "RGPD, optimal": t_reeb, "D2 (Osada 2002)": t_d2,
             "SH (Kazhdan 2003)": t_sh}
    print("| method | NN | FT | ST | E | DCG | mAP | descriptor s/shape |")
    print("|---|--:|--:|--:|--:|--:|--:|--:|")
    curves = {}
    for name, order in methods.items():
        m, curve = measures(order, labels)
        curves[name] = curve
        print(f"| {name} | " + " | ".join(f"{m[k]:.3f}" for k in ("NN", "FT", "ST", "E", "DCG", "mAP"))
              + f" | {times[name] / len(shapes):.3f} |")
    per_class = {}
    m_opt = methods["RGPD, optimal"]
    for c in dict.fromkeys(labels):
        sel = labels == c
        per_class[c] = (labels[m_opt[sel, 0]] == c).mean()
    print("nearest-neighbour rate per class (optimal): " +
          ", ".join(f"{c} {v:.2f}" for c, v in per_class.items()))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=120)
    for name, (rec, prec) in curves.items():
        ax.plot(rec, prec, marker="o", ms=3, label=name)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(f"{len(shapes)} generated shapes, {len(set(labels))} classes (leave-one-out)")
    ax.legend(loc="lower left")
    fig.tight_layout()
    path = os.path.join(args.out, "precision_recall.png")
    fig.savefig(path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
