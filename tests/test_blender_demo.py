"""The README's headless main job: `python -m reeb_addon demo` builds, saves and renders a scene."""

import os
import subprocess
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_demo_saves_a_blend_and_renders_a_png(tmp_path):
    out = tmp_path / "demo"
    run = subprocess.run([sys.executable, "-m", "reeb_addon", "demo", "--output", str(out)], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    png, blend = out / "reeb_demo.png", out / "reeb_demo.blend"
    assert run.stdout.split() == ["wrote", str(blend), "wrote", str(png)]
    with open(png, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    img = bpy.data.images.load(str(png))
    assert tuple(img.size) == (1600, 480)
    px = np.empty(len(img.pixels), np.float32)
    img.pixels.foreach_get(px)
    rgb = px.reshape(-1, 4)[:, :3]
    assert rgb.max() - rgb.min() > 0.2          # not a blank picture
    assert (np.abs(rgb - np.median(rgb, axis=0)).sum(axis=1) > 0.05).mean() > 0.03  # shapes cover some of it
    bpy.data.images.remove(img)
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    sources = [o for o in bpy.data.objects if o.type == "MESH" and not o.get("reeb_role")]
    assert len(sources) == 5 and "Suzanne" in bpy.data.objects
    for ob in sources:
        assert "reeb_field" in ob.data.attributes
        roles = sorted(o["reeb_role"] for o in bpy.data.objects if o.get("reeb_source") == ob)
        assert roles == ["markers", "skeleton"]
    loops = {ob.name: ob["reeb_stats"]["loops"] for ob in sources}
    assert loops["Double Torus"] == 2 and loops["Triple Torus"] == 3
    bpy.ops.wm.read_homefile(use_empty=True)
