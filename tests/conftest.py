"""Shared fixtures. Blender runs as the real ``bpy`` module in background mode.

BLENDER_USER_RESOURCES points at a temporary folder before bpy is imported, so
the tests never read or change the machine's Blender preferences.
"""

import importlib.util
import os
import sys
import tempfile

_USER = tempfile.mkdtemp(prefix="reeb-blender-user-")
os.environ["BLENDER_USER_RESOURCES"] = _USER
# Indexes go to the user's cache by default: the tests' go to a temporary one (subprocesses inherit it).
os.environ["XDG_CACHE_HOME"] = tempfile.mkdtemp(prefix="reeb-cache-")

import pytest  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXT_ID = "reeb_addon"


def _raise(exc):
    raise exc


@pytest.fixture(scope="session")
def addon():
    """The extension enabled from this source tree, through a local extensions repository.

    Yields the add-on's package (``bl_ext.dev.reeb_addon.reeb_addon``) for access to its api.
    """
    bpy = pytest.importorskip("bpy")
    import addon_utils
    import importlib

    repo_dir = tempfile.mkdtemp(prefix="reeb-ext-repo-")
    os.symlink(ROOT, os.path.join(repo_dir, EXT_ID))
    prefs = bpy.context.preferences
    prefs.extensions.repos.new(name="dev", module="dev", custom_directory=repo_dir, source="USER")
    module = f"bl_ext.dev.{EXT_ID}"
    addon_utils.enable(module, default_set=True, handle_error=_raise)
    yield importlib.import_module(module + ".reeb_addon")
    addon_utils.disable(module, default_set=True, handle_error=_raise)


@pytest.fixture
def scene(addon):
    """An empty scene (the add-on stays enabled)."""
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    return bpy.context.scene


@pytest.fixture
def sidebar(addon):
    """The factory file, and ``click(idname, **props)``: an operator run from the 3D view's sidebar."""
    import bpy

    from blender_helpers import clicker

    bpy.ops.wm.read_homefile()
    window = bpy.context.window
    return clicker(window, next(a for a in window.screen.areas if a.type == "VIEW_3D"), "UI")


HAS_BPY = importlib.util.find_spec("bpy") is not None


def pytest_runtest_setup(item):
    if item.get_closest_marker("blender") and not HAS_BPY:
        pytest.skip("marked blender: needs the bpy module, which this environment lacks")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A test that skips for want of bpy without the ``blender`` mark fails: unmarked, no Blender stage
    (``pytest -m blender``) would run it and the bpy-free stage would skip it every time."""
    outcome = yield
    report = outcome.get_result()
    if report.skipped and not item.get_closest_marker("blender") and "bpy" in str(report.longrepr):
        report.outcome = "failed"
        report.longrepr = (f"{item.nodeid} skips for want of bpy ({report.longrepr}) but is not marked "
                           "blender: mark it @pytest.mark.blender")


REAL_MESHES = os.path.join(ROOT, "bench", "data", "cgal", "data", "meshes")


@pytest.fixture(scope="session")
def real_mesh():
    """``real_mesh(name)`` -> (vertices (m, 3), triangles (F, 3)) of one of the bench's real meshes
    (Debian's libcgal-demo, bench/real_meshes.py), read as the bench reads them. A missing one fails the
    test, with how to fetch it: tools/test.sh fetches them before its stages."""
    from reeb_addon.library.mesh_files import read_mesh_file

    def read(name):
        path = os.path.join(REAL_MESHES, f"{name}.off")
        if not os.path.exists(path):
            pytest.fail(f"the bench's real mesh {path} is missing: fetch them with `bash tools/test.sh` (its first "
                        "step) or `.venv/bin/python -c 'import sys; sys.path.insert(0, \"bench\"); import "
                        "real_meshes; real_meshes.load()'` (apt-get download libcgal-demo into bench/data)",
                        pytrace=False)
        return read_mesh_file(path)

    return read


_SESSION = {}


def pytest_sessionfinish(session, exitstatus):
    _SESSION["status"] = int(exitstatus)


def pytest_unconfigure(config):
    # The bpy module (4.2 LTS seen here) can crash while the interpreter shuts down,
    # after every test has run and been reported: leave with pytest's own status.
    if "bpy" in sys.modules and "status" in _SESSION:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_SESSION["status"])
