"""A shape index on disk: one SQLite file per library (no bpy here).

Tables::

    meta(key PRIMARY KEY, value)              the schema version
    files(path PRIMARY KEY, size, mtime_ns, content_hash, indexed_at)
    parameter_sets(id PRIMARY KEY, signature UNIQUE, last_used)
    described(path -> files, set_id -> parameter_sets, error)   a file described with a set
    shapes(path, set_id -> described, name, n_endpoints, n_loops, features BLOB, channels BLOB,
           profiles BLOB, descriptor BLOB)
    packed(set_id -> parameter_sets, name, part, data)   every shape of a set, a few blobs per column

**Several parameter sets.** Descriptors are keyed by the parameters that made
them (:attr:`~reeb_addon.core.parameters.DescriptorParameters.signature`), so
switching between sets re-reads only what a set has not described yet, and
switching back costs nothing. Pruning rule: the index keeps the
:data:`MAX_PARAMETER_SETS` most recently used sets; opening it with another
set drops the least recently used one with all its descriptors. A file whose
content changed loses its descriptors under every set (they describe the old
content) and is described again under each set when that set is next used.

``features`` is the raw little-endian float64 (n, 3) array, ``channels`` the
fused descriptor's (spectrum | sh | d2 | hks) row and ``profiles`` its (n, P) path
profiles (empty without channels; n is the endpoint count of the paths' own
intrinsic skeleton, packed as ``f_profile_counts``), so a query loads every shape with one
SELECT and one ``np.frombuffer`` per column; ``descriptor`` is
:meth:`ShapeDescriptor.to_bytes`. **Packed columns:** the first query after a
change gathers every shape of its parameter set into one row of ``packed``
(little-endian blobs per column, in parts of at most 64 MiB, as SQLite
limits a blob to 1 GB; channels and profiles in float32, as the ranking uses them,
with each shape's profile norm, and each shape's local scale per fused channel
(:mod:`~reeb_addon.core.search.fusion`), computed there over the whole set) and later queries
read those alone (a million shapes in well under a second,
where a row per shape takes seconds); any write to a set's shapes drops its
packed row in the same transaction. Nothing read back is ever unpickled or
evaluated: blobs are parsed by :meth:`ShapeDescriptor.from_bytes` and
length-checked.

**Whose file it is.** An index is marked as this tool's in its SQLite header
(``PRAGMA application_id``, :data:`APPLICATION_ID`) and by its ``meta``
table. Only such a file, or a file with an index's name
(``*`` :data:`INDEX_SUFFIX`), is ever replaced: one that fails SQLite's
integrity check is renamed to ``<name>.corrupt-<time>`` and rebuilt (the
caller is told; ``state`` says created, reused or set aside, and only a file
that was there and unreadable is set aside). An index that cannot be
written (read-only, permission denied, disk full) raises
:class:`IndexUnwritable`, which says why and names the next step. Anything else at the path - a folder, the user's mesh or
notes - is refused with :class:`IndexPathError` and left as it is
(:func:`check_index_path`). An index written by another version of this
schema is left untouched too: :class:`OtherVersionIndex` tells the caller,
which uses :func:`versioned_path` instead, so two versions sharing a library
never undo each other's work.

**Shared storage.** WAL needs shared memory, which network file systems do
not give; ``wal=False`` (any index not in the user's local cache) uses
SQLite's rollback journal, where one writer at a time holds the lock and
readers wait. Either way there is one transaction per library file, so a
process killed mid-indexing leaves the index with every file that was
completed. A reader (``readonly=True``: a query) opens the file read-only
(``mode=ro``, or ``immutable=1`` on a share that cannot lock)
and writes nothing, not even its packed row (the writer packs at the end of
a run, :meth:`ShapeIndex.pack`).
"""

from __future__ import annotations

from dataclasses import dataclass
import errno
import hashlib
import json
import os
import sqlite3
import tempfile
import time

import numpy as np

from ..core import DescriptorTable, FusedTable, ShapeDescriptor
from ..core.descriptors.channels import CHANNEL_SIZES
from ..core.search.fusion import CHANNELS

# 3: faults of content only; heat kernel; local scales. 4: intrinsic path profiles. 5: the spectrum's proxy
# decimated in QEM's block order (a shape's version-4 descriptor is up to fused D 0.03 from its own).
SCHEMA_VERSION = 6
INDEX_SUFFIX = ".reeb_index.sqlite"
INDEX_NAME = INDEX_SUFFIX             # the file name of an index kept beside its library (opt-in)
APPLICATION_ID = 0x52454542           # "REEB": SQLite's header field naming the application of a file
MAX_PARAMETER_SETS = 4
_SQLITE_MAGIC = b"SQLite format 3\x00"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS files (
    path TEXT PRIMARY KEY, size INTEGER NOT NULL, mtime_ns INTEGER NOT NULL,
    content_hash TEXT NOT NULL, indexed_at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS parameter_sets (
    id INTEGER PRIMARY KEY, signature TEXT NOT NULL UNIQUE, last_used REAL NOT NULL);
CREATE TABLE IF NOT EXISTS described (
    path TEXT NOT NULL REFERENCES files(path) ON DELETE CASCADE,
    set_id INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
    error TEXT, PRIMARY KEY (path, set_id));
CREATE TABLE IF NOT EXISTS shapes (
    id INTEGER PRIMARY KEY, path TEXT NOT NULL, set_id INTEGER NOT NULL,
    name TEXT NOT NULL, n_endpoints INTEGER NOT NULL, n_loops INTEGER NOT NULL, features BLOB NOT NULL,
    channels BLOB NOT NULL, profiles BLOB NOT NULL, descriptor BLOB NOT NULL,
    UNIQUE (path, set_id, name),
    FOREIGN KEY (path, set_id) REFERENCES described(path, set_id) ON DELETE CASCADE);
CREATE INDEX IF NOT EXISTS shapes_by_set ON shapes (set_id, n_endpoints);
CREATE TABLE IF NOT EXISTS packed (
    set_id INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
    name TEXT NOT NULL, part INTEGER NOT NULL, data BLOB NOT NULL, PRIMARY KEY (set_id, name, part));
"""
_PACKED = ("a_ids", "b_counts", "c_loops", "d_features", "e_channels", "f_profiles", "f_profile_counts",
           "g_scales")  # in this order
_PACKED_PART = 64 << 20


class IndexPathError(ValueError):
    """A path that must not be used as an index (a folder, or a file that is not an index of this tool)."""


class IndexUnwritable(ValueError):
    """An index that cannot be created or written at its path; the message says why and what to do."""

    def __init__(self, path: str, why: str, created: bool):
        super().__init__(f"index {path} could not be {'created' if created else 'written'} ({why}): give a "
                         "writable place with --index PATH, or set XDG_CACHE_HOME to a writable folder "
                         "for the default one")
        self.why = why


def why_unwritable(path: str) -> str | None:
    """Why the index at ``path`` cannot be created or written here (read-only, permission denied, disk
    full), or None when it can. Nothing is changed: the index is opened for writing and closed, and an
    unnamed file is made and dropped in its folder, where SQLite keeps its journal."""
    folder = os.path.dirname(os.path.abspath(path))
    try:
        if os.path.exists(path):
            with open(path, "r+b"):
                pass
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        return os_reason(exc)
    return None


def os_reason(exc: OSError) -> str:
    """An OSError as the few words a user acts on."""
    return {errno.EROFS: "read-only file system", errno.EACCES: "permission denied", errno.EPERM:
            "permission denied", errno.ENOSPC: "disk full", errno.EDQUOT: "disk quota exceeded",
            errno.ENOENT: "its folder does not exist"}.get(exc.errno, exc.strerror or str(exc))


def _sqlite_reason(exc: sqlite3.Error, path: str) -> str:
    text = str(exc)
    if "readonly" in text:
        return "read-only"
    if "full" in text:
        return "disk full"
    return why_unwritable(path) or text


class OtherVersionIndex(Exception):
    """The index at a path was written by another version of this schema; it is left as it is."""

    def __init__(self, path: str, version):
        super().__init__(f"index {path} was written by another version of reeb_addon (schema {version})")
        self.version = version


def check_index_path(path: str) -> None:
    """Raise :class:`IndexPathError` unless ``path`` may hold this tool's index; see the module docstring."""
    if os.path.isdir(path):
        raise IndexPathError(f"{path} is a folder, not an index file (give a file, e.g. {path}/{INDEX_NAME})")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise IndexPathError(f"the folder of the index {path} does not exist")
    made_by_someone = os.path.exists(path) and os.path.getsize(path) > 0     # an empty file is a new index
    if made_by_someone and not (path.endswith(INDEX_SUFFIX) or is_our_index(path)):
        raise IndexPathError(f"{path} is not an index of this tool, and is left as it is: give a new file "
                             f"name, an existing index, or a name ending in {INDEX_SUFFIX}")


def is_our_index(path: str) -> bool:
    """Whether the file at ``path`` says it is this tool's index (header mark, or an older index's meta table)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(100)
    except OSError:
        return False
    if len(head) < 100 or not head.startswith(_SQLITE_MAGIC):
        return False
    if int.from_bytes(head[68:72], "big") == APPLICATION_ID:
        return True
    try:
        conn = sqlite3.connect(f"file:{_uri_path(path)}?mode=ro", uri=True)
        try:
            return conn.execute("SELECT 1 FROM meta WHERE key = 'schema'").fetchone() is not None
        finally:
            conn.close()
    except sqlite3.Error:
        return False


def versioned_path(path: str, version: int = SCHEMA_VERSION) -> str:
    """The index this schema version uses where another version's index is: ``x.v2.reeb_index.sqlite``."""
    stem = path[: -len(INDEX_SUFFIX)] if path.endswith(INDEX_SUFFIX) else path
    return f"{stem}.v{version}{INDEX_SUFFIX}"


def _uri_path(path: str) -> str:
    from urllib.parse import quote

    return quote(os.path.abspath(path))


@dataclass(frozen=True)
class FileState:
    size: int
    mtime_ns: int
    content_hash: str


@dataclass
class Entry:
    """One shape of the index."""

    path: str
    name: str
    dissimilarity: float = float("nan")
    tier: int = 0          # of a ranked entry: 0 passed the endpoint-count index, 1 listed after those
    why: str = ""          # of a fused search's top entry: which channels agree (core/search/explain.py)


def _columns(d: ShapeDescriptor) -> tuple:
    """(n_endpoints, n_loops, features, channels, profiles, descriptor) of one shape's row."""
    c = d.channels
    return (d.n_endpoints, d.n_loops, np.ascontiguousarray(d.features, "<f8").tobytes(),
            b"" if c is None else np.ascontiguousarray(c.vector(), "<f8").tobytes(),
            b"" if c is None else np.ascontiguousarray(c.profiles, "<f8").tobytes(), d.to_bytes())


def _local_scales(table: DescriptorTable) -> bytes:
    """Every shape's local scale per fused channel (:meth:`FusedTable.library_scales`), packed with the
    set's columns so it is refreshed whenever a write drops them; empty without channels."""
    if table.fused is None:
        return b""
    return np.ascontiguousarray(table.fused.scales, "<f8").tobytes()


def content_hash(path: str) -> str:
    h = hashlib.blake2b(digest_size=16)
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _schema_version(conn) -> str | None:
    """The schema an index says it has; None for a new, empty file; DatabaseError when it is not ours."""
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    if not tables:
        return None
    if "meta" not in tables:
        raise sqlite3.DatabaseError("not a reeb_addon index")
    row = conn.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
    return row[0] if row else None


def _close_quietly(conn) -> None:
    try:
        if conn is not None:
            conn.close()
    except sqlite3.Error:
        pass


class ShapeIndex:
    """The SQLite index of one library, seen through one parameter set; see the module docstring.

    ``signature``: the signature tuple of the descriptors this view reads and
    writes (``DescriptorParameters.signature`` or ``ShapeDescriptor.signature``).
    """

    def __init__(self, db_path: str, signature: tuple, log=None, readonly: bool = False, wal: bool = True):
        self.db_path = db_path
        self.signature = tuple(signature)
        self._signature_text = json.dumps(list(signature))    # the signature as the parameter_sets table holds it
        self.log = log or (lambda msg: None)
        self.readonly = readonly
        if readonly:
            self.conn = self._open_to_read()
            self.set_id = self._find_parameter_set()
        else:
            self.conn = self._open(wal)
            self.set_id = self._use_parameter_set()

    # -- opening, and recovering from a broken file -----------------------------------------

    def _connect(self):
        conn = sqlite3.connect(self.db_path, timeout=30, isolation_level=None)
        conn.execute("PRAGMA foreign_keys = ON")
        return conn

    def _open(self, wal: bool):
        """The index for writing; ``state`` says what happened: created, reused, or set aside and rebuilt."""
        check_index_path(self.db_path)
        new = not os.path.exists(self.db_path) or os.path.getsize(self.db_path) == 0
        why = why_unwritable(self.db_path)
        if why is not None:
            raise IndexUnwritable(self.db_path, why, created=new)
        self.state = "created" if new else "reused"
        try:
            try:
                conn = self._connect()
                if conn.execute("PRAGMA quick_check").fetchone()[0] != "ok":
                    raise sqlite3.DatabaseError("integrity check failed")
                version = _schema_version(conn)
            except sqlite3.OperationalError:
                raise                                     # cannot open, read-only, full: not the file's content
            except sqlite3.DatabaseError as exc:          # not a database, malformed: the file's content
                _close_quietly(locals().get("conn"))
                conn, version = self._set_aside(exc), None
            if version not in (None, str(SCHEMA_VERSION)):
                conn.close()
                raise OtherVersionIndex(self.db_path, version)
            conn.execute(f"PRAGMA journal_mode = {'WAL' if wal else 'DELETE'}")
            conn.executescript(_SCHEMA)
            with conn:
                conn.execute("BEGIN")
                conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                conn.execute("INSERT OR REPLACE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
        except sqlite3.OperationalError as exc:
            _close_quietly(locals().get("conn"))
            raise IndexUnwritable(self.db_path, _sqlite_reason(exc, self.db_path), created=new) from None
        return conn

    def _set_aside(self, exc):
        """A damaged index of ours (or so named) is renamed, never deleted; a new one is made."""
        aside = f"{self.db_path}.corrupt-{time.strftime('%Y%m%d-%H%M%S')}"
        moved = []
        try:
            for suffix in ("", "-wal", "-shm", "-journal"):
                if os.path.exists(self.db_path + suffix):
                    os.replace(self.db_path + suffix, aside + suffix)
                    moved.append(suffix)
        except OSError as err:
            raise IndexUnwritable(self.db_path, f"it is unreadable ({exc}) and could not be set aside: "
                                  f"{os_reason(err)}", created=False) from None
        self.log(f"index {self.db_path} was unreadable ({exc}); moved to {aside} and a new one created")
        self.state = f"set aside (unreadable: moved to {aside}) and created anew"
        return self._connect()

    def _open_to_read(self):
        self.state = "read as it is"
        try:
            try:
                conn = sqlite3.connect(f"file:{_uri_path(self.db_path)}?mode=ro", uri=True, timeout=30)
                version = _schema_version(conn)
            except sqlite3.OperationalError:
                # A file system without locks (a read-only share): read it as a file nothing changes.
                conn = sqlite3.connect(f"file:{_uri_path(self.db_path)}?immutable=1", uri=True, timeout=30)
                version = _schema_version(conn)
        except sqlite3.DatabaseError as exc:
            raise ValueError(f"index {self.db_path} cannot be read ({exc}): index the library again") from None
        if version != str(SCHEMA_VERSION):
            conn.close()
            raise OtherVersionIndex(self.db_path, version)
        return conn

    def _find_parameter_set(self) -> int | None:
        row = self.conn.execute("SELECT id FROM parameter_sets WHERE signature = ?", (self._signature_text,)).fetchone()
        return None if row is None else int(row[0])

    def _use_parameter_set(self) -> int:
        """This view's set id; made on first use, dropping the least recently used beyond the limit."""
        with self.conn:
            self.conn.execute("BEGIN")
            self.conn.execute("INSERT OR IGNORE INTO parameter_sets (signature, last_used) VALUES (?, ?)",
                              (self._signature_text, time.time()))
            self.conn.execute("UPDATE parameter_sets SET last_used = ? WHERE signature = ?",
                              (time.time(), self._signature_text))
            set_id = self.conn.execute("SELECT id FROM parameter_sets WHERE signature = ?",
                                       (self._signature_text,)).fetchone()[0]
            stale = self.conn.execute("SELECT id, signature FROM parameter_sets WHERE id != ? "
                                      "ORDER BY last_used DESC LIMIT -1 OFFSET ?",
                                      (set_id, MAX_PARAMETER_SETS - 1)).fetchall()
            for old_id, old_signature in stale:
                self.conn.execute("DELETE FROM parameter_sets WHERE id = ?", (old_id,))
                self.log(f"index {self.db_path}: dropped the descriptors of the least recently used "
                         f"parameters {old_signature} (an index keeps {MAX_PARAMETER_SETS} sets)")
        return int(set_id)

    def parameter_sets(self) -> list[tuple]:
        """Signatures of the parameter sets the index holds, most recently used first."""
        rows = self.conn.execute("SELECT signature FROM parameter_sets ORDER BY last_used DESC")
        return [tuple(json.loads(r[0])) for r in rows]

    def close(self):
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- writing --------------------------------------------------------------------------

    def known_files(self) -> dict[str, FileState]:
        rows = self.conn.execute("SELECT path, size, mtime_ns, content_hash FROM files")
        return {p: FileState(s, m, h) for p, s, m, h in rows}

    def described_files(self) -> set[str]:
        """Paths described (or found unreadable) under this view's parameters."""
        return {r[0] for r in self.conn.execute("SELECT path FROM described WHERE set_id = ?", (self.set_id,))}

    def put_file(self, path: str, state: FileState, shapes, error: str | None = None) -> None:
        """A new or changed file: forget its old descriptors (every set), store these, in one transaction."""
        with self.conn:
            self.conn.execute("BEGIN")
            self.conn.execute("DELETE FROM files WHERE path = ?", (path,))
            self.conn.execute("DELETE FROM packed")  # the file's old shapes were in every set's
            self.conn.execute("INSERT INTO files VALUES (?, ?, ?, ?, ?)",
                              (path, state.size, state.mtime_ns, state.content_hash, time.time()))
            self._insert_described(path, shapes, error)

    def put_described(self, path: str, shapes, error: str | None = None) -> None:
        """An unchanged file described under this view's parameters for the first time."""
        with self.conn:
            self.conn.execute("BEGIN")
            self.conn.execute("DELETE FROM described WHERE path = ? AND set_id = ?", (path, self.set_id))
            self.conn.execute("DELETE FROM packed WHERE set_id = ?", (self.set_id,))
            self._insert_described(path, shapes, error)

    def _insert_described(self, path, shapes, error) -> None:
        self.conn.execute("INSERT INTO described VALUES (?, ?, ?)", (path, self.set_id, error))
        self.conn.executemany(
            "INSERT INTO shapes (path, set_id, name, n_endpoints, n_loops, features, channels, profiles, descriptor)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", [(path, self.set_id, name, *_columns(d)) for name, d in shapes])

    def touch_file(self, path: str, state: FileState) -> None:
        """Record a new size/mtime for a file whose content did not change."""
        with self.conn:
            self.conn.execute("UPDATE files SET size = ?, mtime_ns = ? WHERE path = ?",
                              (state.size, state.mtime_ns, path))

    def drop_file(self, path: str) -> None:
        with self.conn:
            self.conn.execute("BEGIN")
            self.conn.execute("DELETE FROM files WHERE path = ?", (path,))
            self.conn.execute("DELETE FROM packed")

    # -- reading (this view's parameters only) ---------------------------------------------

    def entries(self) -> list[Entry]:
        return [Entry(p, n) for p, n in
                self.conn.execute("SELECT path, name FROM shapes WHERE set_id = ? ORDER BY id", (self.set_id,))]

    def failures(self) -> dict[str, str]:
        return dict(self.conn.execute("SELECT path, error FROM described WHERE set_id = ? AND error IS NOT NULL",
                                      (self.set_id,)))

    def descriptor(self, path: str, name: str) -> ShapeDescriptor:
        row = self.conn.execute("SELECT descriptor FROM shapes WHERE path = ? AND name = ? AND set_id = ?",
                                (path, name, self.set_id)).fetchone()
        if row is None:
            raise KeyError((path, name))
        return ShapeDescriptor.from_bytes(row[0])

    def table(self) -> tuple[DescriptorTable, np.ndarray]:
        """Every shape packed for ranking, and the row id of each (names are fetched for results only).

        Read from the packed row when there is one, else gathered from the shapes and packed for
        the next query. The fused channels are part of the table when every shape has them.
        """
        parts = self.conn.execute("SELECT name, data FROM packed WHERE set_id = ? ORDER BY name, part",
                                  (self.set_id,)).fetchall()
        if parts:
            joined: dict = {}
            for name, data in parts:
                joined.setdefault(name, []).append(data)
            del parts
            row = tuple(b"".join(joined.pop(name, [b""])) for name in _PACKED)
        else:
            row = self._gathered()
            if not self.readonly:
                self._store_packed(row)
        return self._unpacked(row)

    def pack(self) -> None:
        """Gather this set's shapes into its packed row unless it is there (the writer, at the end of a run)."""
        if self.conn.execute("SELECT 1 FROM packed WHERE set_id = ? LIMIT 1", (self.set_id,)).fetchone() is None:
            self._store_packed(self._gathered())

    def count(self, leaving_out=()) -> int:
        """Number of shapes under this view's parameters (but those of the files ``leaving_out``)."""
        total = self.conn.execute("SELECT count(*) FROM shapes WHERE set_id = ?", (self.set_id,)).fetchone()[0]
        left = sum(self.conn.execute("SELECT count(*) FROM shapes WHERE set_id = ? AND path = ?",
                                     (self.set_id, path)).fetchone()[0] for path in leaving_out)
        return total - left

    def _gathered(self) -> tuple:
        rows = self.conn.execute("SELECT id, n_endpoints, n_loops, features, channels, profiles FROM shapes "
                                 "WHERE set_id = ? ORDER BY n_endpoints, id", (self.set_id,)).fetchall()
        n = len(rows)
        # Sorted by endpoint count, each count's rows are one block: the table's groups are views.
        ints = [np.fromiter((r[c] for r in rows), dtype="<i8", count=n).tobytes() for c in range(3)]
        fused = n > 0 and all(len(r[4]) for r in rows)
        floats = [b"".join(r[3] for r in rows)]
        for c in (4, 5):
            blob = b"".join(r[c] for r in rows) if fused else b""
            floats.append(np.frombuffer(blob, dtype="<f8").astype("<f4").tobytes())
        # The paths' skeleton is not the paper's: its profiles have a count of their own.
        row_bytes = 8 * CHANNEL_SIZES[0]
        profile_counts = np.fromiter((len(r[5]) // row_bytes for r in rows), dtype="<i8", count=n) if fused else []
        del rows
        packed = (*ints, *floats, np.asarray(profile_counts, "<i8").tobytes())
        return packed + (_local_scales(self._unpacked(packed + (b"",))[0]),)

    def _store_packed(self, packed: tuple) -> None:
        with self.conn:
            self.conn.execute("BEGIN")
            self.conn.execute("DELETE FROM packed WHERE set_id = ?", (self.set_id,))
            self.conn.executemany("INSERT INTO packed VALUES (?, ?, ?, ?)", [
                (self.set_id, name, part, blob[lo:lo + _PACKED_PART])
                for name, blob in zip(_PACKED, packed)
                for part, lo in enumerate(range(0, max(len(blob), 1), _PACKED_PART))])

    def _unpacked(self, row) -> tuple[DescriptorTable, np.ndarray]:
        ids_b, counts_b, loops_b, feats_b, vectors_b, profiles_b, profile_counts_b, scales_b = row
        if not (len(ids_b) == len(counts_b) == len(loops_b)) or len(ids_b) % 8:
            raise ValueError(f"index {self.db_path} holds malformed packed rows")
        ids, counts, loops = (np.frombuffer(b, dtype="<i8").astype(np.int64) for b in (ids_b, counts_b, loops_b))
        n, total = len(ids), int(counts.sum()) if len(counts) else 0
        if (counts < 0).any() or (loops < 0).any():
            raise ValueError(f"index {self.db_path} holds malformed packed rows")
        feats = self._checked(feats_b, "<f8", 3 * total, "feature").reshape(-1, 3)
        fused = None
        if len(vectors_b):
            width, sizes = CHANNEL_SIZES[0], CHANNEL_SIZES[1:]
            vectors = self._checked(vectors_b, "<f4", n * sum(sizes), "channel", finite=False)
            profile_counts = self._checked(profile_counts_b, "<i8", n, "profile count").astype(np.int64)
            if (profile_counts < 0).any():
                raise ValueError(f"index {self.db_path} holds malformed profile count rows")
            profiles = self._checked(profiles_b, "<f4", width * int(profile_counts.sum()), "profile")
            if (vectors < 0).any() or (vectors == np.inf).any():   # NaN (no information) is allowed
                raise ValueError(f"index {self.db_path} holds malformed channel rows")
            scales = None                                            # none yet: while packing
            if len(scales_b):
                scales = self._checked(scales_b, "<f8", n * len(CHANNELS), "scale").reshape(n, -1)
                if not (scales > 0).all():
                    raise ValueError(f"index {self.db_path} holds malformed scale rows")
            fused = FusedTable(vectors.reshape(n, -1), loops, profile_counts, profiles.reshape(-1, width),
                               scales=scales)
        return DescriptorTable.from_packed(counts, feats, signature=self.signature, fused=fused), ids

    def _checked(self, blob, dtype, count: int, what: str, finite: bool = True) -> np.ndarray:
        if len(blob) != np.dtype(dtype).itemsize * count:
            raise ValueError(f"index {self.db_path} holds malformed {what} rows")
        out = np.frombuffer(blob, dtype=dtype)
        if finite and not np.isfinite(out).all():
            raise ValueError(f"index {self.db_path} holds non-finite {what}s")
        return out if out.dtype.isnative else out.astype(out.dtype.newbyteorder("="))

    def entries_for(self, ids) -> list[Entry]:
        """Path and name of the shapes with these row ids, in the same order."""
        ids = [int(i) for i in ids]
        found = {}
        for lo in range(0, len(ids), 500):
            chunk = ids[lo:lo + 500]
            marks = ",".join("?" * len(chunk))
            found.update((i, Entry(p, n)) for i, p, n in
                         self.conn.execute(f"SELECT id, path, name FROM shapes WHERE id IN ({marks})", chunk))
        return [found[i] for i in ids]
