"""Features, invariance, robustness, matching and ranking (Sections 4-5)."""

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import meshes
from reeb_addon import shapes
from reeb_addon.core.descriptors.channels import CHANNEL_SIZES
from reeb_addon.core import (
    DescriptorTable,
    ShapeDescriptor,
    analyse,
    describe,
    dissimilarity,
    dissimilarity_matrix,
    endpoint_correspondence,
    endpoint_features,
    rank,
)
from reeb_addon.core.descriptors.matching import optimal_dissimilarities, paper_dissimilarities


def test_endpoint_features_by_hand():
    v, t = meshes.articulated("figure4", 12_000)
    s = analyse(v, t, channels=False).skeleton
    feats, ends = endpoint_features(s, return_nodes=True)
    import scipy.sparse.csgraph as cg
    dist = cg.dijkstra(s.adjacency(weighted=True), directed=False)
    root_sum = dist[s.root, ends].sum()
    for row, e in zip(feats, ends):
        assert row[0] == pytest.approx(s.area[e] / s.area.sum())
        assert row[1] == pytest.approx(dist[e, ends].sum() / root_sum)
        assert row[2] == pytest.approx(dist[s.root, e] / root_sum)
    assert feats[:, 2].sum() == pytest.approx(1.0)
    assert (np.diff(feats[:, 2]) <= 0).all()  # canonical order


@pytest.mark.parametrize("seed", range(4))
def test_rigid_motion_and_scale_invariance(seed):
    rng = np.random.default_rng(seed)
    v, t = meshes.articulated(meshes.ARTICULATED[seed], 16_000)
    a = analyse(v, t, channels=False)
    w = shapes.random_similarity(v, rng, (1e-3, 1e3))
    b = analyse(w, t, channels=False)
    assert b.skeleton.n_nodes == a.skeleton.n_nodes
    assert np.array_equal(b.skeleton.edges, a.skeleton.edges)
    assert np.array_equal(b.skeleton.vertex_node, a.skeleton.vertex_node)
    assert np.allclose(b.descriptor.features, a.descriptor.features, atol=1e-6, rtol=0)


@pytest.mark.parametrize("scale", [1e-8, 1e8])
def test_extreme_scale_same_skeleton(scale):
    v, t = meshes.genus(2)
    a, b = analyse(v, t, channels=False), analyse(v * scale, t, channels=False)
    assert np.array_equal(a.skeleton.edges, b.skeleton.edges)
    assert np.allclose(a.descriptor.features, b.descriptor.features, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("kind", meshes.ARTICULATED)
def test_noise_keeps_endpoint_count(kind):
    """Section 5.1's model p + σN, σ up to 0.35 mean edge lengths."""
    v, t = meshes.articulated(kind)
    n0 = describe(v, t).n_endpoints
    rng = np.random.default_rng(7)
    for sigma in (0.1, 0.2, 0.35):
        assert abs(describe(shapes.add_noise(v, t, sigma, rng), t).n_endpoints - n0) <= 1


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["figure3", "figure4", "figure6"])
def test_remeshing_keeps_endpoint_count(kind):
    """The same shape polygonised at 25.6k and 6.4k faces (decimation to 1.6k: test_blender_robustness)."""
    fine = meshes.articulated(kind, 25_600)
    coarse = meshes.articulated(kind, 6_400)
    assert abs(describe(*fine).n_endpoints - describe(*coarse).n_endpoints) <= 1


def test_self_dissimilarity_is_zero():
    for kind in meshes.ARTICULATED:
        d = describe(*meshes.articulated(kind, 8000))
        assert dissimilarity(d, d, "paper") == 0.0
        assert dissimilarity(d, d, "optimal") == pytest.approx(0.0, abs=1e-12)


@pytest.fixture(scope="module")
def library():
    """21 meshes of different structure and their descriptors, made once for the module."""
    lib = []
    for limbs in (2, 3, 4, 5, 6):
        for pose in (0.0, 0.7):
            lib.append(shapes.figure(limbs, pose, spacing=0.08, seed=limbs))
    for g in (1, 2, 3):
        lib.append(meshes.genus(g))
    for fingers in (3, 4, 5):
        lib.append(shapes.hand(fingers, 0.3, spacing=0.05))
    lib.append(shapes.tube([[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0.5]], 0.15, spacing=0.05))
    lib.append(shapes.tube([[0, 0, 0], [1, 0.2, 0], [2, 0, 0]], 0.2, spacing=0.05))
    lib.append(meshes.genus(0))
    lib.append(shapes.uv_sphere(1.0, 32, 16, squash=(2.0, 1.0, 0.5)))
    lib.append(shapes.figure(4, 0.3, spacing=0.08, limb_length=1.6))
    return lib, [describe(v, t) for v, t in lib]


@pytest.mark.slow
@pytest.mark.parametrize("method", ["paper", "optimal"])
def test_transformed_copy_ranks_first(method, library):
    lib, descs = library
    assert len(descs) >= 21
    rng = np.random.default_rng(11)
    for target in (1, 6, 11, 14):
        v, t = lib[target]
        query = describe(shapes.random_similarity(v, rng, (1e-2, 1e2)), t)
        ranked = rank(query, descs, method=method, top_k=5)
        assert ranked[0].position == target


def test_optimal_is_symmetric_metric_and_matches_assignment():
    rng = np.random.default_rng(0)
    sets = [rng.random((n, 3)) for n in (0, 1, 2, 3, 5, 8, 9)]
    for a in sets:
        for b in sets:
            dab, dba = dissimilarity(a, b, "optimal"), dissimilarity(b, a, "optimal")
            assert dab == pytest.approx(dba)
            for c in sets:
                assert dissimilarity(a, c, "optimal") <= dab + dissimilarity(b, c, "optimal") + 1e-12
    # The enumerated batch form equals the Hungarian algorithm.
    q = rng.random((4, 3))
    stack = rng.random((50, 5, 3))
    batch = optimal_dissimilarities(q, stack)
    for k in range(50):
        phi = np.linalg.norm(q[:, None] - stack[k][None], axis=2)
        gain = phi - np.linalg.norm(q, axis=1)[:, None] - np.linalg.norm(stack[k], axis=1)[None]
        r, c = linear_sum_assignment(gain)
        want = np.linalg.norm(q, axis=1).sum() + np.linalg.norm(stack[k], axis=1).sum() + gain[r, c].sum()
        assert batch[k] == pytest.approx(want)


def test_paper_method_is_algorithm_2():
    rng = np.random.default_rng(2)
    q, s = rng.random((4, 3)), rng.random((30, 6, 3))
    batch = paper_dissimilarities(q, s)
    for k in range(30):
        pairs = endpoint_correspondence(q, s[k], "paper")
        free = list(range(6))
        total = 0.0
        for i in range(4):
            d = [np.linalg.norm(q[i] - s[k][j]) for j in free]
            j = free.pop(int(np.argmin(d)))
            assert tuple(pairs[i]) == (i, j)
            total += min(d)
        assert batch[k] == pytest.approx(total)


def test_dissimilarity_matrix_and_unknown_method():
    descs = [describe(*meshes.articulated(k, 6000)) for k in meshes.ARTICULATED]
    for method in ("paper", "optimal"):
        m = dissimilarity_matrix(descs, method)
        assert m.shape == (4, 4)
        assert np.allclose(np.diag(m), 0.0)
        for i in range(4):
            for j in range(4):
                assert m[i, j] == pytest.approx(dissimilarity(descs[i], descs[j], method))
    with pytest.raises(ValueError, match="unknown method"):
        dissimilarity(descs[0], descs[1], "fast")


def test_rank_indexing_and_fallback():
    rng = np.random.default_rng(5)
    feats = [rng.random((n, 3)) for n in (2, 3, 3, 4, 9, 10, 12)]
    query = feats[1] + 1e-3
    # Only counts 1..5 pass the index (tolerance 2); asking for 6 falls back to the rest.
    r = rank(query, feats, "paper", top_k=6, index_tolerance=2)
    assert [p for p, _, _ in r[:4]] == sorted([0, 1, 2, 3], key=lambda p: dissimilarity(query, feats[p]))
    assert {p for p, _, _ in r[4:]} <= {4, 5, 6} and len(r) == 6
    # Rows that passed the index are tier 0, the fallback tier 1: the list is sorted by (tier, D).
    assert [x.tier for x in r] == [0, 0, 0, 0, 1, 1]
    assert [(x.tier, x.dissimilarity) for x in r] == sorted((x.tier, x.dissimilarity) for x in r)
    assert r[0][0] == 1
    full = rank(query, feats, "paper", top_k=10, index_tolerance=None)
    assert len(full) == 7 and full[0][0] == 1
    table = DescriptorTable(feats)
    assert rank(query, table, "paper", top_k=3) == rank(query, feats, "paper", top_k=3)
    packed = DescriptorTable.from_packed([len(f) for f in feats], np.concatenate(feats))
    assert np.allclose(packed.dissimilarities(query), table.dissimilarities(query))
    assert rank(query, [], top_k=3) == []


def test_rank_refuses_mixed_parameters():
    v, t = meshes.articulated("figure3", 6000)
    a, b = describe(v, t), describe(v, t, resolution=16)
    with pytest.raises(ValueError, match="different parameters"):
        rank(a, [a, b])
    with pytest.raises(ValueError, match="differ"):
        rank(b, [a])


def test_descriptor_round_trips():
    d = describe(*meshes.articulated("hand", 8000), lam=0.4)
    j = json.loads(json.dumps(d.to_dict()))
    assert ShapeDescriptor.from_dict(j) == d
    blob = d.to_bytes()
    width, *sizes = CHANNEL_SIZES
    n_sh = sizes[1]
    n_profiles = len(d.channels.profiles)          # the intrinsic skeleton's endpoints, a count of their own
    assert len(blob) == 40 + 24 * d.n_endpoints + 2 * len(CHANNEL_SIZES) + 4 + 8 * (width * n_profiles + sum(sizes))
    e = ShapeDescriptor.from_bytes(blob)
    assert np.array_equal(e.channels.profiles, d.channels.profiles)
    assert np.array_equal(e.channels.spectrum, d.channels.spectrum, equal_nan=True)
    assert e == d and np.array_equal(e.features, d.features) and e.lam == 0.4 and not e.lam_auto
    for bad in (blob[:-1], b"XXXX" + blob[4:], blob[:10], blob + b"\0" * 24):
        with pytest.raises(ValueError):
            ShapeDescriptor.from_bytes(bad)
    broken = dict(j, features=[[float("nan"), 0, 0]])
    with pytest.raises(ValueError):
        ShapeDescriptor.from_dict(broken)
    with pytest.raises(ValueError):
        ShapeDescriptor.from_dict({"format": "something else"})
    for bad_channels in (dict(j["channels"], spectrum=[1.0]), dict(j["channels"], sh=[-1.0] * n_sh)):
        with pytest.raises(ValueError):
            ShapeDescriptor.from_dict(dict(j, channels=bad_channels))


def test_version_1_descriptors_are_still_read():
    """What the previous release wrote (no channels) reads back as a descriptor without channels."""
    d = replace(describe(*meshes.articulated("hand", 8000)), channels=None)
    v1_blob = bytearray(d.to_bytes())
    v1_blob[4] = 1
    assert ShapeDescriptor.from_bytes(bytes(v1_blob)) == d
    v1_json = {k: v for k, v in d.to_dict().items() if k != "channels"}
    v1_json["version"] = 1
    back = ShapeDescriptor.from_dict(v1_json)
    assert back == d and back.channels is None


def test_optimal_branch_and_bound_is_exact():
    rng = np.random.default_rng(9)
    feats = [rng.random((n, 3)) for n in rng.integers(0, 11, 3000)]
    table = DescriptorTable(feats)
    for nq in (0, 3, 7, 10):
        q = rng.random((nq, 3))
        full = table.dissimilarities(q, "optimal")
        want = np.argsort(full, kind="stable")[:10]
        got = table.nearest(q, "optimal", 10)
        assert np.allclose([d for _, d in got], full[want])
        assert [p for p, _ in got] == sorted(want.tolist(), key=lambda p: (full[p], p))


def test_paper_mode_gives_shapes_without_endpoints_a_place():
    """Eq. 15 over an empty correspondence would give D = 0 against everything (a torus, say)."""
    rng = np.random.default_rng(2)
    none = np.zeros((0, 3))
    some = [rng.random((n, 3)) for n in (1, 2, 3)]
    assert dissimilarity(none, none, "paper") == 0.0
    for f in some:
        expected = np.linalg.norm(f, axis=1).sum()
        assert dissimilarity(none, f, "paper") == pytest.approx(expected)
        assert dissimilarity(f, none, "paper") == pytest.approx(expected)
        assert dissimilarity(none, f, "paper") == pytest.approx(dissimilarity(none, f, "optimal"))
    # Ranked by the paper: the shape without endpoints finds its kind first, then the nearest others.
    library = [some[2], none, some[0], none + 0, some[1]]
    ranked = rank(none, library, method="paper", top_k=5)
    assert {r.position for r in ranked[:2]} == {1, 3} and all(r.dissimilarity == 0 for r in ranked[:2])
    assert all(r.dissimilarity > 0 for r in ranked[2:])


def test_rank_is_fused_by_default_on_what_analyse_and_describe_make():
    v, t = meshes.articulated("figure3", 6000)
    w, u = meshes.articulated("hand", 6000)
    query = analyse(v, t).descriptor
    library = [describe(w, u), describe(v, t)]
    ranked = rank(query, library, top_k=2)
    assert [r.position for r in ranked] == [1, 0] and all(r.tier == 0 for r in ranked)
    assert ranked == rank(query, library, "fused", top_k=2)
    assert ranked[1].dissimilarity == pytest.approx(dissimilarity(query, library[0], "fused"))


def test_rank_without_channels_says_what_to_do():
    v, t = meshes.articulated("figure3", 6000)
    bare = analyse(v, t, channels=False).descriptor
    with pytest.raises(ValueError, match=r"channels=False.*method=\"paper\""):
        rank(bare, [describe(v, t)])
    with pytest.raises(ValueError, match=r"library descriptors with channels.*method=\"paper\""):
        rank(describe(v, t), [bare])
    assert rank(bare, [bare], "paper")[0].dissimilarity == 0.0


def test_index_tolerance_has_one_spelling_of_auto_and_none():
    from reeb_addon.core.parameters import (AUTO_TOLERANCE, DEFAULT_INDEX_TOLERANCE, NO_INDEX,
                                            check_index_tolerance, index_tolerance_for)

    assert [check_index_tolerance(x) for x in (None, "none", "-1", -1, "auto", 0, "3")] == \
        [NO_INDEX, NO_INDEX, NO_INDEX, NO_INDEX, AUTO_TOLERANCE, 0, 3]
    for bad in (-2, 1.5, "many", 10_001):
        with pytest.raises(ValueError, match="endpoint tolerance"):
            check_index_tolerance(bad)
    assert index_tolerance_for(AUTO_TOLERANCE, "paper") == DEFAULT_INDEX_TOLERANCE
    assert index_tolerance_for(AUTO_TOLERANCE, "fused") is NO_INDEX
    assert index_tolerance_for(4, "fused") == 4
