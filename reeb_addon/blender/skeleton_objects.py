"""Skeleton out: a Reeb skeleton as a curve object with marker spheres.

``build(source, skeleton, endpoint_nodes, bevel, marker_radius, in_renders)``
makes, in the "Reeb Skeletons" collection and parented to ``source`` (so
they follow its transform, in its local space), drawn in front of every
surface (the skeleton runs inside its mesh) and left out of renders unless
``in_renders``:

* ``"<source> Reeb Skeleton"``: a curve with one POLY spline per branch
  (:meth:`~reeb_addon.core.ReebSkeleton.branches`), bevelled into a tube;
* ``"<source> Reeb Markers"``: one mesh of small spheres, material
  "Reeb Endpoint" on endpoints, "Reeb Junction" on nodes of degree >= 3 and
  "Reeb Root" on the root, with a point attribute ``reeb_node``.

Both carry ``["reeb_source"]`` (the source object) and ``["reeb_role"]``; that
is how ``remove_for`` finds them again, and all it removes, with the
materials this module made once nothing uses them. That pointer is a user of
the source: when the source is deleted (it is in no collection then) or the
pointer turns empty, ``find_orphans`` lists such objects, the rig (``["reeb_rig"]``)
too, and the add-on's handler removes them (:mod:`reeb_addon.ui.registration`),
so nothing keeps the deleted source, and ``bpy.data.orphans_purge`` removes it and its mesh.
"""

from __future__ import annotations

import bpy
import numpy as np

from .mesh_io import new_mesh

COLLECTION = "Reeb Skeletons"
MATERIALS = {
    # name: viewport and base colour (linear RGBA)
    "Reeb Skeleton": (1.00, 0.20, 0.75, 1.0),   # a pink no part of the field's colour map (viridis) has
    "Reeb Endpoint": (0.95, 0.12, 0.10, 1.0),
    "Reeb Junction": (0.10, 0.45, 0.95, 1.0),
    "Reeb Root": (1.00, 0.85, 0.10, 1.0),
}
MARKER_KINDS = ("Reeb Endpoint", "Reeb Junction", "Reeb Root")
_MADE = "reeb_addon_made"
MARKER_COLOR = "reeb_marker_color"


def _icosahedron():
    g = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g],
                  [0, -1, -g], [0, 1, -g], [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]], float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                  [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                  [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    return v / np.linalg.norm(v, axis=1, keepdims=True), f


_ICO_V, _ICO_F = _icosahedron()


def material(name: str):
    """The add-on's material ``name``, made on first use."""
    mat = bpy.data.materials.get(name)
    if mat is not None and mat.library is None:
        return mat
    mat = bpy.data.materials.new(name)
    rgba = MATERIALS[name]
    mat.diffuse_color = rgba
    if mat.node_tree is None and bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF") if mat.node_tree else None
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = rgba
    mat[_MADE] = True
    return mat


def collection(scene):
    coll = bpy.data.collections.get(COLLECTION)
    if coll is None or coll.library is not None:
        coll = bpy.data.collections.new(COLLECTION)
        coll[_MADE] = True
    if coll.name not in scene.collection.children and coll not in scene.collection.children_recursive:
        scene.collection.children.link(coll)
    return coll


def find_for(source) -> list:
    """Objects this module made for ``source``."""
    return [ob for ob in bpy.data.objects if ob.get("reeb_source") == source and ob.get("reeb_role")]


def find_orphans() -> list:
    """Objects the add-on made (skeleton, markers, rig) whose source object is gone: deleted (in no
    collection: only our pointers keep it), or the pointer empty."""
    out = []
    for ob in bpy.data.objects:
        if ob.library is None and (ob.get("reeb_role") or ob.get("reeb_rig") is not None):
            source = ob.get("reeb_source")
            if not isinstance(source, bpy.types.Object) or not source.users_collection:
                out.append(ob)
    return out


def remove_for(source) -> int:
    """Remove ``source``'s skeleton objects, their data, and our materials left unused; returns the count."""
    return remove_objects(find_for(source))


def remove_objects(obs) -> int:
    """Remove skeleton objects ``obs``, their data, our materials and collection left unused; returns the count."""
    mats = set()
    for ob in obs:
        data = ob.data
        mats.update(m for m in getattr(data, "materials", []) if m is not None)
        bpy.data.objects.remove(ob)
        if data is not None and data.users == 0:
            bpy.data.batch_remove([data])
    for m in mats:
        if m.get(_MADE) and m.users == 0:
            bpy.data.materials.remove(m)
    coll = bpy.data.collections.get(COLLECTION)
    if coll is not None and coll.get(_MADE) and not coll.all_objects and not coll.children:
        bpy.data.collections.remove(coll)
    return len(obs)


def _tag(ob, source, role, in_renders):
    ob["reeb_source"] = source
    ob["reeb_role"] = role
    ob.parent = source
    ob.matrix_parent_inverse.identity()
    ob.show_in_front = True
    ob.hide_render = not in_renders


def build(scene, source, skeleton, endpoint_nodes, bevel: float, marker_radius: float, in_renders: bool = False):
    """Replace ``source``'s skeleton objects with new ones; returns (curve object, marker object)."""
    remove_for(source)
    coll = collection(scene)
    pos = skeleton.positions

    curve = bpy.data.curves.new(f"{source.name} Reeb Skeleton", "CURVE")
    curve.dimensions = "3D"
    curve.bevel_depth = bevel
    curve.bevel_resolution = 2
    curve.use_fill_caps = True
    for chain in skeleton.branches():
        spline = curve.splines.new("POLY")
        spline.points.add(len(chain) - 1)
        xyzw = np.concatenate([pos[chain], np.ones((len(chain), 1))], axis=1)
        spline.points.foreach_set("co", xyzw.astype(np.float32).ravel())
    curve.materials.append(material("Reeb Skeleton"))
    curve_ob = bpy.data.objects.new(curve.name, curve)
    coll.objects.link(curve_ob)
    _tag(curve_ob, source, "skeleton", in_renders)

    junctions = np.setdiff1d(skeleton.junctions, [skeleton.root])
    groups = [np.asarray(endpoint_nodes, dtype=np.int64), junctions, np.array([skeleton.root])]
    nodes = np.concatenate(groups)
    kinds = np.concatenate([np.full(len(g), k) for k, g in enumerate(groups)])
    nv, nf = len(_ICO_V), len(_ICO_F)
    verts = (pos[nodes][:, None, :] + marker_radius * _ICO_V[None]).reshape(-1, 3)
    faces = (_ICO_F[None] + nv * np.arange(len(nodes))[:, None, None]).reshape(-1, 3)
    mesh = new_mesh(f"{source.name} Reeb Markers", verts, faces, smooth=True)
    mesh.polygons.foreach_set("material_index", np.repeat(kinds, nf).astype(np.int32))
    mesh.attributes.new("reeb_node", "INT", "POINT")
    mesh.attributes["reeb_node"].data.foreach_set("value", np.repeat(nodes, nv).astype(np.int32))
    # The same colours as an attribute, for Solid shading in "Attribute" colour mode.
    mesh.color_attributes.new(MARKER_COLOR, "FLOAT_COLOR", "POINT")
    rgba = np.array([MATERIALS[k] for k in MARKER_KINDS], np.float32)[np.repeat(kinds, nv)]
    mesh.color_attributes[MARKER_COLOR].data.foreach_set("color", rgba.ravel())
    mesh.color_attributes.active_color_name = MARKER_COLOR
    for name in MARKER_KINDS:
        mesh.materials.append(material(name))
    marker_ob = bpy.data.objects.new(mesh.name, mesh)
    coll.objects.link(marker_ob)
    _tag(marker_ob, source, "markers", in_renders)
    marker_ob["reeb_marker_counts"] = {"endpoints": len(groups[0]), "junctions": len(groups[1]), "root": 1}
    return curve_ob, marker_ob
