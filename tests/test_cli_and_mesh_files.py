"""The command line and the mesh-file reader, with no Blender: runs in the bpy-free environment too
(bad .blend files, which need bpy, are marked ``blender``).

Every unreadable file ends with exit 1 and one line naming it; parameters out
of the panel's bounds are usage errors (exit 2); mesh files never import bpy;
an index keeps several parameter sets.
"""

import json
import os
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

from reeb_addon import shapes
from reeb_addon.core import describe
from reeb_addon.core.parameters import DescriptorParameters
from reeb_addon.library import indexer
from reeb_addon.core.mesh.polygons import triangulate_polygons
from reeb_addon.core.mesh.weld import weld_coincident
from reeb_addon.library.mesh_files import MeshFileError, read_mesh_file
from reeb_addon.library.store import MAX_PARAMETER_SETS, SCHEMA_VERSION, ShapeIndex

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _write_obj(path, v, t, with_uv_seams=False):
    with open(path, "w") as fh:
        fh.write("# made by a test\nmtllib missing.mtl\no shape\n")
        fh.writelines(f"v {x!r} {y!r} {z!r}\n" for x, y, z in np.asarray(v, float).tolist())
        if with_uv_seams:
            fh.writelines(f"vt {i % 2} {i % 3}\n" for i in range(3 * len(t)))
            fh.writelines(f"f {a + 1}/{3 * k + 1} {b + 1}/{3 * k + 2} {c + 1}/{3 * k + 3}\n"
                          for k, (a, b, c) in enumerate(np.asarray(t).tolist()))
        else:
            fh.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in np.asarray(t).tolist())


def _write_off(path, v, t, header="OFF"):
    extra = " 0.5 0.5 0.5" if header == "NOFF" else (" 255 0 0 255" if header == "COFF" else "")
    with open(path, "w") as fh:
        fh.write(f"{header}\n# comment\n{len(v)} {len(t)} 0\n")
        fh.writelines(f"{x!r} {y!r} {z!r}{extra}\n" for x, y, z in np.asarray(v, float).tolist())
        fh.writelines(f"3 {a} {b} {c}\n" for a, b, c in np.asarray(t).tolist())


def _write_stl(path, v, t):
    """Binary STL: every triangle has its own three corners (float32), as STL files do."""
    tri = v[t].astype("<f4")
    rec = np.zeros(len(t), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = tri
    with open(path, "wb") as fh:
        fh.write(b"\0" * 80 + np.uint32(len(t)).tobytes() + rec.tobytes())


@pytest.fixture(scope="module")
def figure():
    return shapes.figure(4, 0.2, spacing=0.08, seed=3)


def test_every_format_gives_the_files_surface(tmp_path, figure):
    v, t = figure
    paths = {"obj": tmp_path / "a.obj", "seams.obj": tmp_path / "seams.obj", "off": tmp_path / "a.off",
             "noff": tmp_path / "n.off", "coff": tmp_path / "c.off", "stl": tmp_path / "a.stl"}
    _write_obj(paths["obj"], v, t)
    _write_obj(paths["seams.obj"], v, t, with_uv_seams=True)
    _write_off(paths["off"], v, t)
    _write_off(paths["noff"], v, t, "NOFF")
    _write_off(paths["coff"], v, t, "COFF")
    _write_stl(paths["stl"], v, t)
    for kind in ("obj", "seams.obj", "off", "noff", "coff"):
        got_v, got_t = read_mesh_file(str(paths[kind]))
        # Text formats written with repr keep every vertex, in order: the same arrays come back.
        assert np.array_equal(got_v, v) and np.array_equal(got_t, t), kind
    # STL shares no corners: welding gives back the connected surface (float32 positions).
    sv, st = read_mesh_file(str(paths["stl"]))
    assert len(sv) == len(v) and len(st) == len(t)
    ref = describe(v, t)
    for kind, p in paths.items():
        d = describe(*read_mesh_file(str(p)))
        assert d.n_endpoints == ref.n_endpoints and d.n_loops == ref.n_loops, kind
        assert np.allclose(d.features, ref.features, atol=1e-4), kind


def test_weld_keeps_first_occurrences_in_order():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [-0.0, 0, 0], [0, 0, 1]], float)
    t = np.array([[0, 1, 2], [4, 3, 5]])
    wv, wt = weld_coincident(v, t)
    assert np.array_equal(wv, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    assert np.array_equal(wt, [[0, 1, 2], [0, 1, 3]])
    same_v, same_t = weld_coincident(v[[0, 1, 2, 5]], t[:1])
    assert same_v is not None and np.array_equal(same_v, v[[0, 1, 2, 5]])


def _bad_files(tmp_path, figure):
    v, t = figure
    good = tmp_path / "good.off"
    _write_off(good, v, t)
    rng = np.random.default_rng(0)
    files = {
        "random.obj": rng.bytes(4000), "random.ply": rng.bytes(4000), "random.stl": rng.bytes(4000),
        "random.off": rng.bytes(4000), "empty.obj": b"", "empty.off": b"   \n",
        "truncated.off": good.read_bytes()[: len(good.read_bytes()) // 2],
        "faceless.obj": b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "index.obj": b"v 0 0 0\nv 1 0 0\nf 1 2 99\n",
        "nan.off": b"OFF\n3 1 0\nnan 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    }
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    return [str(tmp_path / n) for n in files]


def test_unreadable_mesh_files_raise_one_reason_naming_the_file(tmp_path, figure):
    for path in _bad_files(tmp_path, figure):
        with pytest.raises(MeshFileError) as err:
            read_mesh_file(path)
        msg = str(err.value)
        assert msg.startswith(os.path.basename(path) + ": ") and "\n" not in msg, msg
    with pytest.raises(MeshFileError, match="no_such.obj: cannot be read"):
        read_mesh_file(str(tmp_path / "no_such.obj"))
    with pytest.raises(MeshFileError, match="not a mesh file"):
        read_mesh_file(str(tmp_path / "x.fbx"))


_COUNTING = " (OBJ counts from 1, or back from -1)"


@pytest.mark.parametrize("face, says", [
    (b"f 1 2 9", "line 6: a face refers to vertex 9, but the file has 4 vertices" + _COUNTING),
    (b"f 1/1 2/2 -5/3", "line 6: a face refers to vertex -5, but the file has 4 vertices" + _COUNTING),
    (b"f 1 2 x", "line 6: face corner 'x' does not start with a vertex number"),
    (b"f 1 2 \\\r\n 3 # a face over two lines\r\nf 1 3 9",
     "line 8: a face refers to vertex 9, but the file has 4 vertices" + _COUNTING),
    (b"# caf\x85 \x85 comment\nf 2 3 " + b"7" * 40,
     "line 7: a face refers to vertex 777777777777777777777..., but the file has 4 vertices" + _COUNTING),
])
def test_an_obj_face_that_names_no_vertex_is_reported_by_its_line(tmp_path, face, says):
    """The parser's own words ("index 8 is out of bounds for axis 0 with size 4", "cannot reshape array")
    do not say where to look: the message names the line and what is wrong with it, counting lines as the
    parser does (a continued face is one face, on its first line; a Latin-1 byte 0x85 is no line break)."""
    path = tmp_path / "bad.obj"
    path.write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n" + face + b"\n")
    with pytest.raises(MeshFileError) as err:
        read_mesh_file(str(path))
    assert str(err.value) == "bad.obj: " + says


def _cli(*args, cwd=ROOT):
    """The CLI in a fresh process; it reports whether bpy was imported on the way."""
    probe = (f"import sys, os\nsys.path.insert(0, {ROOT!r})\nfrom reeb_addon.__main__ import main\n"
             "code = main(sys.argv[1:])\nsys.stdout.flush()\n"
             "sys.stderr.write('BPY %s\\n' % ('bpy' in sys.modules))\nsys.stderr.flush()\nos._exit(code)\n")
    return subprocess.run([sys.executable, "-c", probe, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.parametrize("flag", ["--version", "--help"])
def test_version_and_help_import_neither_numpy_nor_the_core(flag):
    run = subprocess.run([sys.executable, "-X", "importtime", "-m", "reeb_addon", flag], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and run.stdout.startswith("reeb-addon 0." if flag == "--version" else "usage:")
    imported = {ln.rsplit("|", 1)[1].strip() for ln in run.stderr.splitlines() if ln.startswith("import time:")}
    assert "reeb_addon" in imported and "argparse" in imported        # the list is complete
    assert not {m for m in imported if m.split(".")[0] in ("numpy", "scipy") or m.startswith("reeb_addon.core")}


def test_a_commands_help_gives_the_panels_defaults():
    run = subprocess.run([sys.executable, "-m", "reeb_addon", "query", "--help"], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0 and "--library" in run.stdout
    for default in ("(default 10)", "(default fused)", "(default 22)", "(default 0.01)"):
        assert default in " ".join(run.stdout.split()), default


def _reason_lines(stderr):
    return [ln for ln in stderr.splitlines() if ln and not ln.startswith(("[", "BPY"))]


def _quad_and_torus(tmp_path, figure):
    """A library folder with the figure (quad.off) and a torus (torus.obj)."""
    lib = tmp_path / "lib"
    lib.mkdir()
    _write_off(lib / "quad.off", *figure)
    _write_obj(lib / "torus.obj", *shapes.torus(nu=48, nv=16))
    return lib


def test_cli_query_on_mesh_files_needs_no_blender(tmp_path, figure):
    lib = _quad_and_torus(tmp_path, figure)
    v, t = figure
    _write_stl(lib / "biped.stl", *shapes.figure(2, 0.1, spacing=0.08, seed=1))
    _write_stl(lib / "pentapod.stl", *shapes.figure(5, 0.1, spacing=0.08, seed=2))
    rng = np.random.default_rng(3)
    query = tmp_path / "query.obj"
    _write_obj(query, shapes.random_similarity(v, rng, (0.5, 2.0)), t)
    run = _cli("query", str(query), "--library", str(lib), "--json", "--top", "3")
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["matches"][0]["name"] == "quad" and len(out["matches"]) == 3
    assert out["method"] == "fused" and out["index_tolerance"] is None       # "auto": no index for fused
    # The top match says which channels agree with it (core/search/explain.py); the others carry no line.
    assert " agree" in out["matches"][0]["why"] and not any("why" in m for m in out["matches"][1:])
    text = _cli("query", str(query), "--library", str(lib), "--top", "3")
    assert text.returncode == 0 and len(text.stdout.splitlines()) == 1 + 3, text.stdout     # a row a result
    assert f"why quad: {out['matches'][0]['why']}" in text.stderr.splitlines(), text.stderr
    assert [(m["tier"], m["dissimilarity"]) for m in out["matches"]] == \
        sorted((m["tier"], m["dissimilarity"]) for m in out["matches"])
    assert "BPY False" in run.stderr


def test_cli_bad_query_files_exit_1_with_one_line(tmp_path, figure):
    lib = tmp_path / "lib"
    lib.mkdir()
    _write_off(lib / "quad.off", *figure)
    bad = _bad_files(tmp_path, figure)
    locked = tmp_path / "locked.obj"
    _write_obj(locked, *figure)
    os.chmod(locked, 0)
    cases = bad + [str(locked), str(tmp_path / "missing.obj"), str(tmp_path / "notes.txt")]
    (tmp_path / "notes.txt").write_text("hello")
    for path in cases:
        if path == str(locked) and os.access(path, os.R_OK):
            continue  # running as a user who reads everything (root): nothing to test here
        run = _cli("query", path, "--library", str(lib))
        lines = _reason_lines(run.stderr)
        assert run.returncode == 1, (path, run.stderr)
        assert len(lines) == 1 and lines[0].startswith("error: ") and os.path.basename(path) in lines[0], \
            (path, run.stderr)
        assert "Traceback" not in run.stderr


def test_cli_usage_errors_share_the_panels_bounds(tmp_path, figure):
    lib = tmp_path / "lib"
    lib.mkdir()
    _write_off(lib / "quad.off", *figure)
    q = str(lib / "quad.off")
    for args in (["--top", "0"], ["--resolution", "1"], ["--resolution", "513"], ["--prune", "1.5"],
                 ["--lam", "-0.1"], ["--resolution", "x"], ["--method", "fancy"], ["--tolerance", "-2"],
                 ["--tolerance", "some"]):
        run = _cli("query", q, "--library", str(lib), *args)
        assert run.returncode == 2, (args, run.stderr)
        assert "Traceback" not in run.stderr
    with pytest.raises(ValueError, match="resolution must be between 2 and 512"):
        DescriptorParameters(resolution=1)


def test_cli_tolerance_is_auto_by_default_and_none_by_name_or_minus_one():
    from reeb_addon.__main__ import _parser

    def tolerance(*args):
        return _parser().parse_args(["query", "a.obj", "--library", "lib", *args]).tolerance

    assert tolerance() == "auto" and tolerance("--tolerance", "3") == 3
    assert tolerance("--tolerance", "none") is None and tolerance("--tolerance", "-1") is None


def test_cli_library_with_nothing_readable_says_what_it_skipped(tmp_path, figure):
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "a.fbx").write_bytes(b"fbx")
    (lib / "b.txt").write_text("notes")
    (lib / "c.obj").write_bytes(b"garbage")
    run = _cli("index", str(lib))
    lines = [ln for ln in _reason_lines(run.stderr) if ln.startswith("error")]
    assert run.returncode == 1 and len(lines) == 1
    assert "no shape could be read" in lines[0] and ".fbx" in lines[0] and ".txt" in lines[0]
    assert "unreadable: c.obj" in run.stderr


@pytest.mark.blender
def test_cli_bad_blend_files_exit_1(tmp_path, figure):
    """bpy raises OSError for these: it must end as one line and exit 1, never a crash (needs bpy)."""
    lib = tmp_path / "lib"
    lib.mkdir()
    _write_off(lib / "quad.off", *figure)
    rng = np.random.default_rng(1)
    for name, data in (("random.blend", rng.bytes(5000)), ("empty.blend", b""),
                       ("truncated.blend", b"BLENDER-v300" + rng.bytes(200))):
        (tmp_path / name).write_bytes(data)
        run = _cli("query", str(tmp_path / name), "--library", str(lib))
        lines = _reason_lines(run.stderr)
        assert run.returncode == 1 and name in lines[-1] and lines[-1].startswith("error: "), run.stderr
        assert "Traceback" not in run.stderr
        # The same file inside a library is reported and skipped; the run succeeds.
        (lib / name).write_bytes(data)
    run = _cli("index", str(lib))
    assert run.returncode == 0 and "1 shapes" in run.stdout
    assert all(f"unreadable: {n}" in run.stderr for n in ("random.blend", "empty.blend", "truncated.blend"))


def test_index_keeps_several_parameter_sets(tmp_path, figure):
    lib = _quad_and_torus(tmp_path, figure)
    sets = [DescriptorParameters(), DescriptorParameters(resolution=16), DescriptorParameters(prune_threshold=0.05)]
    for p in sets:
        assert len(indexer.index_library(str(lib), p).indexed) == 2
    for p in sets:                      # switching back and forth reads nothing again
        report = indexer.index_library(str(lib), p)
        assert report.indexed == [] and report.unchanged == 2 and report.shapes == 2
    db = report.db_path
    with ShapeIndex(db, sets[1].signature) as idx:
        assert idx.descriptor(str(lib / "quad.off"), "quad").resolution == 16
    # A changed file is read again under each set when that set is used.
    _write_off(lib / "quad.off", *shapes.figure(5, 0.2, spacing=0.08, seed=4))
    for p in sets:
        assert indexer.index_library(str(lib), p).indexed == [str(lib / "quad.off")]
    # Beyond MAX_PARAMETER_SETS, the least recently used set is dropped with its rows.
    extra = [DescriptorParameters(resolution=10 + i) for i in range(MAX_PARAMETER_SETS)]
    for p in extra:
        indexer.index_library(str(lib), p)
    with ShapeIndex(db, extra[-1].signature) as idx:
        kept = idx.parameter_sets()
    assert len(kept) == MAX_PARAMETER_SETS and sets[0].signature not in kept
    assert extra[-1].signature == kept[0]


def test_index_of_another_version_is_left_untouched_and_a_separate_one_used(tmp_path, figure):
    lib = tmp_path / "lib"
    lib.mkdir()
    _write_off(lib / "quad.off", *figure)
    db = lib / ".reeb_index.sqlite"
    conn = sqlite3.connect(db)
    conn.executescript("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);"
                       "INSERT INTO meta VALUES ('schema', '1');"
                       "CREATE TABLE files (path TEXT PRIMARY KEY, size INTEGER, mtime_ns INTEGER, "
                       "content_hash TEXT, error TEXT, indexed_at REAL);")
    conn.commit()
    conn.close()
    before = db.read_bytes()
    said = []
    report = indexer.index_library(str(lib), db_path=str(db), log=said.append)
    assert report.indexed == [str(lib / "quad.off")] and report.shapes == 1
    assert any("another version" in m and "left as it is" in m for m in said)
    assert db.read_bytes() == before                       # the other version's index is not touched
    assert report.db_path == str(lib / f".v{SCHEMA_VERSION}.reeb_index.sqlite") and os.path.exists(report.db_path)
    assert not [p for p in os.listdir(lib) if ".corrupt-" in p]
    again = indexer.index_library(str(lib), db_path=str(db), log=said.append)
    assert again.indexed == [] and again.unchanged == 1 and db.read_bytes() == before


def test_index_run_stopped_early_keeps_completed_files(tmp_path, figure):
    lib = tmp_path / "lib"
    lib.mkdir()
    for i in range(4):
        _write_off(lib / f"s{i}.off", *shapes.figure(3 + i, 0.1, spacing=0.1, seed=i))
    run = indexer.IndexRun(str(lib))
    steps = run.steps()
    phases = []
    while phases.count("describing") < 2:   # a step is yielded after each file: two files done
        phases.append(next(steps).phase)
    steps.close()                       # what the panel's Esc does
    # The folder walk and the check of every file were steps too, before any file was described.
    assert phases[:1] == ["listing"] and phases[1:5] == ["checking"] * 4
    assert len(run.report.indexed) == 2
    again = indexer.index_library(str(lib))
    assert again.unchanged == 2 and len(again.indexed) == 2 and again.shapes == 4


def test_packed_columns_follow_every_change(tmp_path, figure):
    """Queries read the packed row; a change drops it in its own transaction and the writer packs again
    at the end of its run, so the next query sees the change; a query (a reader) never writes it."""
    lib = _quad_and_torus(tmp_path, figure)
    query = describe(*figure)
    db = indexer.index_library(str(lib)).db_path
    first = indexer.query_library(query, str(lib), method="fused", top_k=2)
    assert first[0].name == "quad" and first[0].dissimilarity == pytest.approx(0.0, abs=1e-4)
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT count(DISTINCT set_id) FROM packed").fetchone()[0] == 1
        packed_before = conn.execute("SELECT data FROM packed ORDER BY name, part").fetchall()
    _write_off(lib / "quad.off", *shapes.figure(6, 0.3, spacing=0.08, seed=9))
    indexer.index_library(str(lib))
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT data FROM packed ORDER BY name, part").fetchall() != packed_before
        conn.execute("DELETE FROM packed")
    again = indexer.query_library(query, str(lib), method="fused", top_k=2)
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT count(*) FROM packed").fetchone()[0] == 0     # the reader wrote nothing
    assert [m.name for m in again] and min(m.dissimilarity for m in again) > 0.1
    for method in ("paper", "optimal"):
        assert len(indexer.query_library(query, str(lib), method=method, top_k=2)) == 2


def test_off_with_mixed_polygons_comments_and_a_one_line_header(tmp_path):
    """The OFF variants of real collections (CGAL's demo data mixes quads, pentagons, colours)."""
    text = ("OFF 6 3 0\n# a comment\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n\n2 0.5 0\n2 1.5 0.5\n"
            "4 0 1 2 3 255 0 0\n3 1 4 2\n5 1 4 5 2 3\n")
    (tmp_path / "mixed.off").write_text(text)
    v, t = read_mesh_file(str(tmp_path / "mixed.off"))
    assert v.shape == (6, 3) and len(t) == 2 + 1 + 3                  # quad 2, triangle 1, pentagon 3
    got = {tuple(sorted(tri)) for tri in t.tolist()}
    assert {(0, 1, 2), (0, 2, 3), (1, 2, 4)} <= got                   # the convex quad fanned, the triangle
    # The pentagon is concave (it turns back at corner 2): cut within it, each outline edge in one triangle.
    pentagon = t[-3:].tolist()                                          # cut by ear clipping: last
    edges = [tuple(sorted((a, b))) for tri in pentagon for a, b in zip(tri, tri[1:] + tri[:1])]
    assert all(set(tri) <= {1, 2, 3, 4, 5} for tri in pentagon) and all(edges.count(e) == 1 for e in [(1, 4), (4, 5), (2, 5), (2, 3), (1, 3)])
    (tmp_path / "short.off").write_text("OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n")
    with pytest.raises(MeshFileError, match="short.off: .*truncated"):
        read_mesh_file(str(tmp_path / "short.off"))


@pytest.mark.parametrize("extras", ["", " 255 0 0", " 0.5 0.25 1.0"])
def test_off_face_rows_read_the_same_whatever_follows_the_corners(tmp_path, extras):
    """Mixed polygon sizes with nothing after the corners, integer colours, or float colours: the three
    ways the reader takes (row starts alone, tokens with C-read numbers, tokens decoded digit by digit)
    give the same triangles (those of the polygon triangulation of the faces' corners)."""
    rng = np.random.default_rng(4)
    v = rng.random((40, 3))
    sizes = rng.integers(3, 8, 60)
    faces = [rng.choice(40, k, replace=False) for k in sizes]
    rows = "".join(f"{len(f)} {' '.join(map(str, f))}{extras}\n" for f in faces)
    vertex_rows = "".join(f"{a!r} {b!r} {c!r}\n" for a, b, c in v.tolist())
    (tmp_path / "m.off").write_text(f"OFF\n40 {len(faces)} 0\n" + vertex_rows + rows)
    got_v, got_t = read_mesh_file(str(tmp_path / "m.off"), weld=False)
    want = triangulate_polygons(v, np.concatenate(faces), sizes)
    assert np.array_equal(got_v, v) and np.array_equal(got_t, want)
