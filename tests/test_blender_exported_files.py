"""Files written by Blender's own exporters at test time (nothing hand-typed), read back three ways.

Scene meshes (an all-quad cube and torus, a mixed UV sphere, a cylinder with 32-gon caps, a concave
star prism and L prism, two objects in one file) are written with ``wm.obj_export``, ``wm.ply_export``
(binary and ASCII), ``wm.stl_export`` (binary and ASCII) and ``export_scene.gltf`` (GLB and
GLTF_SEPARATE), polygons and triangulated, with and without UVs, normals and materials, the exporters' default axes (Y-up for OBJ and glTF) and Z-up;
each file is read with ``read_mesh_file`` and compared with its scene objects: the same surface area (to
1e-6 relative), the same welded vertex count, the same bounding box up to the axis convention, and
triangles that lie within their polygons (a fan of a concave polygon overlaps itself: its area is not the
polygon's, and its triangles' centroids leave the polygon). The folder is then indexed and searched
through the command line (a subprocess of this Python) and the panel's Find Similar Shapes, and its .fbx
and .usdz (written by Blender too) are reported by extension, never passed over silently.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_helpers import select_only  # noqa: E402
from reeb_addon.core.mesh.weld import weld_coincident  # noqa: E402
from reeb_addon.blender.mesh_io import read_object  # noqa: E402
from reeb_addon.core.parameters import DescriptorParameters  # noqa: E402
from reeb_addon.core.search.fusion import fused_dissimilarity  # noqa: E402
from reeb_addon.library.mesh_files import read_mesh_file  # noqa: E402
from reeb_addon.library.reading import describe_with  # noqa: E402

pytestmark = pytest.mark.blender

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _star_prism(name, points=5, inner=0.4, height=0.5):
    """A prism on a concave 2*points-gon (a star): two concave n-gon caps and quad sides."""
    import bmesh

    angle = np.arange(2 * points) * np.pi / points
    radius = np.where(np.arange(2 * points) % 2, inner, 1.0)
    return _prism(name, np.stack([radius * np.cos(angle), radius * np.sin(angle)], 1), height, bmesh)


def _l_prism(name, height=0.7):
    import bmesh

    return _prism(name, np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float), height, bmesh)


def _prism(name, outline, height, bmesh):
    bm = bmesh.new()
    low = [bm.verts.new((x, y, 0.0)) for x, y in outline]
    high = [bm.verts.new((x, y, height)) for x, y in outline]
    bm.faces.new(low[::-1])
    bm.faces.new(high)
    k = len(outline)
    for i in range(k):
        j = (i + 1) % k
        bm.faces.new((low[i], low[j], high[j], high[i]))
    me = bpy.data.meshes.new(name)
    bm.to_mesh(me)
    bm.free()
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    ob["outline"] = outline.ravel().tolist()
    return ob


def _primitive(op, name, **kw):
    getattr(bpy.ops.mesh, op)(**kw)
    ob = bpy.context.active_object
    ob.name = name
    ob.data.uv_layers.new() if not ob.data.uv_layers else None
    return ob


def _scene_objects():
    bpy.ops.wm.read_homefile(use_empty=True)
    obs = {
        "cube": _primitive("primitive_cube_add", "cube", size=1.6),
        "torus": _primitive("primitive_torus_add", "torus", major_segments=24, minor_segments=8),
        "sphere": _primitive("primitive_uv_sphere_add", "sphere", segments=16, ring_count=8),
        "cylinder": _primitive("primitive_cylinder_add", "cylinder", vertices=32, depth=2.5),
        "star": _star_prism("star"),
        "ell": _l_prism("ell"),
    }
    mat = bpy.data.materials.new("paint")
    for ob in obs.values():
        ob.data.materials.append(mat)
    return obs


def _area(v, t):
    return 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1).sum()


def _scene_geometry(obs):
    """Area, vertex count and sorted bounding-box extents of the scene objects together (world space)."""
    area, n, points = 0.0, 0, []
    for ob in obs:
        me = ob.data
        co = np.empty(len(me.vertices) * 3)
        me.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3) @ np.array(ob.matrix_world)[:3, :3].T + np.array(ob.matrix_world)[:3, 3]
        area += sum(p.area for p in me.polygons)
        n += len(me.vertices)
        points.append(co)
    points = np.concatenate(points)
    return area, n, np.sort(points.max(0) - points.min(0))


# (file name suffix, exporter, keyword arguments); triangulated variants of OBJ and PLY; axes.
_OBJ = [("obj", dict()), ("tri.obj", dict(export_triangulated_mesh=True)),
        ("plain.obj", dict(export_uv=False, export_normals=False, export_materials=False)),
        ("zup.obj", dict(forward_axis="Y", up_axis="Z"))]
_PLY = [("ply", dict()), ("ascii.ply", dict(ascii_format=True)),
        ("tri.ply", dict(export_triangulated_mesh=True)),
        ("plain.ply", dict(export_uv=False, export_normals=True, export_colors="NONE")),
        ("zup.ascii.ply", dict(ascii_format=True, forward_axis="Y", up_axis="Z"))]
_STL = [("zup.stl", dict(forward_axis="Y", up_axis="Z")), ("ascii.stl", dict(ascii_format=True))]
_GLTF = [("glb", dict(export_format="GLB")), ("sep.gltf", dict(export_format="GLTF_SEPARATE")),
         ("zup.glb", dict(export_format="GLB", export_yup=False, export_materials="NONE",
                          export_normals=False, export_texcoord=False))]


def _supported(op, kw):
    """The options of ``kw`` this Blender's exporter has (an option it lacks is left out, and said)."""
    have = set(op.get_rna_type().properties.keys())
    missing = [k for k in kw if k not in have]
    if missing:
        print(f"this Blender's {op.idname()} has no {', '.join(missing)}: written without")
    return {k: v for k, v in kw.items() if k in have}


def _export(folder, name, obs):
    """Every exporter and option of the matrix for ``obs`` (selected): {path: objects}."""
    select_only(*obs)
    written = {}

    def write(suffix, op, path_kw, kw):
        path = str(folder / f"{name}.{suffix}")
        op(**{path_kw: path}, **_supported(op, kw))
        written[path] = obs

    for suffix, kw in _OBJ:
        write(suffix, bpy.ops.wm.obj_export, "filepath", dict(export_selected_objects=True, **kw))
    for suffix, kw in _PLY:
        write(suffix, bpy.ops.wm.ply_export, "filepath", dict(export_selected_objects=True, **kw))
    for suffix, kw in _STL:
        write(suffix, bpy.ops.wm.stl_export, "filepath", dict(export_selected_objects=True, **kw))
    for suffix, kw in _GLTF:
        write(suffix, bpy.ops.export_scene.gltf, "filepath", dict(use_selection=True, **kw))
    return written


@pytest.fixture(scope="module")
def corpus(tmp_path_factory, addon):
    folder = tmp_path_factory.mktemp("exported")
    obs = _scene_objects()
    expected, written = {}, {}
    for name, ob in obs.items():
        written.update(_export(folder, name, [ob]))
    written.update(_export(folder, "pair", [obs["torus"], obs["star"]]))      # two objects in one file
    for path, members in written.items():
        expected[path] = _scene_geometry(members)
    outlines = {name: np.array(ob["outline"]).reshape(-1, 2) for name, ob in obs.items() if "outline" in ob}
    parameters = DescriptorParameters()
    _SCENE_DESCRIPTORS.update({name: describe_with(parameters, read_object(ob).vertices, read_object(ob).triangles)
                               for name, ob in obs.items()})
    select_only(obs["cube"], obs["ell"])
    bpy.ops.export_scene.fbx(filepath=str(folder / "others.fbx"), use_selection=True)
    bpy.ops.wm.usd_export(filepath=str(folder / "others.usdz"), selected_objects_only=True)
    return folder, expected, outlines


_SCENE_DESCRIPTORS: dict = {}


def test_every_exported_file_gives_its_scene_objects_descriptor(corpus):
    """One geometry, one descriptor: each single-object file (polygons or triangulated, Y-up or Z-up,
    seams split or not, any of the four formats) is within fused D 0.01 of its scene object, compared
    alone (the pair scales)."""
    folder, expected, _ = corpus
    parameters = DescriptorParameters()
    far = {}
    for path in expected:
        name = os.path.basename(path).split(".")[0]
        if name not in _SCENE_DESCRIPTORS:
            continue                                        # the two-object file
        d = fused_dissimilarity(_SCENE_DESCRIPTORS[name], describe_with(parameters, *read_mesh_file(path)))
        if not d <= 0.01:
            far[os.path.basename(path)] = round(d, 4)
    assert far == {}


def test_every_exported_file_reads_as_its_scene_objects(corpus):
    folder, expected, outlines = corpus
    assert len(expected) == 7 * (len(_OBJ) + len(_PLY) + len(_STL) + len(_GLTF))
    checked = set()
    for path, (area, n_vertices, extents) in expected.items():
        v, t = read_mesh_file(path)
        name = os.path.basename(path)
        assert abs(_area(v, t) - area) <= 1e-6 * area, (name, _area(v, t), area)
        assert len(weld_coincident(v, t)[0]) == n_vertices, name
        assert np.allclose(np.sort(v.max(0) - v.min(0)), extents, rtol=1e-5, atol=1e-6), name
        assert (np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1) > 0).all(), name
        kind = name.split(".")[0]
        if kind in outlines and "zup" in name:              # the scene's axes: the caps' outlines as built
            _within_caps(v, t, outlines[kind], name)
            checked.add(name)
    assert len(checked) == 2 * 4                            # star and L: OBJ, PLY, STL, GLB


def _within_caps(v, t, outline, name):
    """Every cap triangle (all corners at one height) has its centroid inside the concave outline."""
    z = v[t, 2]
    cap = np.ptp(z, axis=1) < 1e-9
    centroids = v[t[cap]].mean(axis=1)[:, :2]
    assert cap.sum() == 2 * (len(outline) - 2), name
    assert _inside(centroids, outline).all(), name


def _inside(points, polygon):
    """Even-odd test of points (n, 2) against a polygon (k, 2)."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    x, y = points[:, :1], points[:, 1:]
    crosses = ((a[:, 1] > y) != (b[:, 1] > y)) & \
        (x < (b[:, 0] - a[:, 0]) * (y - a[:, 1]) / np.where(b[:, 1] == a[:, 1], 1, b[:, 1] - a[:, 1]) + a[:, 0])
    return crosses.sum(axis=1) % 2 == 1


def test_the_command_line_indexes_and_queries_the_exports_and_names_formats_it_does_not_read(corpus, tmp_path):
    folder, expected, _ = corpus
    env = dict(os.environ, PYTHONPATH=ROOT)
    index = subprocess.run([sys.executable, "-m", "reeb_addon", "index", str(folder), "--index",
                            str(tmp_path / "i.sqlite")], capture_output=True, text=True, timeout=900, env=env)
    assert index.returncode == 0, index.stderr
    assert f"{len(expected)} file(s) indexed" in index.stdout and "0 unreadable" in index.stdout, index.stdout
    assert "skipped 2 files of formats this tool does not read: 1 .fbx, 1 .usdz" in index.stdout
    query = subprocess.run([sys.executable, "-m", "reeb_addon", "query", str(folder / "star.obj"), "--library",
                            str(folder), "--index", str(tmp_path / "i.sqlite"), "--top", "5"],
                           capture_output=True, text=True, timeout=900, env=env)
    assert query.returncode == 0, query.stderr
    assert "skipped 2 files of formats this tool does not read: 1 .fbx, 1 .usdz" in query.stderr
    rows = [line.split() for line in query.stdout.splitlines()[1:]]
    assert rows and rows[0][2].startswith("star")


def test_find_similar_from_the_panel_reads_the_folder_and_names_what_it_skips(corpus, addon, capfd):
    folder, expected, _ = corpus
    bpy.ops.wm.read_homefile()
    window = bpy.context.window
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "UI")
    bpy.ops.mesh.primitive_cylinder_add(vertices=32, depth=2.5)
    query = bpy.context.active_object
    s = bpy.context.scene.reeb
    s.library_kind, s.library_folder = "FOLDER", str(folder)
    with bpy.context.temp_override(window=window, screen=window.screen, area=area, region=region):
        assert bpy.ops.reeb.find_similar(top_k=5) == {"FINISHED"}
    assert [r.name for r in s.results] and all(r.name.startswith("cylinder") for r in s.results[:3])
    assert query.name == bpy.context.active_object.name
    report = addon.api.index_library(str(folder))
    assert not report.failed and len(report.indexed) + report.unchanged == len(expected)
    assert report.unread_formats() == "skipped 2 files of formats this tool does not read: 1 .fbx, 1 .usdz"
    out = capfd.readouterr()
    assert "skipped 2 files of formats this tool does not read" in out.out + out.err
