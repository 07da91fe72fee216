"""Indexing and querying libraries on disk: asset libraries (.blend files) and folders of mesh files.

``index_library(root)`` brings the SQLite index of ``root`` up to date:
files whose size and mtime are unchanged are not opened; files whose content
hash is unchanged are not read again either (only their mtime is updated);
changed and new files are re-indexed, each in its own transaction; removed
files are dropped. A file that cannot be read is recorded with the reason and
skipped until it changes; the run goes on.

.blend files are read without touching the open file
(``bpy.data.temp_data()`` + ``libraries.load(link=True, assets_only=True)``):
only marked object assets are seen, nothing is written to the library, and
script auto-execution is forced off while reading. Mesh files (OBJ, PLY, STL,
glTF) are imported with Blender's own importers into a temporary scene-free
state and removed again: one shape per file, all its meshes together.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field
import hashlib
import os

import bpy
import numpy as np

from ..blender.mesh_io import mesh_arrays
from ..core import DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION, ShapeDescriptor, describe, rank
from .store import INDEX_NAME, Entry, ShapeIndex, content_hash, file_state

BLEND_SUFFIXES = (".blend",)
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".gltf", ".glb")


@dataclass
class IndexReport:
    db_path: str
    indexed: list = field(default_factory=list)     # opened and read
    verified: list = field(default_factory=list)    # mtime changed, content did not
    unchanged: int = 0
    removed: list = field(default_factory=list)
    failed: dict = field(default_factory=dict)      # path -> reason
    shapes: int = 0
    messages: list = field(default_factory=list)

    def summary(self) -> str:
        return (f"{self.shapes} shapes; {len(self.indexed)} file(s) indexed, {self.unchanged} unchanged, "
                f"{len(self.verified)} touched but unchanged, {len(self.removed)} removed, "
                f"{len(self.failed)} unreadable")


@dataclass(frozen=True)
class Settings:
    """Descriptor parameters of an index (they are part of its key)."""

    resolution: int = DEFAULT_RESOLUTION
    prune_threshold: float = DEFAULT_PRUNE_THRESHOLD
    lam: float | None = None
    paper: bool = False

    def describe(self, v, t) -> ShapeDescriptor:
        return describe(v, t, self.resolution, self.prune_threshold, self.lam, paper=self.paper)

    @property
    def signature(self) -> tuple:
        """``ShapeDescriptor.parameters`` of the descriptors these settings make."""
        return ShapeDescriptor(np.zeros((0, 3)), 0, 0, 0, int(self.resolution), float(self.prune_threshold),
                               lam=float("nan") if self.lam is None else float(self.lam),
                               lam_auto=self.lam is None, paper=self.paper,
                               refine_loops=not self.paper).parameters


def default_index_path(root: str) -> str:
    """Beside the library when it is writable, else in the add-on's user (cache) folder."""
    root = os.path.abspath(root)
    if os.access(root, os.W_OK):
        return os.path.join(root, INDEX_NAME)
    return os.path.join(cache_dir(), hashlib.blake2b(root.encode(), digest_size=8).hexdigest() + ".sqlite")


def cache_dir() -> str:
    package = __package__.rsplit(".", 2)[0]
    try:
        path = bpy.utils.extension_path_user(package, path="index_cache", create=True)
    except (ValueError, AttributeError):
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        path = os.path.join(base, "reeb_addon")
    os.makedirs(path, exist_ok=True)
    return path


def library_files(root: str, suffixes) -> list[str]:
    out = []
    for d, dirs, files in os.walk(root):
        dirs[:] = sorted(x for x in dirs if not x.startswith("."))
        out += [os.path.join(d, f) for f in sorted(files)
                if f.lower().endswith(suffixes) and not f.startswith(".")]
    return out


@contextmanager
def no_script_auto_exec():
    fp = bpy.context.preferences.filepaths
    before = fp.use_scripts_auto_execute
    fp.use_scripts_auto_execute = False
    try:
        yield
    finally:
        fp.use_scripts_auto_execute = before


def blend_shapes(path: str, settings: Settings):
    """(asset name, descriptor) of every marked mesh object asset in the .blend at ``path``."""
    out = []
    with no_script_auto_exec(), bpy.data.temp_data() as temp:
        with temp.libraries.load(path, link=True, assets_only=True) as (src, dst):
            dst.objects = list(src.objects)
        for ob in dst.objects:
            if ob is None or ob.type != "MESH":
                continue
            v, t = mesh_arrays(ob.data)
            out.append((ob.name, settings.describe(v, t)))
    return out


_IMPORTERS = {
    ".obj": lambda p: bpy.ops.wm.obj_import(filepath=p),
    ".ply": lambda p: bpy.ops.wm.ply_import(filepath=p),
    ".stl": lambda p: bpy.ops.wm.stl_import(filepath=p),
    ".gltf": lambda p: bpy.ops.import_scene.gltf(filepath=p),
    ".glb": lambda p: bpy.ops.import_scene.gltf(filepath=p),
}


def mesh_file_arrays(path: str):
    """Vertices (world space) and triangles of every mesh a mesh file holds, imported then removed."""
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in _IMPORTERS:
        raise ValueError(f"{path}: not a mesh file this tool reads ({', '.join(MESH_SUFFIXES)})")
    kinds = (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.images)
    before = [set(coll) for coll in kinds]
    try:
        _IMPORTERS[suffix](path)
        new = [ob for ob in bpy.data.objects if ob not in before[0]]
        parts, offset = [], 0
        for ob in new:
            if ob.type != "MESH":
                continue
            v, t = mesh_arrays(ob.data)
            m = np.asarray(ob.matrix_world)
            parts.append((v @ m[:3, :3].T + m[:3, 3], t + offset))
            offset += len(v)
        if not parts:
            raise ValueError(f"{path} holds no mesh")
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    finally:
        for coll, old in zip(kinds, before):
            for item in [x for x in coll if x not in old]:
                coll.remove(item)


def file_shapes(path: str, settings: Settings):
    if path.lower().endswith(BLEND_SUFFIXES):
        return blend_shapes(path, settings)
    v, t = mesh_file_arrays(path)
    return [(os.path.splitext(os.path.basename(path))[0], settings.describe(v, t))]


def index_library(root: str, settings: Settings = Settings(), db_path: str | None = None,
                  suffixes=BLEND_SUFFIXES + MESH_SUFFIXES, progress=None, log=None) -> IndexReport:
    """Bring the index of ``root`` up to date; see the module docstring."""
    root = os.path.abspath(root)
    if not os.path.isdir(root):
        raise ValueError(f"library folder {root} does not exist")
    report = IndexReport(db_path or default_index_path(root))
    say = log or report.messages.append
    with ShapeIndex(report.db_path, settings.signature, log=say) as idx:
        known = idx.known_files()
        files = library_files(root, suffixes)
        present = set(files)
        for path in sorted(set(known) - present):
            idx.drop_file(path)
            report.removed.append(path)
        for i, path in enumerate(files):
            if progress:
                progress(i, len(files), path)
            try:
                state = file_state(path, with_hash=False)
            except OSError as exc:
                report.failed[path] = str(exc)
                continue
            old = known.get(path)
            if old is not None and (old.size, old.mtime_ns) == (state.size, state.mtime_ns):
                report.unchanged += 1
                continue
            try:
                state = type(state)(state.size, state.mtime_ns, content_hash(path))
            except OSError as exc:
                report.failed[path] = str(exc)
                continue
            if old is not None and old.content_hash == state.content_hash:
                idx.touch_file(path, state)
                report.verified.append(path)
                continue
            try:
                shapes = file_shapes(path, settings)
            except Exception as exc:  # an unreadable library file never stops the run
                reason = f"{type(exc).__name__}: {exc}"
                idx.put_file(path, state, [], error=reason)
                report.failed[path] = reason
                say(f"skipped {path}: {reason}")
                continue
            idx.put_file(path, state, shapes)
            report.indexed.append(path)
        report.failed.update({p: e for p, e in idx.failures().items() if p not in report.failed})
        report.shapes = len(idx.entries())
    return report


def query_library(query: ShapeDescriptor, root: str, method: str = "paper", top_k: int = 10,
                  index_tolerance: int | None = 2, settings: Settings = Settings(),
                  db_path: str | None = None) -> list[Entry]:
    """The ``top_k`` shapes of ``root``'s index most like ``query`` (index it first)."""
    db_path = db_path or default_index_path(root)
    if not os.path.exists(db_path):
        raise ValueError(f"{root} has no index yet: index it first")
    with ShapeIndex(db_path, settings.signature) as idx:
        table, ids = idx.table()
        ranked = rank(query, table, method=method, top_k=top_k, index_tolerance=index_tolerance)
        entries = idx.entries_for(ids[[i for i, _ in ranked]])
    return [Entry(e.path, e.name, d) for e, (_, d) in zip(entries, ranked)]
