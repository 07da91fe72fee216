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

**Centre.** In the biharmonic embedding ``e(x) = (φ_i(x) / λ_i)_i``, where d_B is
the Euclidean distance, let E(x) = |e(x) − ē|², ē the part's M-weighted mean
(the origin up to round-off: φ_i is M-orthogonal to the constants of each
part). E is x's mean squared biharmonic distance to the part less the part's
spread, ``Σ_y M_y d_B(x, y)² = E(x) + Σ_y M_y E(y)`` (a part of unit mass), so
each part's centre c, its vertex of least mean squared distance, is its vertex
of least E, found in one pass.

**Field.** ``f(x) = |e(x) − c| / max_y |e(y) − c|`` in [0, 1] (c of x's part),
the intrinsic counterpart of the paper's normalised mixture distance; the
descriptor's R bands and pruning threshold then give the skeleton, as for the
paper's field, but on the proxy's 4,000 vertices (cheap; the bands are taken of
an intrinsic function, so the proxy's vertex positions matter for the node
positions only). The root sits at the first part's centre (:func:`root_position`).

**Centres measured and not kept** (issue 30, "one geometry, one descriptor").
A minimum is not continuous in the geometry: where a body is a flat valley of E
with near-equal minima far apart (the real CGAL dino and bear), cutting its
non-planar quads along the other diagonal moves c 0.22 √area across the dino,
the field's top by 3 % and every profile with it (fused D 0.022, the bear
0.020). :func:`centre_weights` gives, for the bench to measure, a soft minimum
instead: c the mean of the embedded points weighted by
``M exp(−(E − E_min) / (τ (Ē − E_min)))`` (Ē the part's mean of E), the root
the same weights' centroid in space, with τ = :data:`CENTRE_TEMPERATURE`: 0 is
the vertex above (the default: version 4's field), ∞ the
plain mean ē, which moves as little as the surface does (``bench/
storage_invariance.py --centre mean|soft:τ``; docs/BENCHMARKS.md, "One
geometry"). The mean brings the bench's 31 meshes within fused D 0.01 (the dino
0.005, the bear 0.005), but it lies off the surface: a flat face or cap ringed
by the field's least values is a local maximum, nearly level on a symmetric
shape, and the bands cut it by the triangulation's noise. Blender's OBJ of a
concave L-shaped prism then reads 0.0126 from its scene object
(``tests/test_blender_exported_files.py``, limit 0.01), the gen set's paths
retrieval loses 0.017 first tier and the mixed set's fused default 0.013.
Finite τ mixes a symmetric shape's ring of equal minima partly (the cylinder of
``tests/test_core_fusion.py`` 0.03 at τ = 0.3), and τ = 3 and 5, the best on
eight CGAL meshes outside the bench's table, give a straight six-limbed figure
an endpoint more than its bent copies. So the default stays the vertex.

**The valley, measured and not kept** (``--centre valley:δ``, :data:`VALLEY_DEPTH`).
A root that is a region: S = {x : E(x) <= E_min + δ (Ē − E_min)} per part (E_min is
continuous in the geometry where its argmin jumps), the field the biharmonic
distance to S, ``min_{s in S} |e(x) − e(s)|`` (0 on S, on the surface), the root
the centroid of S's weights ``M (1 − (E − E_min) / (δ (Ē − E_min)))`` (0 at S's rim,
so a vertex entering S does not move it); δ → 0 is the vertex. δ = 0.7, chosen on
the eight CGAL meshes outside the bench's table, brings all 31 of the table within
fused D 0.01 (the dino 0.0049, the bear 0.0097). But where E is flat by symmetry S is
a region shaped by how the surface is cut (Blender's triangulated UV sphere reads
0.18 from its scene object), and where its valley is a ring the field grows from it
into both caps of a cylinder, whose level rings the cut of a cap moves (the 64-vertex
cylinder 0.015, limit 0.005; Blender's 32-gon one 0.022); the vertex is safe there
only because every vertex of a symmetric ring gives the same descriptor. No δ from
0.001 to 1.5 keeps the cylinder, and δ = 2 costs the bent six-limbed figure endpoints.
Retrieval loses too (the fused default's first tier, hard-pose 0.924 → 0.907, mixed
0.876 → 0.862; docs/BENCHMARKS.md, "One geometry").

Where the field's least value is above 0 (τ > 0) the path profiles take the
root's level as the lowest band's lower level (:func:`~.path_profiles.node_levels`;
0, as before, at the vertex).

**Length.** The profiles' first number is the endpoint's d_B from the centre
as a length (:data:`BIHARMONIC_UNIT` times d_B on the unit-area surface):
on the unit-area sphere, with its first 24 non-zero eigenpairs (degrees
l = 1..4), that factor makes two antipodal points' d_B their geodesic
distance π r, with r = 1/√(4π), and d_B² = r⁴ Σ_{odd l ≤ 4} 4 (2l + 1) / (l (l + 1))²;
so it reads in the units of √(surface area) of the other lengths. Fixed by that
formula, not fitted to any set.

``intrinsic_field(pairs)`` -> (values (p,) in [0, 1], each part's vertex of least value (parts,),
scale: the largest d_B to a centre on the unit-area proxy); ``centre_weights(pairs)`` -> (weights (p,),
embedding (p, k), parts (p,)); ``root_position(pairs)`` -> (3,); ``intrinsic_skeleton(pairs,
resolution, prune_threshold)`` -> :class:`IntrinsicSkeleton` (the pruned
skeleton on the proxy, its endpoint nodes in canonical order, the field and
the length its range stands for), or
None without eigenpairs; ``intrinsic_profiles(pairs, resolution,
prune_threshold)`` -> (n, PROFILE_SIZE) the path profiles of its endpoints
(:mod:`.path_profiles`), (0, PROFILE_SIZE) without eigenpairs (a surface
without area); ``profiles_from_centres(pairs, centres (parts,), resolution, prune_threshold)`` -> the
same from given centre vertices (the bench's several roots, ``bench/multi_root.py``; not the descriptor's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .features import endpoint_features
from ..mesh.kernels import weak_components
from .path_profiles import PROFILE_SIZE, path_profiles
from ..skeleton.pruning import prune
from ..skeleton.reeb import ReebSkeleton, skeleton_of_checked
from .spectrum import SPECTRUM_SIZE, Eigenpairs

__all__ = ["intrinsic_field", "centre_weights", "root_position", "CENTRE_TEMPERATURE", "VALLEY_DEPTH", "intrinsic_skeleton", "intrinsic_profiles", "profiles_from_centres", "IntrinsicSkeleton", "BIHARMONIC_UNIT"]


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


# The soft minimum's temperature, in units of E's spread (module docstring): 0, the vertex of least E (the
# bench measures the others: inf is the plain mean; docs/BENCHMARKS.md, "One geometry").
CENTRE_TEMPERATURE = 0.0
# The valley's depth δ, in units of E's spread (module docstring): the field is the distance to the set
# S = {E <= E_min + δ (Ē − E_min)}; 0, the vertex of least E alone (the bench measures the others).
VALLEY_DEPTH = 0.0


def intrinsic_field(pairs: Eigenpairs) -> tuple[np.ndarray, np.ndarray, float]:
    """(values (p,) in [0, 1], each part's vertex of least value (parts,), largest d_B to a centre) of the
    proxy; see the module docstring."""
    return _centred_field(pairs)[:3]


def _centred_field(pairs: Eigenpairs) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """:func:`intrinsic_field`'s three, and the root (3,) of :func:`root_position`, from one centre."""
    weights, embedded, part = centre_weights(pairs)
    if VALLEY_DEPTH > 0:
        distance, least = _distance_to_valley(embedded, weights / np.maximum(pairs.mass, 1e-300), part)
    else:
        distance = _distances_to(embedded, _part_means(embedded, weights, part)[part])
        # Per part, its vertex of least distance (lexsort: by part, then distance; the first of each part).
        order = np.lexsort((distance, part))
        least = order[np.r_[True, part[order[1:]] != part[order[:-1]]]]
    values, top = _normalised(distance)
    return values, least, top, _part_means(pairs.vertices, weights, part)[0]


def _embedding(pairs: Eigenpairs) -> np.ndarray:
    """(p, k) the biharmonic embedding e(x) = (φ_i(x) / λ_i)_i of the proxy: d_B is the distance here."""
    return pairs.vectors[:, pairs.n_parts:] / np.maximum(pairs.values[pairs.n_parts:], 1e-12)[None, :]


def _distances_to(embedded: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(p,) each row of ``embedded`` (p, k)'s distance to its row of ``centres`` (p, k)."""
    diff = embedded - centres
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def _normalised(distance: np.ndarray) -> tuple[np.ndarray, float]:
    """(``distance`` scaled into [0, 1], its largest value)."""
    top = float(distance.max())
    return (distance / top if top > 0 else np.zeros_like(distance)), top


def _distance_to_valley(embedded: np.ndarray, depth: np.ndarray, part: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((p,) each vertex's biharmonic distance to its part's valley, the vertices of ``depth`` > 0, and
    (parts,) each part's deepest vertex, its vertex of least E); ``depth`` (p,) is 1 − (E − E_min) /
    (δ (Ē − E_min)) clipped at 0."""
    distance = np.zeros(len(part))
    least = np.zeros(int(part.max()) + 1, np.int64)
    for k in range(len(least)):
        members = np.flatnonzero(part == k)
        valley = members[depth[members] > 0]
        distance[members] = cKDTree(embedded[valley]).query(embedded[members])[0]
        distance[valley] = 0.0
        least[k] = valley[np.argmax(depth[valley])]
    return distance, least


def centre_weights(pairs: Eigenpairs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(weights (p,) of the soft minimum, the embedding (p, k), each vertex's part (p,)) at
    :data:`CENTRE_TEMPERATURE`: ``M exp(-(E - E_min) / (τ (Ē - E_min)))`` per part, E the squared
    distance to the part's mean in the embedding and Ē its mean; τ = 0 the (first) vertex of least E alone.
    With :data:`VALLEY_DEPTH` δ > 0 the valley's weights instead (:func:`_valley_weights`: > 0 on the valley)."""
    embedded = _embedding(pairs)
    part = _parts(pairs)
    if VALLEY_DEPTH > 0:
        return _valley_weights(embedded, pairs.mass, part), embedded, part
    if CENTRE_TEMPERATURE == 0:
        # One vertex per part, the first of least |e|² (ē is 0 up to round-off), as version 4 chose it: a
        # symmetric shape's tied minima must not be averaged into a point off the surface.
        order = np.lexsort((np.einsum("ij,ij->i", embedded, embedded), part))
        first = order[np.r_[True, part[order[1:]] != part[order[:-1]]]]
        weights = np.zeros(len(part))
        weights[first] = 1.0
        return weights, embedded, part
    excess, spread = _energy_excess(embedded, pairs.mass, part)
    scale = CENTRE_TEMPERATURE * np.maximum(spread, 1e-300)
    return pairs.mass * np.exp(-excess / scale[part]), embedded, part


def _energy_excess(embedded: np.ndarray, mass: np.ndarray, part: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((p,) E - E_min of each vertex's part, (parts,) Ē - E_min): E the squared distance to the part's
    M-weighted mean in the embedding, Ē its M-weighted mean."""
    diff = embedded - _part_means(embedded, mass, part)[part]
    energy = np.einsum("ij,ij->i", diff, diff)
    least = np.full(int(part.max()) + 1, np.inf)
    np.minimum.at(least, part, energy)
    excess = energy - least[part]
    return excess, _part_means(excess[:, None], mass, part)[:, 0]


def _valley_weights(embedded: np.ndarray, mass: np.ndarray, part: np.ndarray) -> np.ndarray:
    """(p,) the valley's weights: ``M (1 − (E − E_min) / (δ (Ē − E_min)))`` where positive, else 0
    (δ = :data:`VALLEY_DEPTH`): > 0 exactly on the valley S, and falling to 0 at its rim so that the
    root, their centroid, does not jump where a vertex enters or leaves S."""
    excess, spread = _energy_excess(embedded, mass, part)
    threshold = VALLEY_DEPTH * np.maximum(spread, 1e-300)
    return mass * np.maximum(1.0 - excess / threshold[part], 0.0)


def _part_means(x: np.ndarray, weights: np.ndarray, part: np.ndarray) -> np.ndarray:
    """(parts, d) the weighted mean of the rows of ``x`` (p, d) over each part."""
    n = int(part.max()) + 1
    total = np.bincount(part, weights, n)
    sums = np.stack([np.bincount(part, weights * column, n) for column in x.T], axis=1)
    return sums / np.maximum(total, 1e-300)[:, None]


def root_position(pairs: Eigenpairs) -> np.ndarray:
    """(3,) the skeleton's root: the first part's centroid on the proxy with the centre's weights (at the
    default temperature, 0, its centre vertex)."""
    return _centred_field(pairs)[3]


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
    values, _, top, root = _centred_field(pairs)
    return _skeleton_of_field(pairs, values, top, root, resolution, prune_threshold)


def _skeleton_of_field(pairs: Eigenpairs, values: np.ndarray, top: float, root: np.ndarray, resolution: int,
                       prune_threshold: float) -> IntrinsicSkeleton:
    """The pruned skeleton on the proxy of the field ``values`` (p,) whose range stands for ``top`` (d_B)."""
    v = np.ascontiguousarray(pairs.vertices, dtype=np.float64)
    tri = np.ascontiguousarray(pairs.triangles, dtype=np.int32)
    raw = skeleton_of_checked(v, tri, values, root, resolution, refine_loops=True)
    pruned = prune(raw, prune_threshold)
    _, ends = endpoint_features(pruned, return_nodes=True)
    return IntrinsicSkeleton(pruned, ends, values, BIHARMONIC_UNIT * top)


def profiles_from_centres(pairs: Eigenpairs, centres: np.ndarray, resolution: int,
                          prune_threshold: float) -> np.ndarray:
    """(n, PROFILE_SIZE) the path profiles of the field measured from given centre vertices ``centres``
    (parts,), one per part, the root at the first: what :func:`intrinsic_profiles` does from its own
    centres (which give its bytes), for the bench's several roots (issue 30, docs/BENCHMARKS.md "One
    geometry": ``bench/multi_root.py``). Not used by the descriptor."""
    embedded = _embedding(pairs)
    values, top = _normalised(_distances_to(embedded, embedded[np.asarray(centres)][_parts(pairs)]))
    found = _skeleton_of_field(pairs, values, top, pairs.vertices[int(centres[0])], resolution, prune_threshold)
    return path_profiles(found.skeleton, found.endpoint_nodes, found.field_length)


def intrinsic_profiles(pairs: Eigenpairs | None, resolution: int, prune_threshold: float) -> np.ndarray:
    """(n, PROFILE_SIZE) path profiles of the endpoints of :func:`intrinsic_skeleton`."""
    found = intrinsic_skeleton(pairs, resolution, prune_threshold)
    if found is None:
        return np.zeros((0, PROFILE_SIZE))
    return path_profiles(found.skeleton, found.endpoint_nodes, found.field_length)
