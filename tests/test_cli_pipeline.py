"""The command line as a pipeline uses it: an index that renames nothing it did not make,
one odd file costs one file, one parameter identity, clean signals and pipes, messages that say
what is true. Runs without bpy (stage 5) and with it; the .blend cases need bpy (marked ``blender``)."""

import os
import pty
import re
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from file_helpers import write_off
from reeb_addon import shapes
from reeb_addon.core.search.fusion import channel_distances
from reeb_addon.core.parameters import DescriptorParameters, canonical
from reeb_addon.library import describers, indexer
from reeb_addon.library.store import ShapeIndex

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "PYTHONPATH": ROOT}




def _cli(*args, **kw):
    kw.setdefault("capture_output", True)
    return subprocess.run([sys.executable, "-m", "reeb_addon", *map(str, args)], cwd=ROOT, text=True,
                          timeout=600, env=kw.pop("env", ENV), **kw)


def _library(root, n=3):
    root.mkdir()
    for i in range(n):
        write_off(root / f"s{i}.off", *shapes.figure(2 + i % 4, 0.1 * (i % 3), spacing=0.1, seed=i))
    return root


# -- the index renames nothing it did not make -----------------------------------------------------


def test_index_option_never_takes_a_folder_or_a_users_file(tmp_path):
    lib = _library(tmp_path / "lib")
    folder = tmp_path / "some_folder"
    folder.mkdir()
    (folder / "keep.txt").write_text("mine")
    mesh, notes = tmp_path / "mymesh.off", tmp_path / "readme.txt"
    mesh.write_bytes((lib / "s0.off").read_bytes())
    notes.write_text("notes")
    for target in (folder, mesh, notes):
        before = sorted(os.listdir(tmp_path))
        run = _cli("query", lib / "s1.off", "--library", lib, "--index", target)
        assert run.returncode == 2, (target, run.stderr)
        assert "--index" in run.stderr and "Traceback" not in run.stderr
        assert sorted(os.listdir(tmp_path)) == before            # nothing renamed, nothing made
    assert (folder / "keep.txt").read_text() == "mine" and notes.read_text() == "notes"
    assert mesh.read_bytes() == (lib / "s0.off").read_bytes()


def test_only_this_tools_index_is_set_aside_when_damaged(tmp_path):
    lib = _library(tmp_path / "lib")
    named = tmp_path / "store.reeb_index.sqlite"
    assert _cli("index", lib, "--index", named).returncode == 0
    own = tmp_path / "own.sqlite"                   # our index under another name: its header says so
    assert _cli("index", lib, "--index", own).returncode == 0
    for db in (named, own):
        with open(db, "r+b") as fh:                 # damage the pages, keep the header
            fh.seek(4096)
            fh.write(b"\xff" * 8192)
        run = _cli("index", lib, "--index", db)
        assert run.returncode == 0, run.stderr
        assert "moved to" in run.stderr and "3 shapes" in run.stdout
        assert [p for p in os.listdir(tmp_path) if p.startswith(db.name + ".corrupt-")]
    stranger = tmp_path / "stranger.sqlite"         # someone else's database is never ours to replace
    conn = sqlite3.connect(stranger)
    conn.execute("CREATE TABLE accounts (id INTEGER)")
    conn.commit()
    conn.close()
    before = stranger.read_bytes()
    assert _cli("index", lib, "--index", stranger).returncode == 2
    assert stranger.read_bytes() == before


# -- where the index lives -------------------------------------------------------------------------


def test_default_index_is_in_the_user_cache_keyed_by_the_librarys_path(tmp_path):
    a, b = _library(tmp_path / "a", 2), _library(tmp_path / "b", 2)
    ra, rb = indexer.index_library(str(a)), indexer.index_library(str(b))
    cache = os.path.join(os.environ["XDG_CACHE_HOME"], "reeb_addon", "indexes")
    assert os.path.dirname(ra.db_path) == cache == os.path.dirname(rb.db_path) and ra.db_path != rb.db_path
    assert sorted(os.listdir(a)) == ["s0.off", "s1.off"]                 # nothing written into the library
    with sqlite3.connect(ra.db_path) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert indexer.index_library(str(a)).unchanged == 2                 # found again at the same place


def test_an_index_beside_the_library_uses_the_rollback_journal_and_readers_only_read(tmp_path):
    lib = _library(tmp_path / "lib", 2)
    beside = indexer.beside_index_path(str(lib))
    report = indexer.index_library(str(lib), db_path=beside)
    assert report.db_path == beside and report.shapes == 2
    with sqlite3.connect(beside) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "delete"       # no WAL on shared storage
    before = (open(beside, "rb").read(), sorted(os.listdir(lib)))
    query = DescriptorParameters()
    from reeb_addon.library.reading import file_shapes

    ((_, d),) = file_shapes(str(lib / "s0.off"), query)
    matches = indexer.query_library(d, str(lib), top_k=2, db_path=beside)
    assert matches[0].name == "s0"
    assert (open(beside, "rb").read(), sorted(os.listdir(lib))) == before        # the query wrote nothing


# -- one odd file costs one file -------------------------------------------------------------------


def test_an_undecodable_file_name_costs_that_file_only(tmp_path):
    lib = _library(tmp_path / "lib", 2)
    odd = os.path.join(os.fsencode(lib), b"caf\xe9.off")
    with open(odd, "wb") as fh:
        fh.write((lib / "s0.off").read_bytes())
    for command in (["index", lib], ["query", lib / "s1.off", "--library", lib, "--top", "2"]):
        run = _cli(*command)
        assert run.returncode == 0, run.stderr
        assert "caf\\xe9.off" in run.stderr and "UTF-8" in run.stderr and "Traceback" not in run.stderr
    assert "2 shapes" in _cli("index", lib).stdout


def test_a_latin1_obj_is_read_without_optional_modules(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    v, t = shapes.figure(3, 0.1, spacing=0.1, seed=2)
    with open(lib / "latin.obj", "wb") as fh:
        fh.write("# modélisé à Besançon\n".encode("latin-1"))
        fh.writelines(f"v {x!r} {y!r} {z!r}\n".encode() for x, y, z in v.tolist())
        fh.writelines(f"f {a + 1} {b + 1} {c + 1}\n".encode() for a, b, c in t.tolist())
    report = indexer.index_library(str(lib))
    assert report.indexed == [str(lib / "latin.obj")] and not report.failed and not report.not_read


class _VanishingDescriber(describers.SerialDescriber):
    """Describes in this process, but a file disappears (or its folder) just before it is read."""

    def __init__(self, victim):
        self.victim = victim

    def run(self, paths, parameters):
        for path in paths:
            if path == self.victim:
                os.remove(path)
            yield describers.describe_file(path, describers._fields(parameters))


def test_a_file_vanishing_mid_run_is_reported_and_not_recorded(tmp_path):
    lib = _library(tmp_path / "lib", 3)
    victim = str(lib / "s1.off")
    report = indexer.index_library(str(lib), describer=_VanishingDescriber(victim))
    assert set(report.indexed) == {str(lib / "s0.off"), str(lib / "s2.off")}
    assert victim in report.not_read and "s1.off" in report.not_read[victim] and victim not in report.failed
    with ShapeIndex(report.db_path, DescriptorParameters().signature) as idx:
        assert victim not in idx.known_files() and victim not in idx.failures()


def test_a_folder_vanishing_mid_walk_is_reported_and_the_rest_indexed(tmp_path):
    lib = _library(tmp_path / "lib", 2)
    for sub in ("a", "b"):
        _library(lib / sub, 1)
    run = indexer.IndexRun(str(lib))
    steps = run.steps()
    first = next(steps)
    assert first.phase == "listing" and first.path == str(lib)
    os.rename(lib / "b", tmp_path / "b-moved")           # gone between listing lib and entering lib/b
    for _ in steps:
        pass
    report = run.report
    assert report.shapes == 3 and str(lib / "b") in report.not_read
    assert "cannot be read" in report.not_read[str(lib / "b")]


def _index_without_bpy(lib, blend):
    """``index lib`` in a process where ``import bpy`` fails: ``blend`` is reported as not read for want
    of bpy, and nothing is recorded against it."""
    no_bpy = ("import sys; sys.modules['bpy'] = None; sys.argv[0] = 'reeb_addon'; "
              "from reeb_addon.__main__ import main; raise SystemExit(main(sys.argv[1:]))")
    run = subprocess.run([sys.executable, "-c", no_bpy, "index", str(lib)], cwd=ROOT, env=ENV,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0 and "needs Blender's bpy module" in run.stderr and "nothing recorded against the file" in run.stderr
    report = indexer.IndexRun(str(lib)).report
    with ShapeIndex(report.db_path, DescriptorParameters().signature) as idx:
        assert str(blend) not in idx.known_files() and str(blend) not in idx.failures()


def test_an_environment_problem_is_never_recorded_as_a_property_of_the_file(tmp_path):
    """A .blend met where bpy cannot be imported is reported as such, and nothing is recorded against it."""
    lib = _library(tmp_path / "lib", 1)
    (lib / "assets.blend").write_bytes(b"BLENDER-v500" + b"\0" * 400)
    _index_without_bpy(lib, lib / "assets.blend")


@pytest.mark.blender
def test_a_blend_left_for_want_of_bpy_is_read_by_the_next_run_with_bpy(tmp_path):
    lib = _library(tmp_path / "lib", 1)
    _write_marked_blend(lib / "assets.blend")
    _index_without_bpy(lib, lib / "assets.blend")
    again = _cli("index", lib)
    assert again.returncode == 0 and "1 file(s) indexed" in again.stdout and "2 shapes" in again.stdout


def _write_marked_blend(path, marked=True, extra_helper=False):
    """A .blend (written in a subprocess, so this process need not import bpy) with one mesh."""
    code = f"""
import sys; sys.path.insert(0, {ROOT!r})
import bpy
from reeb_addon import shapes
from reeb_addon.blender.mesh_io import new_mesh_object
bpy.ops.wm.read_homefile(use_empty=True)
ob = new_mesh_object("Shape", *shapes.figure(3, 0.1, spacing=0.1, seed=5))
obs = {{ob}}
if {marked!r}:
    ob.asset_mark()
if {extra_helper!r}:
    helper = new_mesh_object("Shape Reeb Markers", *shapes.uv_sphere(0.1, 8, 4))
    helper["reeb_role"] = "markers"
    obs.add(helper)
bpy.data.libraries.write({str(path)!r}, obs, fake_user=True)
import os; os._exit(0)
"""
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=600)


# -- one parameter identity ------------------------------------------------------------------------


def test_the_panels_float32_values_and_the_clis_are_one_parameter_set(tmp_path):
    f32 = float(np.float32(0.01))
    assert f32 != 0.01 and canonical(f32) == 0.01
    assert DescriptorParameters(22, f32, float(np.float32(0.3))).signature == DescriptorParameters(22, 0.01, 0.3).signature
    lib = _library(tmp_path / "lib", 2)
    run = _cli("index", lib, "--prune", "0.01", "--jobs", "1")
    assert run.returncode == 0, run.stderr
    again = indexer.index_library(str(lib), DescriptorParameters(22, f32))
    assert again.indexed == [] and again.unchanged == 2
    with ShapeIndex(again.db_path, DescriptorParameters().signature) as idx:
        assert len(idx.parameter_sets()) == 1


# -- clean lifecycle -------------------------------------------------------------------------------


def _direct_children(pid):
    out = set()
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return out
    for task in tasks:
        try:
            with open(f"/proc/{pid}/task/{task}/children") as fh:
                out |= {int(x) for x in fh.read().split()}
        except OSError:
            pass
    return out


def _children(pid):
    """Pids of the live descendants of ``pid`` (from /proc): the workers hang below a fork server."""
    out, todo = set(), [pid]
    while todo:
        new = _direct_children(todo.pop()) - out
        out |= new
        todo.extend(new)
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def _until(condition, timeout):
    """Whether ``condition()`` holds within ``timeout`` seconds (checked every 50 ms)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def _pool_run_busy(tmp_path):
    """``index --jobs 2`` on 8 files, once one file is described (the workers busy with others):
    (the library, the process, the pids of its children)."""
    lib = tmp_path / "lib"
    lib.mkdir()
    for i in range(8):
        write_off(lib / f"s{i}.off", *shapes.figure(2 + i % 4, 0.1 * (i % 3), spacing=0.05, seed=i))
    proc = subprocess.Popen([sys.executable, "-m", "reeb_addon", "index", str(lib), "--jobs", "2"], cwd=ROOT,
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers, deadline, line = set(), time.time() + 300, ""
    while "[1/" not in line and time.time() < deadline:
        line = proc.stderr.readline()
        workers |= _children(proc.pid)
    assert "[1/" in line and workers
    return lib, proc, workers


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="reads worker processes from /proc")
@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_the_workers_and_keeps_every_completed_file(tmp_path, signum, code):
    lib, proc, workers = _pool_run_busy(tmp_path)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    stopped = [ln for ln in err.splitlines() if ln.startswith("stopped")]
    assert len(stopped) == 1 and "kept in the index" in stopped[0] and "Traceback" not in err
    assert "leaked semaphore" not in err
    assert _until(lambda: not any(map(_alive, workers)), 30), "the workers outlived the run by 30 s"
    report = indexer.index_library(str(lib))
    assert report.shapes == 8 and len(report.indexed) < 8 and report.unchanged >= 1


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="reads worker processes from /proc")
def test_workers_leave_when_their_parent_is_killed(tmp_path):
    """SIGKILL gives the parent no chance to stop its pool: the workers notice and leave by themselves."""
    _, proc, workers = _pool_run_busy(tmp_path)
    proc.kill()
    proc.communicate(timeout=60)          # the pipes close once no worker holds them
    assert _until(lambda: not any(map(_alive, workers)), 30), "the workers outlived their parent by 30 s"


def test_a_pool_run_ends_without_leaked_semaphores(tmp_path):
    lib = _library(tmp_path / "lib", 6)
    run = _cli("index", lib, "--jobs", "2")
    assert run.returncode == 0 and "on 2 worker(s)" in run.stderr, run.stderr
    assert "leaked semaphore" not in run.stderr and "resource_tracker" not in run.stderr


def test_a_closed_stdout_or_a_full_disk_ends_quietly(tmp_path):
    lib = _library(tmp_path / "lib", 3)
    assert _cli("index", lib).returncode == 0
    query = ["query", lib / "s0.off", "--library", lib, "--top", "3"]
    head = subprocess.run(f"{sys.executable} -m reeb_addon {' '.join(map(str, query))} | head -c 1 >/dev/null",
                          shell=True, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=600)
    assert "Traceback" not in head.stderr and "BrokenPipe" not in head.stderr, head.stderr
    if os.path.exists("/dev/full"):
        with open("/dev/full", "w") as full:
            run = _cli(*query, stdout=full, capture_output=False, stderr=subprocess.PIPE)
        assert run.returncode == 1 and "Traceback" not in run.stderr
        assert "could not be written" in run.stderr.splitlines()[-1]


def test_progress_is_one_line_per_few_files_in_a_log_and_one_updated_line_on_a_terminal(tmp_path):
    lib = _library(tmp_path / "lib", 24)
    logged = _cli("index", lib, "--jobs", "1")
    lines = [ln for ln in logged.stderr.splitlines() if ln.startswith("[")]
    assert 2 <= len(lines) <= 12                                          # not one per file
    first_rate = float(re.search(r"([\d.]+) files/s", lines[0]).group(1))
    assert 0 < first_rate < 1000                                          # a true rate from the first file
    (lib / "s0.off").write_bytes((lib / "s1.off").read_bytes() + b"\n")  # something to do again
    master, slave = pty.openpty()
    run = _cli("index", lib, "--jobs", "1", stderr=slave, capture_output=False, stdout=subprocess.PIPE)
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    os.close(master)
    assert run.returncode == 0 and b"\r\x1b[K[1/1]" in seen


@pytest.mark.parametrize("n", [1, 24, 100_000])
def test_progress_in_a_log_is_at_most_twelve_lines_whatever_the_librarys_size(n):
    from io import StringIO
    from types import SimpleNamespace

    from reeb_addon.__main__ import _Progress

    log = StringIO()                                  # not a terminal
    progress = _Progress(SimpleNamespace(workers=4), log)
    progress(SimpleNamespace(phase="checking", i=0, n=n, path=""))
    for i in range(n):
        progress(SimpleNamespace(phase="describing", i=i, n=n, path=f"/lib/s{i}.off"))
    lines = [ln for ln in log.getvalue().splitlines() if ln.startswith("[")]
    assert lines[0].startswith("[1/") and lines[-1].startswith(f"[{n}/{n}] s{n - 1}.off")
    assert len(lines) <= 12 and len(lines) == len(set(lines)), lines


# -- messages that say what is true ----------------------------------------------------------------


def test_messages_say_what_is_true(tmp_path):
    lib = _library(tmp_path / "lib", 6)
    q = lib / "s0.off"
    cases = [
        (["query", lib, "--library", lib], 1, "is a folder"),
        (["query", q, "--library", q], 1, "is a file, not a folder"),
        (["index", lib, "--jobs", "0"], 2, "--jobs must be at least 1"),
        (["index", lib, "--jobs", "1000"], 0, "--jobs 1000: the library holds 6 file(s); at most 6 worker(s)\n"),
    ]
    for args, code, text in cases:
        run = _cli(*args)
        assert run.returncode == code and text in run.stderr and "Traceback" not in run.stderr, (args, run.stderr)
    wrong = tmp_path / "wrong"
    wrong.mkdir()
    (wrong / "mesh.stl").write_bytes(q.read_bytes())
    run = _cli("index", wrong)
    assert run.returncode == 1 and "holds OFF content, not STL" in run.stderr


def test_jobs_are_never_more_than_the_work(tmp_path):
    lib = _library(tmp_path / "lib", 6)
    describer = describers.ProcessDescriber(5)
    report = indexer.index_library(str(lib), describer=describer)
    assert report.shapes == 6 and describer.workers_used == 3          # two files a worker at least


@pytest.mark.blender
def test_blend_files_without_assets_and_blend_queries_without_object(tmp_path):
    lib = _library(tmp_path / "lib", 2)
    _write_marked_blend(lib / "plain.blend", marked=False)
    run = _cli("index", lib)
    assert run.returncode == 0 and "plain.blend: holds 1 mesh(es) but no marked asset" in run.stderr
    query = tmp_path / "query.blend"
    _write_marked_blend(query, marked=False, extra_helper=True)      # one mesh and the add-on's markers
    run = _cli("query", query, "--library", lib, "--json")
    assert run.returncode == 0, run.stderr
    assert '"query": "Shape"' in run.stdout
    two = tmp_path / "two.blend"
    code = f"""
import sys; sys.path.insert(0, {ROOT!r})
import bpy
from reeb_addon import shapes
from reeb_addon.blender.mesh_io import new_mesh_object
bpy.ops.wm.read_homefile(use_empty=True)
obs = {{new_mesh_object(n, *shapes.figure(3, 0.1, spacing=0.1, seed=5)) for n in ("A", "B")}}
bpy.data.libraries.write({str(two)!r}, obs, fake_user=True)
import os; os._exit(0)
"""
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=600)
    run = _cli("query", two, "--library", lib)
    assert run.returncode == 1 and "choose one with --object" in run.stderr
    assert _cli("query", two, "--library", lib, "--object", "B").returncode == 0


# -- glTF without Blender, one weld rule -----------------------------------------------------------


def _write_glb(path, v, t):
    """A .glb of the surface as two primitives on two nodes (half the faces each; the second node
    scaled by 2 with its vertices halved, exact in binary), every triangle with its own three corners."""
    import trimesh

    half = len(t) // 2
    scene = trimesh.Scene()
    for k, (faces, scale) in enumerate(((t[:half], 1.0), (t[half:], 2.0))):
        corners = v[faces.ravel()] / scale
        mesh = trimesh.Trimesh(corners, np.arange(len(corners)).reshape(-1, 3), process=False)
        scene.add_geometry(mesh, node_name=f"part{k}", transform=np.diag([scale, scale, scale, 1.0]))
    with open(path, "wb") as fh:
        fh.write(scene.export(file_type="glb"))


def test_a_glb_of_split_corners_and_nodes_gives_the_off_files_descriptor(tmp_path):
    from reeb_addon.library.mesh_files import read_mesh_file
    from reeb_addon.library.reading import file_shapes

    v, t = shapes.figure(4, 0.2, spacing=0.08, seed=3)
    v = v.astype(np.float32).astype(np.float64)          # glTF stores float32 positions
    write_off(tmp_path / "shape.off", v, t)
    _write_glb(tmp_path / "shape.glb", v, t)
    gv, gt = read_mesh_file(str(tmp_path / "shape.glb"))
    assert gv.shape == v.shape and len(gt) == len(t)      # node transforms applied, corners welded
    rows = lambda a: sorted(map(tuple, a.tolist()))  # noqa: E731
    assert rows(gv) == rows(v) and rows(np.sort(gv[gt], 1).reshape(len(gt), 9)) == \
        rows(np.sort(v[t], 1).reshape(len(t), 9))       # the same surface, in another order
    ((_, from_off),) = file_shapes(str(tmp_path / "shape.off"), DescriptorParameters())
    ((_, from_glb),) = file_shapes(str(tmp_path / "shape.glb"), DescriptorParameters())
    assert from_glb.n_endpoints == from_off.n_endpoints and from_glb.n_loops == from_off.n_loops
    assert np.allclose(from_glb.features, from_off.features, atol=1e-9)
    # The faces came in another order: every channel is the same all the same (D = 0).
    assert all(d == pytest.approx(0.0, abs=1e-9) for d in channel_distances(from_glb, from_off).values())
    report = indexer.index_library(str(tmp_path))
    assert report.shapes == 2 and not report.failed
    reads = subprocess.run([sys.executable, "-c", "import sys; from reeb_addon.library.mesh_files import "
                            f"read_mesh_file; read_mesh_file({str(tmp_path / 'shape.glb')!r}); "
                            "sys.exit('bpy' in sys.modules)"], cwd=ROOT, env=ENV, timeout=300)
    assert reads.returncode == 0                              # glTF read without importing Blender


def test_wal_only_where_the_cache_is_on_a_local_disk():
    """A studio's home folder (and its cache) may be on a network share, where SQLite's WAL is unsafe."""
    from reeb_addon.library.indexer import _on_network_file_system

    mounts = ("/dev/sda1 / ext4 rw 0 0\n"
              "server:/export/home /home nfs4 rw,relatime 0 0\n"
              "/dev/sdb1 /home/local xfs rw 0 0\n")
    assert _on_network_file_system("/home/anna/.cache/reeb_addon", mounts)
    assert not _on_network_file_system("/home/local/.cache", mounts)
    assert not _on_network_file_system("/var/tmp", mounts)


@pytest.mark.skipif(sys.platform == "win32", reason="the fork server is a Unix socket")
def test_index_jobs_spawns_its_workers_where_no_fork_server_can_start(tmp_path):
    # A temporary folder deeper than a Unix socket's path may be (108 bytes): the server cannot bind there.
    deep = tmp_path / ("t" * 60) / ("u" * 60)
    deep.mkdir(parents=True)
    lib = tmp_path / "lib"
    lib.mkdir()
    for i in range(3):
        write_off(lib / f"s{i}.off", *shapes.figure(2 + i, 0.1, spacing=0.08, seed=i))
    r = subprocess.run([sys.executable, "-m", "reeb_addon", "index", str(lib), "--jobs", "2",
                        "--index", str(tmp_path / "lib.sqlite")], cwd=ROOT, env={**ENV, "TMPDIR": str(deep)},
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "3 file(s) indexed" in r.stderr + r.stdout
