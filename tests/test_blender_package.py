"""The built extension: Blender's validator, one zip per platform and Python, and the installed copy at work.

Runs in every Blender of the test matrix (tools/test.sh): each builds the zips
with its own extension tool, installs the linux zip made for its own Python
through ``package_install_files`` into an isolated user folder, and exercises
that installed copy in a fresh process that sees neither this source tree nor
the test environment's scipy, trimesh, fast_simplification and threadpoolctl: those
must come from the wheels the zip bundles.
"""

import os
import re
import subprocess
import sys
import sysconfig
import zipfile

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Blender 4.2-5.0 run Python 3.11, 5.1 and later 3.13: (zip's Blender range, wheel tag, manifest bounds)
RANGES = {"blender4.2-5.0": ("cp311", {"blender_version_min": "4.2.0", "blender_version_max": "5.1.0"}),
          "blender5.1+": ("cp313", {"blender_version_min": "5.1.0"})}
PLATFORM_WHEEL_TAG = {"linux_x64": r"manylinux_\d+_\d+_x86_64(\.manylinux_\d+_\d+_x86_64)?", "windows_x64": "win_amd64",
                      "macos_arm64": r"macosx_\d+_\d+_arm64", "macos_x64": r"macosx_\d+_\d+_x86_64"}
BUNDLED = ("scipy", "trimesh", "fast_simplification", "threadpoolctl")
PURE_PYTHON = ("threadpoolctl", "trimesh")      # one py3-none-any wheel serves every platform
LINUX_ZIP_LIMIT = 45 * 2**20


def _this_blenders_range():
    return "blender5.1+" if bpy.app.version >= (5, 1, 0) else "blender4.2-5.0"


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    run = subprocess.run(["bash", os.path.join(ROOT, "tools", "build.sh"), sys.executable, str(out)],
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    zips = {}
    for name in os.listdir(out):
        found = re.fullmatch(r"reeb_addon-\d+\.\d+\.\d+-(blender[^-]+(?:-[\d.]+)?)-(\w+)\.zip", name)
        assert found, name
        zips[found.group(1), found.group(2)] = os.path.join(out, name)
    return zips, run.stdout


def test_build_prints_every_zip(build):
    zips, stdout = build
    built = [ln for ln in stdout.splitlines() if ln.startswith("built ")]
    assert sorted(ln.split()[1] for ln in built) == sorted(zips.values())


def _manifest_fields(text):
    return dict(re.findall(r'^(blender_version_m(?:in|ax)) = "([^"]+)"', text, re.M))


def test_each_zip_holds_the_extension_and_one_pythons_wheels_for_its_platform(build):
    zips, _ = build
    assert set(zips) == {(r, p) for r in RANGES for p in PLATFORM_WHEEL_TAG}
    for (blenders, plat), path in zips.items():
        pytag, bounds = RANGES[blenders]
        z = zipfile.ZipFile(path)
        names = z.namelist()
        wheels = sorted(n[len("wheels/"):] for n in names if n.startswith("wheels/"))
        assert len(wheels) == 4, (path, wheels)
        for module, wheel in zip(("fast_simplification", "scipy", "threadpoolctl", "trimesh"), wheels):
            if module in PURE_PYTHON:
                assert re.fullmatch(rf"{module}-[\d.]+-py3-none-any\.whl", wheel), (path, wheel)
            else:
                pattern = rf"{module}-[\d.]+-{pytag}-{pytag}-{PLATFORM_WHEEL_TAG[plat]}\.whl"
                assert re.fullmatch(pattern, wheel), (path, wheel)
        assert _manifest_fields(z.read("blender_manifest.toml").decode()) == bounds, path
        assert "reeb_addon/core/skeleton/reeb.py" in names
        # Only the extension: no demo output, benches, tests, docs, caches or environments.
        stray = [n for n in names if not (n in ("__init__.py", "blender_manifest.toml")
                                          or n.startswith(("reeb_addon/", "wheels/")))]
        assert stray == [], stray
        assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
        if plat == "linux_x64":
            assert os.path.getsize(path) <= LINUX_ZIP_LIMIT, (path, os.path.getsize(path))


def test_the_repository_keeps_one_manifest_for_every_blender():
    with open(os.path.join(ROOT, "blender_manifest.toml"), encoding="utf-8") as fh:
        assert _manifest_fields(fh.read()) == {"blender_version_min": "4.2.0"}


def _site_without_bundled_modules(folder):
    """A folder of links to this environment's site-packages entries, less scipy, trimesh,
    fast_simplification and threadpoolctl (packages, their .libs and .dist-info): what bpy and numpy
    need, nothing the zip brings."""
    os.makedirs(folder)
    for site in sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}):
        for name in os.listdir(site):
            if re.split(r"[-.]", name)[0].lower() not in BUNDLED and not os.path.exists(os.path.join(folder, name)):
                os.symlink(os.path.join(site, name), os.path.join(folder, name))
    return str(folder)


_INSTALLED = r"""
import os, site, sys
site.addsitedir(SITE)          # python -S: this site folder only (bpy, numpy; not what the zip bundles)
import importlib.util
missing = [m for m in BUNDLED if importlib.util.find_spec(m) is None]
assert missing == list(BUNDLED), f"the test environment's {set(BUNDLED) - set(missing)} is visible"
os.environ["BLENDER_USER_RESOURCES"] = USER
import bpy, importlib
import numpy as np
assert not any(os.path.exists(os.path.join(p, "reeb_addon", "api", "__init__.py")) for p in sys.path if p), "source tree visible"
try:                           # the zip for the other Python is refused by this Blender (it says why)
    bpy.ops.extensions.package_install_files(filepath=OTHER_ZIP, repo="user_default", enable_on_install=True)
except RuntimeError:
    pass
installed = os.path.join(bpy.utils.user_resource("EXTENSIONS"), "user_default", "reeb_addon")
assert not os.path.exists(installed), "the other Python's zip was installed"
assert "bl_ext.user_default.reeb_addon" not in bpy.context.preferences.addons.keys()
bpy.ops.extensions.package_install_files(filepath=ZIP, repo="user_default", enable_on_install=True)
assert "bl_ext.user_default.reeb_addon" in bpy.context.preferences.addons.keys() and os.path.isdir(installed)
from bl_ext.user_default.reeb_addon import api          # the short import path the README gives
assert api.__file__.startswith(USER), api.__file__

bpy.ops.wm.read_homefile(use_empty=True)
bpy.ops.mesh.primitive_torus_add(major_segments=64, minor_segments=24)
torus = bpy.context.active_object
assert bpy.ops.reeb.compute_field() == {"FINISHED"}
assert bpy.ops.reeb.build_skeleton() == {"FINISHED"}
loops = torus["reeb_stats"]["loops"]

# Search a collection and a folder of mesh files (read through the bundled reader).
lib = bpy.data.collections.new("Library")
bpy.context.scene.collection.children.link(lib)
for i, (major, minor) in enumerate([(48, 16), (32, 12)]):
    bpy.ops.mesh.primitive_torus_add(major_segments=major, minor_segments=minor, location=(4 * i + 4, 0, 0))
    ob = bpy.context.active_object
    bpy.context.scene.collection.objects.unlink(ob)
    lib.objects.link(ob)
bpy.ops.mesh.primitive_uv_sphere_add(location=(0, 6, 0))
sphere = bpy.context.active_object
bpy.context.scene.collection.objects.unlink(sphere)
lib.objects.link(sphere)
matches = api.find_similar(torus, lib, method="optimal")
folder = os.path.join(USER, "shapes")
os.makedirs(folder)
with open(os.path.join(folder, "tri.obj"), "w") as fh:     # our own OBJ reader
    fh.write("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n")
with open(os.path.join(folder, "tet.stl"), "w") as fh:     # STL goes through the bundled trimesh
    corners = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    fh.write("solid tet\n")
    for face in ((0, 2, 1), (0, 1, 3), (1, 2, 3), (0, 3, 2)):
        fh.write("facet normal 0 0 0\nouter loop\n")
        fh.write("".join("vertex %d %d %d\n" % corners[i] for i in face))
        fh.write("endloop\nendfacet\n")
    fh.write("endsolid tet\n")
folder_matches = api.find_similar(torus, folder)
import fast_simplification     # bundled for the search's decimation
print("RESULT", loops, len(bpy.data.objects), "reeb_field" in torus.data.attributes,
      [m.name for m in matches][-1], len(folder_matches), flush=True)
for name in BUNDLED:
    print("FROM", name, os.path.realpath(sys.modules[name].__file__), flush=True)
print("SITE", os.path.realpath(os.path.join(USER, "extensions", ".local", "lib",
                                            f"python{sys.version_info[0]}.{sys.version_info[1]}", "site-packages")))
os._exit(0)  # skip bpy's interpreter shutdown (seen to crash in 4.2)
"""


def test_installed_zip_works_from_the_user_folder_with_its_own_wheels(build, tmp_path):
    zips, _ = build
    ours = _this_blenders_range()
    (other,) = set(RANGES) - {ours}
    code = (f"USER = {str(tmp_path / 'user')!r}\nZIP = {zips[ours, 'linux_x64']!r}\n"
            f"OTHER_ZIP = {zips[other, 'linux_x64']!r}\nBUNDLED = {BUNDLED!r}\n"
            f"SITE = {_site_without_bundled_modules(tmp_path / 'site')!r}\n" + _INSTALLED)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "BLENDER_USER_RESOURCES")}
    out = subprocess.run([sys.executable, "-S", "-c", code], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    lines = out.stdout.splitlines()
    result = [ln for ln in lines if ln.startswith("RESULT")][0]
    # One loop, torus + skeleton + markers + 3 library objects, the sphere ranked last, two folder shapes.
    assert result.split()[1:] == ["1", "6", "True", "Sphere", "2"]
    (site,) = [ln.split(None, 1)[1] for ln in lines if ln.startswith("SITE ")]
    origins = {ln.split()[1]: ln.split(None, 2)[2] for ln in lines if ln.startswith("FROM ")}
    assert set(origins) == set(BUNDLED)
    for name, path in origins.items():
        assert path.startswith(site + os.sep), (name, path, site)
