"""Why this match: where each channel alone would rank a result of the fused search, and a line an
artist can read ("limbs, overall shape, surface detail agree (rank 1-2); outline, proportions disagree
(rank 14, 30)": the Reeb paths, the spectrum and the heat-kernel signatures put the result first or
second, the spherical harmonics and D2 14th and 30th).

For a query q, a library table T (:class:`.fusion.FusedTable`) and one result x, channel c's rank of x is

    rank_c(x) = 1 + #{entries y of T : d_c(q, y) < d_c(q, x)}

the place x would take if the library were ranked by that channel alone (entries at x's own distance,
e.g. x's copies, do not push it down). The vector channels count over one pass of every entry; the
paths count only the entries whose lower bounds (the cheap one, then the tight one) are below
d_paths(q, x), with exact assignments for those, at most :data:`PATH_RANK_CAP` of them (past it the
rank is given as "over" that many). A channel *agrees* when its rank is at most :data:`AGREE_RANK`.
"""

from __future__ import annotations

import numpy as np

from .fusion import CHANNELS, FusedTable

__all__ = ["CHANNEL_LABELS", "AGREE_RANK", "PATH_RANK_CAP", "channel_ranks", "agreement_line", "why_line"]

# What each channel sees, in an artist's words (the README's channel list gives the methods behind them).
CHANNEL_LABELS = {"paths": "limbs", "spectrum": "overall shape", "hks": "surface detail", "sh": "outline",
                  "d2": "proportions"}
AGREE_RANK = 3
PATH_RANK_CAP = 2048


def channel_ranks(table: FusedTable, query, result) -> dict:
    """{channel: rank of ``result`` (a descriptor) in ``table`` by that channel alone, for ``query``};
    a channel either lacks is left out; a paths rank past PATH_RANK_CAP is PATH_RANK_CAP + 1."""
    q = table._query(query)
    own = {c: d[0] for c, d in FusedTable.from_descriptors([result]).channel_rows(q).items()}
    fixed = table._fixed_rows(q)
    out = {}
    for c in CHANNELS:
        if not np.isfinite(own[c]):
            continue
        if c != "paths":
            out[c] = 1 + int(np.count_nonzero(fixed[c] < own[c] - 1e-9 * max(own[c], 1e-12)))
            continue
        below = np.flatnonzero(table._pruning_path_bounds(q) < own[c])
        if len(below) > PATH_RANK_CAP:
            tight = table._path_distances(q, below, tight_bound=True)
            below = below[tight < own[c]]
        if len(below) > PATH_RANK_CAP:
            out[c] = PATH_RANK_CAP + 1
            continue
        exact = table._path_distances(q, below) if len(below) else np.zeros(0)
        out[c] = 1 + int(np.count_nonzero(exact < own[c] - 1e-9 * max(own[c], 1e-12)))
    return out


def _rank(r: int) -> str:
    return f"{r:,}" if r <= PATH_RANK_CAP else f">{PATH_RANK_CAP:,}"


def agreement_line(ranks: dict, agree_rank: int = AGREE_RANK) -> str:
    """The short line of which channels agree with a result (rank <= ``agree_rank``: "rank 1-2", the
    range) and which do not ("rank 14, 30", each), best rank first, from :func:`channel_ranks`;
    "" without ranks."""
    order = sorted(ranks, key=lambda c: (ranks[c], CHANNELS.index(c)))
    agree = [c for c in order if ranks[c] <= agree_rank]
    disagree = [c for c in order if ranks[c] > agree_rank]
    parts = []
    if agree:
        lo, hi = ranks[agree[0]], ranks[agree[-1]]
        span = _rank(lo) if lo == hi else f"{_rank(lo)}-{_rank(hi)}"
        parts.append(f"{', '.join(CHANNEL_LABELS[c] for c in agree)} {'agree' if len(agree) > 1 else 'agrees'} "
                     f"(rank {span})")
    if disagree:
        parts.append(f"{', '.join(CHANNEL_LABELS[c] for c in disagree)} "
                     f"{'disagree' if len(disagree) > 1 else 'disagrees'} "
                     f"(rank {', '.join(_rank(ranks[c]) for c in disagree)})")
    return "; ".join(parts)


def why_line(table: FusedTable, query, result) -> str:
    """:func:`agreement_line` of ``result`` (a descriptor of ``table``'s library) for ``query``; "" for a
    library of AGREE_RANK shapes or fewer, where every channel ranks every shape among the first."""
    if len(table) <= AGREE_RANK:
        return ""
    return agreement_line(channel_ranks(table, query, result))
