"""The search's tuned passes (core/search/kernels.py) against the plain forms they replace (one entry or
pair at a time), and the branch and bound with two bounds (core/search/topk.py) against brute force:
on random rows of every endpoint count (none included), queries of 0-9 rows, NaN bounds, ties, k past N."""

import numpy as np
import pytest

from reeb_addon.core import FusedTable
from reeb_addon.core.descriptors.channels import CHANNEL_SIZES, VECTOR_CHANNELS
from reeb_addon.core.descriptors.path_profiles import assignment_lower_bounds, profile_distances
from reeb_addon.core.search.fusion import SCALE_REFERENCE, Query
from reeb_addon.core.search.kernels import (SUBSET_ROWS, assignment_bounds_of_entries, assignment_costs_of_entries,
                                            assignment_sum_bounds, paired_assignment_costs,
                                            rows_summed_by_entry)
from reeb_addon.core.search.topk import top_k_by_two_bounds

WIDTH = CHANNEL_SIZES[0]


def _rows(rng, counts):
    """Flat float32 profile rows of entries with ``counts`` rows each, some of them exact copies of
    others' rows (so distances of 0 and ties occur), and each entry's first row."""
    rows = rng.random((int(counts.sum()), WIDTH), dtype=np.float32)
    rows[::7] = rows[0]
    return rows, np.cumsum(counts) - counts


def _by_count(query, rows, starts, counts, entries, per_group):
    """``per_group(query, stack (G, n, P))`` of each entry, one endpoint count at a time (the plain form)."""
    out = np.empty(len(entries))
    for i, e in enumerate(entries):
        stack = rows[starts[e]:starts[e] + counts[e]].astype(np.float64)[None]
        out[i] = per_group(np.asarray(query, np.float64), stack)[0]
    return out


@pytest.mark.parametrize("n_query", [0, 1, 3, SUBSET_ROWS, 9])
def test_the_paths_bounds_and_costs_of_many_entries_are_those_of_each_entry_alone(n_query):
    rng = np.random.default_rng(n_query)
    counts = rng.integers(0, 13, 300)
    rows, starts = _rows(rng, counts)
    query = rows[starts[5]:starts[5] + n_query] if counts[5] >= n_query else rng.random((n_query, WIDTH))
    entries = rng.permutation(len(counts))[:200]
    exact = _by_count(query, rows, starts, counts, entries, lambda q, s: profile_distances(q, s, 0, np.zeros(1)))
    tight = assignment_bounds_of_entries(query, rows, starts, counts, entries)
    plain_tight = _by_count(query, rows, starts, counts, entries, assignment_lower_bounds)
    assert np.all(tight <= exact) and np.allclose(tight, plain_tight, rtol=1e-9, atol=1e-9)
    norm_sums = np.bincount(np.repeat(np.arange(len(counts)), counts),
                            weights=np.linalg.norm(rows.astype(np.float64), axis=1), minlength=len(counts))
    sums = np.zeros((len(counts), WIDTH))
    np.add.at(sums, np.repeat(np.arange(len(counts)), counts), rows.astype(np.float64))
    kept = rows_summed_by_entry(rows, counts)
    assert kept.dtype == np.float32 and np.allclose(kept, sums, rtol=1e-6, atol=1e-6)
    cheap = assignment_sum_bounds(query, norm_sums[entries], kept[entries], counts[entries])
    assert np.all(cheap <= exact) and np.all(cheap >= 0)
    assert np.mean(cheap) > 0.5 * np.mean(np.abs(norm_sums[entries] - np.linalg.norm(query, axis=1).sum()))
    if n_query <= SUBSET_ROWS:
        costs = assignment_costs_of_entries(query, rows, starts, counts, entries)
        assert np.allclose(costs, exact, rtol=1e-12, atol=1e-12)
    else:
        with pytest.raises(ValueError, match="at most"):
            assignment_costs_of_entries(query, rows, starts, counts, entries)


def test_the_two_bound_search_is_the_brute_force_top_k():
    rng = np.random.default_rng(3)
    for trial in range(40):
        n = int(rng.integers(1, 3000))
        exact_d = np.round(rng.random(n) * 50) / 10            # many ties
        exact_d[rng.random(n) < 0.05] = np.nan                 # entries without a channel to compare
        tight = exact_d - rng.random(n) * 0.5 * (rng.random(n) < 0.6)     # some bounds are the distance
        bound = tight - rng.random(n) * 2.0 * (rng.random(n) < 0.6)
        k = int(rng.integers(1, 60))
        calls = []

        def tighter(i):
            assert not np.isnan(bound[i]).any()                # a NaN bound is never looked at
            return tight[i]

        def exact(i):
            calls.append(len(i))
            return exact_d[i]

        found, dist = top_k_by_two_bounds(bound, tighter, exact, k, first=int(rng.integers(1, 64)),
                                          block=int(rng.integers(1, 256)), batch=int(rng.integers(1, 20)))
        assert len(set(found.tolist())) == len(found)          # none solved twice
        keep = np.isfinite(dist)
        got = sorted(zip(dist[keep], found[keep]))[:k]
        finite = np.flatnonzero(np.isfinite(exact_d))
        want = sorted(zip(exact_d[finite], finite))[:k]
        assert [p for _, p in got] == [p for _, p in want]
        if n > 1000 and k < 20:
            assert sum(calls) < n / 2                          # it prunes


def test_the_fused_search_past_the_reference_shapes_is_exact_with_and_without_candidates():
    """A library larger than SCALE_REFERENCE (its query's weights from evenly spaced reference shapes,
    their rows taken from the search's), queries of up to and past SUBSET_ROWS rows, k = 1 to 40."""
    rng = np.random.default_rng(12)
    n = SCALE_REFERENCE + 300
    counts = rng.integers(0, 10, n)
    vectors = rng.random((n, sum(CHANNEL_SIZES[1:]))).astype(np.float32) + 0.05
    rows, _ = _rows(rng, counts)
    scales = rng.uniform(0.5, 2.0, (n, 5))                     # given: the test times no library scales
    table = FusedTable(vectors, rng.integers(0, 3, n), counts, rows, scales=scales)
    candidates = np.flatnonzero(counts % 2 == 0)
    for i, n_rows in ((7, 4), (100, 6), (555, 8)):
        query = Query({c: table.columns[c][i] * np.float32(1.01) for c in VECTOR_CHANNELS},
                      rng.random((n_rows, WIDTH)).astype(np.float32), int(table.loops[i]))
        full = table.dissimilarities(query)
        for k in (1, 10, 40):
            got = table.nearest(query, k)
            want = np.lexsort((np.arange(n), full))[:k]
            assert [p for p, _ in got] == want.tolist()
            assert np.allclose([d for _, d in got], full[want], rtol=1e-12, atol=1e-12)
        got = table.nearest(query, 10, candidates=candidates)
        want = candidates[np.lexsort((candidates, full[candidates]))[:10]]
        assert [p for p, _ in got] == want.tolist()


def test_the_paths_cost_of_pairs_is_each_pairs_assignment():
    rng = np.random.default_rng(4)
    counts = rng.integers(0, 13, 120)
    rows, starts = _rows(rng, counts)
    first, second = np.triu_indices(len(counts), 1)
    few = np.minimum(counts[first], counts[second]) <= SUBSET_ROWS
    first, second = first[few][::5], second[few][::5]
    got = paired_assignment_costs(rows, starts, counts, first, second)
    want = [profile_distances(rows[starts[a]:starts[a] + counts[a]], rows[starts[b]:starts[b] + counts[b]][None], 0,
                              np.zeros(1))[0] for a, b in zip(first, second)]
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12) and (got == 0).any() == (np.asarray(want) == 0).any()
    both_large = np.flatnonzero(counts > SUBSET_ROWS)[:2]
    with pytest.raises(ValueError, match="at most"):
        paired_assignment_costs(rows, starts, counts, both_large[:1], both_large[1:])


def test_exact_duplicates_tie_at_zero_and_come_in_the_full_scans_order():
    """A library holding the query's own rows many times (one asset stored again and again, its endpoints
    listed in any order): every path's cost of such an entry is exactly 0, not +-1e-14 by the path's summing
    order, so the search returns the duplicates by position, as a full scan orders them."""
    rng = np.random.default_rng(5)
    width, n = CHANNEL_SIZES[0], 200
    for trial in range(6):
        c = int(rng.integers(2, 6))
        counts = rng.integers(1, 9, n)
        counts[:60] = c
        base = (rng.random((c, width)) * rng.uniform(1, 30)).astype(np.float32)
        rows = [base[rng.permutation(c)] if i < 60 else (rng.random((counts[i], width)) * 10).astype(np.float32)
                for i in range(n)]
        vectors = rng.random((n, sum(CHANNEL_SIZES[1:]))).astype(np.float32) + 0.05
        vectors[:60] = vectors[0]
        table = FusedTable(vectors, np.zeros(n, int), counts, np.concatenate(rows), scales=np.ones((n, 5)))
        query = Query({ch: table.columns[ch][0] for ch in VECTOR_CHANNELS}, base[rng.permutation(c)], 0)
        full = table.dissimilarities(query)
        assert (full[:60] == 0).all() and (full >= 0).all(), trial
        costs = assignment_costs_of_entries(query.profiles, table.profiles, table.starts, table.counts, np.arange(60))
        assert (costs == 0).all(), trial
        for k in (1, 3, 10):
            assert [p for p, _ in table.nearest(query, k)] == list(np.lexsort((np.arange(n), full))[:k]), (trial, k)
