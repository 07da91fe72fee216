"""Leave-one-set-out: are the fused method's equal weights beaten by weights chosen on other sets?

    .venv/bin/python bench/fusion_weights.py [--per-class 10] [--poses 9] [--real-poses 9]

The three sets of bench/retrieval.py (descriptors cached there). Per set, every
weight vector of the grid (each channel's weight in WEIGHT_GRID, not all zero)
is scored by leave-one-out retrieval with the library's local scales: the mean
of NN, FT and mAP. For each held-out set, the vector with the best mean score
on the *other two* sets is chosen and reported on the held-out one, next to
equal weights (the default, chosen on no set) and the best single channel.
Then the same for the neighbour rank k of the local scale (LOCAL_SCALE_K,
fixed at 5 in core/search/fusion.py a priori): shown, not chosen; here every σ,
the paths' too, is the exact k-th neighbour's distance from the full matrices
(the library's paths σ takes it among 12 candidates, see core/search/fusion.py).
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from sets import load_sets, set_arguments, set_parser  # noqa: E402
from weight_grid import leave_one_set_out  # noqa: E402


def main():
    leave_one_set_out(load_sets(set_arguments(set_parser(__doc__))))


if __name__ == "__main__":
    main()
