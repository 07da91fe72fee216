"""How close the spectrum's proxy keeps the full mesh's spectrum, on the real meshes, and whether it moves
with rotation: the previous proxy (vertex clustering) against quadric decimation (core/descriptors/spectrum.py).

    .venv/bin/python bench/spectrum_proxy.py [--rotations 3]

Per real mesh of bench/real_meshes.py with more vertices than the proxy: the
mean |log ratio| of the first 24 normalized eigenvalues between the proxy and
the full mesh ("to full"), the largest over random rotations between the
rotated mesh's proxy spectrum and the unrotated one's ("rotation"), and the
proxy's Euler characteristic and non-manifold edges against the mesh's. Three
proxies: the previous one (connectivity-keeping vertex clustering to about
2,500 vertices), QEM to 2,500 vertices, and the default (QEM to
PROXY_VERTICES). Prints the medians and maxima over the meshes too.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import real_meshes  # noqa: E402
from reeb_addon.core import spectrum as S  # noqa: E402


def topology(t):
    """(Euler characteristic, edges in more than two triangles) of a triangle list."""
    t = np.asarray(t, np.int64)
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return len(np.unique(t)) - len(counts) + len(t), int((counts > 2).sum())


def clustering_proxy(v, t, target=2500):
    used = np.zeros(len(v), bool)
    used[t.ravel()] = True
    return S._clustered(v, t, int(used.sum()), v[used].min(axis=0), target, None)


def spectrum_of(pv, pt):
    return S.laplace_spectrum(pv, pt, proxy_vertices=10**9)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rotations", type=int, default=3)
    args = ap.parse_args()
    proxies = {"clustering 2,500 (previous)": clustering_proxy,
               "QEM 2,500": lambda v, t: S.surface_proxy(v, t, 2500),
               f"QEM {S.PROXY_VERTICES:,} (default)": lambda v, t: S.surface_proxy(v, t)}
    rng = np.random.default_rng(0)
    rotations = [np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(args.rotations)]
    print("| mesh | vertices | χ, non-manifold edges | " + " | ".join(
        f"{p}: to full / rotation / χ, nm" for p in proxies) + " |")
    print("|---|--:|---|" + "---|" * len(proxies))
    summary = {p: [] for p in proxies}
    for name, (v, t) in real_meshes.load().items():
        if len(v) <= 2500:
            continue
        full = S.laplace_spectrum(v, t, proxy_vertices=10**9)
        cells = []
        for label, make in proxies.items():
            pv, pt = make(v, t)
            own = spectrum_of(pv, pt)
            turned = max(S.spectrum_distance(own, spectrum_of(*make(v @ r.T, t))) for r in rotations)
            to_full = S.spectrum_distance(full, own)
            summary[label].append((to_full, turned))
            chi, nm = topology(pt)
            cells.append(f"{to_full:.4f} / {turned:.4f} / {chi}, {nm}")
        chi, nm = topology(t)
        print(f"| {name} | {len(v):,} | {chi}, {nm} | " + " | ".join(cells) + " |")
        sys.stdout.flush()
    print("\n| proxy | median to full | max to full | median rotation | max rotation |")
    print("|---|--:|--:|--:|--:|")
    for label, rows in summary.items():
        a = np.array(rows)
        print(f"| {label} | {np.median(a[:, 0]):.4f} | {a[:, 0].max():.4f} | {np.median(a[:, 1]):.4f} | "
              f"{a[:, 1].max():.4f} |")


if __name__ == "__main__":
    main()
