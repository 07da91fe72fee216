"""Loops that a band hides: extra cut levels for handles that fit inside one band (our addition to
Algorithm 1; ``refine_loops=False`` keeps the paper's R equal bands).

On a closed surface the graph of band components is a tree plus one cycle per
handle, *unless* a whole handle fits inside one band (its component then has
genus > 0). Per band, that hidden genus is ``(2 n_k - B_k - χ_k) / 2`` with
``n_k`` components, ``B_k`` level curves on its boundary and Euler
characteristic ``χ_k`` (the lower-star sum of PL Morse theory,
:func:`_lower_star_index`). When a closed part of the mesh has fewer skeleton
loops than handles (genus from ``V - E + F``, :func:`_part_genus`), the bands
that hide genus get extra cuts between consecutive saddle values of the field
in them (a handle shows once a cut separates its two saddles).

``cuts_for_hidden_loops(mesh, f (m,), graph, levels (b + 1,))`` -> (c,) new
cut levels, empty when no loop is missing.
"""

from __future__ import annotations

import numpy as np

from .band_graph import BandGraph, component_parts
from .mesh_arrays import MeshArrays

__all__ = ["cuts_for_hidden_loops"]

# Most cut levels one refinement adds inside one band.
_MAX_CUTS_PER_BAND = 16


def cuts_for_hidden_loops(mesh: MeshArrays, f: np.ndarray, graph: BandGraph, levels: np.ndarray) -> np.ndarray:
    """New cut levels inside the bands that hide handles of closed parts missing loops; may be empty."""
    missing, vpart, part = _parts_missing_loops(mesh, graph)
    if len(missing) == 0:
        return np.empty(0)
    # Hidden genus per band, over the parts that miss loops: (2 n_k - B_k - χ_k) / 2.
    nb = graph.n_bands
    in_missing = np.isin(part, missing)
    vmask = vpart >= 0
    vmask[vmask] = np.isin(vpart[vmask], missing)
    index = _lower_star_index(mesh, f, vmask)
    chi = np.bincount(graph.band, weights=index, minlength=nb)[:nb]
    n_k = np.bincount(graph.comp_band[in_missing], minlength=nb)
    lv = graph.curve_level[in_missing[graph.curve_lower]]
    b_k = np.bincount(lv, minlength=nb + 1)[:nb] + np.bincount(lv - 1, minlength=nb)[:nb]
    hidden = np.flatnonzero((2 * n_k - b_k - chi) / 2.0 > 0.25)
    return _saddle_cuts(f, graph.band, index < 0, hidden, levels)


def _parts_missing_loops(mesh: MeshArrays, graph: BandGraph):
    """(closed parts with fewer loops than handles, part of each vertex (m,) (-1 unused), part of each component)."""
    n_parts, part = component_parts(graph)
    # Multigraph cycle rank per part: curves - components + 1.
    loops = (np.bincount(part[graph.curve_lower], minlength=n_parts)
             - np.bincount(part, minlength=n_parts) + 1)
    # Cheap estimate first: on a closed surface E = 3F/2, so χ = V - F/2.
    nv = np.bincount(part, weights=graph.comp_vertices, minlength=n_parts)
    if n_parts == 1:
        vpart = tpart = None
        nf = np.array([len(mesh.tri)])
    else:
        vpart = np.full(mesh.m, -1, np.int64)
        vpart[mesh.referenced] = part[graph.labels[: mesh.m][mesh.referenced]]
        tpart = vpart[mesh.t0]
        nf = np.bincount(tpart, minlength=n_parts)
    genus_bound = 1.0 - (nv - 0.5 * nf) / 2.0
    if not (genus_bound > loops + 0.25).any():
        return np.empty(0, np.int64), vpart, part
    if vpart is None:
        vpart = np.where(mesh.referenced, 0, -1)
        tpart = np.zeros(len(mesh.tri), np.int64)
    genus, closed = _part_genus(mesh, vpart, tpart, n_parts)
    return np.flatnonzero(closed & (genus > loops)), vpart, part


def _saddle_cuts(f, band, saddle, hidden, levels) -> np.ndarray:
    """Cuts between consecutive saddle values of each band in ``hidden`` (its middle if it has fewer than two)."""
    cuts = []
    for k in hidden:
        vals = np.unique(f[saddle & (band == k)])
        if len(vals) < 2:
            cuts.append([0.5 * (levels[k] + levels[k + 1])])
            continue
        mids = 0.5 * (vals[1:] + vals[:-1])
        if len(mids) > _MAX_CUTS_PER_BAND:
            mids = np.quantile(mids, np.linspace(0, 1, _MAX_CUTS_PER_BAND))
        cuts.append(mids)
    return np.concatenate(cuts) if cuts else np.empty(0)


def _part_genus(mesh: MeshArrays, vpart, tpart, n_parts):
    """Genus and closedness of each part from V - E + F (exact edge count)."""
    lo = np.minimum(mesh.hu, mesh.hv).astype(np.int64)
    hi = np.maximum(mesh.hu, mesh.hv).astype(np.int64)
    keys, counts = np.unique(lo * mesh.m + hi, return_counts=True)
    epart = vpart[keys // mesh.m]
    open_or_fin = np.bincount(epart[counts != 2], minlength=n_parts) > 0
    nv = np.bincount(vpart[mesh.referenced], minlength=n_parts)
    ne = np.bincount(epart, minlength=n_parts)
    nf = np.bincount(tpart, minlength=n_parts)
    chi = nv - ne + nf
    return (2 - chi) // 2, ~open_or_fin


def _lower_star_index(mesh: MeshArrays, f: np.ndarray, vmask: np.ndarray) -> np.ndarray:
    """PL critical index of each vertex (m,), 1 - (lower edges) + (lower triangles), 0 outside ``vmask``.

    Vertices are ordered by (field, index) so that every simplex has one top
    vertex; summed over a band this is the band's Euler characteristic.
    """
    order = np.lexsort((np.arange(mesh.m), f))
    rank = np.empty(mesh.m, np.int64)
    rank[order] = np.arange(mesh.m)
    # Each edge of a closed surface appears as two half-edges: count halves.
    top_e = np.where(rank[mesh.hu] > rank[mesh.hv], mesh.hu, mesh.hv)
    top_t = mesh.tri[np.arange(len(mesh.tri)), rank[mesh.tri].argmax(axis=1)]
    w = 1.0 - 0.5 * np.bincount(top_e, minlength=mesh.m) + np.bincount(top_t, minlength=mesh.m)
    w[~vmask] = 0.0
    return w
