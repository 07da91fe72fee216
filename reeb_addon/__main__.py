"""Command line for batch work.

    python -m reeb_addon index LIBRARY-DIR [--jobs N | --dask ADDRESS] [--resolution 22] [--prune 0.01]
                               [--log FILE] [-v]
    python -m reeb_addon query MESH-OR-BLEND --library LIBRARY-DIR [--top 10] [--method fused|paper|optimal]
                               [--rerank | --no-rerank] [--json]
    python -m reeb_addon demo [--output demo_out]

Mesh files (OBJ, PLY, STL, OFF, glTF) are read without Blender (numpy, scipy
and trimesh are enough); the bpy module is imported only for .blend files
and for the demo. Progress goes to stderr, results to stdout. Exit codes:
0 done; 1 the input could not be used (one line says which file and why);
2 bad usage (a parameter out of bounds, --jobs below 1, --index naming a
folder or a file that is not an index of this tool); --jobs above the number
of files runs as many workers as files (one line says so). ``--log FILE``
appends the log (every failure with its traceback) to FILE, ``-v`` shows it on
stderr too; the one-line messages are the same either way. A query whose index
cannot be written (a read-only share) searches it as it is, with what it
lacks described in memory, and says so;
130 / 143 stopped by Ctrl-C / SIGTERM (every file completed is kept);
141 standard output closed before the results were written.
"""

from __future__ import annotations

import argparse
from contextlib import contextmanager
import json
import os
import signal
import sys
import time

from . import __version__

# The core (numpy, scipy) is imported where a command needs it, so `--version` and `--help` start at once.

EXIT_USAGE, EXIT_SIGINT, EXIT_SIGTERM, EXIT_PIPE = 2, 130, 143, 141


class UsageError(ValueError):
    """Bad usage found after parsing (exit 2)."""


class Stopped(Exception):
    """A signal asked the run to stop (raised in the main thread by the handler)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.code = 128 + signum


def _bounded(bound, integer=False, check=None):
    """An argparse type checking ``bound`` (the same bounds as the add-on's panel), by ``check`` if given."""
    check = check or (lambda text: bound.check(text, integer=integer))

    def parse(text):
        try:
            return check(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parse.__name__ = bound.name
    return parse


def _settings_args(p):
    from .core.parameters import LAM, PRUNE_THRESHOLD, RESOLUTION

    p.add_argument("--resolution", type=_bounded(RESOLUTION, True), default=int(RESOLUTION.default),
                   help=f"level bands R, {int(RESOLUTION.minimum)}-{int(RESOLUTION.maximum)} "
                        f"(default {int(RESOLUTION.default)})")
    p.add_argument("--prune", type=_bounded(PRUNE_THRESHOLD), default=PRUNE_THRESHOLD.default,
                   help=f"pruning threshold, share of the area in [0, 1] (default {PRUNE_THRESHOLD.default})")
    p.add_argument("--lam", type=_bounded(LAM), default=None, help="mixture weight λ in [0, 1] (default: from the data)")
    p.add_argument("--paper", action="store_true", help="the paper's formulas as printed")


def _jobs(text):
    try:
        jobs = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--jobs must be a whole number, got {text!r}") from None
    if jobs < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be at least 1, got {jobs}")
    return jobs


def _index_args(p):
    p.add_argument("--index", help="index file (default: in your user cache, keyed by the library's folder; "
                                   "LIBRARY/.reeb_index.sqlite is the one Blender's 'Index Beside Library' uses)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=_jobs, default=None,
                       help="worker processes that describe files, 1 or more (never more than the library's "
                            "files; default: one per core, never more than the work needs)")
    where.add_argument("--dask", metavar="ADDRESS",
                       help="describe files on the workers of this Dask scheduler (tcp://host:8786); "
                            "needs dask.distributed, and the library on storage the workers see")


class _Progress:
    """Progress on stderr: on a terminal one line rewritten in place; otherwise (a log) a line at the first
    file, at each tenth of the run and at the last, at most 12 lines whatever the library's size.

    The rate counts from the moment describing started, so the first line is already a true rate.
    """

    def __init__(self, describer, stream=None):
        self.describer, self.stream = describer, stream or sys.stderr
        self.live = self.stream.isatty()
        self.start, self.described, self.checking = time.perf_counter(), False, False

    def __call__(self, step):
        from .library.file_problems import shown_name

        now = time.perf_counter()
        if step.phase != "describing":
            self.start = now                 # describing starts after the last check
            if step.phase == "checking" and not self.checking:
                self.checking = True
                self._line(f"checking {step.n} file(s) against the index", final=not self.live)
            elif self.live and step.phase == "checking" and step.i % 97 == 0:
                self._line(f"checking {step.i + 1}/{step.n} file(s) against the index")
            return
        i, n = step.i, step.n
        if not self.described:
            self.described = True
            workers = getattr(self.describer, "workers_used", self.describer.workers)
            self._line(f"describing {n} file(s) on {workers} worker(s)", final=True)
        rate = (i + 1) / max(now - self.start, 1e-3)
        text = f"[{i + 1}/{n}] {shown_name(step.path)}  {rate:.2f} files/s, {(n - i - 1) / rate:.0f} s left"
        every = -(-n // 10)                         # a tenth of the run, rounded up
        if self.live:
            self._line(text, final=i + 1 == n)
        elif i == 0 or (i + 1) % every == 0 or i + 1 == n:
            self._line(text, final=True)

    def _line(self, text, final=False):
        if self.live:
            self.stream.write("\r\x1b[K" + text + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def end(self):
        if self.live and (self.checking or self.described):
            self.stream.write("\r\x1b[K")
            self.stream.flush()


def _jobs_of(args) -> int:
    """The worker processes the command asks for (1 with --dask, or for a command that indexes nothing)."""
    from .library.worker_processes import default_jobs

    if getattr(args, "dask", None) or not hasattr(args, "jobs"):
        return 1
    return args.jobs if args.jobs is not None else default_jobs()


def _describer(args):
    from .library import describers

    if getattr(args, "dask", None):
        return describers.DaskDescriber(args.dask)
    jobs = _jobs_of(args)
    return describers.SerialDescriber() if jobs == 1 else describers.ProcessDescriber(jobs)


def _query_descriptor(path, parameters, object_name=None):
    """(name, descriptor) of the query file: a mesh file, or a .blend's named (or only) mesh object."""
    from .library import reading
    from .library.file_problems import shown, shown_name

    if os.path.isdir(path):
        raise ValueError(f"{shown(path)} is a folder: the query is one mesh file or .blend file "
                         "(the folder to search is --library)")
    if not os.path.exists(path):
        raise ValueError(f"{shown(path)}: no such file")
    shapes = reading.file_shapes(path, parameters, object_name=object_name, assets_only=False)
    if not shapes:
        raise ValueError(f"{shown_name(path)}: holds no mesh object")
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


class _Command(argparse.ArgumentParser):
    """A command's parser that adds its arguments (``arguments(parser)``) when it is first used, so the
    top-level ``--version`` and ``--help`` build no defaults and import no core."""

    def __init__(self, *args, arguments=None, **kwargs):
        super().__init__(*args, **kwargs)
        self._arguments = arguments

    def _complete(self):
        if self._arguments is not None:
            arguments, self._arguments = self._arguments, None
            arguments(self)

    def parse_known_args(self, *args, **kwargs):
        self._complete()
        return super().parse_known_args(*args, **kwargs)

    def format_help(self):
        self._complete()
        return super().format_help()

    def format_usage(self):
        self._complete()
        return super().format_usage()


def _parser():
    ap = argparse.ArgumentParser(prog="python -m reeb_addon", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"reeb-addon {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Command)
    sub.add_parser("index", help="index (incrementally) a folder of .blend assets and mesh files",
                   arguments=_index_command)
    sub.add_parser("query", help="rank a library's shapes against a mesh file or .blend", arguments=_query_command)
    p_demo = sub.add_parser("demo", help="build, save and render a demo scene")
    p_demo.add_argument("--output", default="demo_out", help="folder for reeb_demo.blend and reeb_demo.png")
    _log_args(p_demo)
    return ap


def _log_args(p):
    p.add_argument("--log", metavar="FILE", help="append the log (every failure with its traceback) to FILE")
    p.add_argument("-v", "--verbose", action="store_true", help="show the log on stderr too")


def _index_command(p_index):
    p_index.add_argument("library")
    _index_args(p_index)
    _settings_args(p_index)
    _log_args(p_index)


def _query_command(p_query):
    from .core.parameters import (AUTO_TOLERANCE, DEFAULT_INDEX_TOLERANCE, DEFAULT_METHOD, DEFAULT_RERANK,
                                  INDEX_TOLERANCE, TOP_K, check_index_tolerance)
    from .core.search.index import METHODS

    p_query.add_argument("shape")
    p_query.add_argument("--library", required=True)
    p_query.add_argument("--object", help="object of the .blend to use (default: its only marked asset, "
                                          "else its only mesh object)")
    p_query.add_argument("--top", type=_bounded(TOP_K, True), default=int(TOP_K.default),
                         help=f"number of results, {int(TOP_K.minimum)}-{int(TOP_K.maximum)} (default {int(TOP_K.default)})")
    p_query.add_argument("--method", choices=list(METHODS), default=DEFAULT_METHOD,
                         help=f"ranking method (default {DEFAULT_METHOD})")
    p_query.add_argument("--tolerance", type=_bounded(INDEX_TOLERANCE, check=check_index_tolerance),
                         default=AUTO_TOLERANCE,
                         help=f"endpoint-count index tolerance, {int(INDEX_TOLERANCE.minimum)}-"
                              f"{int(INDEX_TOLERANCE.maximum)}, or none (-1 too) (default {AUTO_TOLERANCE}: "
                              f"{DEFAULT_INDEX_TOLERANCE} for paper and optimal, none for fused)")
    p_query.add_argument("--rerank", action=argparse.BooleanOptionalAction, default=None,
                         help="re-order the best results by their own neighbourhoods (fused only; "
                              f"default {'on' if DEFAULT_RERANK else 'off'})")
    _index_args(p_query)
    p_query.add_argument("--json", action="store_true", help="print JSON instead of a table")
    _settings_args(p_query)
    _log_args(p_query)


def main(argv=None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    if getattr(args, "index", None):
        from .library.store import IndexPathError, check_index_path

        try:
            check_index_path(args.index)
        except IndexPathError as exc:
            ap.error(f"--index: {exc}")
    if getattr(args, "rerank", None) and args.method != "fused":
        ap.error(f"--rerank: re-ranking by the results' neighbourhoods is for the fused method, not {args.method}")
    with _logging(args, ap), _signals_stop_the_run(), _stdout_to_stderr():
        outcome = _run_reporting(args)
    if isinstance(outcome, int):
        return outcome
    return _write_results(outcome)


@contextmanager
def _logging(args, ap):
    """The package's log to ``--log FILE`` (appended) and, with ``-v``, to stderr, for this command."""
    import logging

    from . import logs

    handlers = []
    if getattr(args, "log", None):
        try:
            handlers.append(logs.add(logging.FileHandler(args.log, encoding="utf-8", errors="backslashreplace")))
        except OSError as exc:
            ap.error(f"--log: {args.log} cannot be written ({exc.strerror or exc})")
    if getattr(args, "verbose", False):
        handlers.append(logs.add(logging.StreamHandler(sys.stderr)))
    args.logged = bool(handlers)
    try:
        yield
    finally:
        for handler in handlers:
            logs.remove(handler)


@contextmanager
def _signals_stop_the_run():
    """SIGTERM (and SIGINT, Python's KeyboardInterrupt) become an exception in the main thread, so the
    run unwinds: workers stopped, the index closed with every completed file. A second signal waits."""
    def stop(signum, frame):
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        raise Stopped(signum)

    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in before:
        signal.signal(sig, stop)
    try:
        yield
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


def _write_results(lines) -> int:
    """Print the results; a closed pipe ends quietly (141), a full disk in one line (1)."""
    try:
        sys.stdout.reconfigure(errors="backslashreplace")
        for line in lines:
            sys.stdout.write(line + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())       # nothing more reaches the closed pipe at exit
        return EXIT_PIPE
    except OSError as exc:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        print(f"error: the results could not be written to standard output ({exc.strerror or exc})",
              file=sys.stderr)
        return 1
    return 0


_RUN = {}      # the index run in progress, for the line a stopped run prints


def _run_reporting(args):
    """:func:`_run`, with every failure as one line on stderr and exit code 1 (never a traceback)."""
    try:
        return _run(args)
    except UsageError as exc:
        print(f"python -m reeb_addon {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (Stopped, KeyboardInterrupt) as exc:
        code = exc.code if isinstance(exc, Stopped) else EXIT_SIGINT
        run = _RUN.get("run")
        kept = f"{len(run.report.indexed)} file(s) described in this run are kept in the index; " if run else ""
        print(f"stopped ({exc or 'SIGINT'}): {kept}run it again to finish", file=sys.stderr)
        return code
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
    except ImportError as exc:
        print(f"error: a module this command needs is missing ({exc}); see the README's Command line section",
              file=sys.stderr)
    except Exception as exc:  # the promise is one line and exit 1, whatever happened
        from . import logs

        logs.failure(_log(), f"{args.command}: {type(exc).__name__}: {exc}")
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
    return 1


def _log():
    import logging

    return logging.getLogger(__name__)


def _run(args):
    """Do the work; returns an exit code, or the lines to print on stdout."""
    if args.command == "demo":
        from . import demo

        blend, png = demo.run(args.output)
        return [f"wrote {blend}", f"wrote {png}"]

    if _jobs_of(args) > 1:
        from .library.worker_processes import start_fork_server

        start_fork_server()             # the workers' server imports the core beside this process
    from .core.parameters import DescriptorParameters

    parameters = DescriptorParameters(args.resolution, args.prune, args.lam, args.paper)
    describer = _describer(args)
    try:
        return _index_or_query(args, parameters, describer)
    finally:
        getattr(describer, "close", lambda: None)()


def _indexed(args, library, parameters, describer, readonly=False):
    """Index ``library`` with progress (``readonly`` None: a search, which reads an index it cannot write);
    --jobs above the files found runs as many workers as files, and says so."""
    from .library import indexer

    run = _RUN["run"] = indexer.IndexRun(library, parameters, db_path=args.index, readonly=readonly,
                                         log=lambda m: print(m, file=sys.stderr), describer=describer)
    progress = _Progress(describer)
    try:
        for step in run.steps():
            if step.phase == "checking" and step.i == 0 and args.jobs is not None and args.jobs > step.n:
                describer.workers = describer.workers_used = step.n
                print(f"--jobs {args.jobs}: the library holds {step.n} file(s); at most {step.n} worker(s)",
                      file=sys.stderr)
            progress(step)
    finally:
        progress.end()
    report = run.report
    _print_problems(report, getattr(args, "logged", True))
    if report.shapes == 0:
        raise ValueError(report.nothing_read(library))
    return report


def _index_or_query(args, parameters, describer):
    from .library import indexer

    if args.command == "index":
        report = _indexed(args, args.library, parameters, describer)
        return [f"{report.db_path}: {report.summary()}"]
    from .core.parameters import DEFAULT_RERANK, index_tolerance_for
    from .library.file_problems import shown

    name, query = _query_descriptor(args.shape, parameters, args.object)
    name = shown(name)                   # a name that is not UTF-8 text, shown as its bytes
    report = _indexed(args, args.library, parameters, describer, readonly=None)
    tol = index_tolerance_for(args.tolerance, args.method)
    rerank = (DEFAULT_RERANK if args.rerank is None else args.rerank) and args.method == "fused"
    matches = indexer.query_library(query, args.library, args.method, args.top, tol, parameters,
                                    db_path=report.db_path, rerank=rerank, report=report)
    if args.json:
        return [json.dumps({"query": name, "endpoints": query.n_endpoints, "method": args.method, "rerank": rerank,
                            "index_tolerance": tol,
                            "order": "by tier, then dissimilarity; tier 0: endpoint count within the "
                                     "tolerance of the query's, tier 1: the others",
                            "matches": [{"rank": i + 1, "name": m.name, "file": m.path, "tier": m.tier,
                                         "dissimilarity": m.dissimilarity, **({"why": m.why} if m.why else {})}
                                        for i, m in enumerate(matches)]},
                           indent=2)]
    return _table(name, query, args.method, tol, matches, rerank)


def _table(name, query, method, tol, matches, rerank=False):
    lines = [f"query {name} ({query.n_endpoints} endpoints), method {method}"
             + (", re-ranked by the results' neighbourhoods" if rerank else "")]
    tier = None
    for i, m in enumerate(matches):
        if tol is not None and m.tier != tier:
            tier = m.tier
            lines.append(f"-- endpoint count within {tol} of the query's --" if tier == 0 else
                         "-- other endpoint counts (listed after the index's candidates) --")
        lines.append(f"{i + 1:3d}  {m.dissimilarity:10.5f}  {m.name}  ({m.path})")
    if matches and matches[0].why:
        # Which channels agree with the top match (core/search/explain.py): a note for the reader, on
        # stderr with the run's other notes, so stdout stays one row per result for a pipeline.
        print(f"why {matches[0].name}: {matches[0].why}", file=sys.stderr)
    return lines


def _print_problems(report, logged=True):
    from .library.file_problems import shown

    for path, reason in sorted(report.failed.items()):
        print(f"unreadable: {reason} [{shown(path)}]", file=sys.stderr)
    for path, reason in sorted(report.not_read.items()):
        print(f"not read this time (nothing recorded against the file: a later run reads it once the cause "
              f"is gone): {reason}", file=sys.stderr)
    if report.not_read and not logged:
        print("the log has each failure's traceback: run again with -v or --log FILE", file=sys.stderr)
    if report.unread_formats():
        print(f"{report.unread_formats()} (this tool reads .blend, OBJ, PLY, STL, OFF and glTF files)",
              file=sys.stderr)


def _exit(code: int) -> None:
    sys.stdout.flush()
    sys.stderr.flush()
    if "bpy" in sys.modules:
        # The work is done and written; skip interpreter shutdown, where the bpy module has been seen to crash.
        import gc

        gc.collect()      # pools and their semaphores are released before the process ends
        os._exit(code)
    sys.exit(code)


def run() -> None:
    """The ``reeb-addon`` console command: :func:`main`, then the same exit as ``python -m reeb_addon``."""
    _exit(main())


if __name__ == "__main__":
    run()
