"""Speed of similarity search: one query against N descriptors, index loading, incremental re-indexing.

    .venv/bin/python bench/perf_search.py [--sizes 10000 1000000] [--load-sizes 10000] [--files 1000]

* query: ``rank`` (top 10) of one query against N descriptors with 2-12
  endpoints, for every method, best of 5: the endpoint methods with the
  endpoint-count index +-2, the fused one exact over all N (branch and bound);
  the ratio is to one vectorised pass over the same feature rows (a norm),
  measured in the same run; the fused query is checked against a full scan.
  The fused query weighs the channels by each query's neighbourhood agreement
  (core/search/agreement.py); "fused top 10" times ``FusedTable.nearest``
  of this tree and of ``--vs`` (default main: its core/search/fusion.py loaded
  beside this one) on the same arrays and scales in the same run, the two calls
  in turn (best of 9 each), and prints this one's time as a ratio to it.
  The fused query includes the query's own local scales (its k-th neighbour
  per channel, core/search/fusion.py); the library's scales are what the index
  stores: computed once per change ("local scales", timed at the first size;
  at larger sizes the first size's scales are repeated, as the channels are
  synthetic anyway); "fused+rerank M" is the fused query whose best M (RERANK_DEPTH, 40) are re-ranked
  by diffusion on the graph of those results (core/search/rerank.py: their M × M
  fused D, then one (M + 1)-square solve; nothing precomputed), its ratio to the fused
  query without re-ranking in the same run;
* same as (``--same-as REV``): this tree's fused top 10 and top 40 against REV's
  search (its core/search/fusion.py loaded beside this one) for 20 queries (4 past 100k):
  the same positions in the same order and D within 1e-12, or it says so;
* load: reading the N descriptors back from a SQLite index: the first query
  after indexing (gathering a row per shape, then packing) and every later one
  (the packed columns), against the floor of reading and joining the same bytes;
* re-index: ``index_library`` on a folder of ``--files`` .blend assets that
  did not change (a second run: nothing is opened), against ``os.stat`` of
  every file.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from timing import best_of  # noqa: E402
from reeb_addon.core import DescriptorTable, FusedTable, ShapeChannels, ShapeDescriptor, rank  # noqa: E402
from reeb_addon.core.descriptors.channels import CHANNEL_SIZES  # noqa: E402
from reeb_addon.core.search import index as index_module  # noqa: E402
from reeb_addon.core.descriptors.heat_kernel import HKS_TIMES  # noqa: E402
from reeb_addon.core.parameters import RERANK_DEPTH  # noqa: E402

# Issue #28: the fused query with each query's own channel weights, 10k <= 20 ms, 1M <= 1.0 s.
TARGETS = {10_000: 0.020, 1_000_000: 1.0}


def synthetic(n, rng):
    counts = rng.integers(2, 13, n)
    feats = rng.random((int(counts.sum()), 3))
    return counts, feats


def synthetic_channels(counts, rng):
    """Channel arrays shaped like real ones: spectra near 1, unit SH vectors, histograms, profiles."""
    width, k, s, b, h = CHANNEL_SIZES
    n = len(counts)
    spectrum = np.exp(rng.normal(0, 0.3, (n, k))).astype(np.float32)
    sh = rng.random((n, s)).astype(np.float32)
    sh /= np.linalg.norm(sh, axis=1, keepdims=True)
    d2 = rng.random((n, b)).astype(np.float32)
    d2 /= d2.sum(axis=1, keepdims=True)
    hks = rng.random((n, len(HKS_TIMES), h // len(HKS_TIMES))).astype(np.float32)
    hks = (hks / hks.sum(axis=2, keepdims=True)).reshape(n, h)
    profiles = rng.random((int(counts.sum()), width), dtype=np.float32)
    loops = rng.integers(0, 3, n)
    return np.concatenate([spectrum, sh, d2, hks], axis=1), loops, profiles


def _query_descriptor(rng, table_fused):
    width = CHANNEL_SIZES[0]
    vec = table_fused.vectors[7].astype(np.float64) * np.exp(rng.normal(0, 0.05, table_fused.vectors.shape[1]))
    ch = ShapeChannels(rng.random((6, width)), *_split(vec))
    return ShapeDescriptor(rng.random((6, 3)), 10, 10, 0, channels=ch)


def _split(vec):
    """spectrum, sh, d2, hks of one channel row."""
    edges = np.cumsum(CHANNEL_SIZES[1:])[:-1]
    return np.split(vec, edges)


def best_alternating(calls, repeat=9):
    """The best seconds of each of ``calls``, timed in turn ``repeat`` times: on a shared machine whose load
    moves, each gets the same quiet moments (two best-of-5 one after the other can differ by the load)."""
    best = [np.inf] * len(calls)
    for _ in range(repeat):
        for i, call in enumerate(calls):
            t0 = time.perf_counter()
            call()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


def fusion_at(revision: str):
    """core/search/fusion.py as it is at git ``revision``, loaded beside this one (its imports are this
    tree's: only the fusion differs), with ``LABEL``; None if git cannot show it."""
    import importlib.util
    import subprocess

    root = os.path.join(os.path.dirname(__file__), "..")
    shown = subprocess.run(["git", "show", f"{revision}:reeb_addon/core/search/fusion.py"], cwd=root,
                           capture_output=True, text=True)
    if shown.returncode != 0:
        print(f"(no fusion at {revision}: {shown.stderr.strip()})", file=sys.stderr)
        return None
    spec = importlib.util.spec_from_loader("reeb_addon.core.search._fusion_at_revision", loader=None)
    module = importlib.util.module_from_spec(spec)
    module.__package__ = "reeb_addon.core.search"
    exec(compile(shown.stdout, f"{revision}:reeb_addon/core/search/fusion.py", "exec"), module.__dict__)
    module.LABEL = f"fusion at {revision}"
    return module


def bench_query(n, rng, scales=None, depths=(RERANK_DEPTH,), reference=None, same_as=None):
    counts, feats = synthetic(n, rng)
    vectors, loops, profiles = synthetic_channels(counts, rng)
    fused = FusedTable(vectors, loops, counts, profiles)
    if scales is None:
        t0 = time.perf_counter()
        scales = fused.library_scales()
        print(f"| local scales  | {n:>9,d} | {1000 * (time.perf_counter() - t0):9.1f} |         |         |")
    fused = FusedTable(vectors, loops, counts, profiles, scales=np.resize(scales, (n, scales.shape[1])))
    table = DescriptorTable.from_packed(counts, feats, fused=fused)
    query = _query_descriptor(rng, fused)
    floor = best_of(lambda: np.linalg.norm(feats, axis=1))
    got = [r.position for r in rank(query, table, method="fused", top_k=10)]
    full = fused.dissimilarities(query)
    assert got == sorted(np.argsort(full, kind="stable")[:10].tolist(), key=lambda p: (full[p], p)), "not exact"
    for method in ("paper", "optimal", "fused"):
        tol = None if method == "fused" else 2
        t = best_of(lambda: rank(query, table, method=method, top_k=10, index_tolerance=tol))
        target = TARGETS.get(n)
        verdict = "" if target is None else ("ok" if t <= target else f"over {1000 * target:.0f} ms")
        print(f"| query {method:7s} | {n:>9,d} | {1000 * t:9.1f} | {1000 * floor:7.2f} | {t / floor:7.1f} | {verdict}")
    if reference is not None:
        # The fusion of ``--vs`` (core/search/fusion.py at that git revision), on the same arrays and scales
        # in the same run: its exact top 10 against this one's.
        before = reference.FusedTable(vectors, loops, counts, profiles, scales=fused.scales)
        t_new, t_before = best_alternating([lambda: fused.nearest(query, 10), lambda: before.nearest(query, 10)])
        print(f"| fused top 10, {reference.LABEL} | {n:>3,d} | {1000 * t_before:9.1f} | {1000 * floor:7.2f} | "
              f"{t_before / floor:7.1f} | |")
        print(f"| fused top 10, this one | {n:>3,d} | {1000 * t_new:9.1f} | {1000 * floor:7.2f} | "
              f"{t_new / floor:7.1f} | {t_new / t_before:.2f}x {reference.LABEL}")
    if same_as is not None:
        check_same_results(n, fused, same_as, 20 if n <= 100_000 else 4)
    for depth in depths:
        index_module.RERANK_DEPTH = depth          # how many results are re-ranked (the default unless asked)
        # In turn with the plain query, so the ratio is of the same moments.
        plain, t = best_alternating([lambda: rank(query, table, method="fused", top_k=10),
                                     lambda: rank(query, table, method="fused", top_k=10, rerank=True)])
        index_module.RERANK_DEPTH = RERANK_DEPTH
        verdict = "" if target is None else ("ok" if t <= target else f"over {1000 * target:.0f} ms")
        print(f"| query fused+rerank {depth} | {n:>3,d} | {1000 * t:9.1f} | {1000 * floor:7.2f} | {t / floor:7.1f} | "
              f"{verdict} ({t / plain:.2f}x the fused query)")
    return (counts, feats, vectors, loops, profiles), scales


def check_same_results(n, fused, other, queries=20):
    """Whether this tree's fused search gives the top 10 and top 40 of ``other`` (the module of
    ``--same-as``: its core/search/fusion.py loaded beside this one), positions in order and D, for
    ``queries`` queries: half perturbed entries (as the timed query), half entries' own rows; a row
    saying how many differ and the largest D difference."""
    from reeb_addon.core.search import fusion

    rng = np.random.default_rng(1)               # its own stream: the timed rows keep theirs
    theirs_table = other.FusedTable(fused.vectors, fused.loops, fused.counts, fused.profiles, scales=fused.scales)
    asked = [(q, q) for q in (_query_descriptor(rng, fused) for _ in range(queries // 2))]
    for i in rng.integers(0, n, queries - queries // 2):
        _, stack = fused.groups[int(fused.counts[i])]
        rows = ({c: col[i] for c, col in fused.columns.items()}, stack[fused.row_in_group[i]], int(fused.loops[i]))
        asked.append((fusion.Query(*rows), other.Query(*rows)))       # each module's own query type
    differ, largest = 0, 0.0
    for mine_q, theirs_q in asked:
        for k in (10, 40):
            mine, theirs = fused.nearest(mine_q, k), theirs_table.nearest(theirs_q, k)
            differ += [p for p, _ in mine] != [p for p, _ in theirs]
            largest = max([largest] + [abs(a - b) for (_, a), (_, b) in zip(mine, theirs)])
    print(f"| same as {other.LABEL[len('fusion at '):]} | {n:>3,d} | {len(asked)} queries, top 10 and 40: {differ} "
          f"differ, largest D difference {largest:.1e} | | | {'ok' if differ == 0 and largest < 1e-12 else 'DIFFERENT'}")


def bench_load(n, counts, feats, vectors, loops, profiles):
    from reeb_addon.library.store import FileState, ShapeIndex

    params = (22, 0.01, "auto", False, True)
    with tempfile.TemporaryDirectory() as d:
        db = os.path.join(d, "index.sqlite")
        starts = np.cumsum(counts) - counts
        per_file = 1000
        with ShapeIndex(db, params) as idx:
            for f in range(0, n, per_file):
                shapes = []
                for i in range(f, min(n, f + per_file)):
                    vec = vectors[i].astype(np.float64)
                    ch = ShapeChannels(profiles[starts[i]:starts[i] + counts[i]].astype(np.float64), *_split(vec))
                    desc = ShapeDescriptor(feats[starts[i]:starts[i] + counts[i]], 10, 10, int(loops[i]), channels=ch)
                    shapes.append((f"shape{i}", desc))
                idx.put_file(f"/lib/file{f}.blend", FileState(1, 1, "x"), shapes)
        with ShapeIndex(db, params) as idx:
            t0 = time.perf_counter()
            idx.table()
            t_first = time.perf_counter() - t0
            t = best_of(lambda: idx.table(), repeat=3)
            floor = best_of(lambda: _read_packed_bytes(idx), repeat=3)
        target = 1.0 if n >= 1_000_000 else None
        verdict = "" if target is None else ("ok" if t <= target else "over 1000 ms")
        print(f"| load (first)  | {n:>9,d} | {1000 * t_first:9.1f} |         |         |")
        print(f"| load index    | {n:>9,d} | {1000 * t:9.1f} | {1000 * floor:7.1f} | {t / floor:7.2f} | {verdict}")


def _read_packed_bytes(idx):
    """The floor of loading: read the packed rows' bytes and join them, nothing else."""
    parts = idx.conn.execute("SELECT name, data FROM packed WHERE set_id = ? ORDER BY name, part",
                             (idx.set_id,)).fetchall()
    joined = {}
    for name, data in parts:
        joined.setdefault(name, []).append(data)
    return [b"".join(v) for v in joined.values()]


def bench_reindex(n_files):
    import bpy

    from reeb_addon import shapes
    from reeb_addon.library import indexer

    with tempfile.TemporaryDirectory() as root:
        bpy.ops.wm.read_homefile(use_empty=True)
        v, t = shapes.torus(1.0, 0.3, 24, 10)
        me = bpy.data.meshes.new("torus")
        me.from_pydata(v.tolist(), [], t.tolist())
        for i in range(n_files):
            ob = bpy.data.objects.new(f"shape{i}", me)
            ob.asset_mark()
            bpy.data.libraries.write(os.path.join(root, f"lib{i:04d}.blend"), {ob}, fake_user=True)
            bpy.data.objects.remove(ob)
        t0 = time.perf_counter()
        first = indexer.index_library(root)
        t_first = time.perf_counter() - t0
        t_again = best_of(lambda: indexer.index_library(root), repeat=3)
        t_stat = best_of(lambda: [os.stat(os.path.join(root, f)) for f in os.listdir(root)], repeat=3)
        again = indexer.index_library(root)
        assert len(first.indexed) == n_files and not again.indexed and again.unchanged == n_files
        verdict = "ok" if t_again <= 1.0 else "over 1000 ms"
        print(f"| index (first) | {n_files:>9,d} | {1000 * t_first:9.1f} |         |         |")
        print(f"| re-index same | {n_files:>9,d} | {1000 * t_again:9.1f} | {1000 * t_stat:7.2f} | "
              f"{t_again / t_stat:7.1f} | {verdict}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 1_000_000])
    ap.add_argument("--load-sizes", type=int, nargs="*", default=[10_000],
                    help="sizes to also load from SQLite (packing computes every shape's local scales)")
    ap.add_argument("--files", type=int, default=1000)
    ap.add_argument("--rerank-depths", type=int, nargs="+", default=[RERANK_DEPTH],
                    help="re-rank the best this many (one row each; default: core/parameters.py's RERANK_DEPTH)")
    ap.add_argument("--vs", default="main", help="git revision whose fused query is timed beside this one's "
                    "(its core/search/fusion.py; '' for none)")
    ap.add_argument("--same-as", default="", help="git revision whose fused search this one's results must "
                    "equal (top 10 and 40 of 20 queries, 4 past 100k; its core/search/fusion.py; '' for none)")
    args = ap.parse_args()
    reference = fusion_at(args.vs) if args.vs else None
    same_as = fusion_at(args.same_as) if args.same_as else None
    rng = np.random.default_rng(0)
    # The machine may be shared: the ratios are of one run; the load says how far to trust the times.
    print("load average (1, 5, 15 min) at the start: %.2f %.2f %.2f" % os.getloadavg())
    print("| step          |         N | time (ms) | floor ms | ratio | target |")
    print("|---------------|----------:|----------:|--------:|--------:|--------|")
    scales = None
    for n in args.sizes:
        arrays, scales = bench_query(n, rng, scales, args.rerank_depths, reference, same_as)
        if n in args.load_sizes:
            bench_load(n, *arrays)
    if args.files:
        bench_reindex(args.files)
    print("load average (1, 5, 15 min) at the end: %.2f %.2f %.2f" % os.getloadavg())


if __name__ == "__main__":
    main()
