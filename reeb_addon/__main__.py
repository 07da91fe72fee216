"""Command line: ``python -m reeb_addon {demo,index,query} ...`` (needs the bpy module).

Exit codes: 0 done, 1 failed on the input, 2 bad usage.
"""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m reeb_addon", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="build, save and render a demo scene")
    demo.add_argument("--output", default="demo_out", help="folder for reeb_demo.blend and reeb_demo.png")
    args = ap.parse_args(argv)
    if args.command == "demo":
        from . import demo as demo_mod

        blend, png = demo_mod.run(args.output)
        print(f"wrote {blend}\nwrote {png}")
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
