"""Indexing and querying libraries on disk: asset libraries (.blend files) and folders of mesh files.

``index_library(root, parameters)`` brings the SQLite index of ``root`` up to
date for one parameter set: files whose size and mtime are unchanged and
that the set has described are not opened; files whose content hash is
unchanged are not read again either (only their mtime is updated); changed
and new files are described, each in its own transaction; removed files are
dropped. A file that cannot be read is recorded with the reason and skipped
until it changes; the run goes on. A reason outside the file (bpy missing,
no permission, the file gone, a name that is not UTF-8, an unreadable folder)
is reported and never recorded, so the next run reads the file; so is a failure that is not the
file's fault at all (a bug of ours, a dead worker, a lost cluster: :mod:`.describers`), logged with its
traceback (:mod:`reeb_addon.logs`) and counted in the summary as failed "for a reason outside them".
:class:`IndexRun` is the same work step by step, for a caller that wants to
show progress or stop between steps (the panel's modal operator): the folder
walk yields after each folder, the check of what changed after each file (and
each 16 MiB hashed), the describing after each file, so no step blocks for
long even on a library of thousands of files; whatever it stopped at, the
index holds every file it completed. The describing can run on several
processes or a Dask cluster (:mod:`.describers`); this process stays the
index's one writer.

**Where the index lives** (:func:`default_index_path`): in the user's cache,
keyed by the library's path - inside Blender the extension's user folder
(``bpy.utils.extension_path_user``), elsewhere the platform's cache folder
(``$XDG_CACHE_HOME`` or ``~/.cache``, ``%LOCALAPPDATA%``, ``~/Library/Caches``)
- so a shared library is never written to. An index beside the library
(:func:`beside_index_path`) is opt-in; it and any other index outside the
local cache use SQLite's rollback journal, as WAL is unsafe on network file
systems (:mod:`.store`).

**An index that cannot be written** (a read-only share with its index beside it, an unwritable
cache): indexing stops with :class:`~.store.IndexUnwritable`, which says why and what to do; a
search (``IndexRun(readonly=None)``, then :func:`query_library` with the run's report) reads the
index as it is and describes what it lacks (new and changed files) in memory, for that query only:
nothing is written, and the report says so.

What a file holds is read by :mod:`.reading`: mesh files (OBJ, PLY, STL, OFF,
glTF) without Blender; bpy is imported only when a .blend file is met, so
indexing a folder of mesh files needs no Blender.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import hashlib
import logging
import os
import sqlite3
import sys
from typing import NamedTuple

from .. import logs
from ..core import ShapeDescriptor, rank
from ..core.parameters import AUTO_TOLERANCE, DEFAULT_METHOD, DEFAULT_TOP_K, DescriptorParameters
from .describers import SerialDescriber
from .file_problems import shown, shown_name, undecodable
from .reading import LIBRARY_SUFFIXES, file_shapes  # noqa: F401  (file_shapes: part of this module's API)
from .store import (INDEX_NAME, INDEX_SUFFIX, Entry, FileState, IndexUnwritable, OtherVersionIndex, ShapeIndex,
                    os_reason, versioned_path, why_unwritable)

_LOG = logging.getLogger(__name__)

_HASH_CHUNK = 16 << 20
# 3D formats an artist's library holds that this tool does not read: counted in every summary, never
# passed over silently (textures, .mtl and .bin files beside OBJ and glTF files are not counted).
UNREAD_FORMATS = frozenset((".fbx", ".usd", ".usda", ".usdc", ".usdz", ".abc", ".dae", ".3ds", ".x3d", ".wrl",
                            ".vrml", ".max", ".ma", ".mb", ".c4d", ".lwo", ".lxo", ".3mf", ".amf", ".dxf",
                            ".x", ".ms3d", ".ifc", ".step", ".stp", ".iges", ".igs", ".skp"))


@dataclass
class IndexReport:
    db_path: str
    indexed: list = field(default_factory=list)     # opened and read
    verified: list = field(default_factory=list)    # mtime changed, content did not
    unchanged: int = 0
    removed: list = field(default_factory=list)
    failed: dict = field(default_factory=dict)      # path -> reason (the file's content; recorded)
    not_read: dict = field(default_factory=dict)    # path -> reason outside the file (never recorded)
    shapes: int = 0
    skipped: dict = field(default_factory=dict)     # extension -> number of files not read
    messages: list = field(default_factory=list)
    cancelled: bool = False
    index_state: str = ""                           # what happened to the index: created, reused, ...
    readonly: str = ""                              # why the index was read as it is ("": it was written)
    from_index: bool = True                         # whether the index's shapes are part of the search
    in_memory: list = field(default_factory=list)   # [(Entry, ShapeDescriptor)] described for this query only
    stale: set = field(default_factory=set)         # paths whose shapes in the index are not the file's now

    def summary(self) -> str:
        described = "described in memory" if self.readonly else "indexed"
        text = (f"{self.shapes} shapes; {len(self.indexed)} file(s) {described}, {self.unchanged} unchanged, "
                f"{len(self.verified)} touched but unchanged, {len(self.removed)} removed, "
                f"{len(self.failed)} unreadable")
        if self.not_read:
            text += f", {len(self.not_read)} file(s) failed for a reason outside them (see the log)"
        if self.unread_formats():
            text += f"; {self.unread_formats()}"
        if self.cancelled:
            text += " (stopped before the end)"
        if self.index_state:
            text += f"; index {self.index_state}"
        return text

    def readonly_note(self) -> str:
        """What a search did with an index it could not write ("" when it wrote it)."""
        if not self.readonly:
            return ""
        return (f"index {self.db_path} cannot be written ({self.readonly}): searched as it is, "
                f"{len(self.in_memory)} shape(s) of {len(self.indexed)} file(s) it lacks described in memory "
                "for this query only, nothing written")

    def unread_formats(self) -> str:
        """The 3D files of formats this tool does not read, counted by extension, e.g. ``"skipped 3 files
        of formats this tool does not read: 2 .fbx, 1 .usdz"`` ("" when none; other files are not counted)."""
        found = {ext: n for ext, n in self.skipped.items() if ext in UNREAD_FORMATS}
        if not found:
            return ""
        total = sum(found.values())
        return (f"skipped {total} file{'s' if total > 1 else ''} of formats this tool does not read: "
                + ", ".join(f"{n} {ext}" for ext, n in sorted(found.items(), key=lambda e: (-e[1], e[0]))))

    def nothing_read(self, root: str) -> str:
        """Why a library gave no shape: its unreadable files and the extensions it skipped."""
        parts = []
        if self.not_read:
            parts.append(f"{len(self.not_read)} file(s) or folder(s) not read, e.g. {next(iter(self.not_read.values()))}")
        if self.failed:
            parts.append(f"{len(self.failed)} unreadable file(s), e.g. {next(iter(self.failed.values()))}")
        if self.skipped:
            parts.append(f"skipped {self.skipped_text()} (this tool reads {', '.join(sorted(LIBRARY_SUFFIXES))})")
        return f"{shown(root)}: no shape could be read (" + ("; ".join(parts) or "the folder holds no files") + ")"

    def skipped_text(self) -> str:
        """Which files were not mesh files, e.g. ``"12 .fbx, 3 .txt"`` ("" when none)."""
        return ", ".join(f"{n} {shown(ext) or '(no extension)'}" for ext, n in sorted(self.skipped.items()))


# -- where the index lives ---------------------------------------------------------------------


def default_index_path(root: str) -> str:
    """The index of the library at ``root`` in the user's cache, named after the library and keyed by its path."""
    root = os.path.abspath(root)
    key = hashlib.blake2b(os.fsencode(root), digest_size=8).hexdigest()
    label = "".join(c if c.isascii() and (c.isalnum() or c in "-_") else "_" for c in os.path.basename(root))[:40]
    return os.path.join(cache_dir(), f"{label or 'library'}-{key}{INDEX_SUFFIX}")


def beside_index_path(root: str) -> str:
    """The opt-in index kept in the library folder itself (``<root>/.reeb_index.sqlite``)."""
    return os.path.join(os.path.abspath(root), INDEX_NAME)


def cache_dir() -> str:
    """The folder of the user's indexes: the extension's user folder inside Blender, else the platform cache."""
    path = None
    if sys.modules.get("bpy") is not None:  # inside Blender: the extension's own user folder
        from .blend_files import user_cache_dir

        path = user_cache_dir(__package__.rsplit(".", 2)[0])
    if path is None:
        path = os.path.join(_platform_cache(), "reeb_addon", "indexes")
    return path                      # made by the first run that writes an index there


def _platform_cache() -> str:
    home = os.path.expanduser("~")
    if sys.platform == "win32":
        return os.environ.get("LOCALAPPDATA") or os.path.join(home, "AppData", "Local")
    if sys.platform == "darwin":
        return os.path.join(home, "Library", "Caches")
    return os.environ.get("XDG_CACHE_HOME") or os.path.join(home, ".cache")


def in_local_cache(db_path: str) -> bool:
    """Whether an index is in the user's own cache folder on a local disk (WAL is safe there only:
    a studio's home folders, and so their caches, can be on a network share)."""
    folder = os.path.dirname(os.path.abspath(db_path))
    return folder == os.path.abspath(cache_dir()) and not _on_network_file_system(folder)


# File system types of /proc/mounts on which SQLite's WAL (shared memory across hosts) is unsafe.
_NETWORK_FILE_SYSTEMS = ("nfs", "nfs4", "cifs", "smb3", "smbfs", "afs", "ceph", "glusterfs", "lustre", "9p",
                         "fuse.sshfs", "fuse.glusterfs", "fuse.cephfs", "beegfs", "gpfs")


def _on_network_file_system(folder: str, mounts: str | None = None) -> bool:
    """Linux: the type of the mount holding ``folder`` (the longest mount point above it) in
    ``mounts`` (the text of /proc/mounts, read when not given) is a network file system. Elsewhere,
    or when /proc/mounts cannot be read, False (the local-disk default)."""
    if mounts is None:
        try:
            with open("/proc/mounts", encoding="utf-8", errors="replace") as fh:
                mounts = fh.read()
        except OSError:
            return False
    table = [line.split()[1:3] for line in mounts.splitlines() if len(line.split()) >= 3]
    real = os.path.realpath(folder)
    holding = [(point, kind) for point, kind in table if real == point or real.startswith(point.rstrip("/") + "/")]
    return bool(holding) and max(holding, key=lambda m: len(m[0]))[1] in _NETWORK_FILE_SYSTEMS


# -- one run ----------------------------------------------------------------------------------


class Step(NamedTuple):
    """One step of a run: ``i`` of ``n`` done, at ``path`` (``n`` is 0 while the folders are listed)."""

    i: int
    n: int
    path: str
    phase = "describing"


class ListStep(Step):
    __slots__ = ()
    phase = "listing"


class CheckStep(Step):
    __slots__ = ()
    phase = "checking"


@dataclass
class _Job:
    """A file to describe: its new state, and whether its content is the one already indexed."""

    path: str
    state: object
    same_content: bool


class IndexRun:
    """Indexing of one library: ``for i, n, path in run.steps(): ...``; then ``run.report``.

    In this process: the folder walk (one :class:`ListStep` per folder), then every
    file's size and mtime (and, where they changed, its content hash) compared with
    the index (one :class:`CheckStep` per file), which leaves the files to describe;
    those go to the ``describer`` (this process by default, or worker processes, or a
    Dask cluster: :mod:`.describers`), and each result is written as it arrives, one
    transaction per file, one :class:`Step` after each. Stopping early (``run.cancel()``,
    or closing the generator) leaves the index with every completed file; the next run
    picks up the rest.
    """

    def __init__(self, root: str, parameters: DescriptorParameters = DescriptorParameters(),
                 db_path: str | None = None, suffixes=LIBRARY_SUFFIXES, log=None, describer=None,
                 readonly: bool | None = False):
        self.root = os.path.abspath(root)
        self.readonly = readonly        # False: write the index; True: read it as it is; None: as it allows
        if not os.path.exists(self.root):
            raise ValueError(f"library folder {shown(self.root)} does not exist")
        if not os.path.isdir(self.root):
            raise ValueError(f"{shown(self.root)} is a file, not a folder: give the folder that holds the library")
        self.parameters = parameters
        self.suffixes = suffixes
        self.describer = describer or SerialDescriber()
        self.report = IndexReport(db_path or default_index_path(self.root))
        self.say = log or self.report.messages.append
        self.files: list[str] = []
        self._cancel = False

    def cancel(self) -> None:
        self._cancel = True

    def steps(self):
        """Yields a :class:`Step` after each folder, file checked and file described; see the class docstring."""
        yield from self._walk()
        report = self.report
        with self._open_index() as idx:
            try:
                known, described = idx.known_files(), idx.described_files()
                for path in sorted(set(known) - set(self.files)):
                    self._drop(idx, path)
                    report.removed.append(path)
                jobs = {}
                for k, path in enumerate(self.files):
                    job = yield from self._plan(idx, path, known.get(path), path in described, k)
                    if job is not None:
                        jobs[path] = job
                    if self._cancel:
                        report.cancelled = True
                        return
                yield from self._describe(idx, jobs)
                if self.readonly:
                    self.say(report.readonly_note())
                else:
                    idx.pack()
            except sqlite3.OperationalError as exc:      # the disk filled up, the share went read-only
                raise IndexUnwritable(report.db_path, str(exc), created=False) from None
            finally:
                report.failed.update({p: e for p, e in idx.failures().items()
                                      if p not in report.failed and p not in report.stale})
                report.shapes = idx.count(leaving_out=report.stale) + len(report.in_memory)

    def _open_index(self):
        """The index at the report's path, or this version's own beside an index of another version; read
        as it is when it cannot be written and the run allows it (``readonly`` None), or asked (True)."""
        path = self.report.db_path
        if self.readonly is not False:
            why = _why_not_here(path)
            if self.readonly or why is not None:
                self.readonly, self.report.readonly = True, why or "asked to read it only"
                return self._open_to_read(path)
        _LOG.debug("index %s: opening for writing", path)
        try:
            _make_folder(path)
            idx = ShapeIndex(path, self.parameters.signature, log=self.say, wal=in_local_cache(path))
        except OtherVersionIndex as exc:
            own = versioned_path(path)
            self.say(f"{exc}: left as it is; this version uses {own}")
            self.report.db_path = own
            idx = ShapeIndex(own, self.parameters.signature, log=self.say, wal=in_local_cache(own))
        self.report.index_state = idx.state
        return idx

    def _open_to_read(self, path: str):
        """The index read as it is, or nothing (none there, or another version's): all described in memory."""
        report = self.report
        if os.path.exists(path) and os.path.getsize(path) > 0:
            try:
                idx = ShapeIndex(path, self.parameters.signature, readonly=True)
                if idx.set_id is not None:
                    report.index_state = f"read as it is ({report.readonly})"
                    return idx
                idx.close()
                report.index_state = f"read as it is ({report.readonly}), without these parameters"
            except OtherVersionIndex as exc:
                report.index_state = f"not used ({exc}; {report.readonly})"
        else:
            report.index_state = f"not there and not created ({report.readonly})"
        report.from_index = False
        return _NoIndex()

    def _drop(self, idx, path: str) -> None:
        if self.readonly:
            self.report.stale.add(path)
        else:
            idx.drop_file(path)

    def _walk(self):
        """Library files of the root (hidden ones left out), a step per folder; odd names and folders reported."""
        report, out = self.report, []

        def unreadable_folder(exc):
            where = exc.filename if isinstance(exc.filename, str) else self.root
            report.not_read[where] = f"folder {shown(where)}: cannot be read ({exc.strerror or exc})"

        for k, (d, dirs, files) in enumerate(os.walk(self.root, onerror=unreadable_folder)):
            for name in [x for x in dirs if undecodable(x)]:
                where = os.path.join(d, name)
                report.not_read[where] = (f"folder {shown(where)}: its name is not UTF-8 text; rename it to "
                                          "search what it holds")
            dirs[:] = sorted(x for x in dirs if not x.startswith(".") and not undecodable(x))
            for f in sorted(files):
                if f.startswith("."):
                    continue
                path = os.path.join(d, f)
                if not f.lower().endswith(self.suffixes):
                    ext = os.path.splitext(f)[1].lower()
                    report.skipped[ext] = report.skipped.get(ext, 0) + 1
                elif undecodable(f):
                    report.not_read[path] = (f"{shown_name(path)}: its name is not UTF-8 text, which the index "
                                             "stores; rename the file to search it")
                else:
                    out.append(path)
            yield ListStep(k, 0, d)
            if self._cancel:
                break
        self.files = out

    def _plan(self, idx: ShapeIndex, path: str, old, described: bool, k: int):
        """The job for ``path``, or None when the index is up to date for it (recorded in the report).

        A generator: yields a :class:`CheckStep` after the file (and after each chunk it hashes).
        """
        report, n = self.report, len(self.files)
        step = CheckStep(k, n, path)
        try:
            st = os.stat(path)
            state = FileState(st.st_size, st.st_mtime_ns, "")
            if old is not None and (old.size, old.mtime_ns) == (state.size, state.mtime_ns) and described:
                report.unchanged += 1
                yield step
                return None
            digest = hashlib.blake2b(digest_size=16)
            with open(path, "rb") as fh:
                for block in iter(lambda: fh.read(_HASH_CHUNK), b""):
                    digest.update(block)
                    if len(block) == _HASH_CHUNK:
                        yield step
            state = FileState(state.size, state.mtime_ns, digest.hexdigest())
        except OSError as exc:
            report.not_read[path] = f"{shown_name(path)}: cannot be read ({exc.strerror or exc})"
            yield step
            return None
        yield step
        same_content = old is not None and old.content_hash == state.content_hash
        if same_content and described:
            if not self.readonly:
                idx.touch_file(path, state)
            report.verified.append(path)
            return None
        return _Job(path, state, same_content)

    def _describe(self, idx: ShapeIndex, jobs: dict):
        results = self.describer.run(list(jobs), self.parameters)
        try:
            for i, result in enumerate(results):
                self._write(idx, jobs[result.path], result)
                yield Step(i, len(jobs), result.path)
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
                error = f"{shown_name(job.path)}: {exc}"
        if error is not None and not result.recorded:
            # Not the file's fault: reported, logged, nothing recorded, so the next run reads it again.
            self.report.not_read[job.path] = error
            if result.detail:
                logs.failure(_LOG, error, result.detail)
            else:
                _LOG.error("%s", error)
            if not job.same_content or not os.path.exists(job.path):
                self._drop(idx, job.path)       # its old descriptors describe content that is gone
            return
        if error is not None:
            self.report.failed[job.path] = error
            _LOG.warning("unreadable (recorded against the file): %s", error)
        if self.readonly:                       # for this query only
            self.report.stale.add(job.path)
            if error is None:
                self.report.in_memory += [(Entry(job.path, name), d) for name, d in shapes]
                self.report.indexed.append(job.path)
            return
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
                  index_tolerance: int | None | str = AUTO_TOLERANCE,
                  parameters: DescriptorParameters = DescriptorParameters(),
                  db_path: str | None = None, rerank: bool | None = False,
                  report: IndexReport | None = None) -> list[Entry]:
    """The ``top_k`` shapes of ``root``'s index most like ``query`` (index it first); ``rerank``: by the
    neighbourhoods of the best results (:func:`~reeb_addon.core.rank`; None: the surfaces' default).
    ``report``: of the run just made, whose shapes described in memory (an index it could not write)
    are searched with the index's, and whose files changed since are left out of the index's."""
    db_path = db_path or (report.db_path if report is not None else default_index_path(root))
    ranking = dict(method=method, top_k=top_k, index_tolerance=index_tolerance, rerank=rerank)
    if report is not None and (report.in_memory or report.stale or not report.from_index):
        return _query_with_memory(query, db_path, parameters, report, ranking)
    if not os.path.exists(db_path):
        raise ValueError(f"{shown(root)} has no index yet: index it first")
    with ShapeIndex(db_path, parameters.signature, readonly=True) as idx:
        table, ids = idx.table()
        ranked = rank(query, table, **ranking)
        entries = idx.entries_for(ids[[r.position for r in ranked]])
        why = (_why(query, table.fused, idx.descriptor(entries[0].path, entries[0].name))
               if ranked and method == "fused" and table.fused is not None else "")
    return _ranked_entries(entries, ranked, why)


def _why(query, table, top) -> str:
    from ..core.search.explain import why_line

    return why_line(table, query, top)


def _ranked_entries(entries, ranked, why: str) -> list[Entry]:
    """The ranked entries, the first with the why-this-match line of a fused search."""
    return [Entry(e.path, e.name, r.dissimilarity, r.tier, why if i == 0 else "")
            for i, (e, r) in enumerate(zip(entries, ranked))]


def _query_with_memory(query, db_path, parameters, report: IndexReport, ranking: dict) -> list[Entry]:
    """The ranking of the index's shapes still true to their files, and of those described in memory."""
    entries, descriptors = [], []
    if report.from_index:
        with ShapeIndex(db_path, parameters.signature, readonly=True) as idx:
            for e in idx.entries():
                if e.path not in report.stale:
                    entries.append(e)
                    descriptors.append(idx.descriptor(e.path, e.name))
    for e, d in report.in_memory:
        entries.append(e)
        descriptors.append(d)
    ranked = rank(query, descriptors, **ranking)
    why = ""
    if ranked and ranking["method"] == "fused":
        from ..core import FusedTable

        why = _why(query, FusedTable.from_descriptors(descriptors), descriptors[ranked[0].position])
    return _ranked_entries([entries[r.position] for r in ranked], ranked, why)


class _NoIndex:
    """No index to read (none there and none can be made, or another version's): a run describes
    every file in memory."""

    def known_files(self):
        return {}

    def described_files(self):
        return set()

    def failures(self):
        return {}

    def count(self, leaving_out=()):
        return 0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass


def _why_not_here(path: str) -> str | None:
    """Why an index cannot be written at ``path`` (its folder not there and not to be made, read-only,
    permission, disk full), or None."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        parent = folder
        while parent and not os.path.isdir(parent):
            parent = os.path.dirname(parent)
        return why_unwritable(os.path.join(parent, INDEX_NAME)) if parent else "its folder does not exist"
    return why_unwritable(path)


def _make_folder(path: str) -> None:
    """The folder of the index in the user's cache, made on first use."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder) and folder == os.path.abspath(cache_dir()):
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError as exc:
            raise IndexUnwritable(path, os_reason(exc), created=True) from None
