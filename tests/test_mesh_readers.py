"""The polygon triangulation and the PLY reader, on files and polygons written with numpy here (no bpy)."""

import numpy as np
import pytest

from reeb_addon.core.mesh.polygons import triangulate_polygons
from reeb_addon.library.mesh_files import MeshFileError, read_mesh_file
from reeb_addon.library.ply_format import parse_ply


def _area(v, t):
    return 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1).sum()


def _outline_area(p):
    return 0.5 * abs(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1)))


def _inside(points, polygon):
    a, b = polygon, np.roll(polygon, -1, axis=0)
    x, y = points[:, :1], points[:, 1:]
    dy = np.where(b[:, 1] == a[:, 1], 1, b[:, 1] - a[:, 1])
    crosses = ((a[:, 1] > y) != (b[:, 1] > y)) & (x < (b[:, 0] - a[:, 0]) * (y - a[:, 1]) / dy + a[:, 0])
    return crosses.sum(axis=1) % 2 == 1


def _star(points=5, inner=0.4):
    angle = np.arange(2 * points) * np.pi / points
    radius = np.where(np.arange(2 * points) % 2, inner, 1.0)
    return np.stack([radius * np.cos(angle), radius * np.sin(angle)], 1)


L_SHAPE = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)


@pytest.mark.parametrize("outline", [_star(), _star(7, 0.2), L_SHAPE, L_SHAPE[::-1]], ids=["star", "star7", "L", "L-cw"])
def test_concave_polygons_are_cut_into_triangles_within_them(outline):
    rotation = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0]      # any plane, not only z = 0
    v = np.column_stack([outline, np.zeros(len(outline))]) @ rotation.T + [3.0, -1.0, 2.0]
    t = triangulate_polygons(v, np.arange(len(v)), [len(v)])
    assert t.shape == (len(v) - 2, 3)
    assert np.isclose(_area(v, t), _outline_area(outline), rtol=1e-12)
    centroids = (v[t].mean(axis=1) - [3.0, -1.0, 2.0]) @ rotation
    assert _inside(centroids[:, :2], outline).all()
    normal = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])      # the polygon's winding kept
    assert (normal @ np.cross(v[1] - v[0], v[2] - v[1]) * np.sign(_signed(outline)) > 0).all() or \
        (normal @ rotation[:, 2] * np.sign(_signed(outline)) > 0).all()


def _signed(p):
    return np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1))


def test_convex_polygons_are_fanned_and_triangles_kept():
    hexagon = np.array([[np.cos(a), np.sin(a), 0] for a in np.arange(6) * np.pi / 3])
    v = np.concatenate([hexagon, [[0, 0, 1.0]]])
    corners = np.concatenate([np.arange(6), [0, 1, 6]])
    t = triangulate_polygons(v, corners, [6, 3])
    assert t.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5], [0, 1, 6]]
    assert triangulate_polygons(v, np.array([0, 1, 6, 1, 2, 6]), [3, 3]).tolist() == [[0, 1, 6], [1, 2, 6]]
    assert triangulate_polygons(v, np.array([0, 1, 2, 3]), [2, 2]).shape == (0, 3)     # no surface


def test_collinear_corners_give_no_triangle_of_no_area():
    # A square with extra corners on two of its sides: a fan from corner 0 would hold a flat triangle.
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0], [0, 2, 0.0]])
    t = triangulate_polygons(v, np.arange(6), [6])
    assert len(t) == 4 and np.isclose(_area(v, t), 4.0)
    assert (np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1) > 1e-9).all()


def test_non_planar_quads_are_cut_along_one_diagonal():
    v = np.array([[0, 0, 0], [1, 0, 0.2], [1, 1, 0], [0, 1, 0.2]])
    t = triangulate_polygons(v, np.arange(4), [4])
    assert len(t) == 2 and sorted(map(sorted, t.tolist())) in ([[0, 1, 2], [0, 2, 3]], [[0, 1, 3], [1, 2, 3]])
    concave = np.array([[0, 0, 0], [2, 0, 0], [0.5, 0.5, 0.05], [0, 2, 0]])      # a dart, slightly bent
    t = triangulate_polygons(concave, np.arange(4), [4])
    assert sorted(map(sorted, t.tolist())) == [[0, 1, 2], [0, 2, 3]]             # through the reflex corner


def test_many_concave_quads_are_cut_within_them_all_at_once():
    # Darts (one reflex corner) and quads with one straight corner, at every roll and both windings,
    # mixed with convex quads: each cut inside its quad, the quad's area, its winding, no flat triangle.
    rng = np.random.default_rng(4)
    dart = np.array([[0, 0], [2, 0], [0.6, 0.6], [0, 2]], float)
    straight = np.array([[0, 0], [1, 0], [2, 0], [1, 2]], float)
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    outlines = [np.roll(shape[::w], r, axis=0) * rng.uniform(0.5, 2) + rng.normal(size=2)
                for shape in (dart, straight, square) for r in range(4) for w in (1, -1) for _ in range(3)]
    v = np.concatenate([np.column_stack([q, np.zeros(4)]) for q in outlines])
    t = triangulate_polygons(v, np.arange(len(v)), np.full(len(outlines), 4))
    assert t.shape == (2 * len(outlines), 3)
    owner = t[:, 0] // 4
    assert (t // 4 == owner[:, None]).all()                       # each triangle within one quad's corners
    for i, q in enumerate(outlines):
        mine = t[owner == i]
        assert np.isclose(_area(v, mine), _outline_area(q), rtol=1e-12)
        assert _inside(v[mine, :2].mean(axis=1), q).all()
        signed = np.cross(v[mine[:, 1]] - v[mine[:, 0]], v[mine[:, 2]] - v[mine[:, 0]])[:, 2]
        assert (np.sign(signed) == np.sign(_signed(q))).all() and (np.abs(signed) > 1e-9).all()


# -- PLY --------------------------------------------------------------------------------------------


def _ply(encoding, vertex_props, vertices, faces, count="uchar", index="int", face_extra=()):
    """A PLY file's bytes: vertices (m, len(vertex_props)) with their (name, numpy type) properties."""
    order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(encoding)
    names = {"f4": "float", "f8": "double", "u1": "uchar", "i4": "int"}
    header = [f"ply", f"format {encoding} 1.0", "comment written by numpy in the test",
              f"element vertex {len(vertices)}"]
    header += [f"property {names[t]} {n}" for n, t in vertex_props]
    header += [f"element face {len(faces)}", f"property list {count} {index} vertex_indices"]
    header += [f"property {names[t]} {n}" for n, t in face_extra]
    body = b""
    if order is None:
        rows = [" ".join(repr(float(x)) if t.startswith("f") else str(int(x)) for x, (_, t) in zip(row, vertex_props))
                for row in vertices]
        rows += [" ".join(map(str, [len(f), *f, *[7] * len(face_extra)])) for f in faces]
        body = ("\n".join(rows) + "\n").encode()
    else:
        dtype = np.dtype([(n, order + t) for n, t in vertex_props])
        body = np.array([tuple(r) for r in vertices], dtype).tobytes()
        ct, it = {"uchar": "u1", "int": "i4"}[count], {"int": "i4", "uint": "u4"}[index]
        for f in faces:
            body += np.array([len(f)], order + ct).tobytes() + np.array(f, order + it).tobytes()
            body += b"".join(np.array([7], order + t).tobytes() for _, t in face_extra)
    return ("\n".join(header + ["end_header"]) + "\n").encode() + body


def _mixed_mesh():
    rng = np.random.default_rng(5)
    v = rng.random((40, 3))
    faces = [list(rng.choice(40, k, replace=False)) for k in rng.choice([3, 4, 3, 32, 5], 200)]
    faces += [[0, 1, 2, 3]] * 100 + [[4, 5, 6]] * 90           # long runs of one size too
    return v, faces


@pytest.mark.parametrize("encoding", ["binary_little_endian", "binary_big_endian", "ascii"])
@pytest.mark.parametrize("extra", [False, True], ids=["xyz", "normals-uv-colours"])
def test_ply_of_mixed_face_sizes_and_extra_properties(encoding, extra):
    v, faces = _mixed_mesh()
    props = [("x", "f4"), ("y", "f4"), ("z", "f4")]
    rows = v.astype(np.float32)
    if extra:
        props = [("nx", "f4"), ("x", "f4"), ("y", "f4"), ("z", "f4"), ("s", "f8"), ("red", "u1")]
        rows = np.column_stack([np.ones(len(v)), rows, np.full(len(v), 0.5), np.full(len(v), 200)])
    data = _ply(encoding, props, rows, faces, face_extra=[("quality", "f4")] if extra else ())
    got_v, got_t = parse_ply(data)
    assert np.array_equal(got_v, v.astype(np.float32).astype(np.float64))
    sizes = np.array([len(f) for f in faces])
    want = triangulate_polygons(got_v, np.concatenate(faces), sizes)
    assert np.array_equal(got_t, want)


def test_ply_face_counts_of_other_types():
    v, faces = _mixed_mesh()
    a = parse_ply(_ply("binary_big_endian", [("x", "f8"), ("y", "f8"), ("z", "f8")], v, faces, "int", "uint"))
    b = parse_ply(_ply("ascii", [("x", "f8"), ("y", "f8"), ("z", "f8")], v, faces))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


@pytest.mark.parametrize("encoding", ["binary_little_endian", "ascii"])
def test_a_truncated_ply_names_the_file_and_says_so(tmp_path, encoding):
    v, faces = _mixed_mesh()
    data = _ply(encoding, [("x", "f4"), ("y", "f4"), ("z", "f4")], v, faces)
    for cut in (len(data) - 3, len(data) // 2, data.index(b"end_header") + 20):
        (tmp_path / "cut.ply").write_bytes(data[:cut])
        with pytest.raises(MeshFileError, match=r"^cut\.ply: .*truncated"):
            read_mesh_file(str(tmp_path / "cut.ply"))


def test_trimesh_exports_read_back(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    from reeb_addon import shapes

    v, t = shapes.torus(nu=24, nv=8)
    mesh = trimesh.Trimesh(v, t, process=False)
    for name, kw in [("t.ply", dict(encoding="binary")), ("a.ply", dict(encoding="ascii")), ("t.obj", {}),
                     ("t.stl", {}), ("t.glb", {}), ("t.off", {})]:
        mesh.export(str(tmp_path / name), **kw)
        got_v, got_t = read_mesh_file(str(tmp_path / name))
        assert len(got_v) == len(v) and np.isclose(_area(got_v, got_t), _area(v, t), rtol=1e-6), name
