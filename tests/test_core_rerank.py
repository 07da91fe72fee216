"""Re-ranking by the neighbourhood graph of a query's own results (core/search/rerank.py): what it improves,
the distances it is built from, an index that stores nothing for it, and the order rules of a re-ranked
query."""

import sqlite3

import numpy as np
import pytest

from reeb_addon import shapes
from reeb_addon.core import FusedTable, describe, rank
from reeb_addon.core.search.fusion import CHANNELS, combine_rows
from reeb_addon.core.parameters import RERANK_DEPTH
from reeb_addon.core.search.rerank import rerank, result_distances
from reeb_addon.library import indexer
from reeb_addon.library.store import _PACKED, ShapeIndex

from file_helpers import write_off
from test_core_local_scales import library  # noqa: F401  (16 shapes of 4 classes, randomly moved and scaled)

pytestmark = pytest.mark.slow      # the search layer, seconds a test: left out of tools/test.sh --quick


def _chain_and_clump():
    """A query at the origin; class A a chain of near neighbours leading away from it (steps of 0.5);
    class B a tight clump at distance 1.6, nearer the query than most of the chain."""
    chain = np.c_[0.5 * np.arange(1, 9), np.zeros(8)]
    clump = np.array([0.0, 1.6]) + 0.05 * np.random.default_rng(0).normal(size=(8, 2))
    points = np.vstack([chain, clump])
    labels = np.r_[np.zeros(8, int), np.ones(8, int)]
    library = np.linalg.norm(points[:, None] - points[None], axis=2)
    return np.linalg.norm(points, axis=1), library, labels


def test_rerank_brings_a_chain_of_one_class_ahead_of_a_nearer_clump():
    query_d, library, labels = _chain_and_clump()
    before = np.lexsort((np.arange(len(query_d)), query_d))
    after = [p for p, _ in rerank(before, query_d[before], library[np.ix_(before, before)], k=5,
                                  weight=0.1, alpha=0.9)]
    class_a_first = lambda order: int((labels[np.asarray(order)[:8]] == 0).sum())   # noqa: E731
    assert class_a_first(before) == 3                   # the clump comes before most of the chain by D
    assert class_a_first(after) >= 6


def test_rerank_is_a_deterministic_permutation_with_ties_by_distance_then_position():
    query_d, library, _ = _chain_and_clump()
    graph = library + np.diag(np.full(len(library), np.inf))
    pos = np.arange(len(query_d))
    shuffled = np.random.default_rng(3).permutation(len(pos))
    one = rerank(pos, query_d, graph)
    two = rerank(pos[shuffled], query_d[shuffled], graph[np.ix_(shuffled, shuffled)])
    assert one == two and sorted(p for p, _ in one) == pos.tolist()
    star = [d for _, d in one]
    assert star == sorted(star)
    tied = rerank([4, 2, 3], [1.0, 1.0, 1.0], np.full((3, 3), np.inf))
    assert [p for p, _ in tied] == [2, 3, 4]           # nothing to tell them apart: by position
    assert rerank(pos, query_d, graph, weight=1.0) == [(int(p), float(query_d[p])) for p in np.argsort(query_d)]
    with pytest.raises(ValueError, match="re-ranking weight"):
        rerank(pos, query_d, graph, weight=1.5)
    with pytest.raises(ValueError, match="re-ranking spread"):
        rerank(pos, query_d, graph, alpha=1.0)


def test_result_distances_are_the_exact_fused_d_among_the_results(library):
    table = FusedTable.from_descriptors(library)
    pos = np.random.default_rng(1).permutation(len(library))[:11]
    among = result_distances(table, pos)
    assert among.shape == (11, 11) and np.isinf(np.diag(among)).all()
    for a, i in enumerate(pos):
        pair = {c: np.sqrt(table.scales[i, j] * table.scales[:, j]) for j, c in enumerate(CHANNELS)}
        d = combine_rows(table.channel_rows(library[i]), pair)[pos]
        d[a] = np.inf
        assert np.allclose(among[a], d, rtol=1e-6)


def test_rank_reranks_the_fused_best_only_and_keeps_its_rules(library):
    plain = rank(library[0], library, method="fused", top_k=len(library))
    again = rank(library[0], library, method="fused", top_k=5, rerank=True)
    depth = {r.position for r in plain[:RERANK_DEPTH]}
    assert len(again) == 5 and {r.position for r in again} <= depth
    assert [r.dissimilarity for r in again] == sorted(r.dissimilarity for r in again)
    assert again == rank(library[0], library, method="fused", top_k=5, rerank=True)
    assert again[0].position == 0                     # the query's own copy stays first
    assert rank(library[0], library, method="fused", top_k=5, rerank=False) == plain[:5]
    with pytest.raises(ValueError, match="fused"):
        rank(library[0], library, method="paper", top_k=5, rerank=True)


def test_the_index_stores_nothing_for_reranking_and_reads_an_index_that_did(tmp_path):
    from reeb_addon.core.parameters import DescriptorParameters

    lib = tmp_path / "lib"
    lib.mkdir()
    for i in range(8):
        write_off(lib / f"s{i}.off", *shapes.figure(2 + i % 4, 0.2 * (i % 3), spacing=0.1, seed=i))
    write_off(lib / "s8.off", *shapes.hand(5, 0.3, 0.1, spacing=0.07, seed=1))
    db = indexer.index_library(str(lib)).db_path
    with sqlite3.connect(db) as conn:
        names = {r[0] for r in conn.execute("SELECT DISTINCT name FROM packed")}
    assert names == set(_PACKED) and not any("graph" in n for n in names)    # packing writes no graph
    query = describe(*shapes.hand(5, 0.3, 0.1, spacing=0.07, seed=1))
    found = indexer.query_library(query, str(lib), method="fused", top_k=3, rerank=True)
    assert found[0].name == "s8" and len(found) == 3

    # An index packed by the earlier re-ranking, with each shape's neighbours in two more columns, reads
    # the same (the columns are ignored, and dropped with the packed row at the next change).
    signature = DescriptorParameters().signature
    with ShapeIndex(db, signature, readonly=True) as idx:
        table, ids = idx.table()
    with sqlite3.connect(db) as conn:
        conn.executemany("INSERT INTO packed SELECT set_id, ?, 0, ? FROM packed WHERE name = 'a_ids'",
                         [("h_graph", b"\xff" * 360), ("i_graph_distances", b"\x00" * 360)])
    with ShapeIndex(db, signature, readonly=True) as idx:
        again, again_ids = idx.table()
    assert np.array_equal(ids, again_ids) and np.array_equal(again.fused.vectors, table.fused.vectors)
    assert indexer.query_library(query, str(lib), method="fused", top_k=3, rerank=True) == found
    (lib / "s3.off").unlink()
    indexer.index_library(str(lib))
    with sqlite3.connect(db) as conn:
        assert {r[0] for r in conn.execute("SELECT DISTINCT name FROM packed")} == set(_PACKED)


def test_the_command_line_query_reranks_when_asked_and_says_so(tmp_path, capsys):
    import json

    from reeb_addon.__main__ import main

    lib = tmp_path / "lib"
    lib.mkdir()
    for i in range(6):
        write_off(lib / f"s{i}.off", *shapes.figure(2 + i % 3, 0.2 * (i % 2), spacing=0.1, seed=i))
    query = tmp_path / "q.off"
    write_off(query, *shapes.figure(2, 0.0, spacing=0.1, seed=0))
    db = str(tmp_path / "x.reeb_index.sqlite")
    outs = {}
    for flag in ("--rerank", "--no-rerank", None):
        args = ["query", str(query), "--library", str(lib), "--index", db, "--json", "--top", "4"]
        assert main(args + ([flag] if flag else [])) == 0
        outs[flag] = json.loads(capsys.readouterr().out)
    assert outs["--rerank"]["rerank"] is True and outs["--no-rerank"]["rerank"] is False
    assert outs[None] == outs["--rerank"]                          # on by default (core/parameters.py)
    for out in outs.values():
        assert out["matches"][0]["name"] == "s0"
        d = [m["dissimilarity"] for m in out["matches"]]
        assert d == sorted(d)
    with pytest.raises(SystemExit) as stop:
        main(["query", str(query), "--library", str(lib), "--index", db, "--method", "paper", "--rerank"])
    assert stop.value.code == 2 and "fused" in capsys.readouterr().err


def test_rank_reranks_by_the_results_own_distances(library):
    table = FusedTable.from_descriptors(library)
    found = table.nearest(library[5], RERANK_DEPTH)
    pos, d = [p for p, _ in found], [x for _, x in found]
    want = rerank(pos, d, result_distances(table, pos))[:6]
    got = rank(library[5], library, method="fused", top_k=6, rerank=True)
    assert [r.position for r in got] == [p for p, _ in want]
    assert [r.dissimilarity for r in got] == pytest.approx([x for _, x in want])


def test_a_results_own_zero_distance_never_makes_it_its_neighbour():
    """Callers pass D among the results with a zero diagonal (a full distance matrix, as the bench's) or
    an infinite one (result_distances): the same order, since a result is never its own neighbour."""
    query_d, library, _ = _chain_and_clump()
    order = np.lexsort((np.arange(len(query_d)), query_d))
    among = library[np.ix_(order, order)]
    assert np.all(np.diag(among) == 0)
    infinite = among.copy()
    np.fill_diagonal(infinite, np.inf)
    args = dict(k=5, weight=0.1, alpha=0.9)
    assert rerank(order, query_d[order], among, **args) == rerank(order, query_d[order], infinite, **args)


def test_a_long_reranked_list_reorders_the_best_depth_and_follows_with_the_rest_by_d(library):  # noqa: F811
    """top_k past RERANK_DEPTH: the graph stays depth x depth; the results after the depth come by D."""
    descs = list(library) * 4                           # 64 entries, more than the depth of 40
    plain = rank(descs[0], descs, method="fused", top_k=len(descs))
    again = rank(descs[0], descs, method="fused", top_k=len(descs), rerank=True)
    assert len(again) == len(plain) == len(descs)
    assert {r.position for r in again[:RERANK_DEPTH]} == {r.position for r in plain[:RERANK_DEPTH]}
    assert [r.position for r in again[RERANK_DEPTH:]] == [r.position for r in plain[RERANK_DEPTH:]]
