"""Index size per shape, this checkout alone or against another (e.g. the main branch), in one run.

    .venv/bin/python bench/index_size.py [--other CHECKOUT] [--shapes 2000]

Each checkout, in its own process, describes the same meshes (generated
figures and hands, 2-9 endpoints), writes them to a fresh SQLite index
through its own ``ShapeIndex`` (one file per 100 shapes), queries it once
(which writes the packed columns), checkpoints the WAL and reports the file
size over the number of shapes. The descriptors of a few meshes are repeated
to reach ``--shapes`` (the bytes per shape do not depend on the values).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

_CHILD = r"""
import json, os, sqlite3, sys, tempfile
sys.path.insert(0, sys.argv[1])
from reeb_addon import shapes
from reeb_addon.core import describe
from reeb_addon.core.parameters import DescriptorParameters
from reeb_addon.library.store import FileState, ShapeIndex
n = int(sys.argv[2])
base = [describe(*shapes.figure(2 + i % 6, 0.1 * i, spacing=0.1, seed=i)) for i in range(6)]
base += [describe(*shapes.hand(5, 0.3, 0.2 * i, spacing=0.07, seed=i)) for i in range(2)]
with tempfile.TemporaryDirectory() as d:
    db = os.path.join(d, "index.sqlite")
    with ShapeIndex(db, DescriptorParameters().signature) as idx:
        for f in range(0, n, 100):
            idx.put_file(f"/lib/f{f}.blend", FileState(1, 1, "x"),
                         [(f"s{i}", base[i % len(base)]) for i in range(f, min(n, f + 100))])
        idx.table()
        idx.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        idx.conn.execute("VACUUM")
    endpoints = sum(base[i % len(base)].n_endpoints for i in range(n)) / n
    print(json.dumps({"bytes": os.path.getsize(db), "endpoints": endpoints}))
"""


def measure(checkout: str, n: int) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, checkout, str(n)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--other", help="another checkout to compare with (a folder holding reeb_addon/)")
    ap.add_argument("--shapes", type=int, default=2000)
    args = ap.parse_args()
    if args.other is not None and not os.path.isdir(os.path.join(args.other, "reeb_addon")):
        ap.error(f"no checkout at {args.other}: --other takes a folder holding reeb_addon/")
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    mine = measure(here, args.shapes)
    other = mine if args.other is None else measure(args.other, args.shapes)
    print("| checkout | shapes | mean endpoints | index bytes | bytes per shape | ratio |")
    print("|---|--:|--:|--:|--:|--:|")
    rows = [("this one", mine)] if args.other is None else [(args.other, other), ("this one", mine)]
    for name, m in rows:
        print(f"| {name} | {args.shapes:,} | {m['endpoints']:.1f} | {m['bytes']:,} | {m['bytes'] / args.shapes:,.0f} | "
              f"{m['bytes'] / other['bytes']:.2f} |")


if __name__ == "__main__":
    main()
