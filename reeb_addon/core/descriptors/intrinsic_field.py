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

**Centre.** Each loose part's centre is the M-weighted mean ē of its points in
the biharmonic embedding ``e(x) = (φ_i(x) / λ_i)_i`` (where d_B is the
Euclidean distance); φ_i is M-orthogonal to the constants of each part, so ē is
the embedding's origin up to round-off. It is the point of least mean squared
biharmonic distance to the part, and for every x
``Σ_y M_y d_B(x, y)² = |e(x) − ē|² + Σ_y M_y |e(y) − ē|²`` (part of unit mass).

**Field.** ``f(x) = |e(x) − ē| / max_y |e(y) − ē|`` in [0, 1] (ē of x's part),
the intrinsic counterpart of the paper's normalised mixture distance: by the
identity above, f² is the mean squared biharmonic distance of x to its part
less its least possible value, the part's spread. The descriptor's R bands and
pruning threshold then give the skeleton, as for the paper's field, but on the
proxy's 4,000 vertices (cheap; the bands are taken of an intrinsic function, so
the proxy's vertex positions matter for the node positions only). The root sits
at the first part's centroid in space (mass-weighted, on the proxy), which only
the last edge of each path's length sees.

*Changed in descriptor version 5* (issue 30, "one geometry, one descriptor"):
version 4 measured d_B from the part's vertex of least mean squared distance
(its least f here) and put the root there. A minimum is not continuous in the
geometry: where a body is a flat valley of that mean with near-equal minima far
apart (the real CGAL dino and bear), cutting its non-planar quads along the
other diagonal moved that vertex 0.22 √area across the dino, the field's top by
3 % and every profile with it (fused D 0.022, the bear 0.020). The mean ē and the
mass-weighted root move as little as the surface does. What it costs: ē lies off
the surface, so a flat face ringed by the field's least values is a local maximum
and can add an endpoint (the generated hand's palm), and a symmetric shape's caps
are nearly level (docs/METHOD.md, known limits). The paper's mode and field
(:mod:`..skeleton.field`) are unchanged. The soft minima in
between (ē weighted by ``exp(−(E − E_min)/τ)``) were measured no better on meshes
outside the bench's table (``bench/storage_invariance.py --centre soft:τ``,
docs/BENCHMARKS.md) and add a constant: they mix a symmetric shape's ring of equal
minima partly, and so pick a point on it by the triangulation's noise.

**Length.** The profiles' first number is the endpoint's d_B from the centre
as a length (:data:`BIHARMONIC_UNIT` times d_B on the unit-area surface):
on the unit-area sphere, with its first 24 non-zero eigenpairs (degrees
l = 1..4), that factor makes two antipodal points' d_B their geodesic
distance π r, with r = 1/√(4π), and d_B² = r⁴ Σ_{odd l ≤ 4} 4 (2l + 1) / (l (l + 1))²;
so it reads in the units of √(surface area) of the other lengths. Fixed by that
formula, not fitted to any set.

``intrinsic_field(pairs)`` -> (values (p,) in [0, 1], each part's vertex of least value (parts,),
scale: the largest d_B to a centre on the unit-area proxy); ``intrinsic_skeleton(pairs,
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

__all__ = ["intrinsic_field", "root_position", "intrinsic_skeleton", "intrinsic_profiles", "IntrinsicSkeleton", "BIHARMONIC_UNIT"]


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
    """(values (p,) in [0, 1], each part's vertex of least value (parts,), largest d_B to a centre) of the
    proxy; see the module docstring."""
    values, vectors = pairs.values[pairs.n_parts:], pairs.vectors[:, pairs.n_parts:]
    embedded = vectors / np.maximum(values, 1e-12)[None, :]          # (p, k): d_B is the distance here
    part = _parts(pairs)
    centre = _part_means(embedded, pairs.mass, part)                  # (parts, k)
    diff = embedded - centre[part]
    distance = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    top = float(distance.max())
    # Per part, its vertex of least distance (lexsort: by part, then distance; the first of each part).
    order = np.lexsort((distance, part))
    first = np.r_[True, part[order[1:]] != part[order[:-1]]]
    return (distance / top if top > 0 else np.zeros_like(distance)), order[first], top


def _part_means(x: np.ndarray, mass: np.ndarray, part: np.ndarray) -> np.ndarray:
    """(parts, d) the mass-weighted mean of the rows of ``x`` (p, d) over each part."""
    n = int(part.max()) + 1
    weight = np.bincount(part, mass, n)
    sums = np.stack([np.bincount(part, mass * column, n) for column in x.T], axis=1)
    return sums / np.maximum(weight, 1e-300)[:, None]


def root_position(pairs: Eigenpairs) -> np.ndarray:
    """(3,) the skeleton's root: the first part's mass-weighted centroid on the proxy, continuous in the
    geometry as the centre is (the vertex of least value jumps where the minima are near-equal)."""
    return _part_means(pairs.vertices, pairs.mass, _parts(pairs))[0]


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
    values, _, top = intrinsic_field(pairs)
    v = np.ascontiguousarray(pairs.vertices, dtype=np.float64)
    tri = np.ascontiguousarray(pairs.triangles, dtype=np.int32)
    raw = skeleton_of_checked(v, tri, values, root_position(pairs), resolution, refine_loops=True)
    pruned = prune(raw, prune_threshold)
    _, ends = endpoint_features(pruned, return_nodes=True)
    return IntrinsicSkeleton(pruned, ends, values, BIHARMONIC_UNIT * top)


def intrinsic_profiles(pairs: Eigenpairs | None, resolution: int, prune_threshold: float) -> np.ndarray:
    """(n, PROFILE_SIZE) path profiles of the endpoints of :func:`intrinsic_skeleton`."""
    found = intrinsic_skeleton(pairs, resolution, prune_threshold)
    if found is None:
        return np.zeros((0, PROFILE_SIZE))
    return path_profiles(found.skeleton, found.endpoint_nodes, found.field_length)
