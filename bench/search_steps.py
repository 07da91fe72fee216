"""How soon Esc answers: the longest gap between two steps of a folder search, as the panel runs it.

    .venv/bin/python bench/search_steps.py [--files 1000]

The panel's Find Similar runs ``api.search_steps`` a tick (0.05 s) at a
time, and Esc is read between ticks, so Esc waits at most a tick plus the
longest step. On a folder of ``--files`` small OBJ files (tori of a few
hundred vertices): the first search (every file walked, hashed and
described) and a second one (nothing changed: walk and stat only), each
with its step count, its longest step, its whole time, and the longest
step as a share of the whole, measured in the same run.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def write_obj(path: str, v: np.ndarray, t: np.ndarray) -> None:
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in t]
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def timed_steps(steps):
    """(number of steps, longest gap s, what came before it, whole s); the last gap is up to the matches."""
    gaps, names, t_last, t0 = [], [], time.perf_counter(), time.perf_counter()
    while True:
        try:
            names.append(str(next(steps)[2]))
        except StopIteration:
            names.append("(ranking)")
            gaps.append(time.perf_counter() - t_last)
            k = int(np.argmax(gaps))
            return len(gaps) - 1, gaps[k], f"step {k}: {os.path.basename(names[k])}", time.perf_counter() - t0
        now = time.perf_counter()
        gaps.append(now - t_last)
        t_last = now


def main():
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="reeb-bench-user-"))
    from reeb_addon import api, shapes
    from reeb_addon.core import describe

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--files", type=int, default=1000)
    args = ap.parse_args()
    folder = tempfile.mkdtemp(prefix="reeb-bench-folder-")
    for k in range(args.files):
        v, t = shapes.torus(1.0, 0.2 + 0.2 * (k % 7) / 7, 16 + k % 5, 8)
        write_obj(os.path.join(folder, f"shape_{k:04d}.obj"), v, t)
    query = describe(*shapes.torus(1.0, 0.3, 20, 10))
    print("| search | steps | longest step ms | longest step ends at | whole s | longest / whole |")
    print("|---|--:|--:|---|--:|--:|")
    for label in ("first (index every file)", "again (nothing changed)"):
        n, longest, where, whole = timed_steps(api.search_steps(query, folder, top_k=10))
        print(f"| {label} | {n} | {1000 * longest:.1f} | {where} | {whole:.2f} | {longest / whole:.4f} |")


if __name__ == "__main__":
    main()
