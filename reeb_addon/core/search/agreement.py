"""Query-adaptive channel weights: each channel trusted by how far its neighbourhood of the query agrees
with the other channels' neighbourhoods of it, in this library.

The fused D (:mod:`.fusion`) averages five channels. Which of them to trust depends on the library and on
the query: among posed characters the extrinsic channels (SH, D2) see the pose and scatter a character's
poses, so their neighbourhoods of a query share few shapes with the intrinsic channels' (spectrum, HKS,
paths), which agree with each other; in a collection of rigid objects it is the other way round. A
channel whose near neighbours are noise agrees with nobody.

**The rule** (neighbourhood agreement; a cross-channel consensus in the spirit of the graph fusion of
Zhang, Yang, Wang, Lin & Tian, "Query specific fusion for image retrieval", ECCV 2012, which also trusts
what several features' k-nearest neighbourhoods share). For a query q, the library's reference shapes R
(every shape of a library of at most ``SCALE_REFERENCE``, evenly spaced ones past that) and each channel
c that q has, with its distances d_c(q, r) to R (shape (R,), inf where not computed, NaN where the
channel is missing)::

    N_c(q)  = the k shapes of R nearest to q by d_c, among those at d_c > 0      (k = AGREEMENT_K)
    a_c(q)  = 1 / (C − 1) Σ_{c' ≠ c} |N_c(q) ∩ N_c'(q)| / |N_c(q)|                (C: channels q has)
    w_c(q)  = (a_c(q) + ε)^p / Σ_c' (a_c'(q) + ε)^p                               (p = AGREEMENT_POWER)

(|N_c(q)| is k, or fewer where channel c has fewer shapes at a positive distance), with ε = AGREEMENT_FLOOR, so a channel that agrees with none keeps a small say rather than none (it
can still break a tie) and the weights are defined when no neighbourhoods overlap (then equal). The
weights sum to 1 over q's channels, are >= 0, and do not depend on the library entry being compared,
so the fused D of one query stays a positive combination of the channels and every lower bound of a
channel stays a lower bound of D (:meth:`.fusion.FusedTable.nearest`'s branch and bound holds).

Measured alternative (bench/fusion_rules.py, docs/BENCHMARKS.md): Zheng, Wang, Tian, He, Liu & Tian,
"Query-adaptive late fusion for image search and person re-identification", CVPR 2015, weighs a
feature by how sharply its sorted scores fall off after the first few; on distances, 1 − σ_c(q) / median
d_c(q, ·). It did not beat equal weights on the bench's sets, the agreement rule did. k, p and ε were
chosen leave-one-set-out (bench/fusion_rules.py).

What changed from the paper: the paper compares Reeb path features alone; the channels, their local
scales and these weights are this project's (docs/METHOD.md).
"""

from __future__ import annotations

import numpy as np

__all__ = ["AGREEMENT_K", "AGREEMENT_POWER", "AGREEMENT_FLOOR", "neighbourhoods", "agreements",
           "agreement_weights", "equal_weights"]

AGREEMENT_K = 10
AGREEMENT_POWER = 4.0
AGREEMENT_FLOOR = 0.05


def neighbourhoods(rows: dict, k: int = AGREEMENT_K) -> dict:
    """{channel: (<= k,) positions of the k nearest entries at a finite distance > 0} of ``rows``
    ({channel: (R,) distances}); a channel with no such entry is left out."""
    out = {}
    for c, d in rows.items():
        d = np.asarray(d, dtype=np.float64)
        ok = np.flatnonzero(np.isfinite(d) & (d > 0))
        if len(ok) == 0:
            continue
        take = min(k, len(ok))
        near = ok[np.argpartition(d[ok], take - 1)[:take]] if take < len(ok) else ok
        out[c] = near
    return out


def agreements(rows: dict, k: int = AGREEMENT_K) -> dict:
    """{channel: a_c in [0, 1]}, the mean share of its k nearest that each other channel also has
    (module docstring); {} with fewer than two channels."""
    near = neighbourhoods(rows, k)
    if len(near) < 2:
        return {}
    members = {c: set(p.tolist()) for c, p in near.items()}
    out = {}
    for c, mine in members.items():
        size = max(len(mine), 1)
        out[c] = float(np.mean([len(mine & theirs) / size for o, theirs in members.items() if o != c]))
    return out


def equal_weights(channels) -> dict:
    """{channel: 1 / C}: the weights where nothing says otherwise (pairs, tiny libraries)."""
    channels = list(channels)
    return {c: 1.0 / len(channels) for c in channels}


def agreement_weights(rows: dict, k: int = AGREEMENT_K, power: float = AGREEMENT_POWER,
                      floor: float = AGREEMENT_FLOOR) -> dict:
    """{channel: w_c} for every channel of ``rows``: (a_c + ε)^p normalised to sum 1 over the channels
    the query has (0 for a channel it lacks); equal weights when fewer than two channels have
    neighbours."""
    agree = agreements(rows, k)
    if not agree:
        have = [c for c in rows if np.isfinite(np.asarray(rows[c], dtype=np.float64)).any()] or list(rows)
        return {c: (1.0 / len(have) if c in have else 0.0) for c in rows}
    raw = {c: (agree[c] + floor) ** power if c in agree else 0.0 for c in rows}
    total = sum(raw.values())
    return {c: v / total for c, v in raw.items()}
