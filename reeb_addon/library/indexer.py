"""Indexing and querying libraries on disk: asset libraries (.blend files) and folders of mesh files.

``index_library(root, parameters)`` brings the SQLite index of ``root`` up to
date for one parameter set: files whose size and mtime are unchanged and
that the set has described are not opened; files whose content hash is
unchanged are not read again either (only their mtime is updated); changed
and new files are described, each in its own transaction; removed files are
dropped. A file that cannot be read is recorded with the reason and skipped
until it changes; the run goes on. :class:`IndexRun` is the same work step
by step, for a caller that wants to stop between files (the panel's modal
operator): whatever it stopped at, the index holds every file it completed.
The describing can run on several processes or a Dask cluster
(:mod:`.describers`); this process stays the index's one writer.

What a file holds is read by :mod:`.reading`: mesh files (OBJ, PLY, STL,
OFF) without Blender; bpy is imported only when a .blend or glTF file is met,
so indexing a folder of mesh files needs no Blender.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import hashlib
import os
import sys

from ..core import ShapeDescriptor, rank
from ..core.parameters import DEFAULT_METHOD, DEFAULT_TOP_K, DescriptorParameters
from .describers import SerialDescriber
from .reading import LIBRARY_SUFFIXES, file_shapes  # noqa: F401  (file_shapes: part of this module's API)
from .store import INDEX_NAME, Entry, ShapeIndex, content_hash, file_state


@dataclass
class IndexReport:
    db_path: str
    indexed: list = field(default_factory=list)     # opened and read
    verified: list = field(default_factory=list)    # mtime changed, content did not
    unchanged: int = 0
    removed: list = field(default_factory=list)
    failed: dict = field(default_factory=dict)      # path -> reason
    shapes: int = 0
    skipped: dict = field(default_factory=dict)     # extension -> number of files not read
    messages: list = field(default_factory=list)
    cancelled: bool = False

    def summary(self) -> str:
        text = (f"{self.shapes} shapes; {len(self.indexed)} file(s) indexed, {self.unchanged} unchanged, "
                f"{len(self.verified)} touched but unchanged, {len(self.removed)} removed, "
                f"{len(self.failed)} unreadable")
        if self.cancelled:
            text += " (stopped before the end)"
        return text

    def nothing_read(self, root: str) -> str:
        """Why a library gave no shape: its unreadable files and the extensions it skipped."""
        parts = []
        if self.failed:
            parts.append(f"{len(self.failed)} unreadable file(s), e.g. {next(iter(self.failed.values()))}")
        if self.skipped:
            parts.append(f"skipped {self.skipped_text()} (this tool reads {', '.join(sorted(LIBRARY_SUFFIXES))})")
        return f"{root}: no shape could be read (" + ("; ".join(parts) or "the folder holds no files") + ")"

    def skipped_text(self) -> str:
        """Which files were not mesh files, e.g. ``"12 .fbx, 3 .txt"`` ("" when none)."""
        return ", ".join(f"{n} {ext or '(no extension)'}" for ext, n in sorted(self.skipped.items()))


def default_index_path(root: str) -> str:
    """Beside the library when it is writable, else in the add-on's user (cache) folder."""
    root = os.path.abspath(root)
    if os.access(root, os.W_OK):
        return os.path.join(root, INDEX_NAME)
    return os.path.join(cache_dir(), hashlib.blake2b(root.encode(), digest_size=8).hexdigest() + ".sqlite")


def cache_dir() -> str:
    path = None
    if "bpy" in sys.modules:  # inside Blender: the extension's own user folder
        from .blend_files import user_cache_dir

        path = user_cache_dir(__package__.rsplit(".", 2)[0])
    if path is None:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        path = os.path.join(base, "reeb_addon")
    os.makedirs(path, exist_ok=True)
    return path


def library_files(root: str, suffixes=LIBRARY_SUFFIXES) -> tuple[list[str], dict]:
    """Files of ``root`` (recursively, hidden ones left out) with these suffixes; and {suffix: count} of the rest."""
    out, skipped = [], {}
    for d, dirs, files in os.walk(root):
        dirs[:] = sorted(x for x in dirs if not x.startswith("."))
        for f in sorted(files):
            if f.startswith("."):
                continue
            if f.lower().endswith(suffixes):
                out.append(os.path.join(d, f))
            else:
                ext = os.path.splitext(f)[1].lower()
                skipped[ext] = skipped.get(ext, 0) + 1
    return out, skipped


@dataclass
class _Job:
    """A file to describe: its new state, and whether its content is the one already indexed."""

    path: str
    state: object
    same_content: bool


class IndexRun:
    """Indexing of one library: ``for i, n, path in run.steps(): ...``; then ``run.report``.

    First, in this process, every file's size and mtime (and, where they
    changed, its content hash) are compared with the index, which leaves the
    files to describe; those go to the ``describer`` (this process by
    default, or worker processes, or a Dask cluster: :mod:`.describers`), and
    each result is written as it arrives, one transaction per file. ``steps``
    yields (i, n, path) after each described file. Stopping early
    (``run.cancel()``, or closing the generator) leaves the index with every
    completed file; the next run picks up the rest.
    """

    def __init__(self, root: str, parameters: DescriptorParameters = DescriptorParameters(),
                 db_path: str | None = None, suffixes=LIBRARY_SUFFIXES, log=None, describer=None):
        self.root = os.path.abspath(root)
        if not os.path.isdir(self.root):
            raise ValueError(f"library folder {self.root} does not exist")
        self.parameters = parameters
        self.describer = describer or SerialDescriber()
        self.report = IndexReport(db_path or default_index_path(self.root))
        self.say = log or self.report.messages.append
        self.files, self.report.skipped = library_files(self.root, suffixes)
        self._cancel = False

    def cancel(self) -> None:
        self._cancel = True

    def steps(self):
        """Yields (i, n, path) after each described file; the report is complete when the generator ends."""
        report = self.report
        with ShapeIndex(report.db_path, self.parameters.signature, log=self.say) as idx:
            try:
                known, described = idx.known_files(), idx.described_files()
                for path in sorted(set(known) - set(self.files)):
                    idx.drop_file(path)
                    report.removed.append(path)
                jobs = [job for job in (self._plan(idx, path, known.get(path), path in described)
                                        for path in self.files) if job is not None]
                yield from self._describe(idx, {job.path: job for job in jobs})
            finally:
                report.failed.update({p: e for p, e in idx.failures().items() if p not in report.failed})
                report.shapes = len(idx.entries())

    def _plan(self, idx: ShapeIndex, path: str, old, described: bool) -> _Job | None:
        """The job for ``path``, or None when the index is up to date for it (recorded in the report)."""
        report = self.report
        try:
            state = file_state(path, with_hash=False)
            if old is not None and (old.size, old.mtime_ns) == (state.size, state.mtime_ns) and described:
                report.unchanged += 1
                return None
            state = type(state)(state.size, state.mtime_ns, content_hash(path))
        except OSError as exc:
            report.failed[path] = f"{os.path.basename(path)}: cannot be read ({exc.strerror or exc})"
            return None
        same_content = old is not None and old.content_hash == state.content_hash
        if same_content and described:
            idx.touch_file(path, state)
            report.verified.append(path)
            return None
        return _Job(path, state, same_content)

    def _describe(self, idx: ShapeIndex, jobs: dict):
        results = self.describer.run(list(jobs), self.parameters)
        try:
            for i, result in enumerate(results):
                self._write(idx, jobs[result.path], result)
                yield i, len(jobs), result.path
                if self._cancel:
                    self.report.cancelled = True
                    break
        finally:
            results.close()

    def _write(self, idx: ShapeIndex, job: _Job, result) -> None:
        error = result.error
        shapes = []
        if error is None:
            try:
                shapes = [(name, ShapeDescriptor.from_bytes(blob)) for name, blob in result.shapes]
            except ValueError as exc:
                error = f"{os.path.basename(job.path)}: {exc}"
        if error is not None:
            self.report.failed[job.path] = error
        if job.same_content:
            idx.touch_file(job.path, job.state)
            idx.put_described(job.path, shapes, error)
        else:
            idx.put_file(job.path, job.state, shapes, error)
        if error is None:
            self.report.indexed.append(job.path)


def index_library(root: str, parameters: DescriptorParameters = DescriptorParameters(), db_path: str | None = None,
                  suffixes=LIBRARY_SUFFIXES, progress=None, log=None, describer=None) -> IndexReport:
    """Bring the index of ``root`` up to date; see the module docstring and :class:`IndexRun`."""
    run = IndexRun(root, parameters, db_path, suffixes, log, describer)
    for i, n, path in run.steps():
        if progress:
            progress(i, n, path)
    return run.report


def query_library(query: ShapeDescriptor, root: str, method: str = DEFAULT_METHOD, top_k: int = DEFAULT_TOP_K,
                  index_tolerance: int | None | str = "auto",
                  parameters: DescriptorParameters = DescriptorParameters(),
                  db_path: str | None = None) -> list[Entry]:
    """The ``top_k`` shapes of ``root``'s index most like ``query`` (index it first)."""
    db_path = db_path or default_index_path(root)
    if not os.path.exists(db_path):
        raise ValueError(f"{root} has no index yet: index it first")
    with ShapeIndex(db_path, parameters.signature) as idx:
        table, ids = idx.table()
        ranked = rank(query, table, method=method, top_k=top_k, index_tolerance=index_tolerance)
        entries = idx.entries_for(ids[[r.position for r in ranked]])
    return [Entry(e.path, e.name, r.dissimilarity, r.tier) for e, r in zip(entries, ranked)]
