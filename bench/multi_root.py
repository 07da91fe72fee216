"""Several roots for the paths field (issue 30 item 3, an experiment in bench code; not the descriptor).

The paths channel's field is the biharmonic distance from one centre, the proxy vertex of least
E = |e(x)|² in the biharmonic embedding (core/descriptors/intrinsic_field.py). Where E has two wells of
near-equal depth far apart (the real dino and bear) another triangulation flips the argmin. Here each
shape keeps up to H path-profile sets, one per **well**: the local minima of E on the proxy's vertex
graph of the root's part (a vertex below each of its neighbours, ties by index), in order of depth
(E − E_min) / (Ē − E_min) (Ē the part's M-weighted mean of E), kept where the depth is <= δ and, greedily
in that order, where the well lies at least ``separation`` (in √area: the proxy has unit area) from every
well kept before (non-maximum suppression); the deepest is today's centre, so its set is today's profiles
(checked to the byte). Each well's set is the field from that vertex, its skeleton and profiles exactly as
today (:func:`~reeb_addon.core.descriptors.intrinsic_field.profiles_from_centres`; other loose parts keep
their own centres). The paths distance of two shapes is the least over the pairs of sets of today's paths
distance; the other channels are today's.

``capturing()`` wraps the channels' profiles so that every describe in it also records its shape's
:class:`Wells` (the eigenpairs are the descriptor's own); ``Wells.sets(δ, H, separation)`` the profile
sets; ``fused_multi(a, wells_a, b, wells_b, choices)`` {choice: fused D on the pair scales}.
Used by ``bench/storage_invariance.py --roots`` and ``bench/multi_root_retrieval.py``. Run alone it prints
the cost (describe, and what the wells add: finding them, one field + skeleton + profiles each):

    .venv/bin/python bench/multi_root.py [--sizes 50000] [--repeat 3] [--choice 0.1:4:0.1]

and with ``--cylinder`` the fused D of tests/test_core_fusion.py's 64-vertex cylinder, caps fanned against
stripped, with one root and with the choice.
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass, replace

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from reeb_addon.core.descriptors import channels as channels_module  # noqa: E402
from reeb_addon.core.descriptors.intrinsic_field import _parts, profiles_from_centres  # noqa: E402
from reeb_addon.core.search.fusion import PAIR_SCALES, FusedTable, combine_rows  # noqa: E402

# The grid the choice set chooses in (in units of E's spread, √area, wells).
DEPTHS = (0.001, 0.003, 0.01, 0.03, 0.1, 0.3)
SEPARATIONS = (0.05, 0.1, 0.2)
MOST = (2, 3, 4, 6)
MOST_WELLS = max(MOST)


@dataclass
class Wells:
    """One shape's wells: for each separation, the suppressed wells in order of depth, (vertex, depth);
    ``profiles`` {vertex: (n, PROFILE_SIZE)} the path profiles from each (the first is today's)."""

    by_separation: dict
    profiles: dict

    def sets(self, depth: float, most: int, separation: float) -> list:
        """The profile sets of the wells within ``depth`` (at most ``most``), deepest first."""
        kept = [v for v, d in self.by_separation[separation] if d <= depth][:most]
        return [self.profiles[v] for v in kept]

    def count(self, depth: float, most: int, separation: float) -> int:
        return len(self.sets(depth, most, separation))


def local_minima(pairs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wells (w,) the root part's proxy vertices below all their neighbours, deepest first; their depths
    (w,) (E − E_min) / (Ē − E_min); each part's centre (parts,), the vertex of least E as today)."""
    values, vectors = pairs.values[pairs.n_parts:], pairs.vectors[:, pairs.n_parts:]
    embedded = vectors / np.maximum(values, 1e-12)[None, :]
    energy = np.einsum("ij,ij->i", embedded, embedded)
    part = _parts(pairs)
    order = np.lexsort((energy, part))                       # today's centre: the first of least E per part
    centres = order[np.r_[True, part[order[1:]] != part[order[:-1]]]]
    rank = np.empty(len(energy), np.int64)
    rank[np.lexsort((np.arange(len(energy)), energy))] = np.arange(len(energy))
    t = np.asarray(pairs.triangles, np.int64)
    a, b = t.ravel(), t[:, [1, 2, 0]].ravel()
    lowest = np.full(len(energy), np.iinfo(np.int64).max)
    np.minimum.at(lowest, a, rank[b])
    np.minimum.at(lowest, b, rank[a])
    root_part = part == part[centres[0]]
    wells = np.flatnonzero((rank < lowest) & root_part)
    wells = wells[np.argsort(rank[wells])]
    mass = pairs.mass * root_part
    mean = float((mass * energy).sum() / mass.sum())
    least = energy[centres[0]]
    depth = (energy[wells] - least) / max(mean - least, 1e-300)
    return wells, depth, centres


def wells_of(pairs, resolution, prune_threshold, depths=DEPTHS, separations=SEPARATIONS,
             most=MOST_WELLS) -> Wells:
    """:class:`Wells` of one shape for every separation of the grid, with their profiles."""
    wells, depth, centres = local_minima(pairs)
    by_separation = {s: suppressed(wells, depth, pairs.vertices, max(depths), s, most) for s in separations}
    profiles = {}
    for v in {v for kept in by_separation.values() for v, _ in kept}:
        at = centres.copy()
        at[0] = v
        profiles[v] = profiles_from_centres(pairs, at, resolution, prune_threshold)
    return Wells(by_separation, profiles)


def suppressed(wells, depth, positions, deepest: float, separation: float, most: int) -> list:
    """[(vertex, depth)] the wells (deepest first) within ``deepest``, each kept if at least ``separation``
    from every well kept before (greedy non-maximum suppression), at most ``most``."""
    kept = []
    for v, d in zip(wells[depth <= deepest], depth[depth <= deepest]):
        if all(np.linalg.norm(positions[v] - positions[u]) >= separation for u, _ in kept):
            kept.append((int(v), float(d)))
        if len(kept) == most:
            break
    return kept


@contextlib.contextmanager
def capturing(enabled: bool = True):
    """Inside, every descriptor's channels also record the shape's :class:`Wells` (appended to the list
    yielded); the deepest well's profiles are checked to be the descriptor's, to the byte. Not
    ``enabled``: nothing is recorded and the list holds one None."""
    original = channels_module.intrinsic_profiles
    found = []
    if not enabled:
        yield [None]
        return

    def profiles_and_wells(pairs, resolution, prune_threshold):
        today = original(pairs, resolution, prune_threshold)
        if pairs is None or pairs.vertices is None or len(pairs.values) <= pairs.n_parts:
            found.append(None)
            return today
        wells = wells_of(pairs, resolution, prune_threshold)
        first = wells.by_separation[SEPARATIONS[0]][0][0]
        assert wells.profiles[first].tobytes() == today.tobytes(), "the deepest well is not today's centre"
        found.append(wells)
        return today

    channels_module.intrinsic_profiles = profiles_and_wells
    try:
        yield found
    finally:
        channels_module.intrinsic_profiles = original


def with_profiles(d, profiles):
    """The descriptor ``d`` with its paths profiles replaced."""
    return replace(d, channels=replace(d.channels, profiles=profiles))


def paths_table(a, sets_a, b, sets_b) -> np.ndarray:
    """(len(sets_a), len(sets_b)) today's paths distance between every pair of profile sets."""
    tables = [FusedTable.from_descriptors([with_profiles(b, p)]) for p in sets_b]
    return np.array([[t.channel_rows(with_profiles(a, p))["paths"][0] for t in tables] for p in sets_a])


def choices(depths=DEPTHS, most=MOST, separations=SEPARATIONS) -> list:
    return [(d, h, s) for d in depths for h in most for s in separations]


def fused_multi(a, wells_a, b, wells_b, chosen) -> dict:
    """{(δ, H, separation): fused D on the pair scales with the least paths distance over the pairs of
    the two shapes' sets}, and under ``None`` today's (one root)."""
    rows = FusedTable.from_descriptors([b]).channel_rows(a)
    out = {None: float(combine_rows(rows, PAIR_SCALES)[0])}
    if wells_a is None or wells_b is None:
        return out | {c: out[None] for c in chosen}
    cache = {}
    for choice in chosen:
        d, h, s = choice
        key_a, key_b = [v for v, e in wells_a.by_separation[s] if e <= d][:h], \
            [v for v, e in wells_b.by_separation[s] if e <= d][:h]
        for va in key_a:
            for vb in key_b:
                if (va, vb) not in cache:
                    cache[(va, vb)] = paths_table(a, [wells_a.profiles[va]], b, [wells_b.profiles[vb]])[0, 0]
        least = min(cache[(va, vb)] for va in key_a for vb in key_b)
        out[choice] = float(combine_rows(dict(rows, paths=np.array([least])), PAIR_SCALES)[0])
    return out


def _cost(sizes, repeat, choice):
    """Print, per mesh and size, the describe time and what the wells of ``choice`` add (best of ``repeat``,
    same process): finding them, and one field + skeleton + profiles per extra well on the proxy."""
    import time

    import sized_meshes
    from reeb_addon.core import DEFAULT_PRUNE_THRESHOLD as prune, DEFAULT_RESOLUTION as bands, describe
    from reeb_addon.core.descriptors.spectrum import laplace_eigenpairs

    def best(f):
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = f()
            times.append(time.perf_counter() - t0)
        return min(times), out

    print("| mesh | vertices | proxy vertices | describe, ms | finding the wells, ms | wells (δ, H, sep "
          f"{choice}) | each extra well, ms | describe + extra wells / describe |\n|---|--:|--:|--:|--:|--:|--:|--:|")
    for size in sizes:
        for name, make in (("torus", sized_meshes.torus_of), ("genus-2", sized_meshes.genus2_of)):
            v, t = make(size)
            whole, _ = best(lambda: describe(v, t))
            pairs = laplace_eigenpairs(v, t)
            finding, (wells, depth, centres) = best(lambda: local_minima(pairs))
            kept = [w for w, _ in suppressed(wells, depth, pairs.vertices, choice[0], choice[2], choice[1])]
            each = []
            for w in kept[1:]:
                at = centres.copy()
                at[0] = w
                each.append(best(lambda: profiles_from_centres(pairs, at, bands, prune))[0])
            extra = finding + sum(each)
            print(f"| {name} | {len(v):,} | {len(pairs.vertices):,} | {1000 * whole:.0f} | {1000 * finding:.1f} | "
                  f"{len(kept)} | {1000 * np.mean(each) if each else float('nan'):.0f} | "
                  f"{(whole + extra) / whole:.3f} |", flush=True)


def _cylinder(choice):
    """Print the fused D of the 64-vertex cylinder of tests/test_core_fusion.py, caps fanned against caps
    stripped (the test's own functions), with one root and with ``choice``, and its wells."""
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
    from test_core_fusion import _cylinder_polygons, _fan, _strip
    from reeb_addon.core import describe

    v, quads, caps = _cylinder_polygons()
    one = np.concatenate([np.concatenate([_fan(q) for q in quads])] + [_fan(c) for c in caps])
    other = np.concatenate([np.concatenate([_fan(q, 1) for q in quads])] + [_strip(c) for c in caps])
    with capturing() as wells:
        a, b = describe(v, one), describe(v, other)
    d = fused_multi(a, wells[0], b, wells[1], [choice])
    print(f"cylinder, caps fanned against stripped: one root {d[None]:.4f}, δ H sep {choice}: {d[choice]:.4f}, "
          f"wells {wells[0].count(*choice)} and {wells[1].count(*choice)}")


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="the cost of several roots (bench/multi_root.py's docstring)")
    ap.add_argument("--sizes", nargs="+", type=int, default=[50000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--choice", default="0.1:4:0.1", help="δ:H:separation")
    ap.add_argument("--cylinder", action="store_true", help="the test's 64-vertex cylinder instead of the cost")
    a = ap.parse_args()
    d, h, s = a.choice.split(":")
    sys.path.insert(0, os.path.dirname(__file__))
    if a.cylinder:
        _cylinder((float(d), int(h), float(s)))
    else:
        _cost(a.sizes, a.repeat, (float(d), int(h), float(s)))
