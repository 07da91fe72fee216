"""Preview pictures of shapes, for result rows: the asset's own preview, or one drawn here.

``render_thumbnail(vertices (m, 3), triangles (F, 3), size)`` -> (size, size, 4)
float32 RGBA, rows bottom to top as Blender stores image pixels: the surface
seen from a fixed three-quarter view, shaded by its normals, on a transparent
background. It is plain numpy (area-weighted surface samples splatted with a
depth test), so it works headless, where Blender renders no previews.

``asset_picture(path, name, size)`` -> the stored preview of an object asset
of a .blend, else one drawn from its mesh, with one read of the file (which
the open file never sees); None when the asset is gone.
"""

from __future__ import annotations

import bpy
import numpy as np

from .mesh_io import arrays_in_temp_data

__all__ = ["render_thumbnail", "asset_picture", "object_preview"]

_SAMPLES_PER_PIXEL = 6
_COLOUR = np.array([0.55, 0.62, 0.72], np.float32)


def _view_rotation() -> np.ndarray:
    yaw, pitch = np.radians(35.0), np.radians(-25.0)
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, np.cos(pitch), -np.sin(pitch)], [0, np.sin(pitch), np.cos(pitch)]])
    # Blender is Z-up: look along +Y, so screen x = X, screen y = Z, depth = Y.
    return (rx @ rz)[[0, 2, 1]]


def render_thumbnail(vertices, triangles, size: int = 96) -> np.ndarray:
    """The shape as a (size, size, 4) RGBA picture; see the module docstring."""
    v = np.asarray(vertices, dtype=np.float64) @ _view_rotation().T
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    out = np.zeros((size, size, 4), np.float32)
    if len(t) == 0 or not np.isfinite(v).all():
        return out
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    normal = np.cross(b - a, c - a)
    area = np.linalg.norm(normal, axis=1)
    if area.sum() <= 0:
        return out
    rng = np.random.default_rng(0)
    n = _SAMPLES_PER_PIXEL * size * size
    tri = rng.choice(len(t), n, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
    p = (1 - r1)[:, None] * a[tri] + (r1 * (1 - r2))[:, None] * b[tri] + (r1 * r2)[:, None] * c[tri]
    lo, hi = p[:, :2].min(axis=0), p[:, :2].max(axis=0)
    scale = 0.9 * size / max(float((hi - lo).max()), 1e-300)
    xy = ((p[:, :2] - 0.5 * (lo + hi)) * scale + 0.5 * size).astype(np.int64).clip(0, size - 1)
    pixel = xy[:, 1] * size + xy[:, 0]
    nearest = np.lexsort((p[:, 2], pixel))               # by pixel, nearest (smallest depth) first
    pix_sorted = pixel[nearest]
    first = nearest[np.r_[True, pix_sorted[1:] != pix_sorted[:-1]]]
    unit = normal[tri[first]] / np.maximum(area[tri[first]], 1e-300)[:, None]
    light = np.abs(unit @ np.array([-0.4, -0.8, 0.45]) / np.linalg.norm([-0.4, -0.8, 0.45]))
    shade = (0.25 + 0.75 * light).astype(np.float32)
    flat = out.reshape(-1, 4)
    flat[pixel[first], :3] = shade[:, None] * _COLOUR[None, :]
    flat[pixel[first], 3] = 1.0
    return out


def _pixels_of(preview):
    if preview is None:
        return None
    w, h = preview.image_size
    if w == 0 or h == 0:
        return None
    px = np.empty(w * h * 4, np.float32)
    preview.image_pixels_float.foreach_get(px)
    return px.reshape(h, w, 4)


def object_preview(obj):
    """The object's own preview pixels (h, w, 4), or None (Blender makes them only in the UI)."""
    return _pixels_of(obj.preview)


def _linked_asset(path: str, name: str, read):
    try:
        with bpy.data.temp_data() as temp:
            with temp.libraries.load(path, link=True, assets_only=True) as (src, dst):
                dst.objects = [n for n in src.objects if n == name]
            obs = [ob for ob in dst.objects if ob is not None]
            return read(temp, obs[0]) if obs else None
    except (OSError, RuntimeError):
        return None


def asset_picture(path: str, name: str, size: int = 96):
    """The picture (h, w, 4) of object asset ``name`` of the .blend at ``path`` (see the module docstring)."""
    def picture(temp, ob):
        pixels = _pixels_of(ob.preview)
        if pixels is None and ob.type == "MESH":
            pixels = render_thumbnail(*arrays_in_temp_data(temp, [ob])[0], size)
        return pixels

    return _linked_asset(path, name, picture)
