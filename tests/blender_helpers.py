"""Building test objects in the real bpy (no mocks), from numpy arrays."""

import bpy
import numpy as np

from reeb_addon.blender.mesh_io import new_mesh_object


def mesh_object(name, vertices, triangles, collection=None):
    """A new mesh object linked into ``collection`` (default: the scene's)."""
    return new_mesh_object(name, vertices, triangles, collection)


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
