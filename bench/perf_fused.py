"""Cost of the fused descriptor per shape, next to ``analyse`` on the same mesh, in the same run.

    .venv/bin/python bench/perf_fused.py [--sizes 50000 1000000] [--repeat 3]

For each mesh (the torus and genus-2 surface of bench/perf_core.py): the best
time of ``analyse`` (field, skeleton, pruning, the paper's features) and of
``describe`` with every channel (the fused descriptor), each channel's share,
their ratio, and the peak memory of one ``describe`` (tracemalloc, numpy's
allocations included). The spectrum column is the eigenpairs on the QEM proxy
and the heat-kernel histograms from them; the SH + D2 column, both from one set
of surface samples, runs beside the spectrum inside ``describe`` (a second
thread), so the columns add up to more than the channels' share; the paths column the intrinsic field
and its skeleton's profiles from those eigenpairs (core/descriptors/intrinsic_field.py),
with its own ratio to analyse (target <= 1x at 50k). Targets: fused <= 10x
analyse at 50k vertices and <= 4x at 1M with the machine's default BLAS threads
(set nothing in the environment: ``describe`` limits its own, core/mesh/threads.py);
peak memory at 1M <= 1.5 GB. The last columns time ``describe`` again with the
spectrum's BLAS limit lifted to two threads (what ``describe`` did before the
limit), in the same alternation, and the ratio of the two; the load average at
the start and end of each mesh is printed, so an idle run and a loaded one can be
told apart.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from sized_meshes import genus2_of, torus_of  # noqa: E402
from timing import best_of  # noqa: E402
from reeb_addon.core import DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION, analyse  # noqa: E402
from reeb_addon.core.descriptors.extrinsic import extrinsic_channels  # noqa: E402
from reeb_addon.core.descriptors.heat_kernel import heat_kernel_histograms  # noqa: E402
from reeb_addon.core.descriptors.intrinsic_field import intrinsic_profiles  # noqa: E402
from reeb_addon.core.descriptors import channels  # noqa: E402
from reeb_addon.core.descriptors.spectrum import laplace_eigenpairs  # noqa: E402
from reeb_addon.core.mesh import threads  # noqa: E402
from reeb_addon.core.mesh.kernels import triangle_areas  # noqa: E402

TARGET_RATIO = {50_000: 10.0, 1_000_000: 4.0}


def _limited_eigenpairs(v, t, area):
    """The spectrum's eigenpairs as ``describe`` computes them: one BLAS thread, the mesh's area given
    (without it the 1M proxy's clustering sums the areas over the canonical-axes copy of the vertices,
    an (m, 3) array in column order, whose row gathers cost ~5 s at 1M)."""
    with threads.blas_threads_at_most(1):
        return laplace_eigenpairs(v, t, area=area)


def _alternating(v, t, repeat):
    """Best seconds of ``analyse``, ``describe`` and ``describe`` without its BLAS limit, taken in turn
    (so a burst of load on the machine falls on all three alike)."""
    best = [np.inf] * 3
    limited = channels.blas_threads_at_most
    for _ in range(repeat):
        for k in range(3):
            if k == 2:      # lift the limit: the block asks as many threads as BLAS starts with (2 here)
                channels.blas_threads_at_most = lambda n: threads.blas_threads_at_most(os.cpu_count() or 1)
            t0 = time.perf_counter()
            analyse(v, t, channels=k > 0)
            best[k] = min(best[k], time.perf_counter() - t0)
            channels.blas_threads_at_most = limited
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[50_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print("| mesh | vertices | analyse ms | fused ms | spectrum + HKS ms | SH + D2 ms | paths ms | paths / analyse | "
          "ratio | target | peak MiB | fused, 2 BLAS threads ms | ratio | limit / none | load |")
    print("|---|--:|--:|--:|--:|--:|--:|--:|--:|---|--:|--:|--:|--:|---|")
    for n in args.sizes:
        for name, make in (("torus", torus_of), ("genus-2", genus2_of)):
            v, t = make(n)
            load = os.getloadavg()[0]
            t_analyse, t_fused, t_two = _alternating(v, t, args.repeat)
            area = float(triangle_areas(np.asarray(v, np.float64), np.asarray(t).reshape(-1, 3)).sum())
            t_spec = best_of(lambda: heat_kernel_histograms(_limited_eigenpairs(v, t, area)), args.repeat)
            t_ext = best_of(lambda: extrinsic_channels(v, t), args.repeat)
            pairs = _limited_eigenpairs(v, t, area)
            t_paths = best_of(lambda: intrinsic_profiles(pairs, DEFAULT_RESOLUTION, DEFAULT_PRUNE_THRESHOLD),
                              args.repeat)
            tracemalloc.start()
            analyse(v, t, channels=True)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            ratio = t_fused / t_analyse
            target = TARGET_RATIO.get(min(TARGET_RATIO, key=lambda k: abs(k - n)))
            verdict = "ok" if ratio <= target else f"over {target:.0f}x"
            if n >= 1_000_000 and peak > 1.5 * 2**30:
                verdict += ", over 1.5 GB"
            print(f"| {name} | {len(v):,} | {1000 * t_analyse:.1f} | {1000 * t_fused:.1f} | {1000 * t_spec:.1f} | "
                  f"{1000 * t_ext:.1f} | {1000 * t_paths:.1f} | {t_paths / t_analyse:.2f} | {ratio:.2f} | {verdict} | "
                  f"{peak / 2**20:.0f} | {1000 * t_two:.1f} | {t_two / t_analyse:.2f} | {t_fused / t_two:.2f} | "
                  f"{load:.1f}-{os.getloadavg()[0]:.1f} |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
