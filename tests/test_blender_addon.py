"""The extension in the real bpy module: operators, attributes, curves, panels, save and reload."""

import json
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import meshes  # noqa: E402
from blender_helpers import geometry_bytes, mesh_object, positions, select_only, spline_points  # noqa: E402
from reeb_addon import shapes  # noqa: E402
from reeb_addon.core import analyse, mixture_distance  # noqa: E402

pytestmark = pytest.mark.blender


def _figure(scene, name="Figure", kind="figure4", faces=8000):
    v, t = meshes.articulated(kind, faces)
    return mesh_object(name, v, t)


def test_field_operator_writes_the_core_field(scene):
    ob = _figure(scene)
    before = geometry_bytes(ob)
    select_only(ob)
    assert bpy.ops.reeb.compute_field() == {"FINISHED"}
    me = ob.data
    got = np.empty(len(me.vertices), np.float32)
    me.attributes["reeb_field"].data.foreach_get("value", got)
    want = mixture_distance(positions(ob).astype(np.float64)).values
    assert np.allclose(got, want, atol=1e-6)
    col = me.color_attributes["reeb_field_color"]
    assert col.domain == "POINT" and col.data_type == "FLOAT_COLOR"
    assert me.color_attributes.active_color_name == "reeb_field_color"
    # The render colour is the user's (here: none), never the field's.
    assert me.color_attributes.default_color_name == ""
    rgba = np.empty(len(me.vertices) * 4, np.float32)
    col.data.foreach_get("color", rgba)
    rgba = rgba.reshape(-1, 4)
    # The ramp runs dark to bright with the field.
    lum = rgba[:, :3] @ [0.2126, 0.7152, 0.0722]
    assert np.corrcoef(lum, got)[0, 1] > 0.95
    assert geometry_bytes(ob) == before
    # The descriptor is cached on the way, for matching.
    assert ob["reeb_descriptor_key"] and json.loads(ob["reeb_descriptor"])["resolution"] == 22


def test_field_with_given_lambda_and_redo_values(scene):
    ob = _figure(scene)
    select_only(ob)
    bpy.ops.reeb.compute_field(lam_auto=False, lam=0.3)
    got = np.empty(len(ob.data.vertices), np.float32)
    ob.data.attributes["reeb_field"].data.foreach_get("value", got)
    assert np.allclose(got, mixture_distance(positions(ob).astype(float), lam=0.3).values, atol=1e-6)


def _skeleton_objects(ob):
    roles = {o.get("reeb_role"): o for o in bpy.data.objects if o.get("reeb_source") == ob}
    return roles["skeleton"], roles["markers"]


def test_skeleton_curve_matches_the_core_skeleton(scene):
    ob = _figure(scene)
    before = geometry_bytes(ob)
    select_only(ob)
    assert bpy.ops.reeb.build_skeleton(resolution=22, prune_threshold=0.01) == {"FINISHED"}
    curve, markers = _skeleton_objects(ob)
    a = analyse(positions(ob).astype(np.float64), _triangles(ob), 22, 0.01)
    s = a.skeleton
    # Rebuild the edge set from the splines: each point is a node position.
    pos = s.positions.astype(np.float32)
    edges = set()
    for pts in spline_points(curve):
        ids = [int(np.argmin(np.linalg.norm(pos - p, axis=1))) for p in pts]
        assert all(np.allclose(pos[i], p, atol=1e-5) for i, p in zip(ids, pts))
        edges.update(tuple(sorted(e)) for e in zip(ids[:-1], ids[1:]))
    assert edges == {tuple(e) for e in s.edges.tolist()}
    assert sum(len(p) - 1 for p in spline_points(curve)) == len(s.edges)  # no edge drawn twice
    assert curve.data.bevel_depth > 0 and curve.parent == ob
    assert markers.parent == ob and curve.users_collection[0].name == "Reeb Skeletons"
    kinds = np.empty(len(markers.data.polygons), np.int32)
    markers.data.polygons.foreach_get("material_index", kinds)
    per_marker = np.bincount(kinds, minlength=3) // 20
    assert per_marker[0] == a.descriptor.n_endpoints == markers["reeb_marker_counts"]["endpoints"]
    assert per_marker[2] == 1
    assert [m.name for m in markers.data.materials] == ["Reeb Endpoint", "Reeb Junction", "Reeb Root"]
    assert geometry_bytes(ob) == before
    # The descriptor is stored on the object with its key.
    stored = json.loads(ob["reeb_descriptor"])
    assert np.allclose(stored["features"], a.descriptor.features)
    assert ob["reeb_stats"]["endpoints"] == a.descriptor.n_endpoints


def _triangles(ob):
    me = ob.data
    me.calc_loop_triangles()
    t = np.empty(len(me.loop_triangles) * 3, np.int32)
    me.loop_triangles.foreach_get("vertices", t)
    return t.reshape(-1, 3)


def test_rerun_replaces_and_clear_removes_only_ours(scene, addon):
    a, b = _figure(scene, "A"), _figure(scene, "B", "figure3")
    keep = bpy.data.materials.new("User Material")
    keep.use_fake_user = True
    select_only(a, b)
    bpy.ops.reeb.build_skeleton()
    n_objects = len(bpy.data.objects)
    bpy.ops.reeb.build_skeleton(resolution=30)
    assert len(bpy.data.objects) == n_objects == 6
    assert len(bpy.data.curves) == 2
    select_only(a)
    assert bpy.ops.reeb.clear_skeleton() == {"FINISHED"}
    assert not addon.api.skeleton_objects_of(a)
    assert len(addon.api.skeleton_objects_of(b)) == 2
    assert "Reeb Endpoint" in bpy.data.materials  # still used by B's markers
    select_only(b)
    bpy.ops.reeb.clear_skeleton()
    assert sorted(o.name for o in bpy.data.objects) == ["A", "B"]
    assert [m.name for m in bpy.data.materials] == ["User Material"]
    assert len(bpy.data.curves) == 0 and "Reeb Skeletons" not in bpy.data.collections
    assert len(bpy.data.meshes) == 2


def test_save_and_reload_keep_everything(scene, tmp_path):
    ob = _figure(scene)
    select_only(ob)
    bpy.ops.reeb.compute_field()
    bpy.ops.reeb.build_skeleton()
    field = np.empty(len(ob.data.vertices), np.float32)
    ob.data.attributes["reeb_field"].data.foreach_get("value", field)
    desc = ob["reeb_descriptor"]
    path = str(tmp_path / "scene.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=path)
    ob = bpy.data.objects["Figure"]
    got = np.empty(len(ob.data.vertices), np.float32)
    ob.data.attributes["reeb_field"].data.foreach_get("value", got)
    assert np.array_equal(got, field)
    assert "reeb_field_color" in ob.data.color_attributes
    assert ob["reeb_descriptor"] == desc
    curve, markers = _skeleton_objects(ob)
    assert curve.parent == ob and len(curve.data.splines) > 0


def test_cached_descriptor_follows_geometry(scene, addon):
    ob = _figure(scene)
    api = addon.api
    d1 = api.object_descriptor(ob)
    key = ob["reeb_descriptor_key"]
    assert api.object_descriptor(ob) == d1 and ob["reeb_descriptor_key"] == key
    # A changed mesh recomputes.
    co = positions(ob)
    tip = np.argmax(co[:, 0])
    co[tip] += [0.5, 0.0, 0.0]
    ob.data.vertices.foreach_set("co", co.ravel())
    ob.data.update()
    api.object_descriptor(ob)
    assert ob["reeb_descriptor_key"] != key
    # So do changed parameters.
    api.object_descriptor(ob, resolution=16)
    assert api.cached_descriptor(ob, ob["reeb_descriptor_key"]).resolution == 16


def test_bad_selections_and_inputs(scene, addon):
    select_only()
    with pytest.raises(RuntimeError, match="Select a mesh object"):
        bpy.ops.reeb.compute_field()
    with pytest.raises(RuntimeError, match="Select a mesh object"):
        bpy.ops.reeb.build_skeleton()
    empty = bpy.data.objects.new("Empty", None)
    scene.collection.objects.link(empty)
    select_only(empty)
    with pytest.raises(RuntimeError, match="Select a mesh object"):
        bpy.ops.reeb.build_skeleton()
    hollow = mesh_object("Hollow", np.zeros((0, 3)), np.zeros((0, 3)))
    select_only(hollow)
    with pytest.raises(RuntimeError, match="no vertices"):
        bpy.ops.reeb.compute_field()
    with pytest.raises(RuntimeError, match="no faces"):
        bpy.ops.reeb.build_skeleton()
    flat = mesh_object("Flat", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    select_only(flat)
    with pytest.raises(RuntimeError, match="at least 4"):
        bpy.ops.reeb.build_skeleton()
    # A good and a bad object: the good one is done, the bad one is reported.
    good = _figure(scene, "Good", faces=4000)
    select_only(good, hollow)
    assert bpy.ops.reeb.build_skeleton() == {"FINISHED"}
    assert addon.api.skeleton_objects_of(good)


def test_modifiers_evaluated_and_mapped_to_own_vertices(scene):
    ob = _figure(scene, faces=4000)
    select_only(ob)
    mod = ob.modifiers.new("Sub", "SUBSURF")
    mod.levels = 1
    # Subdivision changes the vertex count: the field of the evaluated mesh goes to the own vertices.
    assert bpy.ops.reeb.compute_field() == {"FINISHED"}
    assert len(ob.data.attributes["reeb_field"].data) == len(ob.data.vertices)
    assert bpy.ops.reeb.compute_field(use_modifiers=False) == {"FINISHED"}
    assert bpy.ops.reeb.build_skeleton(use_modifiers=True) == {"FINISHED"}
    ob.modifiers.remove(mod)
    disp = ob.modifiers.new("Cast", "CAST")
    disp.factor = 0.5
    assert bpy.ops.reeb.compute_field(use_modifiers=True) == {"FINISHED"}
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg).to_mesh()
    co = np.empty(len(ev.vertices) * 3, np.float32)
    ev.vertices.foreach_get("co", co)
    ob.evaluated_get(dg).to_mesh_clear()
    got = np.empty(len(ob.data.vertices), np.float32)
    ob.data.attributes["reeb_field"].data.foreach_get("value", got)
    assert np.allclose(got, mixture_distance(co.reshape(-1, 3).astype(float)).values, atol=1e-5)


def test_curves_text_and_linked_objects(scene, tmp_path, addon):
    bpy.ops.curve.primitive_bezier_circle_add()
    circle = bpy.context.active_object
    circle.data.bevel_depth = 0.2
    bpy.ops.object.text_add()
    text = bpy.context.active_object
    text.data.body = "Reeb"
    text.data.extrude = 0.1
    bpy.ops.object.metaball_add(type="BALL")
    ball = bpy.context.active_object
    for ob in (circle, text, ball):
        select_only(ob)
        assert bpy.ops.reeb.build_skeleton() == {"FINISHED"}
        with pytest.raises(RuntimeError, match="mesh objects only"):
            bpy.ops.reeb.compute_field()
    # A linked object: no field, but a skeleton (its figures go on the skeleton object).
    lib = str(tmp_path / "lib.blend")
    src = _figure(scene, "Linked")
    bpy.data.libraries.write(lib, {src})
    bpy.data.objects.remove(src)
    with bpy.data.libraries.load(lib, link=True) as (data_from, data_to):
        data_to.objects = ["Linked"]
    linked = data_to.objects[0]
    scene.collection.objects.link(linked)
    select_only(linked)
    with pytest.raises(RuntimeError, match="linked from a library"):
        bpy.ops.reeb.compute_field()
    assert bpy.ops.reeb.build_skeleton() == {"FINISHED"}
    assert addon.api.stats_of(linked)["endpoints"] >= 1


def test_many_objects_with_progress(scene):
    obs = [mesh_object(f"T{i}", *shapes.torus(1.0, 0.3, 30 + i, 12)) for i in range(12)]
    select_only(*obs)
    assert bpy.ops.reeb.build_skeleton() == {"FINISHED"}
    assert len([o for o in bpy.data.objects if o.get("reeb_role") == "skeleton"]) == 12


class _RecordingLayout:
    """Stands in for UILayout during draw(), and checks every name it is given."""

    def __init__(self, log):
        self.log = log
        self.use_property_split = False
        self.use_property_decorate = True
        self.active = True

    def prop(self, data, name, **kw):
        assert name in data.bl_rna.properties.keys(), f"{type(data).__name__} has no property {name}"
        self.log.append(("prop", name))

    def operator(self, idname, **kw):
        group, op = idname.split(".")
        assert hasattr(getattr(bpy.ops, group), op), f"no operator {idname}"
        self.log.append(("operator", idname))
        rna = getattr(getattr(bpy.ops, group), op).get_rna_type()

        class Props:
            def __setattr__(self, name, value):
                assert name in rna.properties.keys(), f"{idname} has no property {name}"

        return Props()

    def label(self, **kw):
        self.log.append(("label", kw.get("text")))

    def row(self, **kw):
        return self

    column = row

    def separator(self, **kw):
        pass

    def prop_search(self, data, name, search_data, search_name, **kw):
        assert name in data.bl_rna.properties.keys(), f"{type(data).__name__} has no property {name}"
        assert search_name in search_data.bl_rna.properties.keys()

    def menu(self, idname, **kw):
        assert hasattr(bpy.types, idname), f"no menu {idname}"

    def template_list(self, listtype, list_id, data, prop, active_data, active_prop, **kw):
        assert hasattr(bpy.types, listtype)
        assert prop in data.bl_rna.properties.keys() and active_prop in active_data.bl_rna.properties.keys()

    def __getattr__(self, name):  # row(), column(), box(), split() ...
        return lambda *a, **kw: self


def test_panels_register_poll_and_draw_known_names(scene, addon):
    from bl_ui import space_view3d  # noqa: F401  (the Object menu exists)

    panels = [c for c in addon.ui.panels.CLASSES if issubclass(c, bpy.types.Panel)]
    assert panels
    ob = _figure(scene, faces=3000)
    select_only(ob)
    bpy.ops.reeb.build_skeleton()
    for panel_cls in panels:
        registered = getattr(bpy.types, panel_cls.__name__)
        assert registered.bl_space_type == "VIEW_3D" and registered.bl_region_type == "UI"
        assert registered.bl_category == "Reeb"
        if hasattr(panel_cls, "poll"):
            panel_cls.poll(bpy.context)
        log = []
        fake = type("PanelSelf", (), {"layout": _RecordingLayout(log)})()
        panel_cls.draw(fake, bpy.context)
        assert log, panel_cls.__name__
    menu = addon.ui.panels.VIEW3D_MT_reeb
    log = []
    menu.draw(type("MenuSelf", (), {"layout": _RecordingLayout(log)})(), bpy.context)
    assert {("operator", f"reeb.{name}") for name in ("compute_field", "build_skeleton", "clear_skeleton",
                                                      "find_similar", "index_library")} <= set(log)


def test_preferences_give_operator_defaults(scene, addon):
    prefs = bpy.context.preferences.addons[addon.ui.preferences.ADDON_ID].preferences
    ob = _figure(scene, faces=3000)
    select_only(ob)
    prefs.resolution = 12
    try:
        bpy.ops.reeb.build_skeleton()
        assert json.loads(ob["reeb_descriptor"])["resolution"] == 12
        bpy.ops.reeb.build_skeleton(resolution=18)
        assert json.loads(ob["reeb_descriptor"])["resolution"] == 18
    finally:
        prefs.resolution = 22


def test_headless_script_with_python_c(tmp_path):
    """bpy.ops from `python -c` in a fresh process, with the add-on enabled from the source tree."""
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    code = f"""
import os, tempfile
os.environ["BLENDER_USER_RESOURCES"] = {str(tmp_path / 'user')!r}
import bpy, addon_utils
repo = {str(tmp_path / 'repo')!r}
os.makedirs(repo); os.symlink({root!r}, os.path.join(repo, "reeb_addon"))
bpy.context.preferences.extensions.repos.new(name="dev", module="dev", custom_directory=repo, source="USER")
def fail(e): raise e
addon_utils.enable("bl_ext.dev.reeb_addon", default_set=True, handle_error=fail)
bpy.ops.wm.read_homefile(use_empty=True)
bpy.ops.mesh.primitive_monkey_add()
bpy.ops.reeb.compute_field()
bpy.ops.reeb.build_skeleton(resolution=22)
print("OK", len(bpy.data.objects), bpy.context.active_object["reeb_stats"]["endpoints"], flush=True)
os._exit(0)  # skip bpy's interpreter shutdown (seen to crash in 4.2)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("OK")][0]
    assert line.split()[1] == "3" and int(line.split()[2]) >= 1
