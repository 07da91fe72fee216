"""The paths channel's intrinsic field (biharmonic distance on the spectrum's proxy) and its skeleton:
the formula, the centre, and what it is for: a bent limb keeps its endpoint and its profile."""

import os
import sys

import numpy as np
import pytest

from reeb_addon import shapes
from reeb_addon.core import analyse, describe
from reeb_addon.core.descriptors.intrinsic_field import intrinsic_field, intrinsic_profiles, intrinsic_skeleton
from reeb_addon.core.descriptors.path_profiles import PROFILE_SIZE, path_profiles, profile_distances
from reeb_addon.core.descriptors import intrinsic_field as field_module
from reeb_addon.core.descriptors.spectrum import Eigenpairs, laplace_eigenpairs

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "bench"))
import real_poses  # noqa: E402  (the bench's re-posing along a mesh's own skeleton)


def _profile_distance(a, b) -> float:
    return float(profile_distances(a, b[None], 0, [0])[0])


def _paper_profiles(a) -> np.ndarray:
    """The same profiles on the paper's skeleton; its field's range stands for the enclosing sphere's radius."""
    return path_profiles(a.skeleton, a.endpoint_nodes, a.field.radius / np.sqrt(a.skeleton.area.sum()))


def test_the_field_is_the_biharmonic_distance_from_the_vertex_of_least_mean_squared_distance():
    v, t = shapes.figure(3, 0.3, spacing=0.09)
    pairs = laplace_eigenpairs(v, t, proxy_vertices=1500)
    assert len(pairs.vertices) < 2500           # small enough for the full pair matrix below
    values, centres, top = intrinsic_field(pairs)
    lam, phi = pairs.values[pairs.n_parts:], pairs.vectors[:, pairs.n_parts:]
    e = phi / lam                                                  # d_B(x, y) = |e(x) - e(y)|
    sq = (e ** 2).sum(axis=1)
    d2 = sq[:, None] + sq[None, :] - 2 * e @ e.T                   # (p, p) squared biharmonic distances
    mean_sq = d2 @ pairs.mass
    assert len(centres) == 1 and centres[0] == np.argmin(mean_sq)
    direct = np.sqrt(np.maximum(d2[centres[0]], 0))
    assert top == pytest.approx(direct.max(), rel=1e-6)
    assert np.allclose(values, direct / direct.max(), atol=1e-6)
    assert values[centres[0]] == 0 and values.max() == pytest.approx(1.0) and values.min() >= 0


def _two_wells(tilt):
    """Eigenpairs of a made-up embedding e(x) = (x² + tilt·x, 0.3 x), x in [-1, 1]: its squared distance
    to the mean has two near-equal minima far apart (x ≈ ±0.58), the lower one chosen by the tilt's sign."""
    x = np.linspace(-1.0, 1.0, 201)
    return Eigenpairs(np.ones(2), np.stack([x ** 2 + tilt * x, 0.3 * x], 1), np.full(len(x), 1 / len(x)), 0,
                      np.c_[x, np.zeros((len(x), 2))], np.zeros((0, 3), np.int64))


def test_from_the_mean_the_field_moves_as_little_as_the_surface_where_its_least_value_jumps(monkeypatch):
    """Near-equal minima far apart (the real dino's and bear's bodies): a tiny change of the geometry
    moves the vertex of least value across the body; measured from the mean (``CENTRE_TEMPERATURE`` inf,
    the centre bench/storage_invariance.py --centre mean measures) the field and its top do not move, from
    that vertex (the default, 0) the field moves by a third of its range."""
    monkeypatch.setattr(field_module, "CENTRE_TEMPERATURE", np.inf)
    (a, ca, ta), (b, cb, tb) = intrinsic_field(_two_wells(1e-4)), intrinsic_field(_two_wells(-1e-4))
    x = _two_wells(0).vertices[:, 0]
    assert x[ca[0]] * x[cb[0]] < 0 and min(abs(x[ca[0]]), abs(x[cb[0]])) > 0.5   # the least value jumps across
    assert np.abs(a - b).max() < 1e-3 and abs(ta - tb) < 1e-3 * ta
    e = _two_wells(1e-4).vectors
    from_one, from_other = (np.linalg.norm(e - e[c[0]], axis=1) for c in (ca, cb))
    assert np.abs(from_one / from_one.max() - from_other / from_other.max()).max() > 0.3


def test_from_the_valley_the_field_is_zero_on_it_and_does_not_jump_where_the_least_value_does(monkeypatch):
    """The two wells again, measured from the valley S = {E <= E_min + δ (Ē − E_min)} (``VALLEY_DEPTH``,
    bench/storage_invariance.py --centre valley:δ): S holds both wells whichever is lower, the field is 0 on
    S and the biharmonic distance to S elsewhere, and the tilt that moves the vertex across leaves it."""
    monkeypatch.setattr(field_module, "VALLEY_DEPTH", 0.7)
    (a, ca, ta), (b, cb, tb) = intrinsic_field(_two_wells(1e-4)), intrinsic_field(_two_wells(-1e-4))
    weights, e, _ = field_module.centre_weights(_two_wells(1e-4))
    valley = weights > 0
    x = _two_wells(0).vertices[:, 0]
    assert x[valley].min() < -0.5 and x[valley].max() > 0.5 and not valley[np.abs(x) < 0.1].any()
    assert np.all(a[valley] == 0) and np.all(a[~valley] > 0) and a.max() == pytest.approx(1.0)
    nearest = np.sqrt(((e[:, None, :] - e[None, valley, :]) ** 2).sum(axis=2)).min(axis=1)
    assert np.allclose(a, nearest / nearest.max(), atol=1e-12)
    assert x[ca[0]] * x[cb[0]] < 0                                   # its deepest vertex still jumps across
    assert np.abs(a - b).max() < 1e-3 and abs(ta - tb) < 1e-3 * ta


def test_a_valley_only_its_least_vertex_deep_is_the_vertex(monkeypatch):
    v, t = shapes.figure(3, 0.3, spacing=0.09)
    pairs = laplace_eigenpairs(v, t, proxy_vertices=1500)
    at_vertex = intrinsic_field(pairs)
    monkeypatch.setattr(field_module, "VALLEY_DEPTH", 1e-12)
    assert field_module.centre_weights(pairs)[0].astype(bool).sum() == 1
    in_valley = intrinsic_field(pairs)
    assert np.allclose(in_valley[0], at_vertex[0], atol=1e-12) and in_valley[1][0] == at_vertex[1][0]


def test_profiles_from_the_fields_own_centres_are_its_profiles_and_from_another_vertex_differ():
    """The bench's several roots (bench/multi_root.py) build on this: from the default's centres the
    helper gives the descriptor's profiles to the byte; from a far vertex, other profiles."""
    from reeb_addon.core import DEFAULT_PRUNE_THRESHOLD as prune, DEFAULT_RESOLUTION as bands
    from reeb_addon.core.descriptors.intrinsic_field import profiles_from_centres

    v, t = shapes.figure(3, 0.3, spacing=0.09)
    pairs = laplace_eigenpairs(v, t, proxy_vertices=1500)
    values, centres, _ = intrinsic_field(pairs)
    today = intrinsic_profiles(pairs, bands, prune)
    assert profiles_from_centres(pairs, centres, bands, prune).tobytes() == today.tobytes()
    far = profiles_from_centres(pairs, np.array([np.argmax(values)]), bands, prune)
    assert _profile_distance(far, today) > 0.1


def test_each_loose_part_gets_its_own_centre():
    a, ta = shapes.figure(4, 0.0, spacing=0.08)
    b = a + np.array([10.0, 0, 0])
    v, t = np.concatenate([a, b]), np.concatenate([ta, ta + len(a)])
    pairs = laplace_eigenpairs(v, t)
    values, centres, _ = intrinsic_field(pairs)
    assert pairs.n_parts == 2 and len(centres) == 2
    assert np.allclose(values[centres], 0)
    assert (pairs.vertices[centres, 0] < pairs.vertices[:, 0].mean()).sum() == 1     # one in each part


@pytest.mark.slow
@pytest.mark.parametrize("limbs", [4, 6])
def test_bent_limbs_keep_the_paths_endpoints_and_profiles_where_the_papers_field_does_not(limbs):
    """The same character bent along its own skeleton (bench/real_poses.py's re-posing: the same
    triangles, each limb turned up to 60 degrees about its junction), moved and scaled: the intrinsic
    skeleton keeps its endpoint count, and its path profiles move by at most 20 % of their size; on the
    paper's field the endpoint count changes and the same profiles move, on average, 1.5 times as far."""
    v, t = shapes.figure(limbs, 0.0, spacing=0.05)
    straight = analyse(v, t, channels=True)
    reference, paper_reference = straight.descriptor.channels.profiles, _paper_profiles(straight)
    size = np.linalg.norm(reference, axis=1).sum()
    paper_size = np.linalg.norm(paper_reference, axis=1).sum()
    limb_list = real_poses.limbs(straight.skeleton, straight.endpoint_nodes)
    rng = np.random.default_rng(5)
    moves, paper_counts, paper_moves = [], [], []
    for _ in range(4):
        bent = shapes.random_similarity(real_poses.repose(v, straight.skeleton, limb_list, rng), rng, (0.1, 10))
        a = analyse(bent, t, channels=True)
        profiles = a.descriptor.channels.profiles
        assert len(profiles) == len(reference) == limbs + 1            # every limb and the head
        moves.append(_profile_distance(reference, profiles) / size)
        paper_counts.append(len(a.endpoint_nodes))
        paper_moves.append(_profile_distance(paper_reference, _paper_profiles(a)) / paper_size)
    assert max(moves) <= 0.2
    assert set(paper_counts) != {len(straight.endpoint_nodes)}
    assert np.mean(paper_moves) > 1.5 * np.mean(moves)


def test_the_paths_channel_is_invariant_to_rotation_translation_and_scale():
    v, t = shapes.figure(4, 0.5, spacing=0.05)
    rng = np.random.default_rng(3)
    a = describe(v, t).channels.profiles
    for _ in range(2):
        b = describe(shapes.random_similarity(v, rng, (1e-3, 1e3)), t).channels.profiles
        assert len(b) == len(a) and _profile_distance(a, b) <= 0.05 * np.linalg.norm(a, axis=1).sum()


def test_no_eigenpairs_no_paths():
    assert intrinsic_skeleton(None, 22, 0.01) is None
    assert intrinsic_profiles(None, 22, 0.01).shape == (0, PROFILE_SIZE)


def test_the_drop_to_the_root_is_half_the_lowest_band(monkeypatch):
    """From the mean (off the surface) the field's least value is above 0; the root's level is the lower
    level of the lowest band it joins, so the profiles' samples are spread over the path, not over its last
    edge to a root at 0 (at the default centre, a vertex, that level is 0 as before)."""
    from reeb_addon.core.descriptors.path_profiles import node_levels

    v, t = shapes.figure(3, 0.3, spacing=0.09)
    pairs = laplace_eigenpairs(v, t)
    at_vertex = intrinsic_skeleton(pairs, 22, 0.01).skeleton
    assert node_levels(at_vertex)[at_vertex.root] == 0
    monkeypatch.setattr(field_module, "CENTRE_TEMPERATURE", np.inf)
    found = intrinsic_skeleton(pairs, 22, 0.01)
    sk, level = found.skeleton, node_levels(found.skeleton)
    joined = sk.edges[(sk.edges == sk.root).any(axis=1)].ravel()
    joined = joined[joined != sk.root]
    band = int(sk.band[joined].min())
    assert found.values.min() > 0 and level[sk.root] == sk.levels[band] > 0
    assert level[joined].min() - level[sk.root] == pytest.approx(0.5 * (sk.levels[band + 1] - sk.levels[band]))
