"""Command line for batch work (needs the bpy module, runs Blender in background mode).

    python -m reeb_addon index LIBRARY-DIR [--resolution 22] [--prune 0.01]
    python -m reeb_addon query MESH-OR-BLEND --library LIBRARY-DIR [--top 10] [--method paper] [--json]
    python -m reeb_addon demo [--output demo_out]

Progress goes to stderr, results to stdout. Exit codes: 0 done; 1 the input
could not be used (the message says why); 2 bad usage.
"""

from __future__ import annotations

import argparse
from contextlib import contextmanager
import json
import os
import sys


def _settings_args(p):
    p.add_argument("--resolution", type=int, default=22, help="level bands R (default 22)")
    p.add_argument("--prune", type=float, default=0.01, help="pruning threshold (share of area, default 0.01)")
    p.add_argument("--lam", type=float, default=None, help="mixture weight λ (default: from the data)")
    p.add_argument("--paper", action="store_true", help="the paper's formulas as printed")


def _progress(i, n, path):
    print(f"[{i + 1}/{n}] {os.path.basename(path)}", file=sys.stderr, flush=True)


def _query_descriptor(path, settings, object_name=None):
    import bpy

    from .library import indexer

    if path.lower().endswith(".blend"):
        from .blender.mesh_io import mesh_arrays

        with indexer.no_script_auto_exec(), bpy.data.temp_data() as temp:
            with temp.libraries.load(path, link=True) as (src, dst):
                names = [object_name] if object_name else list(src.objects)
                dst.objects = [n for n in names if n in src.objects]
            meshes = [ob for ob in dst.objects if ob is not None and ob.type == "MESH"]
            if not meshes:
                raise ValueError(f"{path} holds no mesh object" + (f" named {object_name}" if object_name else ""))
            v, t = mesh_arrays(meshes[0].data)
            return meshes[0].name, settings.describe(v, t)
    v, t = indexer.mesh_file_arrays(path)
    return os.path.basename(path), settings.describe(v, t)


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
    sub = ap.add_subparsers(dest="command", required=True)
    p_index = sub.add_parser("index", help="index (incrementally) a folder of .blend assets and mesh files")
    p_index.add_argument("library")
    p_index.add_argument("--index", help="index file (default: beside the library, or the user cache)")
    _settings_args(p_index)
    p_query = sub.add_parser("query", help="rank a library's shapes against a mesh file or .blend")
    p_query.add_argument("shape")
    p_query.add_argument("--library", required=True)
    p_query.add_argument("--object", help="object of the .blend to use (default: its first mesh)")
    p_query.add_argument("--top", type=int, default=10)
    p_query.add_argument("--method", choices=["paper", "optimal"], default="paper")
    p_query.add_argument("--tolerance", type=int, default=2, help="endpoint-count index tolerance (-1: none)")
    p_query.add_argument("--index", help="index file (default: beside the library, or the user cache)")
    p_query.add_argument("--json", action="store_true", help="print JSON instead of a table")
    _settings_args(p_query)
    p_demo = sub.add_parser("demo", help="build, save and render a demo scene")
    p_demo.add_argument("--output", default="demo_out", help="folder for reeb_demo.blend and reeb_demo.png")
    args = ap.parse_args(argv)
    with _stdout_to_stderr():
        outcome = _run(args)
    if isinstance(outcome, int):
        return outcome
    for line in outcome:
        print(line)
    return 0


def _run(args):
    """Do the work; returns an exit code, or the lines to print on stdout."""
    try:
        import bpy  # noqa: F401
    except ImportError:
        print("error: this command needs the bpy module (pip install bpy, Python 3.11)", file=sys.stderr)
        return 1
    if args.command == "demo":
        from . import demo

        blend, png = demo.run(args.output)
        return [f"wrote {blend}", f"wrote {png}"]

    from .library import indexer

    settings = indexer.Settings(args.resolution, args.prune, args.lam, args.paper)
    try:
        if args.command == "index":
            report = indexer.index_library(args.library, settings, db_path=args.index, progress=_progress,
                                           log=lambda m: print(m, file=sys.stderr))
            for path, reason in sorted(report.failed.items()):
                print(f"unreadable: {path}: {reason}", file=sys.stderr)
            return [f"{report.db_path}: {report.summary()}"]
        if not os.path.exists(args.shape):
            raise ValueError(f"{args.shape} does not exist")
        name, query = _query_descriptor(args.shape, settings, args.object)
        report = indexer.index_library(args.library, settings, db_path=args.index, progress=_progress,
                                       log=lambda m: print(m, file=sys.stderr))
        tol = None if args.tolerance < 0 else args.tolerance
        matches = indexer.query_library(query, args.library, args.method, args.top, tol, settings,
                                        db_path=report.db_path)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if args.json:
        return [json.dumps({"query": name, "endpoints": query.n_endpoints, "method": args.method,
                            "matches": [{"rank": i + 1, "name": m.name, "file": m.path,
                                         "dissimilarity": m.dissimilarity} for i, m in enumerate(matches)]},
                           indent=2)]
    lines = [f"query {name} ({query.n_endpoints} endpoints), method {args.method}"]
    lines += [f"{i + 1:3d}  {m.dissimilarity:10.5f}  {m.name}  ({m.path})" for i, m in enumerate(matches)]
    return lines


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    # The work is done and written; skip interpreter shutdown, where the bpy module has been seen to crash.
    os._exit(code)
