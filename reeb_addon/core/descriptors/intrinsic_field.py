"""Intrinsic field of the fused descriptor's Reeb paths: the biharmonic distance from an intrinsic centre,
on the spectrum's proxy, and the pruned Reeb skeleton of it.

The paper's field (:mod:`..skeleton.field`, Eqs. 4-13) is a distance to the centroid in
space, so bending a limb moves its values, its endpoint's profile and even
the number of endpoints. The paths channel (:mod:`.path_profiles`) is built
instead on the **biharmonic distance** of Lipman, Rustamov & Funkhouser
(2010), from the eigenpairs (λ_i, φ_i) that :mod:`.spectrum` computes anyway
(unit-area proxy, φ M-orthonormal)::

    d_B(x, y)² = Σ_{i > parts} (φ_i(x) − φ_i(y))² / λ_i²

over the non-zero eigenpairs (the first 24 here: the 1/λ² weights make the
truncation error small). It depends on the metric of the surface only, so a
bent limb keeps it, and it is smooth and global (no cut locus, unlike a
geodesic distance; not dominated by small features, unlike a diffusion
distance at small t).

**Centre.** Each loose part's centre c is its vertex of least mean squared
biharmonic distance to the part, ``Σ_y M_y d_B(x, y)² = Σ_i (φ_i(x)² + 1)/λ_i²``
(φ_i is M-orthogonal to the constants and of unit M-norm), i.e. the vertex
minimising ``Σ_i φ_i(x)² / λ_i²``: intrinsic, found in one pass.

**Field.** ``f(x) = d_B(x, c) / max_y d_B(y, c)`` in [0, 1] (c the centre of
x's part), the intrinsic counterpart of the paper's normalised mixture
distance; the descriptor's R bands and pruning threshold then give the
skeleton, as for the paper's field, but on the proxy's 4,000 vertices (cheap;
the bands are taken of an intrinsic function, so the proxy's vertex positions
matter for the node positions only).

**Length.** The profiles' first number is the endpoint's d_B from the centre
as a length (:data:`BIHARMONIC_UNIT` times d_B on the unit-area surface):
on the unit-area sphere, with its first 24 non-zero eigenpairs (degrees
l = 1..4), that factor makes two antipodal points' d_B their geodesic
distance π r, with r = 1/√(4π), and d_B² = r⁴ Σ_{odd l ≤ 4} 4 (2l + 1) / (l (l + 1))²;
so it reads in the units of √(surface area) of the other lengths. Fixed by that
formula, not fitted to any set.

``intrinsic_field(pairs)`` -> (values (p,) in [0, 1], centre vertices (parts,),
scale: the largest d_B on the unit-area proxy); ``intrinsic_skeleton(pairs,
resolution, prune_threshold)`` -> :class:`IntrinsicSkeleton` (the pruned
skeleton on the proxy, its endpoint nodes in canonical order, the field and
the length its range stands for), or
None without eigenpairs; ``intrinsic_profiles(pairs, resolution,
prune_threshold)`` -> (n, PROFILE_SIZE) the path profiles of its endpoints
(:mod:`.path_profiles`), (0, PROFILE_SIZE) without eigenpairs (a surface
without area).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .features import endpoint_features
from ..mesh.kernels import weak_components
from .path_profiles import PROFILE_SIZE, path_profiles
from ..skeleton.pruning import prune
from ..skeleton.reeb import ReebSkeleton, skeleton_of_checked
from .spectrum import SPECTRUM_SIZE, Eigenpairs

__all__ = ["intrinsic_field", "intrinsic_skeleton", "intrinsic_profiles", "IntrinsicSkeleton", "BIHARMONIC_UNIT"]


def _sphere_biharmonic_unit(k: int = SPECTRUM_SIZE) -> float:
    """Geodesic over biharmonic distance of antipodal points on the unit-area sphere, from its first
    ``k`` non-zero eigenpairs (whole degrees l: 2l + 1 modes of eigenvalue l (l + 1) / r² each)."""
    r = 1.0 / np.sqrt(4 * np.pi)
    degrees = np.arange(1, k + 1)
    degrees = degrees[np.cumsum(2 * degrees + 1) <= k]
    odd = degrees[degrees % 2 == 1]                     # P_l(-1) = (-1)^l: even degrees do not separate them
    biharmonic = r * r * np.sqrt((4 * (2 * odd + 1) / (odd * (odd + 1)) ** 2).sum())
    return float(np.pi * r / biharmonic)


BIHARMONIC_UNIT = _sphere_biharmonic_unit()


@dataclass(frozen=True)
class IntrinsicSkeleton:
    """The pruned Reeb skeleton of the biharmonic field on the proxy.

    skeleton : :class:`~..skeleton.reeb.ReebSkeleton` on the proxy (positions in unit-area proxy units);
    endpoint_nodes : (n,) its endpoints, in :func:`~.features.endpoint_features`' canonical order;
    values : (p,) the field on the proxy's vertices;
    field_length : the length the field's range [0, 1] stands for (BIHARMONIC_UNIT times the largest d_B).
    """

    skeleton: ReebSkeleton
    endpoint_nodes: np.ndarray
    values: np.ndarray
    field_length: float


def intrinsic_field(pairs: Eigenpairs) -> tuple[np.ndarray, np.ndarray, float]:
    """(values (p,) in [0, 1], centre (parts,) vertex ids, largest d_B) of the proxy; see the module docstring."""
    values, vectors = pairs.values[pairs.n_parts:], pairs.vectors[:, pairs.n_parts:]
    embedded = vectors / np.maximum(values, 1e-12)[None, :]          # (p, k): d_B is the distance here
    part = _parts(pairs)
    energy = np.einsum("ij,ij->i", embedded, embedded)
    # Per part, its vertex of least energy (lexsort: by part, then energy; the first of each part).
    order = np.lexsort((energy, part))
    first = np.r_[True, part[order[1:]] != part[order[:-1]]]
    centres = order[first]
    centre_of = np.empty(int(part.max()) + 1, np.int64)
    centre_of[part[centres]] = centres
    diff = embedded - embedded[centre_of[part]]
    distance = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    top = float(distance.max())
    return (distance / top if top > 0 else np.zeros_like(distance)), centres, top


def _parts(pairs: Eigenpairs) -> np.ndarray:
    """(p,) loose part of each proxy vertex (one part when the proxy has one)."""
    if pairs.n_parts <= 1:
        return np.zeros(len(pairs.vertices), np.int64)
    t = pairs.triangles
    return weak_components(len(pairs.vertices), t.ravel(), t[:, [1, 2, 0]].ravel())[1].astype(np.int64)


def intrinsic_skeleton(pairs: Eigenpairs | None, resolution: int, prune_threshold: float) -> IntrinsicSkeleton | None:
    """The pruned skeleton of :func:`intrinsic_field` on the proxy (None without eigenpairs or proxy)."""
    if pairs is None or pairs.vertices is None or len(pairs.values) <= pairs.n_parts:
        return None
    values, centres, top = intrinsic_field(pairs)
    v = np.ascontiguousarray(pairs.vertices, dtype=np.float64)
    tri = np.ascontiguousarray(pairs.triangles, dtype=np.int32)
    # The root at the (first part's) centre vertex: an intrinsic point, not the centroid in space.
    raw = skeleton_of_checked(v, tri, values, v[centres[0]], resolution, refine_loops=True)
    pruned = prune(raw, prune_threshold)
    _, ends = endpoint_features(pruned, return_nodes=True)
    return IntrinsicSkeleton(pruned, ends, values, BIHARMONIC_UNIT * top)


def intrinsic_profiles(pairs: Eigenpairs | None, resolution: int, prune_threshold: float) -> np.ndarray:
    """(n, PROFILE_SIZE) path profiles of the endpoints of :func:`intrinsic_skeleton`."""
    found = intrinsic_skeleton(pairs, resolution, prune_threshold)
    if found is None:
        return np.zeros((0, PROFILE_SIZE))
    return path_profiles(found.skeleton, found.endpoint_nodes, found.field_length)
