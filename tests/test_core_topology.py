"""Skeleton topology: genus, long edges, hidden handles, messy meshes (Algorithm 1)."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

import meshes
from reeb_addon import shapes
from reeb_addon.core import NODE_ROOT, analyse, mixture_distance, prune, reeb_skeleton


@pytest.mark.parametrize("g", [0, 1, 2, 3])
def test_cycle_rank_equals_genus(g):
    v, t = meshes.genus(g)
    a = analyse(v, t, resolution=22)
    assert a.raw_skeleton.n_loops == g
    assert a.skeleton.n_loops == g
    assert a.skeleton.n_components == 1


def test_sphere_from_implicit_surface_is_a_tree():
    v, t = shapes.genus_surface(0, spacing=0.06)
    assert analyse(v, t).skeleton.n_loops == 0


def test_handle_inside_one_band_is_found():
    v, t = meshes.hidden_handle()
    plain = reeb_skeleton(v, t, mixture_distance(v), 22, refine_loops=False)
    # The mesh is the hard case: equal bands really lose the small handle ...
    assert plain.n_loops == 1
    refined = reeb_skeleton(v, t, mixture_distance(v), 22)
    # ... and the refinement finds it.
    assert refined.n_loops == 2
    assert refined.refinements >= 1
    assert len(refined.levels) > 23


def _naive_loops(v, t, f, r=22):
    """The naive reading of Algorithm 1: components of the vertices of each band."""
    band = np.minimum((f * r).astype(int), r - 1)
    m = len(v)
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    same = band[e[:, 0]] == band[e[:, 1]]
    g = sp.coo_matrix((np.ones(same.sum()), (e[same, 0], e[same, 1])), shape=(m, m))
    n, lab = connected_components(g, directed=False)
    up = e[band[e[:, 0]] + 1 == band[e[:, 1]]]
    pairs = np.unique(np.stack([lab[up[:, 0]], lab[up[:, 1]]], 1), axis=0)
    gg = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return len(pairs) - n + connected_components(gg, directed=False)[0]


@pytest.mark.parametrize("nu,nv", [(2500, 4), (1000, 10), (400, 25), (1666, 6), (6, 1666), (10, 1000)])
def test_coarse_torus_edges_spanning_bands(nu, nv):
    v, t = shapes.torus(1.0, 0.35, nu, nv)
    v = v @ shapes.random_rotation(np.random.default_rng(nu)).T
    f = mixture_distance(v)
    s = reeb_skeleton(v, t, f, 22)
    assert s.n_loops == 1
    # Every band component of the surface is a node: the top and bottom of the
    # tube give two per band except at the inner and outer rims.
    assert s.n_nodes >= 2 * 20


def test_naive_slicing_fails_on_coarse_torus():
    # Guards the test above: on these meshes band-restricted vertex sets are wrong.
    v, t = shapes.torus(1.0, 0.35, 2500, 4)
    assert _naive_loops(v, t, mixture_distance(v).values) != 1


def test_loose_parts_join_the_root_once_each():
    parts = [meshes.genus(1), shapes.uv_sphere(0.3, 24, 12), meshes.genus(0)]
    offsets = [(0, 0, 0), (3, 0, 0), (0, 4, 0)]
    v = np.concatenate([p[0] + o for p, o in zip(parts, offsets)])
    base = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    t = np.concatenate([p[1] + b for p, b in zip(parts, base)])
    a = analyse(v, t, prune_threshold=0.0)
    s = a.raw_skeleton
    assert s.meta["parts"] == 3
    assert s.degree[s.root] == 3
    assert s.n_components == 1
    assert s.n_loops == 1
    assert np.isfinite(a.descriptor.features).all()


def test_open_boundary_nonmanifold_duplicates_degenerate_and_unused():
    v, t = shapes.torus(1.0, 0.35, 60, 30)
    keep = v[:, 2] > -0.2                       # cut the torus open
    t = t[keep[t].all(axis=1)]
    fin = np.array([[0, 1, len(v)]])            # an edge shared by three triangles
    dup = v[:3] + 0.0                           # duplicated vertices with their own triangle
    degenerate = np.array([[5, 5, 6], [7, 8, 7]])
    stray = np.array([[40.0, 40.0, 40.0]])      # a vertex no triangle uses, far away
    v2 = np.concatenate([v, [[1.0, 0.1, 0.5]], dup, stray])
    t2 = np.concatenate([t, fin, [[len(v) + 1, len(v) + 2, len(v) + 3]], degenerate])
    a = analyse(v2, t2)
    s = a.skeleton
    assert s.vertex_node[-1] == -1
    used = np.unique(t2)
    assert (s.vertex_node[used] >= 0).all()
    assert np.isfinite(a.descriptor.features).all()
    assert s.n_components == 1
    # The stray vertex did not stretch the field: the shape's values span [0, 1].
    assert a.field.values[used].max() == pytest.approx(1.0)
    assert np.isclose(s.area.sum(), a.raw_skeleton.area.sum())


def test_skeleton_arrays_are_consistent():
    v, t = meshes.articulated("figure4", 12_000)
    a = analyse(v, t)
    for s in (a.raw_skeleton, a.skeleton):
        assert s.positions.shape == (s.n_nodes, 3)
        assert (s.edges[:, 0] < s.edges[:, 1]).all()
        assert len(np.unique(s.edges, axis=0)) == len(s.edges)
        assert s.kind[s.root] == NODE_ROOT
        assert np.allclose(s.positions[s.root], a.field.centroid)
        assert s.vertex_node.shape == (len(v),)
        assert s.vertex_node.max() < s.n_nodes
        # Areas are the mesh's area, shared out.
        d1, d2 = v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]
        assert s.area.sum() == pytest.approx(0.5 * np.linalg.norm(np.cross(d1, d2), axis=1).sum())


def test_pruning_keeps_loops_root_and_something():
    v, t = meshes.genus(2)
    raw = analyse(v, t, prune_threshold=0.0).raw_skeleton
    for thr in (0.01, 0.2, 0.9, 1.0):
        p = prune(raw, thr)
        assert p.n_loops == raw.n_loops
        assert p.n_nodes >= 2
        assert p.kind[p.root] == NODE_ROOT
        assert p.area.sum() == pytest.approx(raw.area.sum())
    sphere = analyse(*meshes.genus(0), prune_threshold=0.0).raw_skeleton
    assert prune(sphere, 1.0).n_nodes >= 2


def test_pruning_removes_noise_branches_only():
    v, t = meshes.articulated("figure4", 20_000)
    clean = analyse(v, t).descriptor.n_endpoints
    noisy = shapes.add_noise(v, t, 0.3, np.random.default_rng(3))
    a = analyse(noisy, t)
    assert len(a.raw_skeleton.endpoints) > len(a.skeleton.endpoints)
    assert abs(a.descriptor.n_endpoints - clean) <= 1


def test_paper_mode_reproduces_the_printed_method():
    v, t = meshes.hidden_handle()
    a = analyse(v, t, paper=True)
    assert a.descriptor.paper and not a.descriptor.refine_loops
    assert a.raw_skeleton.refinements == 0 and len(a.raw_skeleton.levels) == 23
    assert a.skeleton.n_loops == 1  # equal bands lose the handle, as the paper's slicing would
    # The printed field: raw squared distance, λ from Section 5 on it.
    vc = v - a.field.centroid
    e = np.einsum("ij,ij->i", vc, vc)
    q = np.einsum("ij,jk,ik->i", vc, a.field.affine, vc)
    assert a.field.lam == pytest.approx(np.max(e / (e + q)))


@pytest.mark.parametrize("public_api", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_band_components_are_those_of_same_band_edges_whatever_the_orientation(seed, public_api, monkeypatch):
    """On a mesh where no edge skips a band, a band's components are the components of its
    same-band mesh edges; flipping random triangles (inconsistent orientation) changes nothing."""
    if public_api:
        from reeb_addon.core.mesh import kernels

        monkeypatch.setattr(kernels, "_connected_components_undirected", None)
    rng = np.random.default_rng(seed)
    v, t = shapes.genus_surface(2, spacing=0.05)
    flip = rng.random(len(t)) < 0.5
    t = t.copy()
    t[flip] = t[flip][:, ::-1]
    fld = mixture_distance(v)
    s = reeb_skeleton(v, t, fld, resolution=8, refine_loops=False)
    band = np.minimum((fld.values * 8).astype(int), 7)
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    assert (np.abs(band[edges[:, 0]] - band[edges[:, 1]]) <= 1).all(), "test mesh must not skip bands"
    same = band[edges[:, 0]] == band[edges[:, 1]]
    g = sp.coo_matrix((np.ones(same.sum()), (edges[same, 0], edges[same, 1])), shape=(len(v),) * 2)
    n_ref, ref = connected_components(g, directed=False)
    assert len(np.unique(s.vertex_node)) == n_ref
    assert len(np.unique(np.stack([s.vertex_node, ref], 1), axis=0)) == n_ref


def test_component_sums_match_a_direct_count():
    """Vertex counts, areas and positions of the band components against plain numpy on the labels."""
    v, t = shapes.genus_surface(2, spacing=0.05)                # no edge skips a band at R = 8: no pieces
    stray = np.array([[9.0, 9.0, 9.0]])
    v2 = np.concatenate([v, stray])
    s = reeb_skeleton(v2, t, mixture_distance(v).evaluate(v2), resolution=8, refine_loops=False)
    lab = s.vertex_node
    assert lab[-1] == -1
    band_nodes = np.flatnonzero(s.kind == 0)
    counts = np.bincount(lab[lab >= 0], minlength=s.n_nodes)
    assert (counts[band_nodes] > 0).all()                       # fine mesh: every component holds vertices
    mean = np.stack([np.bincount(lab[lab >= 0], weights=v2[lab >= 0, i], minlength=s.n_nodes)
                     for i in range(3)], 1)[band_nodes] / counts[band_nodes, None]
    assert np.allclose(s.positions[band_nodes], mean, rtol=0, atol=1e-12)
    tri_area = 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)
    assert s.area.sum() == pytest.approx(tri_area.sum(), rel=1e-12)
