"""Retrieval quality on five sets: the paper's method, the optimal one, the fused one (each query's
agreement weights, and the equal weights before), each channel of the fused descriptor alone, and the
fused one with fixed weights chosen on the other sets.

    .venv/bin/python bench/retrieval.py [--per-class 10] [--poses 9] [--real-poses 9] [--sets ...] [--out bench/out]

Sets: ``gen`` (bench/dataset.py ``make``: 21 generated classes, articulated,
topological and rigid man-made), ``pose`` (bench/dataset.py ``make_poses``: 9
generated characters in 9 poses each) and ``real-pose`` (bench/real_poses.py:
the real CGAL meshes, each re-posed along its own Reeb skeleton), and the two that are not saturated,
``hard-pose`` and ``mixed`` (bench/hard_sets.py: several subjects per class, strong poses, LODs and
noise). Every shape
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

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import rerank_grid  # noqa: E402
import weight_grid  # noqa: E402
from sets import fused_matrix, load_sets, measures, rankings, set_arguments, set_parser  # noqa: E402
from reeb_addon.core import dissimilarity_matrix  # noqa: E402
from reeb_addon.core.search.fusion import CHANNELS, combine_rows  # noqa: E402

CHANNEL_NAMES = {"paths": "Reeb paths alone", "spectrum": "Laplace-Beltrami spectrum alone",
                 "sh": "SH energy (Kazhdan 2003) alone", "d2": "D2 (Osada 2002) alone",
                 "hks": "heat-kernel signatures alone"}
# The release before: fixed per-channel scales and weights fitted on gen and pose (no hks).
PREVIOUS_SCALES = {"paths": 4.998, "spectrum": 0.2585, "sh": 0.691, "d2": 0.2637, "hks": 1.0}
PREVIOUS_WEIGHTS = {"paths": 0.5, "spectrum": 2.0, "sh": 3.0, "d2": 0.5, "hks": 0.0}


def _nan_last(dist):
    return np.where(np.isfinite(dist), dist, np.inf)


def methods_of(data, cross_weights, rerank_choice=None):
    descs, mats, scales, weights = data["descs"], data["mats"], data["scales"], data["weights"]
    counts = np.array([d.n_endpoints for d in descs])
    indexed = np.abs(counts[:, None] - counts[None, :]) <= 2
    out = {
        "RGPD, paper (Alg. 2)": rankings(dissimilarity_matrix(descs, "paper"), indexed),
        "RGPD, optimal": rankings(dissimilarity_matrix(descs, "optimal"), indexed),
        "fused (default: local scales, each query's agreement weights)": rankings(fused_matrix(mats, scales, weights)),
        "fused, before (local scales, equal weights)": rankings(fused_matrix(mats, scales)),
        "fused, weights from the other sets": rankings(fused_matrix(mats, scales, cross_weights)),
        "fused, previous (fitted scales and weights)":
            rankings(_nan_last(combine_rows(mats, PREVIOUS_SCALES, PREVIOUS_WEIGHTS))),
    }
    out.update(rerank_rows(fused_matrix(mats, scales, weights), rerank_choice, fused_matrix(mats, scales)))
    for c in CHANNELS:
        out[CHANNEL_NAMES[c]] = rankings(_nan_last(mats[c]))
    return out


def rerank_rows(dist, choice, among=None) -> dict:
    """The fused default re-ranked by the graph of each query's results (core/search/rerank.py): with the
    default k, λ, α, and with those chosen on the other sets (bench/rerank_sets.py); ``among``: the D
    between results (the library's fixed weights)."""
    from reeb_addon.core.parameters import RERANK_ALPHA, RERANK_NEIGHBOURS, RERANK_WEIGHT

    default = (int(RERANK_NEIGHBOURS.default), RERANK_WEIGHT.default, RERANK_ALPHA.default)
    out = {"fused + re-ranking (k {}, λ {}, α {})".format(*default):
           rerank_grid.reranked_orders(dist, *default, among=among)}
    out["fused + re-ranking, chosen on the other sets"] = rankings(dist) if choice is None else \
        rerank_grid.reranked_orders(dist, *choice, among=among)         # None: the other sets chose it off
    return out


def main():
    args = set_arguments(set_parser(__doc__))
    sets = load_sets(args)
    chosen = weight_grid.leave_one_set_out(sets)
    rerank_chosen = rerank_grid.leave_one_set_out(sets)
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
