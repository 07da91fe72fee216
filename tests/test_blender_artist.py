"""The add-on as an artist uses it: a factory file's window, the Layout screen, the 3D view's sidebar.

Every operator here is clicked the way the sidebar clicks it: inside
``temp_override(window, screen, area=<VIEW_3D>, region=<UI>)`` of the file
``bpy.ops.wm.read_homefile()`` opens (with its Cube, Camera and Light).
"""

import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import meshes  # noqa: E402
from blender_helpers import mesh_object, positions, select_only  # noqa: E402
from reeb_addon import shapes  # noqa: E402
from reeb_addon.core import mixture_distance  # noqa: E402
from reeb_addon.core.search.index import dissimilarity  # noqa: E402

pytestmark = pytest.mark.blender


def _field(ob):
    got = np.empty(len(ob.data.vertices), np.float32)
    ob.data.attributes["reeb_field"].data.foreach_get("value", got)
    return got


def test_edit_mode_objects_are_read_with_their_edits(sidebar, addon):
    import bmesh

    v, t = meshes.articulated("figure4", 3000)
    ob = mesh_object("Edited", v, t)
    select_only(ob)
    bpy.ops.object.mode_set(mode="EDIT")
    bm = bmesh.from_edit_mesh(ob.data)
    for vert in bm.verts:                      # stretched along x: the field changes with it
        vert.co.x *= 3.0
    bmesh.update_edit_mesh(ob.data)
    with pytest.raises(addon.api.ReebError, match="Edit Mode"):     # a script is told why, not given a traceback
        addon.api.compute_field(ob)
    assert sidebar("reeb.compute_field") == {"FINISHED"}
    assert ob.mode == "EDIT"                   # back where the artist was
    bpy.ops.object.mode_set(mode="OBJECT")
    edited = v * [3.0, 1.0, 1.0]
    assert np.allclose(positions(ob), edited, atol=1e-5)          # the edits are kept
    want = mixture_distance(edited).values
    assert np.allclose(_field(ob), want, atol=1e-5)
    assert not np.allclose(mixture_distance(v).values, want, atol=1e-3)
    bpy.ops.object.mode_set(mode="EDIT")
    assert sidebar("reeb.build_skeleton") == {"FINISHED"}
    skeleton = next(o for o in addon.api.skeleton_objects_of(ob) if o.get("reeb_role") == "skeleton")
    xs = np.concatenate([np.array([p.co[0] for p in s.points]) for s in skeleton.data.splines])
    assert xs.max() - xs.min() > 2.0 * (v[:, 0].max() - v[:, 0].min())   # built on the stretched mesh


def _ngon_torus(nu=48, nv=16, major=1.0, minor=0.35):
    """A torus of triangle + pentagon pairs: 4 corners a face on average, no quad."""
    u, w = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = 2 * np.pi * u / nu, 2 * np.pi * w / nv
    verts = np.stack([(major + minor * np.cos(b)) * np.cos(a), (major + minor * np.cos(b)) * np.sin(a),
                      minor * np.sin(b)], -1).reshape(-1, 3)
    vid = lambda i, j: (i % nu) * nv + (j % nv)  # noqa: E731
    faces = []
    for i in range(0, nu, 2):                  # two quads side by side make a hexagon, cut into 3 + 5
        for j in range(nv):
            p0, p1, p2 = vid(i, j), vid(i + 1, j), vid(i + 2, j)
            q0, q1, q2 = vid(i, j + 1), vid(i + 1, j + 1), vid(i + 2, j + 1)
            faces.append([p0, p1, p2])
            faces.append([p0, p2, q2, q1, q0])
    return verts, faces


def _polygon_mesh(name, verts, faces):
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts.tolist(), [], faces)
    me.update()
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def test_ngon_torus_has_one_loop(sidebar, addon):
    verts, faces = _ngon_torus()
    ob = _polygon_mesh("Ngon Torus", verts, faces)
    corners = sum(len(f) for f in faces)
    assert corners == 4 * len(faces)           # the case "4 corners a face" mistook for quads
    select_only(ob)
    assert sidebar("reeb.build_skeleton") == {"FINISHED"}
    assert addon.api.stats_of(ob)["loops"] == 1
    # Its Blender-triangulated copy is the same shape.
    ob.data.calc_loop_triangles()
    t = np.array([tri.vertices[:] for tri in ob.data.loop_triangles])
    copy = mesh_object("Triangulated", verts, t)
    assert dissimilarity(addon.api.object_descriptor(ob), addon.api.object_descriptor(copy), "fused") < 1e-6


def test_mixed_triangles_and_quads_stay_within_their_faces(sidebar):
    from reeb_addon.blender.mesh_io import mesh_arrays

    # A grid of quads with every third one cut into two triangles: 3 and 4 corners mixed.
    n = 9
    verts = np.array([[x, y, 0.0] for y in range(n + 1) for x in range(n + 1)], float)
    faces = []
    for y in range(n):
        for x in range(n):
            a, b, c, d = y * (n + 1) + x, y * (n + 1) + x + 1, (y + 1) * (n + 1) + x + 1, (y + 1) * (n + 1) + x
            faces += [[a, b, c], [a, c, d]] if (x + y) % 3 == 0 else [[a, b, c, d]]
    ob = _polygon_mesh("Mixed", verts, faces)
    _, tris = mesh_arrays(ob.data)
    assert len(tris) == sum(len(f) - 2 for f in faces)
    face_sets = [set(f) for f in faces]
    assert all(any(set(t) <= f for f in face_sets) for t in tris.tolist())
    area = 0.5 * np.linalg.norm(np.cross(verts[tris[:, 1]] - verts[tris[:, 0]],
                                         verts[tris[:, 2]] - verts[tris[:, 0]]), axis=1).sum()
    assert area == pytest.approx(n * n)


def test_one_geometry_gives_one_descriptor_whatever_carries_it(sidebar, addon, tmp_path):
    """Scene object, .obj, .glb and a marked .blend asset of one mesh: within D <= 0.02 of each other."""
    from reeb_addon.core.parameters import DescriptorParameters
    from reeb_addon.library import reading

    v, t = meshes.articulated("figure3", 6000)
    ob = mesh_object("Shape", v, t)           # flat shaded: glTF splits every corner, the weld joins them
    select_only(ob)
    paths = {"obj": tmp_path / "shape.obj", "glb": tmp_path / "shape.glb", "blend": tmp_path / "shape.blend"}
    bpy.ops.wm.obj_export(filepath=str(paths["obj"]), export_selected_objects=True, export_materials=False,
                          forward_axis="Y", up_axis="Z")
    bpy.ops.export_scene.gltf(filepath=str(paths["glb"]), use_selection=True, export_materials="NONE",
                              export_yup=False)
    ob.asset_mark()
    bpy.data.libraries.write(str(paths["blend"]), {ob}, fake_user=True)
    ob.asset_clear()
    descriptors = {"scene": addon.api.object_descriptor(ob)}
    for kind, path in paths.items():
        ((_, d),) = reading.file_shapes(str(path), DescriptorParameters())
        descriptors[kind] = d
    names = list(descriptors)
    far = {(a, b): round(dissimilarity(descriptors[a], descriptors[b], "fused"), 4)
           for i, a in enumerate(names) for b in names[i + 1:]}
    assert {pair: d for pair, d in far.items() if d > 0.02} == {}


def test_skeleton_drawn_in_front_not_rendered_and_render_colour_kept(sidebar, addon):
    ob = mesh_object("Figure", *meshes.articulated("figure4", 3000))
    me = ob.data
    me.color_attributes.new("Paint", "BYTE_COLOR", "CORNER")
    me.color_attributes.new("Dirt", "FLOAT_COLOR", "POINT")
    me.color_attributes.default_color_name = "Dirt"           # the user's render colour
    select_only(ob)
    assert sidebar("reeb.compute_field") == {"FINISHED"}
    assert me.color_attributes.active_color_name == "reeb_field_color"
    assert me.color_attributes.default_color_name == "Dirt"
    assert sidebar("reeb.build_skeleton") == {"FINISHED"}
    parts = addon.api.skeleton_objects_of(ob)
    assert len(parts) == 2 and all(p.show_in_front and p.hide_render for p in parts)
    bpy.context.scene.reeb.in_renders = True
    assert sidebar("reeb.build_skeleton", in_renders=True) == {"FINISHED"}
    assert all(p.show_in_front and not p.hide_render for p in addon.api.skeleton_objects_of(ob))


def test_clear_reeb_data_removes_everything_and_orphans(sidebar, addon):
    a = mesh_object("A", *meshes.articulated("figure4", 3000))
    b = mesh_object("B", *meshes.articulated("figure3", 3000))
    select_only(a, b)
    assert sidebar("reeb.compute_field") == {"FINISHED"}
    assert sidebar("reeb.build_skeleton") == {"FINISHED"}
    assert "UNDO" in bpy.types.REEB_OT_clear_data.bl_options
    before = {o.name for o in bpy.data.objects}
    bpy.data.objects.remove(b)                 # B's skeleton is left without its source
    select_only(a)
    assert sidebar("reeb.clear_data") == {"FINISHED"}
    assert "reeb_field" not in a.data.attributes and "reeb_field_color" not in a.data.color_attributes
    assert not {"reeb_descriptor", "reeb_descriptor_key", "reeb_stats"} & set(a.keys())
    left = {o.name for o in bpy.data.objects}
    assert left == before - {"B", "A Reeb Skeleton", "A Reeb Markers", "B Reeb Skeleton", "B Reeb Markers"}
    assert not [o for o in bpy.data.objects if o.get("reeb_role")]
    assert "Reeb Skeletons" not in bpy.data.collections
    assert sidebar("reeb.clear_data") == {"CANCELLED"}          # nothing left: a warning, no change


def _asset_library(tmp_path, names=("quad", "hexapod")):
    root = tmp_path / "assets"
    root.mkdir()
    made = []
    for k, name in enumerate(names):
        ob = mesh_object(name, *shapes.figure(4 if k == 0 else 6, 0.2, spacing=0.09, seed=k))
        ob.asset_mark()
        made.append(ob)
    bpy.data.libraries.write(str(root / "figures.blend"), set(made), fake_user=True)
    for ob in made:
        bpy.data.objects.remove(ob)
    prefs = bpy.context.preferences.filepaths
    lib = prefs.asset_libraries.new(name="Artist Library", directory=str(root))
    return root, lib


def test_find_select_link_twice_and_import_methods(sidebar, addon, tmp_path):
    root, lib = _asset_library(tmp_path)
    try:
        (tmp_path / "shot").mkdir()
        bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "shot" / "shot.blend"))
        s = bpy.context.scene.reeb
        s.library_kind, s.asset_library = "ASSET_LIBRARY", lib.name
        query = mesh_object("query", *shapes.figure(4, 0.3, spacing=0.09, seed=5))
        select_only(query)
        assert sidebar("reeb.find_similar", method="optimal", top_k=2) == {"FINISHED"}
        # Method and count are the operator's own (its redo panel), not only the scene's (fused, 10).
        assert {"method", "top_k"} <= set(bpy.ops.reeb.find_similar.get_rna_type().properties.keys())
        assert s.method == "fused" and s.top_k == 10
        assert len(s.results) == 2 and s.results[0].name == "quad"
        set_coll = bpy.data.collections.new("Set")
        bpy.context.scene.collection.children.link(set_coll)
        bpy.context.view_layer.active_layer_collection = bpy.context.view_layer.layer_collection.children["Set"]
        bpy.context.scene.cursor.location = (1.0, 2.0, 3.0)
        lib.import_method = "LINK"
        for _ in range(2):                     # twice: the linked object is reused, no error
            assert sidebar("reeb.import_match", index=0) == {"FINISHED"}
        linked = [o for o in bpy.data.objects if o.library is not None]
        assert len(linked) == 1 and linked[0].users_collection == (set_coll,)
        assert linked[0].library.filepath.startswith("//")           # a relative path
        for _ in range(2):
            assert sidebar("reeb.import_match", index=0, method="APPEND_REUSE") == {"FINISHED"}
        local = [o for o in set_coll.objects if o.library is None and o.data.name.startswith("quad")]
        assert len(local) == 2 and local[0].data == local[1].data   # the data appended once, reused
        assert all(tuple(o.location) == pytest.approx((1.0, 2.0, 3.0)) for o in local)
        lib.import_method = "APPEND"                                # a new copy each time
        assert sidebar("reeb.import_match", index=0) == {"FINISHED"}
        assert len({o.data for o in set_coll.objects if o.library is None}) == 2
        if bpy.app.version >= (5, 1, 0):      # Pack: linked data kept inside the open file (an archive library)
            assert sidebar("reeb.import_match", index=1, method="PACK") == {"FINISHED"}
            packed = [o for o in bpy.data.objects if o.library is not None and o.name == s.results[1].name]
            assert packed and packed[0].library.is_archive
    finally:
        bpy.context.preferences.filepaths.asset_libraries.remove(lib)


def test_select_match_from_the_sidebar_frames_it(sidebar, addon):
    lib = bpy.data.collections.new("Library")
    bpy.context.scene.collection.children.link(lib)
    far = mesh_object("far", *shapes.figure(4, 0.2, spacing=0.09, seed=1), collection=lib)
    far.location = (30.0, 0.0, 0.0)
    mesh_object("other", *shapes.figure(6, 0.2, spacing=0.09, seed=2), collection=lib)
    query = mesh_object("query", *shapes.figure(4, 0.3, spacing=0.09, seed=3))
    select_only(query)
    s = bpy.context.scene.reeb
    s.library_kind, s.library_collection = "COLLECTION", lib
    assert sidebar("reeb.find_similar", method="optimal") == {"FINISHED"}
    view = sidebar.area.spaces.active.region_3d
    before = np.array(view.view_location)
    row = [r.name for r in s.results].index("far")
    assert sidebar("reeb.select_match", index=row) == {"FINISHED"}
    assert bpy.context.view_layer.objects.active == far and far.select_get() and not query.select_get()
    after = np.array(view.view_location)
    assert np.linalg.norm(after - far.matrix_world.translation) < np.linalg.norm(before - far.location)


def _id_snapshot():
    kinds = ("objects", "meshes", "materials", "images", "cameras", "lights", "collections", "textures",
             "actions", "node_groups")
    return {k: sorted(i.name for i in getattr(bpy.data, k)) for k in kinds}


def test_gltf_folder_search_leaves_the_file_alone_and_imports_a_mesh(sidebar, addon, tmp_path):
    folder = tmp_path / "folder"
    folder.mkdir()
    for k, (name, n) in enumerate((("four", 4), ("six", 6))):
        ob = mesh_object(name, *shapes.figure(n, 0.2, spacing=0.09, seed=k))
        select_only(ob)
        bpy.ops.export_scene.gltf(filepath=str(folder / f"{name}.glb"), use_selection=True,
                                  export_materials="NONE", export_yup=False)
        bpy.ops.wm.obj_export(filepath=str(folder / f"{name}.obj"), export_selected_objects=True,
                              export_materials=False, forward_axis="Y", up_axis="Z")
        bpy.data.objects.remove(ob)
    query = mesh_object("query", *shapes.figure(4, 0.3, spacing=0.09, seed=7))
    cube = bpy.data.objects["Cube"]
    select_only(query, cube)
    bpy.context.view_layer.objects.active = query
    before = _id_snapshot()
    s = bpy.context.scene.reeb
    s.library_kind, s.library_folder = "FOLDER", str(folder)
    assert sidebar("reeb.find_similar", top_k=4) == {"FINISHED"}
    assert {r.library_path.rsplit(".", 1)[1] for r in s.results} == {"glb", "obj"}
    assert _id_snapshot() == before
    assert {o.name for o in bpy.context.selected_objects} == {"query", "Cube"}
    assert bpy.context.view_layer.objects.active == query
    row = next(i for i, r in enumerate(s.results) if r.library_path.endswith(".glb"))
    assert sidebar("reeb.import_match", index=row) == {"FINISHED"}
    new = set(_id_snapshot()["objects"]) - set(before["objects"])
    (name,) = new
    imported = bpy.data.objects[name]
    assert imported.type == "MESH" and len(imported.data.polygons) > 100
    assert _id_snapshot()["cameras"] == before["cameras"] and _id_snapshot()["lights"] == before["lights"]


class _Probe:
    """Runs Find Similar's own invoke-side methods on a real operator instance, inside a real operator call,
    the way the window manager would: begin, a few timer ticks, then what the test asks for."""

    log = {}


def _probe_operator(base, plan, ui):
    """An operator with Find Similar's own work and SteppedWork's methods (not a subclass of the registered
    class: Blender 5.2 breaks a registered operator when a subclass of it is unregistered)."""
    properties = ui.properties

    class REEB_OT_probe(ui.match_operators.SteppedWork, bpy.types.Operator):
        bl_idname = "reeb.probe_" + base.bl_idname.split(".")[1]
        bl_label = "Probe"
        label = base.label
        work = base.work
        __annotations__ = {"method": properties.method(), "top_k": properties.top_k(), "rerank": properties.rerank(),
                           "use_modifiers": properties.use_modifiers()}

        def execute(self, context):
            _Probe.log.clear()
            _Probe.log["begin"] = self.begin(context)
            _Probe.log["status"] = context.scene.reeb.status
            for action in plan:
                _Probe.log[action] = action_result = self.tick(context) if action.startswith("tick") else None
                if action == "delete":
                    bpy.data.objects.remove(bpy.data.objects["member_1"])
                elif action == "undo":
                    for handler in bpy.app.handlers.undo_pre:
                        handler(context.scene)
                    _Probe.log["stale"] = self.stale()
                elif action == "cancel":
                    self.cancel(context)
                if action_result == {"FINISHED"}:
                    break
            _Probe.log["timer"] = self._timer
            _Probe.log["work"] = self._work
            _Probe.log["status_after"] = context.scene.reeb.status
            return {"FINISHED"}

    return REEB_OT_probe


def test_modal_search_survives_deletion_and_cancels_cleanly(sidebar, addon):
    lib = bpy.data.collections.new("Library")
    bpy.context.scene.collection.children.link(lib)
    for i in range(6):
        mesh_object(f"member_{i}", *shapes.figure(4 + i % 3, 0.2, spacing=0.1, seed=i), collection=lib)
    query = mesh_object("query", *shapes.figure(4, 0.3, spacing=0.1, seed=9))
    select_only(query)
    s = bpy.context.scene.reeb
    s.library_kind, s.library_collection = "COLLECTION", lib
    base = addon.ui.match_operators.REEB_OT_find_similar
    runs = {"finish": ["tick", "delete"] + ["tick%d" % k for k in range(40)],
            "cancel": ["tick", "cancel"], "undo": ["tick", "undo", "cancel"]}
    for name, plan in runs.items():
        probe = _probe_operator(base, plan, addon.ui)
        bpy.utils.register_class(probe)
        try:
            assert sidebar(probe.bl_idname) == {"FINISHED"}
        finally:
            bpy.utils.unregister_class(probe)
        log = _Probe.log
        assert log["begin"] == {"RUNNING_MODAL"} and log["status"].startswith("Searching")
        assert log["timer"] is None and log["work"] is None and log["status_after"] == "", name
        if name == "finish":
            assert {"FINISHED"} in log.values()
            assert "member_1" not in [r.name for r in s.results] and len(s.results) == 5
            assert all(addon.ui.previews.pixels(r.preview_key) is not None for r in s.results)
        if name == "undo":
            assert log["stale"] is True


def test_split_vertices_are_welded_and_the_field_maps_back(sidebar, addon):
    """A mesh whose faces do not share corners (as glTF files come in): read welded by the one rule, and
    the field written back on every one of the object's own vertices."""
    from reeb_addon.blender.mesh_io import read_object
    from reeb_addon.core.mesh.weld import weld_coincident

    v, t = meshes.articulated("figure3", 2000)
    split_v = v[t.ravel()]                                  # three own corners a triangle
    split_t = np.arange(len(split_v)).reshape(-1, 3)
    ob = mesh_object("Split", split_v, split_t)
    data = read_object(ob)
    want_v, want_t = weld_coincident(positions(ob).astype(np.float64), split_t)
    assert np.array_equal(data.vertices, want_v) and np.array_equal(data.triangles, want_t)
    assert len(data.vertices) == len(v) and data.object_vertex_count == len(split_v)
    whole = mesh_object("Whole", v, t)
    assert read_object(whole).inverse is None and np.array_equal(read_object(whole).vertices, positions(whole))
    select_only(ob)
    assert sidebar("reeb.compute_field") == {"FINISHED"}
    field = _field(ob)
    assert np.allclose(field, mixture_distance(positions(whole).astype(np.float64)).values[t.ravel()], atol=1e-5)
    assert addon.api.stats_of(ob)["loops"] == 0


class _ButtonLayout:
    """Stands in for the panel's layout and keeps what each button would pass to its operator."""

    def __init__(self):
        self.buttons = {}
        self.use_property_split = self.use_property_decorate = False
        self.active = True

    def operator(self, idname, **_kw):
        props = self.buttons.setdefault(idname, {})

        class Props:
            def __setattr__(self, name, value):
                props[name] = value

        return Props()

    def __getattr__(self, name):  # prop(), row(), label() ...
        return lambda *a, **kw: self


def test_field_button_takes_the_panels_resolution_not_the_preferences(sidebar, addon):
    import json

    prefs = bpy.context.preferences.addons[addon.ui.preferences.ADDON_ID].preferences
    s = bpy.context.scene.reeb
    s.resolution, s.prune_threshold = 14, 0.02
    prefs.resolution = 30
    try:
        ob = mesh_object("Figure", *meshes.articulated("figure4", 3000))
        select_only(ob)
        layout = _ButtonLayout()
        addon.ui.panels.VIEW3D_PT_reeb_field.draw(type("P", (), {"layout": layout})(), bpy.context)
        props = layout.buttons["reeb.compute_field"]
        assert props["resolution"] == 14 and props["prune_threshold"] == pytest.approx(0.02)
        assert sidebar("reeb.compute_field", **props) == {"FINISHED"}
        assert json.loads(ob["reeb_descriptor"])["resolution"] == 14
    finally:
        prefs.resolution = 22


def test_many_unreadable_files_are_one_warning(sidebar, addon, tmp_path, capfd):
    folder = tmp_path / "junk"
    folder.mkdir()
    for k in range(6):
        (folder / f"broken_{k}.obj").write_text("not an obj\nf 1 2 99\n")
    v, t = meshes.articulated("figure4", 2000)
    ob = mesh_object("good", v, t)
    select_only(ob)
    bpy.ops.wm.obj_export(filepath=str(folder / "good.obj"), export_selected_objects=True, export_materials=False)
    s = bpy.context.scene.reeb
    s.library_kind, s.library_folder = "FOLDER", str(folder)
    capfd.readouterr()
    assert sidebar("reeb.index_library") == {"FINISHED"}
    out = capfd.readouterr()
    text = out.out + out.err
    warnings = [ln for ln in text.splitlines() if "unreadable:" in ln and "file(s) unreadable" in ln]
    assert len(warnings) == 1 and "6 file(s) unreadable" in warnings[0] and "and 5 more" in warnings[0]
    assert sum("reeb_addon: unreadable:" in ln for ln in text.splitlines()) == 6   # each one named


def test_mesh_file_result_becomes_a_mesh_object_at_the_cursor(sidebar, addon, tmp_path):
    folder = tmp_path / "objs"
    folder.mkdir()
    for k, n in enumerate((4, 6)):
        ob = mesh_object(f"shape{n}", *shapes.figure(n, 0.2, spacing=0.09, seed=k))
        select_only(ob)
        bpy.ops.wm.obj_export(filepath=str(folder / f"shape{n}.obj"), export_selected_objects=True,
                              export_materials=False, forward_axis="Y", up_axis="Z")
        bpy.data.objects.remove(ob)
    query = mesh_object("query", *shapes.figure(4, 0.3, spacing=0.09, seed=3))
    select_only(query)
    s = bpy.context.scene.reeb
    s.library_kind, s.library_folder = "FOLDER", str(folder)
    assert sidebar("reeb.find_similar") == {"FINISHED"}
    assert s.results[0].name == "shape4"
    before = _id_snapshot()
    bpy.context.scene.cursor.location = (0.0, -4.0, 1.0)
    for _ in range(2):
        assert sidebar("reeb.import_match", index=0) == {"FINISHED"}
    after = _id_snapshot()
    new = [bpy.data.objects[n] for n in set(after["objects"]) - set(before["objects"])]
    assert len(new) == 2 and new[0].data == new[1].data and len(after["meshes"]) == len(before["meshes"]) + 1
    from reeb_addon.library.mesh_files import read_mesh_file

    v, _ = read_mesh_file(str(folder / "shape4.obj"))
    assert len(new[0].data.vertices) == len(v)
    assert all(tuple(o.location) == pytest.approx((0.0, -4.0, 1.0)) for o in new)
    assert bpy.context.view_layer.objects.active in new and not query.select_get()
    assert {k: after[k] for k in after if k not in ("objects", "meshes")} == \
        {k: before[k] for k in before if k not in ("objects", "meshes")}
