"""Honest failures and studio shares (issue 25), without bpy: a file's own fault is recorded, anything
else (a bug of ours, a dead worker) never is and the file is read again next run; the log has each
failure's traceback; a read-only share is searched without a write; every index message says what
happened; --jobs above the number of files runs as many workers as files."""

import hashlib
import logging
import os
import shutil
import subprocess
import sys

import pytest

from file_helpers import dying_describe, write_off
from reeb_addon import shapes
from reeb_addon.__main__ import main
from reeb_addon.library import describers, indexer, mesh_files
from reeb_addon.library.store import IndexUnwritable, why_unwritable

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "PYTHONPATH": ROOT}


def _library(root, n=3, start=0):
    root.mkdir(parents=True, exist_ok=True)
    for i in range(start, start + n):
        write_off(root / f"s{i}.off", *shapes.figure(2 + i % 4, 0.1 * (i % 3), spacing=0.1, seed=i))
    return root


def _digest(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def _cli(*args, env=ENV, prefix=()):
    return subprocess.run([*prefix, sys.executable, "-m", "reeb_addon", *map(str, args)], cwd=ROOT, text=True,
                          capture_output=True, timeout=600, env=env)


# -- one rule for failures -------------------------------------------------------------------------


def test_a_bug_of_ours_is_never_recorded_against_the_file(tmp_path, monkeypatch, caplog):
    lib = _library(tmp_path / "lib", 3)
    (lib / "bad.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")          # truncated: the file's own fault
    real = describers.file_shapes

    def buggy(path, parameters):
        if path.endswith("s1.off"):
            return [][1]                                                 # an IndexError in our code
        return real(path, parameters)

    monkeypatch.setattr(describers, "file_shapes", buggy)
    real_off = mesh_files._OWN_PARSERS["off"]

    def buggy_parser(data):
        if b"seed-2" in data[:0] or data == open(lib / "s2.off", "rb").read():
            raise TypeError("a bug in our OFF parser")
        return real_off(data)

    monkeypatch.setitem(mesh_files._OWN_PARSERS, "off", buggy_parser)
    db = str(tmp_path / "x.reeb_index.sqlite")
    with caplog.at_level(logging.DEBUG, logger="reeb_addon"):
        report = indexer.index_library(str(lib), db_path=db)
    outside = {os.path.basename(p) for p in report.not_read}
    assert outside == {"s1.off", "s2.off"} and list(map(os.path.basename, report.failed)) == ["bad.off"]
    assert "2 file(s) failed for a reason outside them (see the log)" in report.summary()
    assert "reeb_addon's own code (IndexError" in report.not_read[str(lib / "s1.off")]
    logged = caplog.text
    assert "Traceback" in logged and "IndexError" in logged and "a bug in our OFF parser" in logged
    monkeypatch.undo()
    again = indexer.index_library(str(lib), db_path=db)                 # the bugs fixed: both read now
    assert sorted(map(os.path.basename, again.indexed)) == ["s1.off", "s2.off"]
    assert not again.not_read and list(map(os.path.basename, again.failed)) == ["bad.off"]
    assert again.shapes == 3


def test_a_dead_worker_is_never_recorded_and_the_file_is_read_next_run(tmp_path):
    lib = _library(tmp_path / "lib", 4)
    shutil.copy(lib / "s0.off", lib / "die.off")
    db = str(tmp_path / "x.reeb_index.sqlite")
    dying = describers.ProcessDescriber(2)
    dying.work = dying_describe
    report = indexer.index_library(str(lib), db_path=db, describer=dying)
    # The files in flight beside it when the pool broke are tried again alone and indexed: only the file
    # that kills its worker is reported, and it is not recorded.
    assert list(report.not_read) == [str(lib / "die.off")] and not report.failed
    assert "a worker died twice" in report.not_read[str(lib / "die.off")]
    assert len(report.indexed) == 4
    assert "1 file(s) failed for a reason outside them (see the log)" in report.summary()
    again = indexer.index_library(str(lib), db_path=db)
    assert again.indexed == [str(lib / "die.off")] and again.shapes == 5 and not again.failed


def test_the_log_has_the_traceback_and_the_lines_stay_as_they_are(tmp_path, monkeypatch, capfd):
    lib = _library(tmp_path / "lib", 2)

    def buggy(path, parameters):
        raise KeyError("a bug of ours")

    monkeypatch.setattr(describers, "file_shapes", buggy)
    log = tmp_path / "run.log"
    db = tmp_path / "x.reeb_index.sqlite"
    assert main(["index", str(lib), "--jobs", "1", "--index", str(db), "--log", str(log)]) == 1   # no shape
    err = capfd.readouterr().err
    assert "Traceback" not in err and "2 file(s) failed for a reason outside them" not in err
    assert "reeb_addon's own code (KeyError" in err
    text = log.read_text()
    assert text.count("Traceback") == 2 and "KeyError: 'a bug of ours'" in text
    assert main(["index", str(lib), "--jobs", "1", "--index", str(db), "-v"]) == 1
    assert "Traceback" in capfd.readouterr().err                        # -v: the log on stderr too
    main(["index", str(lib), "--jobs", "1", "--index", str(db)])
    assert "run again with -v or --log FILE" in capfd.readouterr().err


# -- --jobs above the number of files --------------------------------------------------------------


def test_jobs_above_the_files_run_as_many_workers_as_files(tmp_path):
    lib = _library(tmp_path / "lib", 3)
    run = _cli("index", lib, "--jobs", "8", "--index", tmp_path / "x.reeb_index.sqlite")
    assert run.returncode == 0, run.stderr
    assert run.stderr.count("--jobs 8: the library holds 3 file(s); at most 3 worker(s)\n") == 1
    assert "3 shapes" in run.stdout
    bad = _cli("index", lib, "--jobs", "0")
    assert bad.returncode == 2 and "--jobs must be at least 1" in bad.stderr


# -- every index message says what happened --------------------------------------------------------


def test_index_messages_say_created_reused_set_aside(tmp_path):
    lib = _library(tmp_path / "lib", 2)
    db = tmp_path / "x.reeb_index.sqlite"
    first = _cli("index", lib, "--index", db, "--jobs", "1")
    assert first.returncode == 0 and first.stdout.rstrip().endswith("; index created"), first.stdout
    second = _cli("index", lib, "--index", db, "--jobs", "1")
    assert second.stdout.rstrip().endswith("; index reused") and "moved to" not in second.stderr
    db.write_bytes(b"not an index at all, but named as one" * 100)
    third = _cli("index", lib, "--index", db, "--jobs", "1")
    assert "moved to" in third.stderr and "index set aside" in third.stdout, (third.stdout, third.stderr)


def test_an_unwritable_index_says_why_and_what_to_do(tmp_path):
    lib = _library(tmp_path / "lib", 2)
    folder = tmp_path / "ro"
    folder.mkdir()
    os.chmod(folder, 0o555)
    try:
        if why_unwritable(str(folder / "x.reeb_index.sqlite")) is None:
            pytest.skip("this user writes into a folder of mode 555 (root): the read-only mounts of "
                        "test_read_only_share_is_searched_and_never_written cover it")
        run = _cli("index", lib, "--index", folder / "x.reeb_index.sqlite")
        assert run.returncode == 1 and "could not be created (permission denied)" in run.stderr
        assert "--index PATH" in run.stderr and "XDG_CACHE_HOME" in run.stderr and "moved to" not in run.stderr
    finally:
        os.chmod(folder, 0o755)


def test_a_read_only_index_is_searched_with_what_it_lacks_described_in_memory(tmp_path):
    """The read-only path itself, asked for (``readonly=True``): any user, any platform."""
    from reeb_addon.library.reading import file_shapes
    from reeb_addon.core.parameters import DescriptorParameters

    lib = _library(tmp_path / "lib", 3)
    db = str(tmp_path / "x.reeb_index.sqlite")
    indexer.index_library(str(lib), db_path=db)
    before = _digest(db)
    _library(lib, 1, start=5)                                   # new: s5
    (lib / "s0.off").unlink()                                   # removed
    shutil.copy(lib / "s5.off", lib / "s1.off")                 # changed: now s5's shape
    run = indexer.IndexRun(str(lib), db_path=db, readonly=True)
    for _ in run.steps():
        pass
    report = run.report
    assert report.readonly and sorted(map(os.path.basename, report.indexed)) == ["s1.off", "s5.off"]
    assert report.shapes == 3 and "nothing written" in report.readonly_note()
    (name, query), = file_shapes(str(lib / "s5.off"), DescriptorParameters())
    found = indexer.query_library(query, str(lib), top_k=10, db_path=db, report=report)
    assert sorted(m.name for m in found) == ["s1", "s2", "s5"]
    assert {m.name for m in found if m.dissimilarity < 1e-9} == {"s1", "s5"}   # s1 as it is now
    assert _digest(db) == before and not os.path.exists(db + "-journal")


def _read_only_mount_prefix(folder):
    """A command prefix running in a private mount namespace where ``folder`` is read-only; None if this
    machine cannot (no ``unshare``, or not allowed)."""
    if shutil.which("unshare") is None:
        return None
    script = f'mount --bind "$0" "$0" && mount -o remount,bind,ro "$0" && exec "$@"'
    prefix = ["unshare", "-m", "sh", "-c", script, str(folder)]
    probe = subprocess.run([*prefix, "sh", "-c", f'! touch "{folder}/.probe" 2>/dev/null'], capture_output=True)
    if os.path.exists(folder / ".probe"):
        os.unlink(folder / ".probe")
    return prefix if probe.returncode == 0 else None


def test_read_only_share_is_searched_and_never_written(tmp_path):
    share = tmp_path / "share"
    lib = _library(share / "lib", 3)
    db = lib / ".reeb_index.sqlite"
    assert _cli("index", lib, "--index", db, "--jobs", "1").returncode == 0
    _library(lib, 1, start=6)                                   # a file the index lacks
    prefix = _read_only_mount_prefix(share)
    if prefix is None:
        pytest.skip("no read-only bind mount here (needs unshare -m and mount, as root or in a user "
                    "namespace); test_a_read_only_index_is_searched_... covers the read-only path")
    before, listing = _digest(db), sorted(os.listdir(lib))
    query = _cli("query", lib / "s6.off", "--library", lib, "--index", db, "--jobs", "1", prefix=prefix)
    assert query.returncode == 0, query.stderr
    rows = [line.split() for line in query.stdout.splitlines()[1:]]
    assert [r[2] for r in rows][:1] == ["s6"] and len(rows) == 4
    assert "cannot be written (read-only file system)" in query.stderr and "nothing written" in query.stderr
    index = _cli("index", lib, "--index", db, "--jobs", "1", prefix=prefix)
    assert index.returncode == 1 and "could not be written (read-only file system)" in index.stderr
    assert "--index PATH" in index.stderr and "moved to" not in index.stderr
    cache = _cli("index", lib, "--jobs", "1", prefix=prefix, env={**ENV, "XDG_CACHE_HOME": str(share / "c")})
    assert cache.returncode == 1 and "could not be created (read-only file system)" in cache.stderr
    assert "XDG_CACHE_HOME" in cache.stderr
    fresh = _cli("query", lib / "s6.off", "--library", lib, "--jobs", "1", prefix=prefix,
                 env={**ENV, "XDG_CACHE_HOME": str(share / "c")})    # no index at all: all in memory
    assert fresh.returncode == 0 and len(fresh.stdout.splitlines()) == 5, fresh.stderr
    assert _digest(db) == before and sorted(os.listdir(lib)) == listing and not os.path.exists(share / "c")


def test_index_unwritable_is_a_value_error_naming_the_next_step():
    exc = IndexUnwritable("/x/y.reeb_index.sqlite", "disk full", created=False)
    assert isinstance(exc, ValueError) and "(disk full)" in str(exc) and "--index PATH" in str(exc)
