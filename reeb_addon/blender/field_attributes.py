"""Field out: the normalized mixture distance as mesh attributes.

``write_field(mesh, values (m,))`` stores the values as a FLOAT point
attribute and, through a perceptual colour ramp, as a FLOAT_COLOR point
colour attribute made the active one (what Solid shading in *Attribute* mode
shows). The render colour stays the user's: Blender makes a mesh's first
colour attribute its render colour, so the one before is put back.
Positions and topology are not touched.
"""

from __future__ import annotations

import numpy as np

FIELD_ATTRIBUTE = "reeb_field"
COLOR_ATTRIBUTE = "reeb_field_color"

# Control points of the viridis colour map (linear sRGB after conversion below):
# perceptually uniform and readable in grey and by most colour-blind viewers.
_RAMP_SRGB = np.array([
    [0.267, 0.005, 0.329], [0.283, 0.141, 0.458], [0.254, 0.265, 0.530], [0.207, 0.372, 0.553],
    [0.164, 0.471, 0.558], [0.128, 0.567, 0.551], [0.135, 0.659, 0.518], [0.267, 0.749, 0.441],
    [0.478, 0.821, 0.318], [0.741, 0.873, 0.150], [0.993, 0.906, 0.144],
])


def _srgb_to_linear(c):
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


_RAMP = _srgb_to_linear(_RAMP_SRGB)
# The ramp sampled finely: a colour is one table lookup (a million vertices in a few ms, where
# interpolating per vertex took ~90 ms); neighbouring entries differ by < 0.1 % of the range.
_TABLE_SIZE = 4096


def _ramp_table() -> np.ndarray:
    x = np.linspace(0.0, 1.0, _TABLE_SIZE) * (len(_RAMP) - 1)
    i = np.minimum(x.astype(int), len(_RAMP) - 2)
    w = (x - i)[:, None]
    rgb = _RAMP[i] * (1 - w) + _RAMP[i + 1] * w
    return np.concatenate([rgb, np.ones((_TABLE_SIZE, 1))], axis=1).astype(np.float32)


_TABLE = _ramp_table()


def colour_ramp(values: np.ndarray) -> np.ndarray:
    """(m,) values in [0, 1] -> (m, 4) float32 linear RGBA on the ramp (NaN maps to the low end)."""
    x = np.asarray(values, dtype=np.float32) * np.float32(_TABLE_SIZE - 1) + np.float32(0.5)
    index = np.nan_to_num(x, nan=0.0).clip(0, _TABLE_SIZE - 1).astype(np.intp)
    return _TABLE[index]


def _fresh_attribute(collection, name, data_type, domain):
    old = collection.get(name)
    if old is not None and (old.data_type != data_type or old.domain != domain):
        collection.remove(old)
        old = None
    return old if old is not None else collection.new(name, data_type, domain)


def write_field(mesh, values: np.ndarray) -> None:
    """Store ``values`` (m,) on ``mesh`` as attribute and colour attribute (see module docstring)."""
    values = np.asarray(values, dtype=np.float32)
    if len(values) != len(mesh.vertices):
        raise ValueError(f"{len(values)} field values for {len(mesh.vertices)} vertices")
    render_colour = mesh.color_attributes.default_color_name
    _fresh_attribute(mesh.attributes, FIELD_ATTRIBUTE, "FLOAT", "POINT")
    # Re-fetch by name: a reference goes stale after another attribute is added.
    mesh.attributes[FIELD_ATTRIBUTE].data.foreach_set("value", values)
    _fresh_attribute(mesh.color_attributes, COLOR_ATTRIBUTE, "FLOAT_COLOR", "POINT")
    mesh.color_attributes[COLOR_ATTRIBUTE].data.foreach_set("color", colour_ramp(values).ravel())
    mesh.color_attributes.active_color_name = COLOR_ATTRIBUTE
    if mesh.color_attributes.default_color_name != render_colour:
        mesh.color_attributes.default_color_name = render_colour
    mesh.update()


def remove_field(mesh) -> int:
    """Remove the field attributes from ``mesh``; returns how many there were."""
    removed = 0
    for collection, name in ((mesh.attributes, FIELD_ATTRIBUTE), (mesh.color_attributes, COLOR_ATTRIBUTE)):
        attribute = collection.get(name)
        if attribute is not None:
            collection.remove(attribute)
            removed += 1
    if removed:
        mesh.update()
    return removed


def show_vertex_colours(screen) -> int:
    """Switch Solid shading of every 3D view of ``screen`` to attribute colours; returns how many."""
    if screen is None:
        return 0
    count = 0
    for area in screen.areas:
        if area.type != "VIEW_3D":
            continue
        for space in area.spaces:
            if space.type == "VIEW_3D" and space.shading.type == "SOLID":
                space.shading.color_type = "VERTEX"
                count += 1
    return count
