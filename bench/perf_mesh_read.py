"""Reading a mesh file against describing it: a 1M-vertex OFF must read in at most its fused descriptor's time.

    .venv/bin/python bench/perf_mesh_read.py [--vertices 1000000] [--repeat 2]

Writes the torus of bench/perf_core.py as OFF files (all triangles; and the
same surface with its quads kept, mixed with triangles, as real collections
mix polygon sizes), then times, in the same run: ``read_mesh_file`` of each
(the parse alone, and the library's weld of the result, ``core.mesh.weld``), and
``describe`` with every channel (the fused descriptor) of the mesh. Prints them
and the ratio parse / fused (target <= 1) and (parse + weld) / fused.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from sized_meshes import torus_of  # noqa: E402
from timing import best_of  # noqa: E402
from reeb_addon.core import analyse  # noqa: E402
from reeb_addon.core.mesh.weld import weld_coincident  # noqa: E402
from reeb_addon.library.mesh_files import read_mesh_file  # noqa: E402


def write_off(path, vertices, faces_by_size):
    """An OFF file: ``faces_by_size`` is a list of (F_k, k) index arrays, written interleaved by row."""
    rows = [np.column_stack([np.full(len(f), f.shape[1]), f]) for f in faces_by_size]
    with open(path, "w") as fh:
        fh.write(f"OFF\n{len(vertices)} {sum(len(r) for r in rows)} 0\n")
        np.savetxt(fh, vertices, fmt="%.9g")
        if len(rows) == 1:
            np.savetxt(fh, rows[0], fmt="%d")
        else:   # alternate the sizes row by row: the reader cannot take one block at a time
            lines = [[" ".join(map(str, r)) for r in rows_k.tolist()] for rows_k in rows]
            n = max(len(x) for x in lines)
            fh.write("\n".join(x[i] for i in range(n) for x in lines if i < len(x)) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--vertices", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    v, t = torus_of(args.vertices)
    half = len(t) // 4 * 2        # even: the quads pair triangles 2i and 2i + 1
    quads = np.column_stack([t[:half:2, 0], t[:half:2, 1], t[:half:2, 2], t[1:half:2, 2]])  # 4 corners a row
    with tempfile.TemporaryDirectory() as tmp:
        files = {"triangles": os.path.join(tmp, "tri.off"), "mixed 3/4": os.path.join(tmp, "mixed.off")}
        write_off(files["triangles"], v, [t])
        write_off(files["mixed 3/4"], v, [quads, t[half:]])
        t_fused = best_of(lambda: analyse(v, t, channels=True), args.repeat)
        print("| OFF file | vertices | MB | parse s | weld s | fused descriptor s | parse / fused | target | "
              "(parse + weld) / fused |")
        print("|---|--:|--:|--:|--:|--:|--:|---|--:|")
        for kind, path in files.items():
            t_read = best_of(lambda: read_mesh_file(path, weld=False), args.repeat)
            mv, mt = read_mesh_file(path, weld=False)
            t_weld = best_of(lambda: weld_coincident(mv, mt), args.repeat)
            ratio = t_read / t_fused
            print(f"| {kind} | {len(v):,} | {os.path.getsize(path) / 1e6:.0f} | {t_read:.2f} | {t_weld:.2f} | "
                  f"{t_fused:.2f} | {ratio:.2f} | {'ok' if ratio <= 1 else 'over 1'} | "
                  f"{(t_read + t_weld) / t_fused:.2f} |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
