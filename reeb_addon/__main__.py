"""Command line for batch work.

    python -m reeb_addon index LIBRARY-DIR [--jobs N | --dask ADDRESS] [--resolution 22] [--prune 0.01]
    python -m reeb_addon query MESH-OR-BLEND --library LIBRARY-DIR [--top 10] [--method paper] [--json]
    python -m reeb_addon demo [--output demo_out]

Mesh files (OBJ, PLY, STL, OFF) are read without Blender (numpy, scipy and
trimesh are enough); the bpy module is imported only for .blend and glTF
files and for the demo. Progress goes to stderr, results to stdout. Exit
codes: 0 done; 1 the input could not be used (one line says which file and
why); 2 bad usage (a parameter out of bounds, say).
"""

from __future__ import annotations

import argparse
from contextlib import contextmanager
import json
import os
import sys

from . import __version__
from .core.index import METHODS
from .core.parameters import (DEFAULT_METHOD, INDEX_TOLERANCE, LAM, PRUNE_THRESHOLD, RESOLUTION, TOP_K,
                              DescriptorParameters)


def _bounded(bound, integer=False):
    """An argparse type checking ``bound`` (the same bounds as the add-on's panel)."""
    def parse(text):
        try:
            return bound.check(text, integer=integer)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parse.__name__ = bound.name
    return parse


def _settings_args(p):
    p.add_argument("--resolution", type=_bounded(RESOLUTION, True), default=int(RESOLUTION.default),
                   help=f"level bands R, {int(RESOLUTION.minimum)}-{int(RESOLUTION.maximum)} "
                        f"(default {int(RESOLUTION.default)})")
    p.add_argument("--prune", type=_bounded(PRUNE_THRESHOLD), default=PRUNE_THRESHOLD.default,
                   help=f"pruning threshold, share of the area in [0, 1] (default {PRUNE_THRESHOLD.default})")
    p.add_argument("--lam", type=_bounded(LAM), default=None, help="mixture weight λ in [0, 1] (default: from the data)")
    p.add_argument("--paper", action="store_true", help="the paper's formulas as printed")


def _index_args(p):
    p.add_argument("--index", help="index file (default: beside the library, or the user cache)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=int, default=None,
                       help="worker processes that describe files (default: one per core)")
    where.add_argument("--dask", metavar="ADDRESS",
                       help="describe files on the workers of this Dask scheduler (tcp://host:8786); "
                            "needs dask.distributed, and the library on storage the workers see")


class _Progress:
    """Files done / to do, rate and time left on stderr, with the number of workers."""

    def __init__(self, workers: int):
        self.workers, self.start = workers, None

    def __call__(self, i, n, path):
        import time

        now = time.perf_counter()
        if self.start is None:
            self.start = now
            print(f"describing {n} file(s) on {self.workers} worker(s)", file=sys.stderr, flush=True)
        rate = (i + 1) / max(now - self.start, 1e-9)
        left = (n - i - 1) / rate if rate > 0 else 0.0
        print(f"[{i + 1}/{n}] {os.path.basename(path)}  {rate:.1f} files/s, {left:.0f} s left",
              file=sys.stderr, flush=True)


def _describer(args):
    from .library import describers

    if getattr(args, "dask", None):
        return describers.DaskDescriber(args.dask)
    jobs = args.jobs if args.jobs is not None else describers.default_jobs()
    if jobs < 1:
        raise ValueError(f"--jobs must be at least 1, got {jobs}")
    return describers.SerialDescriber() if jobs == 1 else describers.ProcessDescriber(jobs)


def _query_descriptor(path, parameters, object_name=None):
    """(name, descriptor) of the query file: a mesh file, or a .blend's first (or named) mesh object."""
    from .library import reading

    if not os.path.isfile(path):
        raise ValueError(f"{path}: no such file")
    shapes = reading.file_shapes(path, parameters, object_name=object_name, assets_only=False)
    if not shapes:
        raise ValueError(f"{os.path.basename(path)}: holds no mesh object")
    return shapes[0]


@contextmanager
def _stdout_to_stderr():
    """Blender and its importers print to file descriptor 1: keep stdout for our results."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m reeb_addon", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"reeb-addon {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    p_index = sub.add_parser("index", help="index (incrementally) a folder of .blend assets and mesh files")
    p_index.add_argument("library")
    _index_args(p_index)
    _settings_args(p_index)
    p_query = sub.add_parser("query", help="rank a library's shapes against a mesh file or .blend")
    p_query.add_argument("shape")
    p_query.add_argument("--library", required=True)
    p_query.add_argument("--object", help="object of the .blend to use (default: its first mesh)")
    p_query.add_argument("--top", type=_bounded(TOP_K, True), default=int(TOP_K.default),
                         help=f"number of results, {int(TOP_K.minimum)}-{int(TOP_K.maximum)} (default {int(TOP_K.default)})")
    p_query.add_argument("--method", choices=list(METHODS), default=DEFAULT_METHOD,
                         help=f"ranking method (default {DEFAULT_METHOD})")
    p_query.add_argument("--tolerance", type=_bounded(INDEX_TOLERANCE, True), default=None,
                         help="endpoint-count index tolerance (-1: none; default: 2 for paper and optimal, "
                              "none for fused)")
    _index_args(p_query)
    p_query.add_argument("--json", action="store_true", help="print JSON instead of a table")
    _settings_args(p_query)
    p_demo = sub.add_parser("demo", help="build, save and render a demo scene")
    p_demo.add_argument("--output", default="demo_out", help="folder for reeb_demo.blend and reeb_demo.png")
    args = ap.parse_args(argv)
    with _stdout_to_stderr():
        outcome = _run_reporting(args)
    if isinstance(outcome, int):
        return outcome
    for line in outcome:
        print(line)
    return 0


def _run_reporting(args):
    """:func:`_run`, with every failure as one line on stderr and exit code 1 (never a traceback)."""
    try:
        return _run(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
    except ImportError as exc:
        print(f"error: a module this command needs is missing ({exc}); see the README's Command line section",
              file=sys.stderr)
    except Exception as exc:  # the promise is one line and exit 1, whatever happened
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
    return 1


def _run(args):
    """Do the work; returns an exit code, or the lines to print on stdout."""
    if args.command == "demo":
        from . import demo

        blend, png = demo.run(args.output)
        return [f"wrote {blend}", f"wrote {png}"]

    parameters = DescriptorParameters(args.resolution, args.prune, args.lam, args.paper)
    describer = _describer(args)
    try:
        return _index_or_query(args, parameters, describer)
    finally:
        getattr(describer, "close", lambda: None)()


def _index_or_query(args, parameters, describer):
    from .library import indexer

    log = lambda m: print(m, file=sys.stderr)  # noqa: E731
    progress = _Progress(describer.workers)
    if args.command == "index":
        report = indexer.index_library(args.library, parameters, db_path=args.index, progress=progress, log=log,
                                       describer=describer)
        _print_failures(report)
        if report.shapes == 0:
            raise ValueError(report.nothing_read(args.library))
        return [f"{report.db_path}: {report.summary()}"]
    name, query = _query_descriptor(args.shape, parameters, args.object)
    report = indexer.index_library(args.library, parameters, db_path=args.index, progress=progress, log=log,
                                   describer=describer)
    _print_failures(report)
    if report.shapes == 0:
        raise ValueError(report.nothing_read(args.library))
    tol = "auto" if args.tolerance is None else (None if args.tolerance < 0 else args.tolerance)
    matches = indexer.query_library(query, args.library, args.method, args.top, tol, parameters,
                                    db_path=report.db_path)
    if args.json:
        return [json.dumps({"query": name, "endpoints": query.n_endpoints, "method": args.method,
                            "index_tolerance": _tolerance_used(tol, args.method),
                            "order": "by tier, then dissimilarity; tier 0: endpoint count within the "
                                     "tolerance of the query's, tier 1: the others",
                            "matches": [{"rank": i + 1, "name": m.name, "file": m.path, "tier": m.tier,
                                         "dissimilarity": m.dissimilarity} for i, m in enumerate(matches)]},
                           indent=2)]
    return _table(name, query, args.method, tol, matches)


def _tolerance_used(tol, method):
    if tol == "auto":
        return None if method == "fused" else int(INDEX_TOLERANCE.default)
    return tol


def _table(name, query, method, tol, matches):
    tol = _tolerance_used(tol, method)
    lines = [f"query {name} ({query.n_endpoints} endpoints), method {method}"]
    tier = None
    for i, m in enumerate(matches):
        if tol is not None and m.tier != tier:
            tier = m.tier
            lines.append(f"-- endpoint count within {tol} of the query's --" if tier == 0 else
                         "-- other endpoint counts (listed after the index's candidates) --")
        lines.append(f"{i + 1:3d}  {m.dissimilarity:10.5f}  {m.name}  ({m.path})")
    return lines


def _print_failures(report):
    for path, reason in sorted(report.failed.items()):
        print(f"unreadable: {reason} [{path}]", file=sys.stderr)


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    # The work is done and written; skip interpreter shutdown, where the bpy module has been seen to crash.
    os._exit(code)
