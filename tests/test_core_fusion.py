"""The fused descriptor: its channels (Reeb paths, Laplace–Beltrami spectrum, heat kernel, SH, D2), their
invariances, the spectrum's proxy, real-file troubles, and the exact top-k search."""

import numpy as np
import pytest
from scipy.sparse.linalg import ArpackNoConvergence

from reeb_addon import shapes
from reeb_addon.core import FusedTable, ShapeDescriptor, describe, dissimilarity, rank, spectrum as spectrum_module
from reeb_addon.core.descriptors.channels import CHANNEL_SIZES
from reeb_addon.core.descriptors.heat_kernel import HKS_TIMES, hks_distances
from reeb_addon.core.descriptors.spectrum import PROXY_VERTICES, _closed_euler, laplace_spectrum, spectrum_distance, surface_proxy

pytestmark = pytest.mark.slow      # the search layer, seconds a test: left out of tools/test.sh --quick


def _cup(seed=0):
    r = np.random.default_rng(seed)
    top, h = r.uniform(0.45, 0.55), r.uniform(0.8, 1.0)
    handle = [lambda p: shapes.sd_torus(p, (top + 0.12, 0, 0.5 * h), (0, 1, 0), 0.2, 0.05)]
    return shapes.revolved([(0.0, 0.0), (0.35, 0.0), (top, h)], 0.05, 0.05, extra=handle)


def _table(seed=0):
    r = np.random.default_rng(seed)
    w, d, h = r.uniform(0.9, 1.2), r.uniform(0.5, 0.7), r.uniform(0.7, 0.9)
    legs = [((sx * (w - 0.07), sy * (d - 0.07), h / 2), (0.07, 0.07, h / 2)) for sx in (-1, 1) for sy in (-1, 1)]
    return shapes.boxes([((0, 0, h), (w, d, 0.05))] + legs, 0.05)


@pytest.fixture(scope="module")
def classes():
    """Two members of each of six classes that differ in kind: {class: [descriptor, descriptor]}."""
    makers = {
        "biped": lambda i: shapes.figure(2, 0.2 * i, spacing=0.07, seed=i),
        "quadruped": lambda i: shapes.figure(4, 0.2 * i, spacing=0.07, seed=10 + i),
        "hand": lambda i: shapes.hand(5, 0.28, 0.2 * i, spacing=0.045, seed=i),
        "double torus": lambda i: shapes.genus_surface(2, spacing=0.06, hole=0.4 + 0.05 * i),
        "cup": _cup,
        "table": _table,
    }
    return {name: [make(i) for i in range(2)] for name, make in makers.items()}


def test_every_channel_has_its_size_and_survives_both_forms(classes):
    v, t = classes["hand"][0]
    d = describe(v, t)
    width, k, n_sh, n_d2, n_hks = CHANNEL_SIZES
    c = d.channels
    assert c.profiles.shape == (6, width)          # the intrinsic skeleton's own endpoints: five fingers, the wrist
    assert (len(c.spectrum), len(c.sh), len(c.d2), len(c.hks)) == (k, n_sh, n_d2, n_hks)
    assert np.isfinite(c.spectrum).all() and (c.spectrum > 0).all()
    assert np.allclose(c.hks.reshape(len(HKS_TIMES), -1).sum(axis=1), 1.0)      # one histogram per time
    assert describe(v, t) == d                                       # the same mesh, the same bytes


def test_fused_distance_ignores_rotation_translation_and_scale(classes):
    rng = np.random.default_rng(3)
    originals = {name: describe(*meshes[0]) for name, meshes in classes.items()}
    for name, (v, t) in ((n, m[0]) for n, m in classes.items()):
        for scale in ((1e-3, 1e-3), (1e3, 1e3), (0.5, 2.0)):
            copy = describe(shapes.random_similarity(v, rng, scale), t)
            own = dissimilarity(copy, originals[name], "fused")
            others = min(dissimilarity(copy, d, "fused") for n, d in originals.items() if n != name)
            assert own < 0.25 * others, (name, scale, own, others)


def test_a_posed_copy_is_closer_to_its_original_than_to_any_other_class(classes):
    for name, (first, second) in classes.items():
        if name not in ("biped", "quadruped", "hand"):
            continue
        a, b = describe(*first), describe(*second)
        others = [describe(*m[0]) for n, m in classes.items() if n != name]
        assert dissimilarity(a, b, "fused") < min(dissimilarity(a, o, "fused") for o in others), name


def test_the_proxy_spectrum_stays_close_to_the_full_one():
    v, t = shapes.torus(1.0, 0.35, 100, 100)                      # 10k vertices: both are affordable
    full = laplace_spectrum(v, t, proxy_vertices=10**9)
    proxy = laplace_spectrum(v, t)
    assert len(surface_proxy(v, t)[0]) < 0.5 * len(v)
    assert spectrum_distance(full, proxy) < 0.02


def test_the_proxy_keeps_touching_sheets_apart():
    """Two parallel plates closer than a proxy cell stay two parts: contact does not glue the surface."""
    plate = shapes.boxes([((0, 0, 0), (1.0, 1.0, 0.03))], 0.02)
    v, t = plate
    two_v = np.concatenate([v, v + [0, 0, 0.061]])                  # 1 mm gaps, far below the cell size
    two_t = np.concatenate([t, t + len(v)])
    pv, pt = surface_proxy(two_v, two_t, 800)
    from reeb_addon.core.mesh.kernels import weak_components

    n_parts, _ = weak_components(len(pv), pt.ravel(), pt[:, [1, 2, 0]].ravel())
    assert n_parts == 2


def test_loose_parts_and_specks():
    v, t = shapes.torus(1.0, 0.35, 80, 60)
    alone = laplace_spectrum(v, t)
    speck_v, speck_t = shapes.uv_sphere(0.01, 8, 6)
    with_speck = laplace_spectrum(np.concatenate([v, speck_v + 3.0]), np.concatenate([t, speck_t + len(v)]))
    assert spectrum_distance(alone, with_speck) < 0.02             # a speck carries no shape
    twice = laplace_spectrum(np.concatenate([v, v + 5.0]), np.concatenate([t, t + len(v)]))
    assert np.isfinite(twice).all() and twice.min() > 0.05          # one zero eigenvalue per part skipped
    d = describe(np.concatenate([v, v + 5.0]), np.concatenate([t, t + len(v)]))
    assert np.isfinite(d.channels.sh).all() and np.isfinite(d.channels.d2).all()


def test_a_triangle_soup_has_the_spectrum_of_its_surface():
    v, t = shapes.uv_sphere(1.0, 48, 24)
    soup_v = v[t].reshape(-1, 3)
    soup_t = np.arange(len(soup_v)).reshape(-1, 3)
    assert spectrum_distance(laplace_spectrum(v, t), laplace_spectrum(soup_v, soup_t)) < 0.01


def test_a_solver_that_does_not_converge_falls_back(monkeypatch):
    v, t = shapes.torus(1.0, 0.35, 80, 60)
    expected = laplace_spectrum(v, t)

    def no_convergence(*args, **kwargs):
        raise ArpackNoConvergence("no convergence", np.zeros(0), np.zeros((0, 0)))

    monkeypatch.setattr(spectrum_module, "eigsh", no_convergence)
    fallback = laplace_spectrum(v, t)
    assert np.isfinite(fallback).all() and spectrum_distance(expected, fallback) < 0.1


@pytest.mark.parametrize("scale", [1e-8, 1e8])
def test_channels_at_extreme_scales(scale):
    v, t = shapes.figure(3, 0.2, spacing=0.08, seed=2)
    unit, scaled = describe(v, t), describe(v * scale, t)
    assert dissimilarity(unit, scaled, "fused") < 0.05 * dissimilarity(unit, describe(*shapes.hand(5)), "fused")


def test_surfaces_without_area_give_nan_channels_not_errors():
    line = np.c_[np.linspace(0, 1, 8), np.zeros(8), np.zeros(8)]
    flat_t = np.array([[0, 1, 2], [2, 3, 4], [4, 5, 6], [5, 6, 7]])
    d = describe(line, flat_t)                                       # collinear: no area at all
    assert np.isnan(d.channels.spectrum).all() and np.isnan(d.channels.sh).all() and np.isnan(d.channels.d2).all()
    assert np.isfinite(dissimilarity(d, describe(*shapes.hand(5)), "fused"))   # the path channel still speaks
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0]], float)
    fan = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    d = describe(square, fan)                                        # planar: a sensible descriptor
    assert np.isfinite(d.channels.sh).all() and d.channels.spectrum.shape == (CHANNEL_SIZES[1],)


def test_fused_top_k_is_exact(classes):
    rng = np.random.default_rng(5)
    descs = []
    for meshes in classes.values():
        for v, t in meshes:
            for _ in range(3):
                descs.append(describe(shapes.add_noise(shapes.random_similarity(v, rng, (0.5, 2)), t, 0.2, rng), t))
    table = FusedTable.from_descriptors(descs)
    for q in descs[::7]:
        full = table.dissimilarities(q)
        want = np.argsort(full, kind="stable")[:5]
        got = table.nearest(q, 5)
        assert np.allclose([d for _, d in got], full[want])
        assert [r.position for r in rank(q, descs, method="fused", top_k=5)] == [p for p, _ in got]
        assert all(r.tier == 0 for r in rank(q, descs, method="fused", top_k=5))   # no endpoint index by default


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def test_the_qem_proxy_does_not_move_with_rotation():
    """A rotated copy's spectrum and heat-kernel histograms stay far closer to the original's than two poses
    of one character are to each other (the grid proxy moved by up to 0.06 in spectrum; a pose class is ~0.035)."""
    rng = np.random.default_rng(7)
    v, t = shapes.figure(4, 0.1, spacing=0.05, seed=3)
    other_pose = describe(*shapes.figure(4, 0.6, spacing=0.05, seed=3)).channels
    base = describe(v, t).channels
    same_class = spectrum_distance(base.spectrum, other_pose.spectrum)
    same_class_hks = hks_distances(base.hks[None], other_pose.hks)[0]
    for _ in range(3):
        turned = describe(v @ _random_rotation(rng).T * 7.0 + 3.0, t).channels
        assert spectrum_distance(base.spectrum, turned.spectrum) < 0.2 * same_class
        assert hks_distances(base.hks[None], turned.hks)[0] < 0.2 * same_class_hks


@pytest.mark.parametrize("make", [lambda: shapes.genus_surface(2, spacing=0.05, hole=0.4),
                                  lambda: shapes.hand(5, 0.28, 0.3, spacing=0.03, seed=1)])
def test_the_proxy_of_a_closed_mesh_is_closed_with_its_euler_characteristic(make):
    v, t = make()
    assert len(v) > 2 * PROXY_VERTICES
    pv, pt = surface_proxy(v, t)
    assert len(pv) < 0.6 * len(v)
    assert _closed_euler(pt) == _closed_euler(t) is not None


def test_a_mesh_past_the_qem_limit_is_clustered_first(monkeypatch):
    v, t = shapes.torus(1.0, 0.35, 200, 100)                       # 20k vertices
    direct = laplace_spectrum(v, t)
    monkeypatch.setattr(spectrum_module, "QEM_LIMIT", 10_000)
    monkeypatch.setattr(spectrum_module, "QEM_INPUT", 8_000)
    assert spectrum_distance(direct, laplace_spectrum(v, t)) < 0.02


def test_heat_kernel_histograms_see_pose_less_than_kind(classes):
    """Two poses of a hand are closer in HKS than a hand is to a biped or a cup."""
    a, b = (describe(*m).channels.hks for m in classes["hand"])
    others = [describe(*classes[n][0]).channels.hks for n in ("biped", "cup", "table")]
    assert hks_distances(b[None], a)[0] < min(hks_distances(o[None], a)[0] for o in others)


def test_version_2_and_3_descriptors_are_read_without_channels(classes):
    """Their path profiles were built on the paper's field and do not compare with version 4's: the
    descriptor is kept (features, counts), its channels dropped, so the fused method describes it again."""
    d = describe(*classes["cup"][0])
    c = d.channels
    head = bytearray(d.to_bytes()[:40 + 24 * d.n_endpoints])
    old_profiles = np.zeros((d.n_endpoints, CHANNEL_SIZES[0]))          # as many as the features, then
    for version, sizes, parts in ((2, CHANNEL_SIZES[:4], (c.spectrum, c.sh, c.d2)),
                                  (3, CHANNEL_SIZES, (c.spectrum, c.sh, c.d2, c.hks))):
        head[4] = version
        old = bytes(head) + np.array(sizes, "<u2").tobytes() + b"".join(
            np.ascontiguousarray(x, "<f8").tobytes() for x in (old_profiles, *parts))
        back = ShapeDescriptor.from_bytes(old)
        assert back.channels is None and np.array_equal(back.features, d.features), version
        with pytest.raises(ValueError, match="length"):
            ShapeDescriptor.from_bytes(old[:-8])
        as_json = d.to_dict()
        as_json["version"] = version
        assert ShapeDescriptor.from_dict(as_json).channels is None
    with pytest.raises(ValueError, match="channels"):
        dissimilarity(back, d, "fused")


def test_the_descriptor_depends_on_the_surface_not_on_how_its_faces_were_ordered():
    """Formats and importers order faces (and a face's corners) as they like: permuted triangles, rolled
    corners and permuted vertices give the descriptor of the same surface, at D = 0."""
    from reeb_addon.core.search.fusion import PAIR_SCALES, channel_distances

    v, t = shapes.figure(4, 0.3, spacing=0.06, seed=3)
    rng = np.random.default_rng(0)
    base = describe(v, t)
    p = rng.permutation(len(v))
    carried = {"faces permuted": describe(v, t[rng.permutation(len(t))]),
               "corners rolled": describe(v, np.roll(t, 1, axis=1)),
               "vertices permuted": describe(v[p], np.argsort(p)[t])}
    for how, other in carried.items():
        distances = channel_distances(base, other)
        assert all(d == pytest.approx(0.0, abs=1e-9) for d in distances.values()), (how, distances)


def test_lattice_crossings_follow_the_area_and_need_no_order():
    """Two triangles of areas 1 and 3: their crossings weigh 1 : 3, lie inside them, number about n;
    the faces permuted and their corners rolled give the same points in the same order."""
    from reeb_addon.core.descriptors.surface_points import lattice_crossings

    v = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [5, 0, 0], [8, 0, 0], [5, 2, 0]], float)
    v = v @ shapes.random_rotation(np.random.default_rng(3)).T          # not along a lattice axis
    t = np.array([[0, 1, 2], [3, 4, 5]])
    n = 40_000
    p, w = lattice_crossings(v, t, n)
    assert 0.5 * n < len(p) < 1.5 * n
    back = p @ shapes.random_rotation(np.random.default_rng(3))
    left = back[:, 0] < 2.5
    assert (w[left].sum() / w.sum()) == pytest.approx(0.25, abs=0.01)
    q = back[left]
    assert (q[:, 0] >= -1e-9).all() and (q[:, 1] >= -1e-9).all() and (q[:, 0] + q[:, 1] / 2 <= 1 + 1e-9).all()
    again = lattice_crossings(v, np.roll(t[::-1], 1, axis=1), n)      # the plane from another corner:
    assert np.allclose(p, again[0], rtol=0, atol=1e-12) and np.allclose(w, again[1], rtol=0, atol=1e-12)


def test_a_triangle_without_area_crosses_nothing():
    """A degenerate triangle (here two corners one vertex, its span along y rounding to a column) adds no
    crossing: SH and D2 are those of the mesh without it, and finite (they were NaN: a property test's find)."""
    from reeb_addon.core.descriptors.extrinsic import extrinsic_channels
    from reeb_addon.core.descriptors.surface_points import lattice_crossings

    v = np.array([[0.0, 0.0, 0.0], [1.0, -2.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, -1.0]])
    t = np.array([[2, 3, 1], [1, 3, 3], [3, 0, 2]])
    p, w = lattice_crossings(v, t, 400)
    assert np.isfinite(p).all() and (w > 0).all()
    with_it, without = extrinsic_channels(v, t), extrinsic_channels(v, t[[0, 2]])
    for a, b in zip(with_it, without):
        assert np.isfinite(a).all() and np.array_equal(a, b)


@pytest.mark.parametrize("scale", [1e-8, 3.7, 1e8])
def test_lattice_crossings_of_a_moved_and_scaled_copy_are_its_crossings_moved_and_scaled(scale):
    """The lattice sits in the mesh's own frame (its mean, a spacing from its area): a copy moved and
    scaled crosses it at the same points, moved and scaled, in the same order."""
    from reeb_addon.core.descriptors.surface_points import lattice_crossings

    v, t = shapes.figure(3, 0.2, spacing=0.08, seed=2)
    shift = np.array([12.5, -3.25, 0.1]) * scale
    p, w = lattice_crossings(v, t, 4096)
    q, u = lattice_crossings(v * scale + shift, t, 4096)
    assert len(p) == len(q)
    assert np.allclose((q - shift) / scale, p, rtol=0, atol=1e-9 * np.abs(v).max())
    assert np.allclose(u, w)


def test_coordinates_rounded_as_obj_writes_them_keep_the_crossings_and_the_proxy():
    """OBJ keeps 6 decimals: the crossings move by the rounding only, and D2's pairs and QEM's triangle
    order hash coarse cells, so a rounded copy keeps almost every point and pair."""
    from reeb_addon.core.descriptors.surface_points import lattice_crossings
    from reeb_addon.core.search.fusion import PAIR_SCALES, channel_distances

    v, t = shapes.figure(3, 0.2, spacing=0.08, seed=2)
    rounded = np.round(v, 6)
    p, q = lattice_crossings(v, t, 8192)[0], lattice_crossings(rounded, t, 8192)[0]
    kept = {tuple(x) for x in np.round(p, 4)} & {tuple(x) for x in np.round(q, 4)}
    assert len(kept) >= 0.98 * len(p)
    d = channel_distances(describe(v, t), describe(rounded, t))
    assert max(d[c] / PAIR_SCALES[c] for c in ("spectrum", "hks", "sh", "d2")) < 0.02


def _cylinder_polygons(n=32):
    """A closed n-gon prism as polygons: (vertices (2n, 3), quads (n, 4), caps [(n,), (n,)])."""
    angle = 2 * np.pi * np.arange(n) / n
    ring = np.stack([np.cos(angle), np.sin(angle)], 1)
    v = np.concatenate([np.c_[ring, -np.ones(n)], np.c_[ring, np.ones(n)]])
    i = np.arange(n)
    quads = np.stack([i, (i + 1) % n, n + (i + 1) % n, n + i], 1)
    return v, quads, [i[::-1], n + i]


def _fan(polygon, start=0):
    p = np.roll(np.asarray(polygon), -start)
    return np.stack([np.full(len(p) - 2, p[0]), p[1:-1], p[2:]], 1)


def _strip(polygon):
    """A zigzag triangulation of a convex polygon (what 'beauty' gives a regular n-gon, roughly)."""
    p, out, lo, hi, left = list(polygon), [], 0, len(polygon) - 1, True
    while hi - lo >= 2:
        out.append([p[lo], p[lo + 1], p[hi]] if left else [p[lo], p[hi - 1], p[hi]])
        lo, hi = (lo + 1, hi) if left else (lo, hi - 1)
        left = not left
    return np.array(out)


def test_one_surface_cut_into_other_triangles_gives_one_descriptor():
    """A 64-vertex cylinder, its quads cut along either diagonal and its 32-gon caps fanned or
    stripped: the same surface, so the extrinsic channels are equal (the same lattice crossings) and
    the fused D on the pair scales is near 0 (the spectrum on a refined proxy); was 0.09."""
    from reeb_addon.core.descriptors.extrinsic import extrinsic_channels
    from reeb_addon.core.search.fusion import fused_dissimilarity

    v, quads, caps = _cylinder_polygons()
    one = np.concatenate([np.concatenate([_fan(q) for q in quads])] + [_fan(c) for c in caps])
    other = np.concatenate([np.concatenate([_fan(q, 1) for q in quads])] + [_strip(c) for c in caps])
    for a, b in zip(extrinsic_channels(v, one), extrinsic_channels(v, other)):
        assert np.allclose(a, b, rtol=0, atol=1e-12)
    assert fused_dissimilarity(describe(v, one), describe(v, other)) < 0.005


def test_a_turn_of_the_axes_gives_one_descriptor():
    """Exporters write Y-up (a 90 degree turn, a signed permutation of the axes): the crossings are the
    same points turned, the proxy is decimated in canonical axes, so the descriptor hardly moves (was
    fused D 0.012-0.020 on the bench's meshes)."""
    from reeb_addon.core.search.fusion import fused_dissimilarity

    v, t = shapes.figure(4, 0.3, seed=1)
    y_up = v @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float).T
    mirrored = v[:, [2, 0, 1]] * [-1, 1, 1]
    base = describe(v, t)
    for other in (y_up, mirrored):
        assert fused_dissimilarity(base, describe(other, t)) < 0.003


def test_near_copies_keep_their_d_however_crowded_the_library():
    """A library of one model's near-copies (rounded like an OBJ, turned like a glTF, its faces listed
    otherwise) and other shapes: the copies come first at D <= 0.02 with local scales too (the floor:
    the k-th neighbour is itself a copy)."""
    from reeb_addon.core.search.fusion import FusedTable

    v, t = shapes.figure(4, 0.3, seed=1)
    rng = np.random.default_rng(0)
    turn = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)
    copies = [describe(np.round(v, 6), t), describe(v @ turn.T, t), describe(v, t[rng.permutation(len(t))]),
              describe(np.round(v @ turn.T, 5), t), describe(v, np.roll(t, 1, axis=1)), describe(v * 3.0, t)]
    others = [describe(*shapes.figure(limbs, 0.3, seed=seed)) for limbs, seed in ((3, 2), (5, 3), (6, 4))]
    table = FusedTable.from_descriptors(copies + others)
    found = table.nearest(describe(v, t), len(copies) + len(others))
    ranked = [int(i) for i, _ in found]
    assert sorted(ranked[:len(copies)]) == list(range(len(copies)))
    assert max(d for _, d in found[:len(copies)]) <= 0.02


def test_near_duplicate_vertices_are_joined_and_their_folded_triangles_dropped():
    v, t = shapes.torus(1.0, 0.35, 40, 20)                      # 800 vertices: no decimation
    t = np.asarray(t, np.int64)
    v = v.copy()
    v[t[0, 1]] = v[t[0, 0]] + 1e-9                               # an edge far under 2^-20 of the box
    pv, pt = surface_proxy(v, t, len(v))                         # at its own size: neither cut nor refined
    assert len(pv) == len(v) - 1 and len(pt) == len(t) - 2      # the two triangles on that edge fold
    assert _closed_euler(pt) == _closed_euler(t) == 0
