"""The whole pipeline of Algorithm 3, steps 1-8, and the descriptor it leaves.

``analyse(vertices (m, 3), triangles (F, 3), ...)`` -> :class:`ShapeAnalysis`
(field, raw and pruned skeleton, descriptor, per-stage timings).
``describe(...)`` -> :class:`ShapeDescriptor`, what matching needs: the
endpoint features (n, 3), a few counts, the parameters used and, for the
``"fused"`` method, the channels of :mod:`.channels` (computed by default),
with JSON (``to_dict`` / ``from_dict``) and compact binary (``to_bytes`` /
``from_bytes``) round trips. Version 2 of both forms added the channels,
version 3 the heat-kernel one and version 4 path profiles of the intrinsic
field's skeleton (:mod:`.intrinsic_field`), as many as that skeleton has
endpoints (the binary form stores their count), and surface samples and a
spectrum proxy that need no face order. Versions 1-3 are still read,
without channels: the profiles of 2 and 3 were built on the paper's field and
do not compare with version 4's, so the fused method describes such shapes
again (an index of the previous schema is left as it is). ``from_*`` treat
their input as untrusted: they check it and raise ValueError, they never
evaluate or unpickle.

The field is computed over the vertices that triangles use, so a stray
vertex (left over from modelling) cannot move the centroid or stretch the
range; unused vertices still get a value, from the same formula, clipped.
"""

from __future__ import annotations

from dataclasses import dataclass, field as dc_field, replace
import math
import struct
import time

import numpy as np

from .channels import CHANNEL_SIZES, VECTOR_CHANNELS, ShapeChannels, shape_channels
from .features import endpoint_features
from ..skeleton.field import MixtureField, field_of_checked, validate_vertices
from ..parameters import DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION, PRUNE_THRESHOLD, RESOLUTION, signature
from ..skeleton.pruning import prune
from ..skeleton.mesh_arrays import MeshArrays
from ..skeleton.mesh_build import build_beside
from ..skeleton.reeb import ReebSkeleton, skeleton_of_checked, validate_triangles

__all__ = ["ShapeDescriptor", "ShapeAnalysis", "analyse", "describe", "DEFAULT_RESOLUTION"]

_MAGIC = b"RGPD"
# A change of what the numbers mean takes a new version (an index then describes its shapes again); a change
# of their last digits (summing order, a solver's form: ~1e-15, fused D 0) does not, so an index stays.
_VERSION = 4
_READS = (1, 2, 3, 4)
_HEADER = struct.Struct("<4sBBHddIIII")
_CHANNEL_HEADER = struct.Struct("<" + "H" * len(CHANNEL_SIZES) + "I")   # channel sizes, then the profile count
_OLD_CHANNEL_HEADERS = {2: struct.Struct("<HHHH"), 3: struct.Struct("<HHHHH")}   # profiles as many as features
_FLAG_PAPER, _FLAG_LAM_AUTO, _FLAG_REFINE, _FLAG_CHANNELS = 1, 2, 4, 8
_MAX_ENDPOINTS = 1_000_000


@dataclass(frozen=True)
class ShapeDescriptor:
    """What matching needs of one shape.

    features : (n, 3) endpoint features (:func:`~.features.endpoint_features`).
    n_nodes, n_edges, n_loops : of the pruned skeleton.
    resolution, prune_threshold, lam, lam_auto, paper, refine_loops : the parameters used
    (``lam`` is the value used, ``lam_auto`` whether it came from the data).
    channels : the fused descriptor's :class:`~.channels.ShapeChannels`, or None
    (``describe(..., channels=False)``, or a version-1 descriptor).
    """

    features: np.ndarray
    n_nodes: int
    n_edges: int
    n_loops: int
    resolution: int = DEFAULT_RESOLUTION
    prune_threshold: float = DEFAULT_PRUNE_THRESHOLD
    lam: float = float("nan")
    lam_auto: bool = True
    paper: bool = False
    refine_loops: bool = True
    channels: ShapeChannels | None = None

    @property
    def n_endpoints(self) -> int:
        return len(self.features)

    @property
    def signature(self) -> tuple:
        """The settings two descriptors must share to be compared (:attr:`.DescriptorParameters.signature`)."""
        return signature(self.resolution, self.prune_threshold, None if self.lam_auto else self.lam,
                         self.paper, self.refine_loops)

    @property
    def parameters(self) -> tuple:
        """:attr:`signature` by its former name, kept so scripts using it still run."""
        return self.signature

    def to_dict(self) -> dict:
        return {
            "format": "reeb_addon.ShapeDescriptor",
            "version": _VERSION,
            "features": self.features.tolist(),
            "n_nodes": self.n_nodes,
            "n_edges": self.n_edges,
            "n_loops": self.n_loops,
            "resolution": self.resolution,
            "prune_threshold": self.prune_threshold,
            "lam": self.lam,
            "lam_auto": self.lam_auto,
            "paper": self.paper,
            "refine_loops": self.refine_loops,
            "channels": None if self.channels is None else {
                name: _json_numbers(getattr(self.channels, name)) for name in ("profiles",) + VECTOR_CHANNELS},
        }

    @classmethod
    def from_dict(cls, data) -> "ShapeDescriptor":
        if not isinstance(data, dict) or data.get("format") != "reeb_addon.ShapeDescriptor":
            raise ValueError("not a reeb_addon shape descriptor")
        if data.get("version") not in _READS:
            raise ValueError(f"unsupported descriptor version {data.get('version')!r}")
        try:
            feats = np.asarray(data["features"], dtype=np.float64).reshape(-1, 3)
            channels = data.get("channels") if data["version"] >= 4 else None
            if channels is not None:
                channels = ShapeChannels(
                    profiles=_json_array(channels["profiles"]).reshape(-1, CHANNEL_SIZES[0]),
                    **{k: _json_array(channels[k]) for k in VECTOR_CHANNELS})
            out = cls(
                features=feats,
                n_nodes=_count(data["n_nodes"]),
                n_edges=_count(data["n_edges"]),
                n_loops=_count(data["n_loops"]),
                resolution=_count(data["resolution"]),
                prune_threshold=float(data["prune_threshold"]),
                lam=float(data["lam"]),
                lam_auto=bool(data["lam_auto"]),
                paper=bool(data["paper"]),
                refine_loops=bool(data["refine_loops"]),
                channels=channels,
            )
        except (KeyError, TypeError, AttributeError) as exc:
            raise ValueError(f"malformed descriptor: {exc}") from None
        return out._checked()

    def to_bytes(self) -> bytes:
        flags = (_FLAG_PAPER * self.paper) | (_FLAG_LAM_AUTO * self.lam_auto) | (_FLAG_REFINE * self.refine_loops)
        flags |= _FLAG_CHANNELS * (self.channels is not None)
        head = _HEADER.pack(_MAGIC, _VERSION, flags, self.resolution, self.prune_threshold, self.lam,
                            self.n_nodes, self.n_edges, self.n_loops, len(self.features))
        out = head + np.ascontiguousarray(self.features, dtype="<f8").tobytes()
        if self.channels is not None:
            c = self.channels
            out += _CHANNEL_HEADER.pack(*CHANNEL_SIZES, len(c.profiles)) + b"".join(
                np.ascontiguousarray(getattr(c, x), dtype="<f8").tobytes() for x in ("profiles",) + VECTOR_CHANNELS)
        return out

    @classmethod
    def from_bytes(cls, blob) -> "ShapeDescriptor":
        blob = bytes(blob)
        if len(blob) < _HEADER.size:
            raise ValueError("descriptor bytes are truncated")
        magic, version, flags, res, thr, lam, nn, ne, nl, n = _HEADER.unpack_from(blob)
        if magic != _MAGIC:
            raise ValueError("not a reeb_addon shape descriptor")
        if version not in _READS:
            raise ValueError(f"unsupported descriptor version {version}")
        end = _HEADER.size + 24 * n
        if n > _MAX_ENDPOINTS or len(blob) < end:
            raise ValueError("descriptor bytes have the wrong length")
        feats = np.frombuffer(blob, dtype="<f8", offset=_HEADER.size, count=3 * n).reshape(n, 3).astype(np.float64)
        channels = _channels_from_bytes(blob, end, n, version) if flags & _FLAG_CHANNELS else None
        if not flags & _FLAG_CHANNELS and len(blob) != end:
            raise ValueError("descriptor bytes have the wrong length")
        return cls(features=feats, n_nodes=nn, n_edges=ne, n_loops=nl, resolution=res, prune_threshold=thr,
                   lam=lam, lam_auto=bool(flags & _FLAG_LAM_AUTO), paper=bool(flags & _FLAG_PAPER),
                   refine_loops=bool(flags & _FLAG_REFINE), channels=channels)._checked()

    def _checked(self) -> "ShapeDescriptor":
        if not np.isfinite(self.features).all():
            raise ValueError("descriptor features must be finite")
        if self.channels is not None:
            self.channels.checked()
        if self.resolution < 1 or not math.isfinite(self.prune_threshold) or self.prune_threshold < 0:
            raise ValueError("descriptor parameters are out of range")
        return self

    def __eq__(self, other):
        return (isinstance(other, ShapeDescriptor) and self.to_bytes() == other.to_bytes())

    def __hash__(self):
        return hash(self.to_bytes())


def _channels_from_bytes(blob: bytes, offset: int, n: int, version: int) -> ShapeChannels | None:
    """The channels after the features (``n`` rows); those of versions 2 and 3 are checked and dropped."""
    header = _OLD_CHANNEL_HEADERS.get(version, _CHANNEL_HEADER)
    if len(blob) < offset + header.size:
        raise ValueError("descriptor bytes are truncated")
    sizes = header.unpack_from(blob, offset)
    if version >= 4:
        sizes, n = sizes[:-1], sizes[-1]
    if sizes != CHANNEL_SIZES[:len(sizes)]:
        raise ValueError(f"descriptor channels have sizes {sizes}, this version reads {CHANNEL_SIZES}")
    counts = (n * sizes[0],) + sizes[1:]
    offset += header.size
    if n > _MAX_ENDPOINTS or len(blob) != offset + 8 * sum(counts):
        raise ValueError("descriptor bytes have the wrong length")
    if version < 4:
        return None
    parts = []
    for count in counts:
        parts.append(np.frombuffer(blob, dtype="<f8", offset=offset, count=count).astype(np.float64))
        offset += 8 * count
    return ShapeChannels(parts[0].reshape(n, sizes[0]), *parts[1:])


def _json_numbers(x: np.ndarray):
    """A list (of lists) of floats with NaN as None (JSON has no NaN)."""
    return np.where(np.isnan(x), None, x).tolist() if np.isnan(x).any() else x.tolist()


def _json_array(x) -> np.ndarray:
    return np.array([np.nan if e is None else e for e in np.asarray(x, dtype=object).ravel()],
                    dtype=np.float64).reshape(np.shape(x))


def _count(x) -> int:
    if isinstance(x, bool) or int(x) != x or x < 0:
        raise ValueError(f"expected a non-negative integer, got {x!r}")
    return int(x)


@dataclass
class ShapeAnalysis:
    """Everything :func:`analyse` computed: ``field``, ``raw_skeleton``, ``skeleton`` (pruned), ``descriptor``."""

    field: MixtureField
    raw_skeleton: ReebSkeleton
    skeleton: ReebSkeleton
    endpoint_nodes: np.ndarray
    descriptor: ShapeDescriptor
    timings: dict = dc_field(default_factory=dict)


def analyse(
    vertices,
    triangles,
    resolution: int = DEFAULT_RESOLUTION,
    prune_threshold: float = DEFAULT_PRUNE_THRESHOLD,
    lam: float | None = None,
    *,
    paper: bool = False,
    refine_loops: bool | None = None,
    channels: bool = True,
) -> ShapeAnalysis:
    """Field, skeleton, pruning, endpoint features and the fused channels of one mesh.

    ``channels=False`` leaves the channels out (the skeleton and the endpoint methods need none of
    them; they are most of the cost): its descriptor then ranks by ``"paper"`` or ``"optimal"`` only.

    ``paper=True`` reproduces the paper: raw Euclidean term in the field and
    R equal bands without loop refinement (unless ``refine_loops`` says otherwise).
    Raises ValueError with the reason for unusable input.
    """
    if refine_loops is None:
        refine_loops = not paper
    t0 = time.perf_counter()
    v = validate_vertices(vertices)
    tri = validate_triangles(triangles, len(v))
    resolution = RESOLUTION.check(resolution, integer=True)
    prune_threshold = PRUNE_THRESHOLD.check(prune_threshold)
    # The mesh arrays need no field: they are built on two threads, the field on this one.
    mesh = MeshArrays(v, tri)
    fld = build_beside(mesh, field_of_checked, v, lam, paper)
    if len(mesh.unused):
        # Stray vertices must not move the centroid or stretch the range: the field again without them.
        n_used = len(v) - len(mesh.unused)
        if n_used < 4:
            raise ValueError(f"triangles use only {n_used} distinct vertices; need at least 4")
        fld = field_of_checked(v[mesh.referenced], lam, paper)
        fld = replace(fld, values=fld.evaluate(v))
    t1 = time.perf_counter()
    raw = skeleton_of_checked(v, tri, fld.values, fld.centroid, resolution, refine_loops, mesh=mesh)
    t2 = time.perf_counter()
    pruned = prune(raw, prune_threshold)
    t3 = time.perf_counter()
    feats, ends = endpoint_features(pruned, return_nodes=True)
    t4 = time.perf_counter()
    extra = shape_channels(v, tri, resolution, prune_threshold, areas=mesh.areas.finish()) if channels else None
    t5 = time.perf_counter()
    desc = ShapeDescriptor(
        features=feats,
        n_nodes=pruned.n_nodes,
        n_edges=len(pruned.edges),
        n_loops=pruned.n_loops,
        resolution=int(resolution),
        prune_threshold=float(prune_threshold),
        lam=fld.lam,
        lam_auto=lam is None,
        paper=bool(paper),
        refine_loops=bool(refine_loops),
        channels=extra,
    )
    timings = {"field": t1 - t0, "skeleton": t2 - t1, "pruning": t3 - t2, "features": t4 - t3,
               "channels": t5 - t4, "total": t5 - t0}
    return ShapeAnalysis(fld, raw, pruned, ends, desc, timings)


def describe(vertices, triangles, resolution: int = DEFAULT_RESOLUTION,
             prune_threshold: float = DEFAULT_PRUNE_THRESHOLD, lam: float | None = None,
             *, paper: bool = False, refine_loops: bool | None = None, channels: bool = True) -> ShapeDescriptor:
    """The :class:`ShapeDescriptor` of one mesh, with every channel unless ``channels=False`` (see :func:`analyse`)."""
    return analyse(vertices, triangles, resolution, prune_threshold, lam,
                   paper=paper, refine_loops=refine_loops, channels=channels).descriptor
