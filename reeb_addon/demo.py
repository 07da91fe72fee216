"""The headless demo: a scene of generated shapes and Suzanne with fields and skeletons, saved and rendered.

    python -m reeb_addon demo --output demo_out      (bpy in background mode)

Writes ``demo_out/reeb_demo.blend`` and ``demo_out/reeb_demo.png`` (Workbench).
"""

from __future__ import annotations

import os

import bpy
from mathutils import Vector
import numpy as np

from . import api, shapes
from .blender.mesh_io import new_mesh_object


def normalise(v):
    v = np.asarray(v, float)
    c = 0.5 * (v.min(0) + v.max(0))
    return (v - c) / (0.5 * np.linalg.norm(v.max(0) - v.min(0)))


def build_scene():
    """Generated shapes and Suzanne, each with its field and skeleton; returns the objects."""
    bpy.ops.wm.read_homefile(use_empty=True)
    # (name, mesh, rotation about x so the shape faces the camera)
    items = [
        ("Figure", shapes.figure(5, 0.5, spacing=0.05), 0.0),
        ("Double Torus", shapes.genus_surface(2, spacing=0.04), 90.0),
        ("Hand", shapes.hand(5, 0.3, 0.3, spacing=0.03), 90.0),
        ("Triple Torus", shapes.genus_surface(3, spacing=0.04), 90.0),
    ]
    obs = []
    for name, (v, t), tilt in items:
        ob = new_mesh_object(name, normalise(v), t, smooth=True)
        ob.rotation_euler = (np.radians(tilt), 0.0, 0.0)
        obs.append(ob)
    bpy.ops.mesh.primitive_monkey_add()
    monkey = bpy.context.active_object
    mod = monkey.modifiers.new("Subdivision", "SUBSURF")
    mod.levels = 2
    bpy.ops.object.modifier_apply(modifier=mod.name)
    monkey.scale = (0.75, 0.75, 0.75)
    obs.insert(2, monkey)
    for i, ob in enumerate(obs):
        ob.location = (2.5 * (i - (len(obs) - 1) / 2), 0.0, 0.0)
        show(ob)
    return obs


def show(ob, label_drop: float = 1.25):
    """Field, a skeleton drawn to read at thumbnail size, and a label with the name and counts under ``ob``."""
    api.compute_field(ob)
    result = api.build_skeleton(ob, marker_size=2.4, in_renders=True)   # drawn in front, and here rendered
    result.curve.data.bevel_depth *= 2.5          # a tube that reads at 600 px
    stats = ob["reeb_stats"]
    label(f"{ob.name}\n{_count(stats['endpoints'], 'endpoint')}, {_count(stats['loops'], 'loop')}",
          (ob.location[0], ob.location[1] - 1.2, ob.location[2] - label_drop))


def _count(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


def label(text: str, location, size: float = 0.2):
    """A text object facing the camera (-y), centred at ``location``."""
    curve = bpy.data.curves.new(f"Label {text.splitlines()[0]}", "FONT")
    curve.body = text
    curve.size = size
    curve.align_x = "CENTER"
    curve.align_y = "TOP"
    ob = bpy.data.objects.new(curve.name, curve)
    bpy.context.scene.collection.objects.link(ob)
    ob.location = location
    ob.rotation_euler = (np.radians(90), 0.0, 0.0)
    return ob


# Every picture's camera: orthographic, from the front (-y), looking slightly down.
CAMERA_TILT = 83.0          # degrees about x (90: level)
FRAME_MARGIN = 0.03         # space left around the content on every side, as a share of its width


def rendered_objects(scene) -> list:
    """The scene's objects that show in a render (meshes, curves, text)."""
    return [ob for ob in scene.objects if ob.type in ("MESH", "CURVE", "FONT") and not ob.hide_render]


def _camera_space_corners(camera, objects) -> np.ndarray:
    """(8 n, 3) corners of the objects' bounding boxes in the camera's own coordinates."""
    bpy.context.view_layer.update()                      # bounding boxes of new objects and text
    to_camera = np.array(camera.matrix_world.inverted()) @ np.stack(
        [np.array(ob.matrix_world) for ob in objects])   # (n, 4, 4)
    corners = np.array([ob.bound_box[:] for ob in objects], float)       # (n, 8, 3)
    corners = np.concatenate([corners, np.ones(corners.shape[:2] + (1,))], axis=2)
    return np.einsum("nij,nkj->nki", to_camera, corners)[..., :3].reshape(-1, 3)


def place_camera(width: int = 1600, height: int | None = None, margin: float = FRAME_MARGIN):
    """An orthographic camera that frames every rendered object with ``margin`` on each side; the
    picture is ``width`` px wide and, unless ``height`` is given, as high as the content needs.
    Sets the scene's camera and resolution; returns the camera."""
    scene = bpy.context.scene
    cam_data = bpy.data.cameras.new("Demo Camera")
    cam_data.type = "ORTHO"
    cam_data.sensor_fit = "HORIZONTAL"                   # ortho_scale is the frame's width
    cam = bpy.data.objects.new("Demo Camera", cam_data)
    scene.collection.objects.link(cam)
    cam.rotation_euler = (np.radians(CAMERA_TILT), 0.0, 0.0)
    cam.location = (0.0, -30.0, 0.0)
    xyz = _camera_space_corners(cam, rendered_objects(scene))
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    centre = 0.5 * (lo + hi)
    cam.location = cam.matrix_world @ Vector((centre[0], centre[1], hi[2] + 20.0))   # 20 in front of it all
    pad = margin * (hi[0] - lo[0])
    frame_w, frame_h = hi[0] - lo[0] + 2 * pad, hi[1] - lo[1] + 2 * pad
    if height is None:
        height = max(1, int(round(width * frame_h / frame_w)))
    cam_data.ortho_scale = max(frame_w, frame_h * width / height)
    cam_data.clip_end = (hi[2] - lo[2]) + 40.0
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    return cam


def objects_outside_frame(scene, camera, margin: float = 0.01) -> list[str]:
    """Names of the rendered objects whose bounding box reaches within ``margin`` (share of the
    frame) of the camera frame's edge, or beyond it: what a picture would cut off."""
    from bpy_extras.object_utils import world_to_camera_view

    bpy.context.view_layer.update()
    out = []
    for ob in rendered_objects(scene):
        uv = np.array([world_to_camera_view(scene, camera, ob.matrix_world @ Vector(c))[:2] for c in ob.bound_box])
        if uv.min() < margin or uv.max() > 1.0 - margin:
            out.append(ob.name)
    return out


def render(path: str, width: int = 1600, height: int | None = None, color_type: str = "VERTEX") -> None:
    """Workbench render, from the front, of meshes in attribute colours with their skeletons drawn in
    front, on a dark background so the light skeleton tubes, the markers and the labels stand out;
    every rendered object framed (:func:`place_camera`)."""
    scene = bpy.context.scene
    place_camera(width, height)
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.film_transparent = False
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = color_type
    shading.show_xray = False
    shading.show_cavity = False
    shading.show_object_outline = True
    scene.display.render_aa = "8"
    world = bpy.data.worlds.new("Demo World")
    world.color = (0.025, 0.027, 0.035)
    scene.world = world
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.compression = 100    # the README's pictures stay under 1 MB
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def run(output: str) -> tuple[str, str]:
    os.makedirs(output, exist_ok=True)
    build_scene()
    blend = os.path.abspath(os.path.join(output, "reeb_demo.blend"))
    png = os.path.abspath(os.path.join(output, "reeb_demo.png"))
    render(png, 1600, 480)
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    return blend, png
