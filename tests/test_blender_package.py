"""The built extension: Blender's validator, per-platform zips, and the installed copy at work.

Runs in every Blender of the test matrix (tools/test.sh): each builds the zips
with its own extension tool, installs the linux zip through
``package_install_files`` into an isolated user folder, and exercises that
installed copy in a fresh process that cannot see this source tree.
"""

import os
import subprocess
import sys
import zipfile

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PLATFORM_WHEEL_TAG = {"linux_x64": "manylinux_2_27_x86_64", "windows_x64": "win_amd64",
                      "macos_arm64": "macosx_14_0_arm64", "macos_x64": "macosx_14_0_x86_64"}


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    run = subprocess.run(["bash", os.path.join(ROOT, "tools", "build.sh"), sys.executable, str(out)],
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    zips = {p.split("-")[-1][:-4]: os.path.join(out, p) for p in os.listdir(out)}
    return zips, run.stdout


def test_build_prints_every_zip(build):
    zips, stdout = build
    built = [ln for ln in stdout.splitlines() if ln.startswith("built ")]
    assert sorted(ln.split()[1] for ln in built) == sorted(zips.values())


def test_each_zip_holds_the_extension_and_its_platforms_wheels_only(build):
    zips, _ = build
    assert set(zips) == set(PLATFORM_WHEEL_TAG)
    for plat, path in zips.items():
        names = zipfile.ZipFile(path).namelist()
        wheels = sorted(n for n in names if n.startswith("wheels/"))
        tag = PLATFORM_WHEEL_TAG[plat]
        assert wheels == sorted([f"wheels/scipy-1.17.1-cp311-cp311-{tag}" + _suffix(tag),
                                 f"wheels/scipy-1.17.1-cp313-cp313-{tag}" + _suffix(tag),
                                 "wheels/trimesh-5.2.5-py3-none-any.whl"]), (plat, wheels)
        assert "blender_manifest.toml" in names and "reeb_addon/core/skeleton.py" in names
        # Only the extension: no demo output, benches, tests, docs, caches or environments.
        stray = [n for n in names if not (n in ("__init__.py", "blender_manifest.toml")
                                          or n.startswith(("reeb_addon/", "wheels/")))]
        assert stray == [], stray
        assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)


def _suffix(tag):
    return ".manylinux_2_28_x86_64.whl" if tag.startswith("manylinux") else ".whl"


_INSTALLED = r"""
import os, sys
os.environ["BLENDER_USER_RESOURCES"] = USER
import bpy, importlib
import numpy as np
assert not any(os.path.exists(os.path.join(p, "reeb_addon", "api.py")) for p in sys.path if p), "source tree visible"
bpy.ops.extensions.package_install_files(filepath=ZIP, repo="user_default", enable_on_install=True)
assert "bl_ext.user_default.reeb_addon" in bpy.context.preferences.addons.keys()
from bl_ext.user_default.reeb_addon import api          # the short import path the README gives
assert api.__file__.startswith(USER), api.__file__
site = os.path.join(USER, "extensions", ".local", "lib", f"python{sys.version_info[0]}.{sys.version_info[1]}",
                    "site-packages")
bundled = sorted(n for n in os.listdir(site) if n in ("scipy", "trimesh"))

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
with open(os.path.join(folder, "tri.obj"), "w") as fh:
    fh.write("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n")
folder_matches = api.find_similar(torus, folder)
print("RESULT", loops, len(bpy.data.objects), "reeb_field" in torus.data.attributes,
      [m.name for m in matches][-1], len(folder_matches), " ".join(bundled), flush=True)
os._exit(0)  # skip bpy's interpreter shutdown (seen to crash in 4.2)
"""


def test_installed_zip_works_from_the_user_folder(build, tmp_path):
    zips, _ = build
    code = f"USER = {str(tmp_path / 'user')!r}\nZIP = {zips['linux_x64']!r}\n" + _INSTALLED
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "BLENDER_USER_RESOURCES")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT")][0]
    # One loop, torus + skeleton + markers + 3 library objects, the sphere ranked last,
    # one folder shape, and both wheels installed for this Blender's Python.
    assert line.split()[1:] == ["1", "6", "True", "Sphere", "1", "scipy", "trimesh"]
