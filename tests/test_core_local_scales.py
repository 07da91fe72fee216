"""The fused distance on the library's own scales: each shape's local scale per channel (its k-th
neighbour's distance), what the index stores of it, and the exact search with it."""

import sqlite3

import numpy as np
import pytest

from reeb_addon import shapes
from reeb_addon.core import FusedTable, describe, rank
from reeb_addon.core.search.fusion import (CHANNELS, LOCAL_SCALE_K, PAIR_SCALES, SCALE_FLOOR, combine_rows,
                                           fused_dissimilarity, kth_positive)
from reeb_addon.library import indexer

pytestmark = pytest.mark.slow      # the search layer, seconds a test: left out of tools/test.sh --quick


@pytest.fixture(scope="module")
def library():
    rng = np.random.default_rng(11)
    makers = [lambda i: shapes.figure(2, 0.15 * i, spacing=0.09, seed=i),
              lambda i: shapes.figure(4, 0.15 * i, spacing=0.09, seed=20 + i),
              lambda i: shapes.hand(5, 0.3, 0.15 * i, spacing=0.06, seed=i),
              lambda i: shapes.genus_surface(1 + i % 2, spacing=0.09, hole=0.4 + 0.03 * i)]
    out = []
    for make in makers:
        for i in range(4):
            v, t = make(i)
            out.append(describe(shapes.random_similarity(v, rng, (0.5, 2.0)), t))
    return out


def test_kth_positive_skips_zeros_and_gaps():
    assert kth_positive([0.0, 3.0, np.nan, 1.0, 2.0, 0.0], 2) == 2.0
    assert kth_positive([0.0, 4.0], 5) == 4.0                        # fewer than k: the largest there is
    assert np.isnan(kth_positive([0.0, np.nan], 3))


def test_each_scale_is_the_distance_to_the_kth_neighbour(library):
    """Exactly for the vector channels; for the paths among the candidates of smallest bound: never below
    the true k-th neighbour's distance, and equal to it for most shapes of a small library; never below
    the floor (SCALE_FLOOR of the channel's pair scale) either."""
    table = FusedTable.from_descriptors(library)
    paths_equal = 0
    for i in range(len(library)):
        rows = table.channel_rows(library[i])
        want = {c: max(kth_positive(np.delete(rows[c], i), LOCAL_SCALE_K), SCALE_FLOOR * PAIR_SCALES[c])
                for c in CHANNELS}
        got = dict(zip(CHANNELS, table.scales[i]))
        assert np.allclose([got[c] for c in CHANNELS if c != "paths"], [want[c] for c in CHANNELS if c != "paths"])
        assert got["paths"] >= want["paths"] - 1e-9
        paths_equal += bool(np.isclose(got["paths"], want["paths"]))
        assert table.query_scales(library[i]) == pytest.approx(got)
    assert paths_equal >= len(library) // 2


def test_fused_distance_is_symmetric_and_zero_on_itself(library):
    """With fixed weights the library's D is symmetric; with each query's agreement weights a query's D
    is its own view, zero on itself, and a comparison of two shapes (fused_dissimilarity) stays symmetric."""
    fixed = FusedTable.from_descriptors(library, adaptive=False)
    d = np.array([fixed.dissimilarities(q) for q in library])
    assert np.allclose(d, d.T) and np.allclose(np.diag(d), 0.0)
    rows = fixed.channel_rows(library[3])
    by_hand = np.mean([rows[c] / np.sqrt(fixed.scales[3, j] * fixed.scales[:, j]) for j, c in enumerate(CHANNELS)],
                      axis=0)
    assert np.allclose(d[3], by_hand)                                # equal weights, every channel present
    table = FusedTable.from_descriptors(library)
    adaptive = np.array([table.dissimilarities(q) for q in library])
    assert np.allclose(np.diag(adaptive), 0.0) and not np.allclose(adaptive, d)
    w = table.query_weights(library[3])
    weighted = sum(w[c] * rows[c] / np.sqrt(table.scales[3, j] * table.scales[:, j])
                   for j, c in enumerate(CHANNELS)) / sum(w.values())
    assert np.allclose(adaptive[3], weighted)
    ab, ba = fused_dissimilarity(library[1], library[7], table), fused_dissimilarity(library[7], library[1], table)
    assert ab == pytest.approx(ba) and np.isfinite(ab)


def test_a_channel_counts_by_its_neighbourhoods_not_its_units(library):
    """Multiplying one channel's distances by 1000 (a unit change) leaves the fused ranking as it was."""
    table = FusedTable.from_descriptors(library)
    rows = table.channel_rows(library[0])
    pair = {c: np.sqrt(table.scales[0, j] * table.scales[:, j]) for j, c in enumerate(CHANNELS)}
    base = combine_rows(rows, pair)
    louder = combine_rows({**rows, "paths": 1000 * rows["paths"]}, {**pair, "paths": 1000 * pair["paths"]})
    assert np.array_equal(np.argsort(base, kind="stable"), np.argsort(louder, kind="stable"))


def test_the_search_stays_exact_with_local_scales(library):
    table = FusedTable.from_descriptors(library)
    for q in library[::3]:
        full = table.dissimilarities(q)
        got = table.nearest(q, 4)
        assert np.allclose([d for _, d in got], np.sort(full)[:4])
        assert [r.position for r in rank(q, library, method="fused", top_k=4)] == [p for p, _ in got]


def test_a_library_of_k_shapes_or_fewer_uses_the_pair_scales(library):
    small = FusedTable.from_descriptors(library[:LOCAL_SCALE_K])
    assert small.query_scales(library[7]) == PAIR_SCALES


def _write_off(path, v, t):
    with open(path, "w") as fh:
        fh.write(f"OFF\n{len(v)} {len(t)} 0\n")
        fh.writelines(f"{x!r} {y!r} {z!r}\n" for x, y, z in np.asarray(v, float).tolist())
        fh.writelines(f"3 {a} {b} {c}\n" for a, b, c in np.asarray(t).tolist())


def test_the_index_stores_the_scales_and_refreshes_them_on_change(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    meshes = [shapes.figure(2 + i % 4, 0.2 * (i % 3), spacing=0.1, seed=i) for i in range(8)]
    for i, (v, t) in enumerate(meshes):
        _write_off(lib / f"s{i}.off", v, t)
    db = indexer.index_library(str(lib)).db_path
    query = describe(*meshes[0])
    first = indexer.query_library(query, str(lib), method="fused", top_k=8)

    def stored_scales():
        with sqlite3.connect(db) as conn:
            blob = b"".join(r[0] for r in conn.execute("SELECT data FROM packed WHERE name = 'g_scales' ORDER BY part"))
        return np.frombuffer(blob, "<f8").reshape(-1, len(CHANNELS))

    descs = [describe(*m) for m in meshes]
    # The packed row keeps shapes in (endpoint count, id) order: compare as sets of rows.
    want = FusedTable.from_descriptors(descs).scales
    got = stored_scales()
    assert got.shape == want.shape and np.allclose(np.sort(got, axis=0), np.sort(want, axis=0), rtol=1e-4)
    assert first[0].name == "s0" and first[0].dissimilarity == pytest.approx(0.0, abs=1e-4)
    _write_off(lib / "s7.off", *shapes.genus_surface(3, spacing=0.1, hole=0.4))
    indexer.index_library(str(lib))
    indexer.query_library(query, str(lib), method="fused", top_k=3)
    assert not np.allclose(np.sort(stored_scales(), axis=0), np.sort(got, axis=0))


# -- each query's channel weights (core/search/agreement.py) ----------------------------------------

def _clustered_rows(rng, noisy: str, n=60, classes=6):
    """{channel: (n,) distances of a query of class 0 to n shapes}: every channel but ``noisy`` puts the
    query's own class nearest (with its own jitter), ``noisy`` is noise."""
    labels = np.arange(n) % classes
    shared = np.where(labels == 0, 0.2, 1.0) + rng.uniform(0, 0.3, n)        # the shapes' true nearness
    return {c: rng.uniform(0.1, 1.5, n) if c == noisy else shared + rng.uniform(0, 0.02, n) for c in CHANNELS}


def test_a_channel_whose_neighbourhood_is_noise_gets_less_weight():
    from reeb_addon.core.search.agreement import agreement_weights, agreements

    rng = np.random.default_rng(4)
    for noisy in CHANNELS:
        rows = _clustered_rows(rng, noisy)
        w, a = agreement_weights(rows), agreements(rows)
        assert sum(w.values()) == pytest.approx(1.0) and all(v >= 0 for v in w.values())
        assert w[noisy] < min(w[c] for c in CHANNELS if c != noisy) / 3
        assert a[noisy] < min(a[c] for c in CHANNELS if c != noisy)


def test_weights_are_equal_when_nothing_says_otherwise():
    from reeb_addon.core.search.agreement import agreement_weights

    same = {c: np.linspace(0.1, 1.0, 30) for c in CHANNELS}          # every channel orders alike
    assert agreement_weights(same) == pytest.approx({c: 0.2 for c in CHANNELS})
    lone = {c: (np.linspace(0.1, 1.0, 30) if c == "sh" else np.full(30, np.nan)) for c in CHANNELS}
    w = agreement_weights(lone)                                       # one channel: no agreement to measure
    assert w["sh"] == pytest.approx(1.0) and sum(w.values()) == pytest.approx(1.0)


def test_the_bound_stays_a_lower_bound_under_each_querys_weights():
    """On random channels (the bench's synthetic library), the fused top-k by branch and bound with each
    query's agreement weights is the brute-force top-k, and the bound is below D for every entry."""
    from reeb_addon.core.descriptors.channels import CHANNEL_SIZES

    rng = np.random.default_rng(8)
    n, width = 400, CHANNEL_SIZES[0]
    counts = rng.integers(2, 9, n)
    vectors = rng.random((n, sum(CHANNEL_SIZES[1:]))).astype(np.float32) + 0.1
    # SH and D2 (columns after the spectrum) made to order the entries alike, so they agree and the
    # query's weights are not equal.
    spec, sh, d2 = CHANNEL_SIZES[1:4]
    vectors[:, spec + sh:spec + sh + d2] = vectors[:, spec:spec + d2]
    table = FusedTable(vectors, rng.integers(0, 3, n), counts, rng.random((int(counts.sum()), width)))
    for i in (0, 57, 311):
        scales, weights = table.query_profile(_entry_query(table, i))
        assert sum(weights.values()) == pytest.approx(1.0) and weights != pytest.approx({c: 0.2 for c in CHANNELS})
        full = table.dissimilarities(_entry_query(table, i))
        bound = combine_rows({**table._fixed_rows(_entry_query(table, i)),
                              "paths": table._path_bounds(_entry_query(table, i))},
                             table._pair_scales(scales), weights)
        assert np.all(bound <= full + 1e-6)          # float32 rows: rounding only
        got = table.nearest(_entry_query(table, i), 7)
        assert np.allclose([d for _, d in got], np.sort(full)[:7])


def _entry_query(table, i):
    """Entry i of ``table`` as a query (its own rows)."""
    from reeb_addon.core.search.fusion import Query
    from reeb_addon.core.descriptors.channels import VECTOR_CHANNELS

    pos, stack = table.groups[int(table.counts[i])]
    profiles = stack[table.row_in_group[i]]
    return Query({c: table.columns[c][i] for c in VECTOR_CHANNELS}, profiles, int(table.loops[i]))


def test_each_channels_rank_of_a_result_is_its_place_by_that_channel_alone(library):
    """core/search/explain.py against brute force: sorting the library by each channel alone."""
    from reeb_addon.core.search.explain import agreement_line, channel_ranks

    table = FusedTable.from_descriptors(library)
    query = library[5]
    rows = table.channel_rows(query)
    for result in (library[6], library[12]):
        ranks = channel_ranks(table, query, result)
        own = FusedTable.from_descriptors([result]).channel_rows(query)
        for c in CHANNELS:
            assert ranks[c] == 1 + int(np.sum(rows[c] < own[c][0] - 1e-9)), c
        line = agreement_line(ranks)
        assert line.count("rank") == (1 if min(ranks.values()) > 3 or max(ranks.values()) <= 3 else 2), line
    assert agreement_line({"spectrum": 1, "hks": 2, "paths": 1, "sh": 14, "d2": 30}) == \
        "limbs, overall shape, surface detail agree (rank 1-2); outline, proportions disagree (rank 14, 30)"
    assert agreement_line({"spectrum": 1, "hks": 1, "paths": 1, "sh": 2, "d2": 3000}).endswith(
        "proportions disagrees (rank >2,048)")
    assert agreement_line({}) == ""
