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



def _views(scene, camera, objects):
    """(x_min, y_min, x_max, y_max) of the objects' bounding boxes in the camera's 0..1 frame."""
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    uv = np.array([world_to_camera_view(scene, camera, ob.matrix_world @ Vector(c))[:2]
                   for ob in objects for c in ob.bound_box])
    return (*uv.min(axis=0), *uv.max(axis=0))


def test_demo_picture_frames_every_object_and_the_check_sees_one_cut_off():
    from reeb_addon import demo

    obs = demo.build_scene()
    scene = bpy.context.scene
    camera = demo.place_camera(1600, 480)
    assert (scene.render.resolution_x, scene.render.resolution_y) == (1600, 480)
    assert len(demo.rendered_objects(scene)) == 4 * len(obs)     # mesh, skeleton, markers, label each
    assert demo.objects_outside_frame(scene, camera) == []
    # Centred, and filling the frame in one direction but for the margin.
    x0, y0, x1, y1 = _views(scene, camera, demo.rendered_objects(scene))
    assert x0 == pytest.approx(1 - x1, abs=0.005) and y0 == pytest.approx(1 - y1, abs=0.005)
    assert 0.01 < min(x0, y0) < 0.05
    moved = obs[-1]
    moved.location.x += 1.5                        # the last shape moved half out (its skeleton is its child)
    assert sorted(demo.objects_outside_frame(scene, camera)) == sorted(
        o.name for o in scene.objects if moved in (o, o.parent))
    bpy.ops.wm.read_homefile(use_empty=True)


def test_gallery_rows_are_all_framed_with_no_empty_band():
    sys.path.insert(0, os.path.join(ROOT, "bench"))
    import gallery
    from reeb_addon import demo, shapes

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    tall = shapes.figure(4, 0.4, spacing=0.12)     # a standing figure: the top row's heads were cut off
    wide = shapes.genus_surface(1, spacing=0.12)
    items = [(f"tall {i}", tall, (0, 0)) for i in range(4)] + [("wide", wide, (90, 0)), ("tall 5", tall, (0, 0))]
    gallery.lay_out(items, columns=3)
    camera = demo.place_camera(1600)               # as high as the rows need
    width, height = scene.render.resolution_x, scene.render.resolution_y
    assert width == 1600 and 0.3 < height / width < 1.5
    assert demo.objects_outside_frame(scene, camera) == []
    x0, y0, x1, y1 = _views(scene, camera, demo.rendered_objects(scene))
    margin = demo.FRAME_MARGIN / (1 + 2 * demo.FRAME_MARGIN)
    assert x0 == pytest.approx(margin, abs=0.005) and x1 == pytest.approx(1 - margin, abs=0.005)
    # Nothing cut at the top, no empty band at the bottom: the same small margin above and below.
    assert y0 == pytest.approx(1 - y1, abs=0.005) and 0.01 < y0 < 0.08, (y0, y1)
    bpy.ops.wm.read_homefile(use_empty=True)
