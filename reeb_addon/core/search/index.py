"""Indexing by endpoint count and ranking (Section 4.1), for every method.

A :class:`DescriptorTable` packs N descriptors into flat arrays
(``counts`` (N,), ``features`` (Σ n_i, 3)) grouped by endpoint count, so one
query is scored against a whole group at once with the batch forms of
:mod:`..descriptors.matching`.

``rank(query, library, method, top_k, index_tolerance)`` -> ``[Ranked(position,
dissimilarity, tier), ...]``: the paper first narrows the search to shapes
whose endpoint count is within ``index_tolerance`` of the query's (Section
4.1: "an error rate of 2 or 3 nodes"), then ranks them by D. When fewer than
``top_k`` shapes pass, the rest follow, ranked by D too, so a query always
gets ``min(top_k, N)`` answers. Candidates that passed the index (tier 0)
always come before those that did not (tier 1), so a larger D can be listed
above a smaller one; the tier is part of every result, so a list can say why.
The list is sorted by ``(tier, dissimilarity)``.

Methods (:data:`METHODS`): ``"paper"`` and ``"optimal"`` compare endpoint
features (:mod:`..descriptors.matching`); ``"fused"`` compares the fused descriptor's
channels (:mod:`.fusion`) and, by default, skips the endpoint-count index
(``index_tolerance="auto"``, :func:`~..parameters.index_tolerance_for`). :func:`rank`
defaults to ``"fused"`` (:data:`~..parameters.DEFAULT_METHOD`, as every surface does);
:func:`dissimilarity` and :func:`dissimilarity_matrix` take any of them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..descriptors import matching
from .fusion import FusedTable, fused_dissimilarity
from ..descriptors.matching import feature_array, optimal_dissimilarities, paper_dissimilarities
from ..descriptors.path_profiles import assignment_lower_bounds
from ..parameters import (AUTO_TOLERANCE, DEFAULT_METHOD, DEFAULT_RERANK, DEFAULT_TOP_K, PAPER_METHOD, RERANK_DEPTH,
                          check_index_tolerance, index_tolerance_for)
from .fusion import NEEDS_CHANNELS
from .rerank import rerank as reranked, result_distances
from ..mesh.kernels import rows_by_count
from .topk import top_k_by_bound

__all__ = ["METHODS", "DescriptorTable", "Ranked", "rank", "dissimilarity", "dissimilarity_matrix", "TIER_INDEXED",
           "TIER_OUTSIDE"]

METHODS = matching.ENDPOINT_METHODS + ("fused",)

TIER_INDEXED, TIER_OUTSIDE = 0, 1


class Ranked(NamedTuple):
    """One ranked library entry: its position in the library, D, and its tier (0: passed the index)."""

    position: int
    dissimilarity: float
    tier: int = TIER_INDEXED


class DescriptorTable:
    """Feature arrays of N descriptors, grouped by endpoint count.

    counts : (N,) endpoint count of each entry (in the order given).
    groups : {n: (positions (G,), stack (G, n, 3))}.
    fused : the entries' :class:`~.fusion.FusedTable` when they all have channels, else None.
    """

    fused = None

    def __init__(self, feature_arrays, signature=None):
        feats = [feature_array(f) for f in feature_arrays]
        self.counts = np.array([len(f) for f in feats], dtype=np.int64)
        self.signature = signature
        self.groups = {}
        for n in np.unique(self.counts):
            pos = np.flatnonzero(self.counts == n)
            stack = np.stack([feats[i] for i in pos]) if n else np.zeros((len(pos), 0, 3))
            self.groups[int(n)] = (pos, stack)

    @classmethod
    def from_descriptors(cls, descriptors) -> "DescriptorTable":
        descriptors = list(descriptors)
        signatures = {d.signature for d in descriptors}
        if len(signatures) > 1:
            raise ValueError("library descriptors were made with different parameters: "
                             f"{sorted(map(str, signatures))}")
        table = cls([d.features for d in descriptors], signatures.pop() if signatures else None)
        if descriptors and all(d.channels is not None for d in descriptors):
            table.fused = FusedTable.from_descriptors(descriptors)
        return table

    @classmethod
    def from_packed(cls, counts, features, signature=None, fused: FusedTable | None = None) -> "DescriptorTable":
        """From ``counts`` (N,) and the rows of all entries stacked, ``features`` (Σ counts, 3)
        (and their fused channels, when they have them)."""
        counts = np.asarray(counts, dtype=np.int64)
        features = feature_array(features)
        if (counts < 0).any() or counts.sum() != len(features):
            raise ValueError("packed descriptor counts do not match the feature rows")
        self = cls.__new__(cls)
        self.counts, self.signature, self.fused = counts, signature, fused
        self.groups = rows_by_count(counts, features)
        return self

    def __len__(self) -> int:
        return len(self.counts)

    def nearest(self, query, method: str = PAPER_METHOD, k: int = DEFAULT_TOP_K, counts=None):
        """The ``k`` entries with the smallest D (among groups of the sizes in ``counts``).

        "paper" scores every candidate (one vectorised pass per group).
        "optimal" is exact too, but by branch and bound: a cheap lower bound
        for every candidate, then exact assignments in order of the bound
        until no remaining bound can beat the k-th best.
        """
        if method == "fused":
            pool = None if counts is None else np.concatenate(
                [self.groups[n][0] for n in self.groups if n in counts] or [np.zeros(0, np.int64)])
            return self._fused_table().nearest(query, k, candidates=pool)
        if method != "optimal":
            d = self.dissimilarities(query, method, counts)
            keep = np.isfinite(d)
            return _top(np.flatnonzero(keep), d[keep], k)
        q = feature_array(query)
        groups = [(n, pos, stack) for n, (pos, stack) in self.groups.items() if counts is None or n in counts]
        if not groups or k < 1:
            return []
        bounds = np.concatenate([assignment_lower_bounds(q, stack) for _, _, stack in groups])
        gid = np.concatenate([np.full(len(pos), i) for i, (_, pos, _) in enumerate(groups)])
        row = np.concatenate([np.arange(len(pos)) for _, pos, _ in groups])
        position = np.concatenate([pos for _, pos, _ in groups])

        def exact(chunk):
            out = np.empty(len(chunk))
            for i in np.unique(gid[chunk]):
                sel = gid[chunk] == i
                out[sel] = optimal_dissimilarities(q, groups[i][2][row[chunk[sel]]])
            return out

        found, dist = top_k_by_bound(bounds, exact, k)
        return _top(position[found], dist, k)

    def dissimilarities(self, query, method: str = PAPER_METHOD, counts=None) -> np.ndarray:
        """D(query, entry) for every entry -> (N,); with ``counts`` only groups of those sizes (others inf)."""
        _check_method(method)
        if method == "fused":
            out = self._fused_table().dissimilarities(query)
            if counts is not None:
                out[~np.isin(self.counts, list(counts))] = np.inf
            return out
        q = feature_array(query)
        batch = paper_dissimilarities if method == "paper" else optimal_dissimilarities
        out = np.full(len(self.counts), np.inf)
        for n, (pos, stack) in self.groups.items():
            if counts is None or n in counts:
                out[pos] = batch(q, stack)
        return out


    def _fused_table(self) -> FusedTable:
        if self.fused is None:
            raise ValueError(NEEDS_CHANNELS.format(which="library descriptors"))
        return self.fused


def _check_method(method):
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")


def rank(query, library, method: str = DEFAULT_METHOD, top_k: int = DEFAULT_TOP_K,
         index_tolerance: int | None | str = AUTO_TOLERANCE, rerank: bool | None = False):
    """Rank ``library`` (descriptors, feature arrays or a DescriptorTable) against ``query``.

    Returns up to ``top_k`` :class:`Ranked` entries sorted by (tier, D).
    ``method``: ``"fused"`` by default, which needs descriptors with channels (what :func:`~..analyse`
    and :func:`~..describe` make by default); ``"paper"`` and ``"optimal"`` also take feature arrays.
    ``index_tolerance=None`` skips the indexing step (a linear scan; every entry tier 0);
    ``"auto"``: see :func:`~..parameters.index_tolerance_for`. ``rerank``: re-order each tier's
    best :data:`~..parameters.RERANK_DEPTH` by the neighbourhood graph of those results (:mod:`.rerank`;
    D is then the re-ranked d*; any beyond them follow by D); fused only. False by default here (the
    core's functions rank plainly); None: :data:`~..parameters.DEFAULT_RERANK`, the user-facing default.
    """
    _check_method(method)
    if rerank and method != "fused":
        raise ValueError(f"re-ranking uses the fused method's neighbourhoods, not the {method!r} method's")
    rerank = (DEFAULT_RERANK if rerank is None else bool(rerank)) and method == "fused"
    index_tolerance = index_tolerance_for(check_index_tolerance(index_tolerance), method)
    if isinstance(library, DescriptorTable):
        table = library
    else:
        library = list(library)
        is_desc = len(library) > 0 and all(hasattr(x, "signature") for x in library)
        table = DescriptorTable.from_descriptors(library) if is_desc else DescriptorTable(library)
    signature = getattr(query, "signature", None)
    if signature is not None and table.signature is not None and signature != table.signature:
        raise ValueError(f"query parameters {signature} differ from the library's {table.signature}")
    top_k = int(top_k)
    if top_k < 1 or len(table) == 0:
        return []
    nq = len(feature_array(query))

    def nearest(k, counts=None):
        if not rerank:
            return table.nearest(query, method, k, counts)
        # The best RERANK_DEPTH re-ordered, any asked for beyond them after, by D: the graph's cost is
        # O(depth²) assignments, whatever top_k is.
        found = table.nearest(query, method, max(k, RERANK_DEPTH), counts)
        positions = [p for p, _ in found[:RERANK_DEPTH]]
        head = reranked(positions, [d for _, d in found[:RERANK_DEPTH]], result_distances(table.fused, positions))
        return (head + found[RERANK_DEPTH:])[:k]

    if index_tolerance is None:
        return [Ranked(p, d) for p, d in nearest(top_k)]
    near = {n for n in table.groups if abs(n - nq) <= index_tolerance}
    result = [Ranked(p, d, TIER_INDEXED) for p, d in nearest(top_k, near)]
    if len(result) < top_k:
        result += [Ranked(p, d, TIER_OUTSIDE) for p, d in nearest(top_k - len(result), set(table.groups) - near)]
    return result


def _top(positions: np.ndarray, d: np.ndarray, k: int):
    if len(positions) == 0:
        return []
    k = min(k, len(positions))
    if k < len(d):
        kth = d[np.argpartition(d, k - 1)[k - 1]]
        part = np.flatnonzero(d <= kth)  # everything tied with the k-th too
    else:
        part = np.arange(len(d))
    # Ties broken by position, so the order is reproducible.
    order = part[np.lexsort((positions[part], d[part]))][:k]
    return [(int(positions[i]), float(d[i])) for i in order]


def dissimilarity(a, b, method: str = PAPER_METHOD) -> float:
    """D(G, G') between two descriptors (or, for the endpoint methods, feature arrays) by ``method``."""
    _check_method(method)
    if method == "fused":
        return fused_dissimilarity(a, b)
    return matching.dissimilarity(a, b, method)


def dissimilarity_matrix(descriptors, method: str = PAPER_METHOD) -> np.ndarray:
    """(N, N) matrix of D(descriptors[i], descriptors[j]), one vectorised pass per row and group."""
    _check_method(method)
    descriptors = list(descriptors)
    if method == "fused":
        table = FusedTable.from_descriptors(descriptors)
        return np.array([table.dissimilarities(d) for d in descriptors]).reshape(len(descriptors), -1)
    feats = [feature_array(d) for d in descriptors]
    table = DescriptorTable(feats)
    return np.array([table.dissimilarities(f, method) for f in feats]).reshape(len(feats), len(feats))
