"""Retrieval quality on three sets: the paper's method, the optimal one, the fused one, each channel of
the fused descriptor alone, and the fused one with weights chosen on the other sets.

    .venv/bin/python bench/retrieval.py [--per-class 10] [--poses 9] [--real-poses 9] [--out bench/out]

Sets: ``gen`` (bench/dataset.py ``make``: 21 generated classes, articulated,
topological and rigid man-made), ``pose`` (bench/dataset.py ``make_poses``: 9
generated characters in 9 poses each) and ``real-pose`` (bench/real_poses.py:
the real CGAL meshes, each re-posed along its own Reeb skeleton). Every shape
queries all others (leave-one-out); the library's local scales (core/search/fusion.py)
are those of the whole set. Prints nearest neighbour, first tier, second
tier, E-measure (32 retrieved), normalized DCG and mAP per method and set, in
one run. The Reeb endpoint methods rank as Section 4.1 says: shapes within 2
endpoints of the query first, then the rest, each by D; the fused method uses
no endpoint index. "fused, weights from the other sets" takes, for each set,
the weight vector that bench/fusion_weights.py chooses on the *other* two (no
constant chosen on the set it is reported on). "fused, previous" is the
release before this one: fixed scales and weights fitted on ``gen`` and
``pose``, without the heat-kernel channel. "fused + re-ranking" re-orders each
query's best 40 by diffusion on the neighbour graph of those 40
(core/search/rerank.py, bench/rerank_sets.py), with the default k, λ, α and with those
bench/rerank_sets.py chooses on the other two sets.

Descriptors are cached in ``<out>/descriptors-<set>-<code>.npz`` (the binary
form of each, read back with ``allow_pickle=False``; ``<code>`` is a hash of
the core's descriptor modules, so a change re-describes). With matplotlib the
precision-recall curves of every set go to ``<out>/precision_recall.png``.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import dataset  # noqa: E402
import real_poses  # noqa: E402
from reeb_addon.core import ShapeDescriptor, describe, dissimilarity_matrix  # noqa: E402
from reeb_addon.core.search.fusion import CHANNELS, WEIGHTS, FusedTable, combine_rows  # noqa: E402

CHANNEL_NAMES = {"paths": "Reeb paths alone", "spectrum": "Laplace-Beltrami spectrum alone",
                 "sh": "SH energy (Kazhdan 2003) alone", "d2": "D2 (Osada 2002) alone",
                 "hks": "heat-kernel signatures alone"}
# The release before: fixed per-channel scales and weights fitted on gen and pose (no hks).
PREVIOUS_SCALES = {"paths": 4.998, "spectrum": 0.2585, "sh": 0.691, "d2": 0.2637, "hks": 1.0}
PREVIOUS_WEIGHTS = {"paths": 0.5, "spectrum": 2.0, "sh": 3.0, "d2": 0.5, "hks": 0.0}
# What makes a descriptor: the core's first two rooms and the parameters (core/search only compares them).
_CODE = ("skeleton", "descriptors")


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


def measures(order: np.ndarray, labels: np.ndarray, curve: bool = False):
    n = len(labels)
    rel = labels[order] == labels[:, None]                   # (N, N-1)
    c = rel.sum(axis=1)                                       # relevant per query
    nn = rel[:, 0].mean()
    ranks = np.arange(n - 1)
    ft = np.mean((rel & (ranks[None] < c[:, None])).sum(axis=1) / c)
    st = np.mean((rel & (ranks[None] < 2 * c[:, None])).sum(axis=1) / c)
    p32 = rel[:, :32].sum(axis=1) / 32
    r32 = rel[:, :32].sum(axis=1) / c
    e = np.mean(np.where(p32 + r32 > 0, 2 * p32 * r32 / np.maximum(p32 + r32, 1e-12), 0))
    disc = np.r_[1.0, 1.0 / np.log2(np.arange(2, n))]
    ideal = np.cumsum(disc)[c - 1]
    dcg = (rel * disc).sum(axis=1) / ideal
    hits = np.cumsum(rel, axis=1)
    prec = hits / np.arange(1, n)
    ap = (prec * rel).sum(axis=1) / c
    out = {"NN": nn, "FT": ft, "ST": st, "E": e, "DCG": dcg.mean(), "mAP": ap.mean()}
    if not curve:
        return out
    recall_levels = np.linspace(0.05, 1.0, 20)
    rec = hits / c[:, None]
    pr = [np.where(rec >= r, prec, 0).max(axis=1).mean() for r in recall_levels]
    return out, (recall_levels, np.array(pr))


def _code_hash() -> str:
    core = os.path.join(os.path.dirname(__file__), "..", "reeb_addon", "core")
    h = hashlib.blake2b(digest_size=6)
    paths = [os.path.join(core, "parameters.py")]
    for room in _CODE:
        paths += sorted(os.path.join(core, room, f) for f in os.listdir(os.path.join(core, room)) if f.endswith(".py"))
    for path in paths:
        with open(path, "rb") as fh:
            h.update(fh.read())
    return h.hexdigest()


def descriptors(set_name: str, make, out_dir: str):
    """(labels (N,), [ShapeDescriptor]) of one set, from the cache when the core's code is the same."""
    path = os.path.join(out_dir, f"descriptors-{set_name}-{_code_hash()}.npz")
    if os.path.exists(path):
        data = np.load(path, allow_pickle=False)
        n = len(data["labels"])
        return data["labels"], [ShapeDescriptor.from_bytes(data[f"d{i}"].tobytes()) for i in range(n)]
    t0 = time.perf_counter()
    shapes = make()
    t1 = time.perf_counter()
    descs = [describe(v, t) for _, v, t in shapes]
    labels = np.array([c for c, _, _ in shapes])
    print(f"{set_name}: {len(shapes)} shapes made in {t1 - t0:.0f} s, described in {time.perf_counter() - t1:.0f} s "
          f"({(time.perf_counter() - t1) / len(shapes):.3f} s/shape; "
          f"{np.mean([len(t) for _, _, t in shapes]):.0f} faces on average)", file=sys.stderr)
    np.savez(path, labels=labels, **{f"d{i}": np.frombuffer(d.to_bytes(), np.uint8) for i, d in enumerate(descs)})
    return labels, descs


def channel_matrices(descs):
    """({channel: (N, N) distances}, (N, C) local scales of the whole set) as the search computes them."""
    table = FusedTable.from_descriptors(descs)
    rows = [table.channel_rows(d) for d in descs]
    return {c: np.array([r[c] for r in rows]) for c in CHANNELS}, table.scales


def fused_matrix(mats, scales, weights=WEIGHTS):
    """(N, N) fused D with the library's local scales (σ_i σ_j)^½; NaN (no channel left) ranks last."""
    pair = {c: np.sqrt(np.outer(scales[:, j], scales[:, j])) for j, c in enumerate(CHANNELS)}
    d = combine_rows(mats, pair, weights)
    return np.where(np.isfinite(d), d, np.inf)


def _nan_last(dist):
    return np.where(np.isfinite(dist), dist, np.inf)


SETS = ("gen", "pose", "real-pose")


def load_sets(args):
    makers = {"gen": lambda: dataset.make(args.per_class), "pose": lambda: dataset.make_poses(args.poses),
              "real-pose": lambda: real_poses.make(args.real_poses)}
    out = {}
    for name in SETS:
        labels, descs = descriptors(f"{name}-{args.per_class}-{args.poses}-{args.real_poses}", makers[name], args.out)
        mats, scales = channel_matrices(descs)
        out[name] = dict(labels=labels, descs=descs, mats=mats, scales=scales)
    return out


def methods_of(data, cross_weights, rerank_choice=None):
    descs, mats, scales = data["descs"], data["mats"], data["scales"]
    counts = np.array([d.n_endpoints for d in descs])
    indexed = np.abs(counts[:, None] - counts[None, :]) <= 2
    out = {
        "RGPD, paper (Alg. 2)": rankings(dissimilarity_matrix(descs, "paper"), indexed),
        "RGPD, optimal": rankings(dissimilarity_matrix(descs, "optimal"), indexed),
        "fused (default: local scales, equal weights)": rankings(fused_matrix(mats, scales)),
        "fused, weights from the other sets": rankings(fused_matrix(mats, scales, cross_weights)),
        "fused, previous (fitted scales and weights)":
            rankings(_nan_last(combine_rows(mats, PREVIOUS_SCALES, PREVIOUS_WEIGHTS))),
    }
    out.update(rerank_rows(fused_matrix(mats, scales), rerank_choice))
    for c in CHANNELS:
        out[CHANNEL_NAMES[c]] = rankings(_nan_last(mats[c]))
    return out


def rerank_rows(dist, choice) -> dict:
    """The fused default re-ranked by the graph of each query's results (core/search/rerank.py): with the
    default k, λ, α, and with those chosen on the other sets (bench/rerank_sets.py)."""
    from rerank_sets import reranked_orders

    from reeb_addon.core.parameters import RERANK_ALPHA, RERANK_NEIGHBOURS, RERANK_WEIGHT

    default = (int(RERANK_NEIGHBOURS.default), RERANK_WEIGHT.default, RERANK_ALPHA.default)
    out = {"fused + re-ranking (k {}, λ {}, α {})".format(*default): reranked_orders(dist, *default)}
    out["fused + re-ranking, chosen on the other sets"] = rankings(dist) if choice is None else \
        reranked_orders(dist, *choice)                          # None: the other sets chose it off
    return out


def set_arguments(description: str):
    """The command line of the benches on these sets (the sets' sizes, the cache folder), parsed."""
    ap = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-class", type=int, default=10)
    ap.add_argument("--poses", type=int, default=9)
    ap.add_argument("--real-poses", type=int, default=9)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "out"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    return args


def main():
    import fusion_weights
    import rerank_sets

    args = set_arguments(__doc__)
    sets = load_sets(args)
    chosen = fusion_weights.leave_one_set_out(sets)
    rerank_chosen = rerank_sets.leave_one_set_out(sets)
    curves = {}
    for name, data in sets.items():
        labels = data["labels"]
        print(f"\n**{name}**: {len(labels)} shapes in {len(set(labels))} classes\n")
        print("| method | NN | FT | ST | E | DCG | mAP |")
        print("|---|--:|--:|--:|--:|--:|--:|")
        for method, order in methods_of(data, chosen[name], rerank_chosen[name]).items():
            m, curve = measures(order, labels, curve=True)
            curves[(name, method)] = curve
            print(f"| {method} | " + " | ".join(f"{m[k]:.3f}" for k in ("NN", "FT", "ST", "E", "DCG", "mAP")) + " |")
        sys.stdout.flush()
    _plot(curves, sets, args.out)


def _plot(curves, sets, out_dir):
    try:
        import matplotlib
    except ImportError:
        print("(no matplotlib here: no precision-recall picture)", file=sys.stderr)
        return
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(sets), figsize=(5.2 * len(sets), 4.6), dpi=110)
    for ax, name in zip(np.atleast_1d(axes), sets):
        for (set_name, method), (rec, prec) in curves.items():
            if set_name == name and "other sets" not in method:
                ax.plot(rec, prec, marker="o", ms=2, label=method, lw=2.5 if method.startswith("fused (") else 1.0)
        ax.set(xlabel="recall", ylabel="precision", xlim=(0, 1), ylim=(0, 1.02), title=name)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(loc="lower left", fontsize=6)
    fig.tight_layout()
    path = os.path.join(out_dir, "precision_recall.png")
    fig.savefig(path)
    print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
