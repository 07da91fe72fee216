"""The built extension: Blender's validator, per-platform zips, install from the linux zip."""

import os
import subprocess
import sys
import zipfile

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def zips(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    run = subprocess.run(["bash", os.path.join(ROOT, "tools", "build.sh"), sys.executable, str(out)],
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return {p.split("-")[-1][:-4]: os.path.join(out, p) for p in os.listdir(out)}


def test_one_zip_per_platform_with_its_scipy(zips):
    assert set(zips) == {"linux_x64", "windows_x64", "macos_arm64", "macos_x64"}
    wheel_tag = {"linux_x64": "manylinux", "windows_x64": "win_amd64", "macos_arm64": "arm64",
                 "macos_x64": "macosx_14_0_x86_64"}
    for plat, path in zips.items():
        names = zipfile.ZipFile(path).namelist()
        wheels = [n for n in names if n.startswith("wheels/")]
        assert len(wheels) == 1 and wheel_tag[plat] in wheels[0] and "scipy" in wheels[0]
        assert "blender_manifest.toml" in names and "reeb_addon/core/skeleton.py" in names
        assert not any(n.startswith(("tests/", "bench/", ".venv", ".git/")) for n in names)
        assert not any("numpy" in n for n in names)


def test_linux_zip_installs_enables_and_runs(zips, tmp_path):
    code = f"""
import os
os.environ["BLENDER_USER_RESOURCES"] = {str(tmp_path / 'user')!r}
import bpy, importlib, sys
bpy.ops.extensions.package_install_files(filepath={zips['linux_x64']!r}, repo="user_default",
                                         enable_on_install=True)
pkg = importlib.import_module("bl_ext.user_default.reeb_addon")
assert "bl_ext.user_default.reeb_addon" in bpy.context.preferences.addons.keys()
bpy.ops.wm.read_homefile(use_empty=True)
bpy.ops.mesh.primitive_torus_add(major_segments=64, minor_segments=24)
assert bpy.ops.reeb.compute_field() == {{"FINISHED"}}
assert bpy.ops.reeb.build_skeleton() == {{"FINISHED"}}
ob = bpy.context.active_object
print("RESULT", ob["reeb_stats"]["loops"], len(bpy.data.objects), "reeb_field" in ob.data.attributes, flush=True)
os._exit(0)  # skip bpy's interpreter shutdown (seen to crash in 4.2)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT")][0]
    assert line.split()[1:] == ["1", "3", "True"]
