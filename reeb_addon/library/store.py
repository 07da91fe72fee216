"""A shape index on disk: one SQLite file per library (no bpy here).

Tables::

    meta(key PRIMARY KEY, value)            schema version and the descriptor parameters
    files(path PRIMARY KEY, size, mtime_ns, content_hash, error, indexed_at)
    shapes(path -> files, name, n_endpoints, features BLOB, descriptor BLOB)

``features`` is the raw little-endian float64 (n, 3) array, so a query loads
every shape with one SELECT and one ``np.frombuffer``; ``descriptor`` is
:meth:`ShapeDescriptor.to_bytes`. Nothing read back is ever unpickled or
evaluated: blobs are parsed by :meth:`ShapeDescriptor.from_bytes` and
length-checked.

Crash safety: WAL journal and one transaction per library file, so a process
killed mid-indexing leaves the index with every file that was completed. An
index that fails SQLite's integrity check, or is not ours, is renamed to
``<name>.corrupt-<time>`` and rebuilt (the caller is told).
"""

from __future__ import annotations

from dataclasses import dataclass
import hashlib
import json
import os
import sqlite3
import time

import numpy as np

from ..core import DescriptorTable, ShapeDescriptor

SCHEMA_VERSION = 1
INDEX_NAME = ".reeb_index.sqlite"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS files (
    path TEXT PRIMARY KEY, size INTEGER NOT NULL, mtime_ns INTEGER NOT NULL,
    content_hash TEXT NOT NULL, error TEXT, indexed_at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS shapes (
    id INTEGER PRIMARY KEY, path TEXT NOT NULL REFERENCES files(path) ON DELETE CASCADE,
    name TEXT NOT NULL, n_endpoints INTEGER NOT NULL, features BLOB NOT NULL, descriptor BLOB NOT NULL,
    UNIQUE (path, name));
CREATE INDEX IF NOT EXISTS shapes_by_endpoints ON shapes (n_endpoints);
"""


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


def file_state(path: str, with_hash: bool = True) -> FileState:
    st = os.stat(path)
    return FileState(st.st_size, st.st_mtime_ns, content_hash(path) if with_hash else "")


def content_hash(path: str) -> str:
    h = hashlib.blake2b(digest_size=16)
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class ShapeIndex:
    """The SQLite index of one library; see the module docstring."""

    def __init__(self, db_path: str, parameters: tuple, log=None):
        self.db_path = db_path
        self.parameters = json.dumps(list(parameters))
        self.log = log or (lambda msg: None)
        self.conn = self._open()

    # -- opening, and recovering from a broken file -------------------------------------------

    def _connect(self):
        conn = sqlite3.connect(self.db_path, timeout=30, isolation_level=None)
        conn.execute("PRAGMA foreign_keys = ON")
        return conn

    def _open(self):
        try:
            conn = self._connect()
            ok = conn.execute("PRAGMA quick_check").fetchone()[0] == "ok"
            conn.execute("PRAGMA journal_mode = WAL")
            conn.executescript(_SCHEMA)
            version = conn.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
            if not ok or (version is not None and version[0] != str(SCHEMA_VERSION)):
                raise sqlite3.DatabaseError("integrity check failed" if not ok else "unknown schema version")
        except sqlite3.DatabaseError as exc:
            try:
                conn.close()
            except Exception:
                pass
            aside = f"{self.db_path}.corrupt-{time.strftime('%Y%m%d-%H%M%S')}"
            for suffix in ("", "-wal", "-shm"):
                if os.path.exists(self.db_path + suffix):
                    os.replace(self.db_path + suffix, aside + suffix)
            self.log(f"index {self.db_path} was unreadable ({exc}); moved to {aside} and rebuilt")
            conn = self._connect()
            conn.execute("PRAGMA journal_mode = WAL")
            conn.executescript(_SCHEMA)
        with conn:
            conn.execute("BEGIN")
            conn.execute("INSERT OR REPLACE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
            stored = conn.execute("SELECT value FROM meta WHERE key = 'parameters'").fetchone()
            if stored is not None and stored[0] != self.parameters:
                # Other parameters make other descriptors: start again.
                conn.execute("DELETE FROM shapes")
                conn.execute("DELETE FROM files")
                self.log("index parameters changed: every file is indexed again")
            conn.execute("INSERT OR REPLACE INTO meta VALUES ('parameters', ?)", (self.parameters,))
        return conn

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

    def put_file(self, path: str, state: FileState, shapes, error: str | None = None) -> None:
        """Replace everything indexed for ``path`` in one transaction."""
        with self.conn:
            self.conn.execute("BEGIN")
            self.conn.execute("DELETE FROM files WHERE path = ?", (path,))
            self.conn.execute("INSERT INTO files VALUES (?, ?, ?, ?, ?, ?)",
                              (path, state.size, state.mtime_ns, state.content_hash, error, time.time()))
            self.conn.executemany(
                "INSERT INTO shapes (path, name, n_endpoints, features, descriptor) VALUES (?, ?, ?, ?, ?)",
                [(path, name, d.n_endpoints, np.ascontiguousarray(d.features, "<f8").tobytes(), d.to_bytes())
                 for name, d in shapes])

    def touch_file(self, path: str, state: FileState) -> None:
        """Record a new size/mtime for a file whose content did not change."""
        with self.conn:
            self.conn.execute("UPDATE files SET size = ?, mtime_ns = ? WHERE path = ?",
                              (state.size, state.mtime_ns, path))

    def drop_file(self, path: str) -> None:
        with self.conn:
            self.conn.execute("DELETE FROM files WHERE path = ?", (path,))

    # -- reading --------------------------------------------------------------------------

    def entries(self) -> list[Entry]:
        return [Entry(p, n) for p, n in self.conn.execute("SELECT path, name FROM shapes ORDER BY id")]

    def failures(self) -> dict[str, str]:
        return dict(self.conn.execute("SELECT path, error FROM files WHERE error IS NOT NULL"))

    def descriptor(self, path: str, name: str) -> ShapeDescriptor:
        row = self.conn.execute("SELECT descriptor FROM shapes WHERE path = ? AND name = ?", (path, name)).fetchone()
        if row is None:
            raise KeyError((path, name))
        return ShapeDescriptor.from_bytes(row[0])

    def table(self) -> tuple[DescriptorTable, np.ndarray]:
        """Every shape packed for ranking, and the row id of each (names are fetched for results only)."""
        rows = self.conn.execute("SELECT id, n_endpoints, features FROM shapes ORDER BY id").fetchall()
        ids = np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))
        counts = np.fromiter((r[1] for r in rows), dtype=np.int64, count=len(rows))
        blob = b"".join([r[2] for r in rows])
        del rows
        if len(blob) != 24 * int(counts.sum()):
            raise ValueError(f"index {self.db_path} holds malformed feature rows")
        feats = np.frombuffer(blob, dtype="<f8").reshape(-1, 3).astype(np.float64)
        if not np.isfinite(feats).all():
            raise ValueError(f"index {self.db_path} holds non-finite features")
        params = tuple(json.loads(self.parameters))
        return DescriptorTable.from_packed(counts, feats, parameters=params), ids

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
