"""Re-ranking by the library's neighbourhood graph (core/rerank.py): what it improves, the graph the
index stores of it and refreshes, and the order rules of a re-ranked query."""

import sqlite3

import numpy as np
import pytest

from reeb_addon import shapes
from reeb_addon.core import FusedTable, describe, rank
from reeb_addon.core.fusion import CHANNELS, combine_rows
from reeb_addon.core.parameters import RERANK_DEPTH
from reeb_addon.core.rerank import GRAPH_K, NeighbourGraph, library_graph, neighbour_graph, rerank
from reeb_addon.library import indexer
from reeb_addon.library.store import ShapeIndex

from file_helpers import write_off
from test_core_local_scales import library  # noqa: F401  (16 shapes of 4 classes, randomly moved and scaled)


def _graph_of(dist: np.ndarray, k: int = GRAPH_K) -> NeighbourGraph:
    """Every point's k nearest others in a full distance matrix, ties by position."""
    n = len(dist)
    d = np.where(np.eye(n, dtype=bool), np.inf, dist)
    order = np.lexsort((np.broadcast_to(np.arange(n), d.shape), d), axis=-1)[:, :k]
    return NeighbourGraph(order, np.take_along_axis(d, order, 1))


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
    after = [p for p, _ in rerank(before, query_d[before], _graph_of(library), k=5, weight=0.1, alpha=0.9)]
    class_a_first = lambda order: int((labels[np.asarray(order)[:8]] == 0).sum())   # noqa: E731
    assert class_a_first(before) == 3                   # the clump comes before most of the chain by D
    assert class_a_first(after) >= 6


def test_rerank_is_a_deterministic_permutation_with_ties_by_distance_then_position():
    query_d, library, _ = _chain_and_clump()
    graph = _graph_of(library)
    pos = np.arange(len(query_d))
    shuffled = np.random.default_rng(3).permutation(len(pos))
    one = rerank(pos, query_d, graph)
    two = rerank(pos[shuffled], query_d[shuffled], graph)
    assert one == two and sorted(p for p, _ in one) == pos.tolist()
    star = [d for _, d in one]
    assert star == sorted(star)
    tied = rerank([4, 2, 3], [1.0, 1.0, 1.0], NeighbourGraph(np.full((5, GRAPH_K), -1), np.full((5, GRAPH_K), np.inf)))
    assert [p for p, _ in tied] == [2, 3, 4]           # nothing to tell them apart: by position
    assert rerank(pos, query_d, graph, weight=1.0) == [(int(p), float(query_d[p])) for p in np.argsort(query_d)]
    with pytest.raises(ValueError, match="re-ranking weight"):
        rerank(pos, query_d, graph, weight=1.5)
    with pytest.raises(ValueError, match="alpha"):
        rerank(pos, query_d, graph, alpha=1.0)


def test_library_graph_is_each_shapes_exact_nearest_others(library):
    table = FusedTable.from_descriptors(library)
    graph = neighbour_graph(table)
    n = len(library)
    assert graph.positions.shape == (n, GRAPH_K)
    for i in range(n):
        pair = {c: np.sqrt(table.scales[i, j] * table.scales[:, j]) for j, c in enumerate(CHANNELS)}
        d = combine_rows(table.channel_rows(library[i]), pair)
        d[i] = np.inf
        want = np.lexsort((np.arange(n), d))[:GRAPH_K]
        assert graph.positions[i].tolist() == want.tolist()
        assert np.allclose(graph.distances[i], d[want])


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


def _stored_graph(db, parameters):
    """The graph the index holds, and the graph computed afresh from the same packed table."""
    with ShapeIndex(db, parameters, readonly=True) as idx:
        table, _ = idx.table()
    fused = table.fused
    fresh = FusedTable(fused.vectors, fused.loops, fused.counts, fused.profiles, scales=fused.scales)
    return fused.graph, library_graph(fresh)


def _same(a: NeighbourGraph, b: NeighbourGraph) -> bool:
    return a.positions.shape == b.positions.shape and np.array_equal(a.positions, b.positions) and \
        np.allclose(a.distances, b.distances, rtol=1e-5)


def test_the_index_stores_the_graph_and_refreshes_it_on_add_remove_change(tmp_path):
    from reeb_addon.core.parameters import DescriptorParameters

    lib = tmp_path / "lib"
    lib.mkdir()
    for i in range(8):
        write_off(lib / f"s{i}.off", *shapes.figure(2 + i % 4, 0.2 * (i % 3), spacing=0.1, seed=i))
    db = indexer.index_library(str(lib)).db_path
    signature = DescriptorParameters().signature
    with sqlite3.connect(db) as conn:
        names = {r[0] for r in conn.execute("SELECT DISTINCT name FROM packed")}
    assert {"h_graph", "i_graph_distances"} <= names       # written by the indexer, not by the first query
    stored, fresh = _stored_graph(db, signature)
    assert _same(stored, fresh) and (stored.positions[:, :7] >= 0).all()
    edits = {"added": lambda: write_off(lib / "s8.off", *shapes.hand(5, 0.3, 0.1, spacing=0.07, seed=1)),
             "removed": lambda: (lib / "s3.off").unlink(),
             "changed": lambda: write_off(lib / "s5.off", *shapes.genus_surface(2, spacing=0.1, hole=0.4))}
    for what, edit in edits.items():
        before = stored
        edit()
        indexer.index_library(str(lib))
        stored, fresh = _stored_graph(db, signature)
        assert _same(stored, fresh), what
        assert not _same(stored, before), what

    query = describe(*shapes.hand(5, 0.3, 0.1, spacing=0.07, seed=1))
    found = indexer.query_library(query, str(lib), method="fused", top_k=3, rerank=True)
    assert found[0].name == "s8" and len(found) == 3

    # An index packed before the graph existed (same schema): the next index run packs it again.
    with sqlite3.connect(db) as conn:
        conn.execute("DELETE FROM packed WHERE name IN ('h_graph', 'i_graph_distances')")
    indexer.index_library(str(lib))
    again, fresh = _stored_graph(db, signature)
    assert _same(again, stored) and _same(again, fresh)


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
    assert outs[None] == outs["--no-rerank"]                       # off by default (core/parameters.py)
    for out in outs.values():
        assert out["matches"][0]["name"] == "s0"
        d = [m["dissimilarity"] for m in out["matches"]]
        assert d == sorted(d)
    with pytest.raises(SystemExit) as stop:
        main(["query", str(query), "--library", str(lib), "--index", db, "--method", "paper", "--rerank"])
    assert stop.value.code == 2 and "fused" in capsys.readouterr().err


def test_a_library_past_the_graph_limit_is_ranked_by_d_alone(library, monkeypatch):
    from reeb_addon.core import rerank as rerank_module

    monkeypatch.setattr(rerank_module, "GRAPH_MAX_SHAPES", len(library) - 1)
    table = FusedTable.from_descriptors(library)
    assert neighbour_graph(table) is None
    assert rank(library[5], library, method="fused", top_k=6, rerank=True) == \
        rank(library[5], library, method="fused", top_k=6)
