"""The preview pictures of result rows, in one ``bpy.utils.previews`` collection.

``ensure(match)`` gives a row its picture and returns its key: the asset's
own preview for asset matches, the object's for collection matches, and one
drawn from the shape's mesh when there is none (headless Blender, a fresh
object, a mesh file). ``icon_id(key)`` is what the result list draws.
"""

import bpy.utils.previews
import numpy as np

from .. import api

_SIZE, _ICON = 96, 32
_collection = None


def _previews():
    global _collection
    if _collection is None:
        _collection = bpy.utils.previews.new()
    return _collection


def ensure(match) -> str:
    """The key of ``match``'s preview, made if missing (see the module docstring)."""
    key = f"{match.library_path}|{match.name}" if match.library_path else f"object|{match.name}"
    pcoll = _previews()
    if key in pcoll:
        pcoll.pop(key)   # the shape may have changed since the last search
    pixels = api.match_preview(match, _SIZE)
    if pixels is None:
        return ""
    item = pcoll.new(key)
    h, w = pixels.shape[:2]
    item.image_size = (w, h)
    item.image_pixels_float.foreach_set(np.ascontiguousarray(pixels, np.float32).ravel())
    step = max(1, w // _ICON)
    icon = np.ascontiguousarray(pixels[::step, ::step][:_ICON, :_ICON], np.float32)
    item.icon_size = (icon.shape[1], icon.shape[0])
    item.icon_pixels_float.foreach_set(icon.ravel())
    return key


def pixels(key: str):
    """The stored picture (h, w, 4) of ``key``, or None."""
    pcoll = _previews()
    if not key or key not in pcoll:
        return None
    item = pcoll[key]
    w, h = item.image_size
    out = np.empty(w * h * 4, np.float32)
    item.image_pixels_float.foreach_get(out)
    return out.reshape(h, w, 4)


def icon_id(key: str) -> int:
    pcoll = _previews()
    return pcoll[key].icon_id if key and key in pcoll else 0


def clear():
    global _collection
    if _collection is not None:
        bpy.utils.previews.remove(_collection)
        _collection = None
