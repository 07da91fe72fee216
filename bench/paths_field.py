"""The paths channel's skeleton on the proxy or on the full mesh, and how its endpoint count holds under pose.

    .venv/bin/python bench/paths_field.py [--real-poses 9]

On the real-mesh pose set (bench/real_poses.py: each real mesh and its copies
re-posed along its own skeleton) the paths channel's intrinsic field
(core/descriptors/intrinsic_field.py) is turned into a skeleton two ways: on the
spectrum's QEM proxy (the default) and on the full mesh, each vertex taking
the field of its nearest proxy vertex. For each: the paths channel alone as a
ranking (leave-one-out NN, FT, mAP, as bench/retrieval.py measures them), the
time per shape of field + skeleton + profiles (best of one, same run), and the
share of re-posed copies whose endpoint count equals their original's; the
paper's skeleton (the drawn one) is shown beside for that share.

:func:`centre_variant` sets, for a measurement, the field's centre (core/descriptors/intrinsic_field.py):
the temperature of its soft minimum (``CENTRE_TEMPERATURE``): ``vertex`` (0: d_B from each part's vertex
of least mean squared distance, the root there: the default), ``mean`` (inf: the plain mean in
the embedding), ``soft:τ``; or the valley's depth (``VALLEY_DEPTH``): ``valley:δ``, d_B to the set
E <= E_min + δ (Ē − E_min), the root at its weights' centroid; or ``default``
(``bench/storage_invariance.py --centre``).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import real_poses  # noqa: E402
from sets import measures, rankings  # noqa: E402
from reeb_addon.core import DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION, analyse  # noqa: E402
from reeb_addon.core.descriptors.features import endpoint_features  # noqa: E402
from reeb_addon.core.descriptors import intrinsic_field as field_module  # noqa: E402
from reeb_addon.core.descriptors.intrinsic_field import BIHARMONIC_UNIT, intrinsic_field, intrinsic_profiles  # noqa: E402
from reeb_addon.core.mesh.kernels import triangle_areas  # noqa: E402
from reeb_addon.core.descriptors.path_profiles import path_profiles, profile_distances  # noqa: E402
from reeb_addon.core.skeleton.pruning import prune  # noqa: E402
from reeb_addon.core.skeleton.reeb import skeleton_of_checked  # noqa: E402
from reeb_addon.core.descriptors.spectrum import _main_parts, laplace_eigenpairs, surface_proxy  # noqa: E402
from reeb_addon.core.mesh.weld import geometric_order  # noqa: E402


@contextlib.contextmanager
def centre_variant(name: str):
    """The paths field's centre while inside: ``default`` (the core's), ``vertex`` (τ 0, the vertex of least
    mean squared distance, today's default), ``mean`` (τ inf, the plain mean in the embedding), ``soft:τ``,
    or ``valley:δ`` (the distance to the valley E <= E_min + δ (Ē − E_min))."""
    saved = field_module.CENTRE_TEMPERATURE, field_module.VALLEY_DEPTH
    if name.startswith("valley:"):
        field_module.CENTRE_TEMPERATURE, field_module.VALLEY_DEPTH = 0.0, float(name.split(":")[1])
    elif name != "default":
        named = {"vertex": 0.0, "mean": np.inf}
        field_module.VALLEY_DEPTH = 0.0
        field_module.CENTRE_TEMPERATURE = named[name] if name in named else float(name.split(":")[1])
    try:
        yield
    finally:
        field_module.CENTRE_TEMPERATURE, field_module.VALLEY_DEPTH = saved


def in_proxy_units(v, t):
    """``v`` in the units of the eigenpairs' proxy (which is the proxy centred and scaled to unit area)."""
    proxy, proxy_t = surface_proxy(v, t)
    proxy, proxy_t, _ = _main_parts(proxy, proxy_t)
    return (v - proxy.mean(axis=0)) / np.sqrt(triangle_areas(proxy, proxy_t).sum())


def full_mesh_profiles(unit_v, t, pairs):
    """The intrinsic field carried to the full mesh (nearest proxy vertex), its skeleton's profiles there."""
    values, _, top = intrinsic_field(pairs)
    f = values[cKDTree(pairs.vertices).query(unit_v)[1]]
    raw = skeleton_of_checked(unit_v, t.astype(np.int32), f, unit_v[np.argmin(f)], DEFAULT_RESOLUTION)
    pruned = prune(raw, DEFAULT_PRUNE_THRESHOLD)
    ends = endpoint_features(pruned, return_nodes=True)[1]
    return path_profiles(pruned, ends, BIHARMONIC_UNIT * top)


def ranking_scores(profiles, loops, labels) -> dict:
    n = len(profiles)
    dist = np.array([[profile_distances(profiles[i], profiles[j][None], loops[i], [loops[j]])[0]
                      for j in range(n)] for i in range(n)])
    return measures(rankings(dist), labels)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--real-poses", type=int, default=9)
    args = ap.parse_args()
    shapes = real_poses.make(args.real_poses)
    labels = np.array([name for name, _, _ in shapes])
    found = {"proxy": [], "full mesh": []}
    seconds = {"proxy": 0.0, "full mesh": 0.0}
    paper_counts, loops = [], []
    for _, v, t in shapes:
        a = analyse(v, t, channels=False)
        paper_counts.append(len(a.endpoint_nodes))
        loops.append(a.descriptor.n_loops)
        t_sorted = geometric_order(v, t)[0]
        pairs = laplace_eigenpairs(v, t_sorted)
        unit_v = in_proxy_units(v, t_sorted)
        for name, make in (("proxy", lambda: intrinsic_profiles(pairs, DEFAULT_RESOLUTION, DEFAULT_PRUNE_THRESHOLD)),
                           ("full mesh", lambda: full_mesh_profiles(unit_v, t_sorted, pairs))):
            t0 = time.perf_counter()
            found[name].append(make())
            seconds[name] += time.perf_counter() - t0
    original = np.r_[True, labels[1:] != labels[:-1]]
    first = np.maximum.accumulate(np.where(original, np.arange(len(labels)), 0))

    def kept(counts):
        counts = np.asarray(counts)
        return float((counts[~original] == counts[first][~original]).mean())

    print(f"real-pose, {len(labels)} shapes in {len(set(labels))} classes\n")
    print("| paths skeleton | NN | FT | mAP | ms per shape | re-posed copies keeping the endpoint count |")
    print("|---|--:|--:|--:|--:|--:|")
    for name, profiles in found.items():
        m = ranking_scores(profiles, loops, labels)
        print(f"| intrinsic, on the {name} | {m['NN']:.3f} | {m['FT']:.3f} | {m['mAP']:.3f} | "
              f"{1000 * seconds[name] / len(labels):.0f} | {kept([len(p) for p in profiles]):.0%} |")
    print(f"| the paper's (drawn) skeleton | | | | | {kept(paper_counts):.0%} |")


if __name__ == "__main__":
    main()
