"""The retrieval sets the benches share (``gen``, ``pose``, ``real-pose``, see bench/retrieval.py; and the two
that are not saturated, ``hard-pose`` and ``mixed``, see bench/hard_sets.py),
their descriptors cached in ``<out>/descriptors-<set>-<code>.npz``, their channel matrices and fused D
with the library's local scales, and the measures of a leave-one-out ranking.

Used by bench/retrieval.py, bench/fusion_weights.py, bench/rerank_sets.py and bench/paths_field.py;
imports no bench.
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
import hard_sets  # noqa: E402
import real_poses  # noqa: E402
from reeb_addon.core import ShapeDescriptor, describe  # noqa: E402
from reeb_addon.core.search.fusion import CHANNELS, WEIGHTS, FusedTable, combine_rows  # noqa: E402

# What makes a descriptor: the core's first two rooms and the parameters (core/search only compares them).
_CODE = ("skeleton", "descriptors")
SETS = ("gen", "pose", "real-pose", "hard-pose", "mixed")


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


def query_weights(descs) -> np.ndarray:
    """(N, C) each shape's channel weights as a query of the whole set (core/search/agreement.py, as the
    search computes them)."""
    table = FusedTable.from_descriptors(descs)
    return np.array([[w[c] for c in CHANNELS] for w in map(table.query_weights, descs)])


def fused_matrix(mats, scales, weights=WEIGHTS):
    """(N, N) fused D with the library's local scales (σ_i σ_j)^½; NaN (no channel left) ranks last.
    ``weights``: {channel: weight}, or an (N, C) array of each query's (row's) weights."""
    pair = {c: np.sqrt(np.outer(scales[:, j], scales[:, j])) for j, c in enumerate(CHANNELS)}
    if isinstance(weights, np.ndarray):
        weights = {c: weights[:, j:j + 1] for j, c in enumerate(CHANNELS)}
    d = combine_rows(mats, pair, weights)
    return np.where(np.isfinite(d), d, np.inf)


def load_sets(args):
    makers = {"gen": lambda: dataset.make(args.per_class), "pose": lambda: dataset.make_poses(args.poses),
              "real-pose": lambda: real_poses.make(args.real_poses),
              "hard-pose": hard_sets.make_pose_only, "mixed": hard_sets.make_mixed}
    from paths_field import centre_variant     # paths_field imports this module

    out = {}
    centre = "" if args.centre == "default" else "-centre-" + args.centre.replace(":", "_")
    for name in args.sets:
        sizes = f"{args.per_class}-{args.poses}-{args.real_poses}" if name in SETS[:3] else \
            f"{hard_sets.POSE_MEMBERS}-{hard_sets.MIXED_MEMBERS}"
        with centre_variant(args.centre):
            labels, descs = descriptors(f"{name}-{sizes}{centre}", makers[name], args.out)
        mats, scales = channel_matrices(descs)
        out[name] = dict(labels=labels, descs=descs, mats=mats, scales=scales, weights=query_weights(descs))
    return out


def set_parser(description: str) -> argparse.ArgumentParser:
    """The command line of the benches on these sets (the sets' sizes, the cache folder); a bench adds its own."""
    ap = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-class", type=int, default=10)
    ap.add_argument("--poses", type=int, default=9)
    ap.add_argument("--real-poses", type=int, default=9)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "out"))
    ap.add_argument("--centre", default="default",
                    help="the paths field's centre (bench/paths_field.py's centre_variant: default, vertex, mean, "
                         "soft:TAU, valley:DELTA); descriptors cached per centre")
    ap.add_argument("--sets", nargs="+", choices=SETS, default=list(SETS),
                    help="which sets (default: all; choices chosen leave-one-set-out over those given)")
    return ap


def set_arguments(ap: argparse.ArgumentParser) -> argparse.Namespace:
    """``ap`` (from :func:`set_parser`) parsed, its cache folder made."""
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    return args
