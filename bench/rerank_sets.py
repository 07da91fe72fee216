"""Leave-one-set-out: does re-ranking by diffusion on a neighbourhood graph (core/search/rerank.py) help, with
which k, λ and α, and is the graph of the query's own results as good as the library's?

    .venv/bin/python bench/rerank_sets.py [--per-class 10] [--poses 9] [--real-poses 9] [--depth 40]

The three sets of bench/retrieval.py (descriptors cached there), every shape querying all the others; the
query's best RERANK_DEPTH results (``--depth``) are re-ordered, as the search does, and the rest follow in their fused
order. Two graphs, same affinity rule, diffusion and d*:

* **results** (what the add-on does): each result's k nearest among the query's results, from their
  (M, M) fused D (core/search/rerank.py's ``rerank``);
* **library** (the earlier design, kept here for comparison only): each result's k nearest among the
  whole set without the query (the set's graph keeps GRAPH_K + 1 neighbours per shape, and for query i
  each list has i removed and keeps its first GRAPH_K: what the library's exact graph would be without i).

Each (k, λ, α) of the grid, and re-ranking off, is scored per set (mean of NN, FT and mAP); for each
held-out set the choice with the best mean score on the *other two* is reported on the held-out one.
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from rerank_grid import leave_one_set_out  # noqa: E402
from sets import load_sets, set_arguments, set_parser  # noqa: E402
from reeb_addon.core.parameters import RERANK_DEPTH  # noqa: E402


def main():
    ap = set_parser(__doc__)
    ap.add_argument("--depth", type=int, default=RERANK_DEPTH, help="results re-ranked per query")
    args = set_arguments(ap)
    print(f"Re-ranking each query's best {args.depth}.")
    leave_one_set_out(load_sets(args), args.depth)


if __name__ == "__main__":
    main()
