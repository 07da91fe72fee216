"""Building test objects in the real bpy (no mocks), from numpy arrays."""

import bpy
import numpy as np

from reeb_addon.blender.mesh_io import new_mesh_object


def mesh_object(name, vertices, triangles, collection=None):
    """A new mesh object linked into ``collection`` (default: the scene's)."""
    return new_mesh_object(name, vertices, triangles, collection)


def clicker(window, area, region_type="WINDOW"):
    """``click(idname, **props)``: an operator run in ``area``'s region of that type, as a click there runs it;
    ``click.area``, ``.region``, ``.window`` are where."""
    region = next(r for r in area.regions if r.type == region_type)

    def click(idname, **props):
        group, name = idname.split(".")
        with bpy.context.temp_override(window=window, screen=window.screen, area=area, region=region):
            return getattr(getattr(bpy.ops, group), name)(**props)

    click.area, click.region, click.window = area, region, window
    return click


def select_only(*objects):
    for ob in bpy.context.view_layer.objects:
        ob.select_set(False)
    for ob in objects:
        ob.select_set(True)
    if objects:
        bpy.context.view_layer.objects.active = objects[0]


def positions(ob):
    me = ob.data
    out = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", out)
    return out.reshape(-1, 3)


def geometry_bytes(ob):
    """Positions, corner vertices and polygon layout: what 'the user's geometry' is."""
    me = ob.data
    co = positions(ob)
    corners = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", corners)
    starts = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", starts)
    return co.tobytes() + corners.tobytes() + starts.tobytes()


def spline_points(curve_ob):
    out = []
    for spline in curve_ob.data.splines:
        co = np.empty(len(spline.points) * 4, np.float32)
        spline.points.foreach_get("co", co)
        out.append(co.reshape(-1, 4)[:, :3])
    return out
