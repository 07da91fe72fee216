"""The tuned kernels (:mod:`reeb_addon.core.mesh.kernels`) and the second core (:mod:`.threads`,
:mod:`.mesh_build`): each gives the plain numpy/scipy result, on every path, with one thread or two."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from reeb_addon import shapes
from reeb_addon.core import analyse
from reeb_addon.core.mesh import kernels, threads
from reeb_addon.core.skeleton import mesh_arrays, mesh_build


@pytest.mark.parametrize("seed", range(4))
def test_weak_components_match_scipy_on_both_paths(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    n = 500
    e = rng.integers(0, 400)  # sparse enough to leave many components and isolated nodes
    rows, cols = rng.integers(0, n, e).astype(np.int32), rng.integers(0, n, e).astype(np.int32)
    g = sp.csr_matrix((np.ones(e), (rows, cols)), shape=(n, n))
    want_count, want = connected_components(g, directed=False)

    def same_partition(labels):
        pairs = np.unique(np.stack([labels, want], 1), axis=0)
        return len(pairs) == want_count == len(np.unique(labels))

    count, labels = kernels.weak_components(n, rows, cols)
    assert count == want_count and labels.dtype == np.int32 and same_partition(labels)
    # The public-API path (used when scipy's private traversal is not importable).
    monkeypatch.setattr(kernels, "_connected_components_undirected", None)
    count, labels = kernels.weak_components(n, rows, cols)
    assert count == want_count and same_partition(labels)


def test_weak_components_with_returns_on_a_triangle_soup():
    """Triangle cycles plus two-way edges reach symmetrically: one CSR gives the components."""
    rng = np.random.default_rng(7)
    n = 300
    tri = rng.integers(0, n, (120, 3)).astype(np.int32)
    pairs = rng.integers(0, n, (40, 2)).astype(np.int32)
    rows = np.concatenate([tri[:, 0], tri[:, 1], tri[:, 2], pairs[:, 0], pairs[:, 1]])
    cols = np.concatenate([tri[:, 1], tri[:, 2], tri[:, 0], pairs[:, 1], pairs[:, 0]])
    want_count, want = connected_components(
        sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)), directed=False)
    count, labels = kernels.weak_components(n, rows, cols, returns=True)
    assert count == want_count
    assert len(np.unique(np.stack([labels, want], 1), axis=0)) == want_count


def test_triangle_order_changes_nothing_but_speed():
    """A large mesh with its triangles shuffled is put in local order inside (the skeleton has no
    per-triangle output); the skeleton equals that of the ordered mesh."""
    v, t = shapes.torus(1.0, 0.35, 400, 400)
    assert len(t) >= kernels._LOCAL_MIN_TRIANGLES
    shuffled = t[np.random.default_rng(3).permutation(len(t))]
    same, order = kernels.in_local_order(t)
    assert same is t and order is None                          # already local: left alone
    local, order = kernels.in_local_order(shuffled)
    assert np.array_equal(local, shuffled[order])
    assert (np.diff(local[:, 0] >> kernels._LOCAL_BLOCK_BITS) >= 0).all()
    rows = lambda x: x[np.lexsort(x.T[::-1])]
    assert np.array_equal(rows(local), rows(shuffled))         # the same triangles, corners untouched
    a, b = analyse(v, t, channels=False), analyse(v, shuffled, channels=False)
    for x, y in ((a.raw_skeleton, b.raw_skeleton), (a.skeleton, b.skeleton)):
        assert np.array_equal(x.edges, y.edges)
        assert np.array_equal(x.vertex_node, y.vertex_node)
        assert np.allclose(x.positions, y.positions, rtol=0, atol=1e-12)
        assert np.allclose(x.area, y.area, rtol=1e-12)
    assert np.allclose(a.descriptor.features, b.descriptor.features, rtol=1e-9)


def test_counting_sort_is_stable_on_both_paths(monkeypatch):
    rng = np.random.default_rng(5)
    keys = rng.integers(0, 50, 2000).astype(np.int32)
    values = rng.integers(0, 10**6, 2000).astype(np.int32)
    want = values[np.argsort(keys, kind="stable")]
    want_ptr = np.concatenate([[0], np.cumsum(np.bincount(keys, minlength=60))])
    for path in ("scipy", "numpy"):
        if path == "numpy":
            monkeypatch.setattr(kernels, "_coo_tocsr", None)
        indptr, out = kernels.grouped(keys, 60, values)
        assert np.array_equal(out, want) and np.array_equal(indptr, want_ptr), path


def test_two_threads_give_the_one_thread_result():
    """A mesh above every size that shares work with the second thread: identical skeletons."""
    v, t = shapes.torus(1.0, 0.35, 400, 400)
    assert len(t) >= mesh_build.PARALLEL_TRIANGLES and 3 * len(t) // 2 >= kernels._PARALLEL_EDGES
    shuffled = t[np.random.default_rng(4).permutation(len(t))]    # and the reordering path
    for tri in (t, shuffled):
        two = analyse(v, tri, channels=False)
        threads.set_threads(1)
        try:
            one = analyse(v, tri, channels=False)
        finally:
            threads.set_threads(2)
        assert np.array_equal(one.raw_skeleton.edges, two.raw_skeleton.edges)
        assert np.array_equal(one.raw_skeleton.vertex_node, two.raw_skeleton.vertex_node)
        assert np.array_equal(one.raw_skeleton.area, two.raw_skeleton.area)
        assert np.array_equal(one.descriptor.features, two.descriptor.features)


def test_background_errors_reach_the_caller():
    def fails():
        raise ValueError("from the worker")

    for n in (2, 1):
        threads.set_threads(n)
        try:
            with pytest.raises(ValueError, match="from the worker"):
                threads.in_background(fails).result()
        finally:
            threads.set_threads(2)
    with pytest.raises(ValueError, match="1 or 2"):
        threads.set_threads(3)


def test_a_field_error_beside_the_second_thread_is_the_one_reported():
    """The field fails while the worker builds the mesh arrays: the field's reason comes out."""
    v, t = shapes.torus(1.0, 0.35, 400, 400)
    assert len(t) >= mesh_build.PARALLEL_TRIANGLES
    with pytest.raises(ValueError, match="all vertices coincide"):
        analyse(np.zeros_like(v), t)

    def fails():
        raise RuntimeError("in the field")

    with pytest.raises(RuntimeError, match="in the field"):
        mesh_build.build_beside(mesh_arrays.MeshArrays(v, t.astype(np.int32)), fails)
    # The worker is free again afterwards.
    assert analyse(v, t).skeleton.n_loops == 1


def test_an_error_on_the_worker_while_the_field_runs_is_reported_not_waited_for(monkeypatch):
    def broken(tri):
        raise MemoryError("no room for the reordering")

    monkeypatch.setattr(mesh_arrays, "in_local_order", broken)
    v, t = shapes.torus(1.0, 0.35, 400, 400)
    with pytest.raises(MemoryError, match="no room"):
        analyse(v, t)



def test_shifted_inverse_solves_the_shifted_system_and_gives_eigsh_its_eigenvalues():
    from scipy.sparse.linalg import eigsh

    from reeb_addon.core.descriptors.spectrum import cotangent_operator

    v, t = shapes.torus(1.0, 0.35, 40, 20)
    stiffness, mass = cotangent_operator(v, np.asarray(t, np.int64))
    op = kernels.shifted_inverse(stiffness, mass, -0.01)
    b = np.random.default_rng(0).random(len(v))
    assert np.allclose((stiffness + 0.01 * mass) @ op.matvec(b), b, atol=1e-10)
    start = np.random.default_rng(1).random(len(v))
    plain = eigsh(stiffness, k=8, M=mass, sigma=-0.01, which="LM", v0=start)[0]
    tuned = eigsh(stiffness, k=8, M=mass, sigma=-0.01, which="LM", v0=start, OPinv=op)[0]
    assert np.allclose(np.sort(tuned), np.sort(plain), rtol=1e-8, atol=1e-10)


def test_scaled_shifted_inverse_gives_the_standard_problem_the_pencils_eigenpairs():
    """(C - σI)⁻¹ with C = M^-½ L M^-½: eigsh on it alone finds the eigenvalues of L x = λ M x, and
    x = M^-½ y are M-orthonormal eigenvectors of the pencil."""
    from scipy.sparse.linalg import eigsh

    from reeb_addon.core.descriptors.spectrum import cotangent_operator

    v, t = shapes.torus(1.0, 0.35, 40, 20)
    stiffness, mass = cotangent_operator(v, np.asarray(t, np.int64))
    op = kernels.scaled_shifted_inverse(stiffness, mass, -0.01)
    start = np.random.default_rng(1).random(len(v))
    plain = eigsh(stiffness, k=8, M=mass, sigma=-0.01, which="LM", v0=start)[0]
    values, y = eigsh(op, k=8, sigma=-0.01, which="LM", v0=start, OPinv=op)
    assert np.allclose(np.sort(values), np.sort(plain), rtol=1e-8, atol=1e-10)
    x = y / np.sqrt(mass.diagonal())[:, None]
    assert np.allclose(x.T @ (mass @ x), np.eye(8), atol=1e-8)
    assert np.allclose(stiffness @ x, (mass @ x) * values[None], atol=1e-6 * np.abs(values).max())


def test_the_geometric_order_sort_is_lexsort_with_the_tie_key_only_where_keys_tie():
    """The triangle order's sort (weld._sorted_with_ties) is np.lexsort((rows, tie key, key)), on keys that
    tie often (as the coarse hashes of neighbouring triangles do) and on ties of the tie key too."""
    from reeb_addon.core.mesh.weld import _sorted_with_ties

    rng = np.random.default_rng(3)
    for n, distinct in ((1, 1), (50, 3), (10_000, 2_000), (10_000, 10**9)):
        key = rng.integers(0, distinct, n).astype(np.uint64)
        tie = rng.integers(0, 4, n).astype(np.uint64)
        asked = []
        order = _sorted_with_ties(key, lambda rows: (asked.append(len(rows)), tie[rows])[1])
        assert np.array_equal(order, np.lexsort((np.arange(n), tie, key)))
        assert sum(asked) <= n and (distinct < n or sum(asked) < 0.01 * n + 2)


def test_the_geometric_order_keeps_a_blocks_triangles_together_and_depends_on_positions_alone():
    """Triangles go block by block (a block's triangles contiguous, unless two blocks' hashes share their
    top 32 bits); faces permuted and their corners rolled, or the vertices renumbered, give the same
    triangles (as positions) in the same order with the same corners first."""
    from reeb_addon.core.mesh import weld

    v, t = shapes.torus(1.0, 0.35, 120, 60)
    t = np.asarray(t, np.int64)
    ordered, order = weld.geometric_order(v, t)
    coarse_cells = weld._frame_cells(v, weld.COARSE_CELLS)[0]
    block = weld._row_hashes(coarse_cells >> weld._BLOCK_SHIFT)[ordered[:, 0]]
    runs = 1 + np.count_nonzero(block[1:] != block[:-1])
    blocks = len(np.unique(block))
    assert 50 < blocks < len(t) / 3 and runs <= blocks + 2
    assert np.array_equal(np.sort(ordered, axis=1), np.sort(t[order], axis=1))
    rng = np.random.default_rng(0)
    listed = np.roll(t[rng.permutation(len(t))], 1, axis=1)
    assert np.array_equal(weld.geometric_order(v, listed)[0], ordered)
    renumbered = rng.permutation(len(v))
    again = weld.geometric_order(v[renumbered], np.argsort(renumbered)[t])[0]
    assert np.array_equal(v[renumbered][again], v[ordered])


@pytest.mark.parametrize("span", [40, 5000])          # packed into one word, and one field too wide for it
def test_corners_apart_is_the_plain_comparison_per_field(span):
    rng = np.random.default_rng(span)
    m, f = 300, 900
    fields = [rng.integers(-span // 2, span // 2, m).astype(np.int32) for _ in range(2)]
    fields.append(rng.integers(0, 3, m).astype(np.int32))                  # few values: most corners agree
    tri = rng.integers(0, m, (f, 3))
    corners = [np.ascontiguousarray(tri[:, i]) for i in range(3)]
    bits = kernels.corners_apart(fields, corners)
    assert bits.dtype == np.uint8 and bits.shape == (f,)
    for i, field in enumerate(fields):
        r = field[tri]
        want = (r[:, 0] != r[:, 1]) | (r[:, 1] != r[:, 2])
        assert np.array_equal((bits >> i) & 1 == 1, want)
    assert 0 < ((bits >> 2) & 1).sum() < f
