"""Mixture distance (Eqs. 4-13) and the minimal enclosing sphere."""

import itertools

import numpy as np
import pytest

import meshes
from reeb_addon import shapes
from reeb_addon.core import minimal_enclosing_sphere, mixture_distance


def _brute_force_sphere(p):
    """Smallest of all spheres through 2-4 points that contain every point."""
    best = (None, np.inf)
    for k in (2, 3, 4):
        for idx in itertools.combinations(range(len(p)), k):
            b = p[list(idx)]
            d = b[1:] - b[0]
            try:
                coef = np.linalg.solve(d @ d.T, 0.5 * np.einsum("ij,ij->i", d, d))
            except np.linalg.LinAlgError:
                continue
            c = b[0] + coef @ d
            r = np.linalg.norm(b[0] - c)
            if r < best[1] and (np.linalg.norm(p - c, axis=1) <= r * (1 + 1e-9)).all():
                best = (c, r)
    return best


@pytest.mark.parametrize("seed", range(8))
def test_enclosing_sphere_is_the_minimal_one(seed):
    p = np.random.default_rng(seed).normal(size=(10, 3)) * [1, 2, 0.5]
    c, r = minimal_enclosing_sphere(p)
    bc, br = _brute_force_sphere(p)
    assert r == pytest.approx(br, rel=1e-9)
    assert np.allclose(c, bc, atol=1e-7)
    assert (np.linalg.norm(p - c, axis=1) <= r * (1 + 1e-9)).all()


@pytest.mark.parametrize("seed", range(6))
def test_enclosing_sphere_of_flat_and_repeated_points(seed):
    """Coplanar, collinear and repeated points reach the solver's degenerate cases."""
    rng = np.random.default_rng(seed)
    planar = np.c_[rng.normal(size=(9, 2)), np.zeros(9)] @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
    square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.5, 0]], float)  # four cocircular
    line = np.outer(rng.normal(size=7), rng.normal(size=3))
    for p in (planar, square, line, np.concatenate([planar, planar[:4]])):
        c, r = minimal_enclosing_sphere(p)
        bc, br = _brute_force_sphere(p)
        assert r == pytest.approx(br, rel=1e-9)
        assert np.allclose(c, bc, atol=1e-7)


def test_enclosing_sphere_of_many_points_touches_them():
    p = np.random.default_rng(1).normal(size=(200_000, 3))
    c, r = minimal_enclosing_sphere(p)
    d = np.linalg.norm(p - c, axis=1)
    assert d.max() == pytest.approx(r, rel=1e-12)
    # Minimal: at least two points on the sphere, and moving c towards any of them grows it.
    on = np.flatnonzero(d > r * (1 - 1e-9))
    assert len(on) >= 2
    for i in on:
        moved = c + 1e-6 * (p[i] - c)
        assert np.linalg.norm(p - moved, axis=1).max() >= r * (1 - 1e-12)


def test_field_shape_range_and_parameters():
    v, t = meshes.genus(1)
    f = mixture_distance(v)
    assert f.values.shape == (len(v),)
    assert f.values.min() == 0.0 and f.values.max() == pytest.approx(1.0)
    assert 0.0 < f.lam < 1.0
    vc = v - f.centroid
    assert np.allclose(f.affine, len(v) * np.linalg.inv(vc.T @ vc))
    # Eq. 8 with the documented scaling of the Euclidean term, then Eq. 13.
    e = np.einsum("ij,ij->i", vc, vc)
    e = 3 * e / e.mean()
    a = np.einsum("ij,jk,ik->i", vc, f.affine, vc)
    d = f.lam * e + (1 - f.lam) * a
    assert np.allclose(f.values, (d - d.min()) / (d.max() - d.min()))
    # λ as in Section 5.
    assert f.lam == pytest.approx(np.max(e / (e + a)))


def test_given_lambda_is_used():
    v, _ = meshes.genus(1)
    assert mixture_distance(v, lam=0.25).lam == 0.25
    with pytest.raises(ValueError, match="lam"):
        mixture_distance(v, lam=1.5)


def test_paper_formula_is_not_scale_invariant_but_ours_is():
    v, _ = meshes.articulated("figure4", 8000)
    ours = [mixture_distance(v * s) for s in (1e-3, 1.0, 1e3)]
    paper = [mixture_distance(v * s, paper=True) for s in (1e-3, 1.0, 1e3)]
    for f in ours[1:]:
        assert f.lam == pytest.approx(ours[0].lam, rel=1e-9)
        assert np.allclose(f.values, ours[0].values, atol=1e-9)
    # The printed λ drifts towards 0 for small and 1 for large objects.
    assert paper[0].lam < paper[1].lam < paper[2].lam
    assert np.abs(paper[0].values - paper[2].values).max() > 1e-2


@pytest.mark.parametrize("scale", [1e-8, 1e8])
def test_extreme_scales_give_the_same_field(scale):
    v, _ = meshes.genus(2)
    assert np.allclose(mixture_distance(v * scale + 3 * scale).values, mixture_distance(v).values, atol=1e-9)


def test_planar_and_collinear_vertices_fall_back():
    rng = np.random.default_rng(0)
    planar = np.c_[rng.normal(size=(50, 2)), np.zeros(50)]
    f = mixture_distance(planar)
    assert f.rank == 2 and np.isfinite(f.values).all()
    line = np.c_[np.linspace(0, 1, 20), np.zeros(20), np.zeros(20)]
    f = mixture_distance(line)
    assert f.rank == 1 and np.isfinite(f.values).all()
    assert f.values.max() == pytest.approx(1.0)


def test_constant_field_is_zero_not_amplified_rounding():
    # Euclidean only on a sphere, and both terms on the cube's corners (isotropic).
    v, _ = shapes.uv_sphere(2.0, 48, 24)
    assert (mixture_distance(v, lam=1.0).values == 0).all()
    cube = np.array(list(itertools.product((-1.0, 1.0), repeat=3))) * 3.0 + 7.0
    assert (mixture_distance(cube).values == 0).all()


@pytest.mark.parametrize(
    "verts,message",
    [
        (np.zeros((0, 3)), "at least 4"),
        (np.zeros((3, 3)), "at least 4"),
        (np.ones((10, 3)), "coincide"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [np.nan, 0, 1]]), "NaN"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [np.inf, 0, 1]]), "infinite"),
        (np.zeros((5, 2)), "shape"),
    ],
)
def test_bad_vertices_raise_value_error(verts, message):
    with pytest.raises(ValueError, match=message):
        mixture_distance(verts)


def test_circumsphere_of_cocircular_points_lies_in_their_plane():
    """Four points on one circle have a singular Gram matrix: the least-squares fallback picks
    the sphere centred in their plane, the smallest through all four."""
    from reeb_addon.core.skeleton.field import _circumsphere

    centre, r2 = _circumsphere([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (1.0, 1.0, 0.0)])
    assert np.allclose(centre, (0.5, 0.5, 0.0)) and r2 == pytest.approx(0.5)
    centre, r2 = _circumsphere([(0.0, 0.0, 0.0), (2.0, 0.0, 0.0), (0.0, 2.0, 0.0), (0.0, 0.0, 2.0)])
    assert np.allclose(centre, (1.0, 1.0, 1.0)) and r2 == pytest.approx(3.0)
