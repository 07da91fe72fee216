"""The arrays of one mesh that every slicing shares, whatever the field (computed once per mesh).

:class:`MeshArrays` ``(v (m, 3) float64, tri (F, 3) int32)`` takes checked
arrays and holds:

* ``tri`` (F, 3): the triangles, in local order (:func:`~.kernels.in_local_order`);
* ``t0``, ``t1``, ``t2`` (F,) intp: their corner columns;
* ``tri_next`` (F, 3): the head of each half-edge t0->t1, t1->t2, t2->t0;
* ``unused`` (u,): the vertices no triangle uses, and ``referenced`` (m,) bool;
* the triangle areas (:meth:`areas_of`) and ``first_corner_area`` (m,), the
  area of the triangles whose first corner each vertex is (after :meth:`finish_areas`).

None of it needs the field. :func:`~.mesh_build.build_beside` builds it on the
second core while the field is computed; the areas are computed a chunk at a
time by whichever thread gets there (:class:`AreaChunks`).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from ..mesh.kernels import in_local_order, triangle_areas

__all__ = ["MeshArrays", "AreaChunks", "validate_triangles"]

# Triangles per chunk of the area computation that two threads share.
_AREA_CHUNK = 1 << 17


def validate_triangles(triangles, n_vertices: int) -> np.ndarray:
    """Return ``triangles`` as an (F, 3) int array indexing ``n_vertices`` vertices, or raise ValueError."""
    t = np.asarray(triangles)
    if t.size == 0:
        raise ValueError("the mesh has no triangles")
    if t.ndim != 2 or t.shape[1] != 3:
        raise ValueError(f"triangles must have shape (F, 3), got {t.shape}")
    if t.dtype.kind not in "iu":
        if t.dtype.kind == "f" and np.isfinite(t).all() and (t == np.round(t)).all():
            t = t.astype(np.int64)
        else:
            raise ValueError(f"triangles must hold integer vertex indices, got dtype {t.dtype}")
    lo, hi = int(t.min()), int(t.max())
    if lo < 0 or hi >= n_vertices:
        raise ValueError(
            f"triangles index vertices {lo}..{hi} but the mesh has {n_vertices} vertices (valid: 0..{n_vertices - 1})"
        )
    dtype = np.int32 if n_vertices < 2**31 - 1 else np.int64
    return np.ascontiguousarray(t, dtype=dtype)


class AreaChunks:
    """The triangle areas of ``tri`` as given, computed a chunk at a time by any thread that asks.

    ``take(one=True)`` computes one chunk not taken yet (False when none is
    left); ``next()`` on the shared chunk iterator is atomic under the GIL, so
    two threads never compute the same chunk. ``worker`` is the Future of a
    thread also taking chunks; :meth:`finish` waits for it.
    """

    def __init__(self, v: np.ndarray, tri: np.ndarray):
        self.v, self.tri = v, tri
        self.values = np.empty(len(tri))
        self._chunks = iter(range(0, len(tri), _AREA_CHUNK))
        self.worker = None

    def take(self, one: bool = False) -> bool:
        took = False
        for s in self._chunks:
            triangle_areas(self.v, self.tri[s:s + _AREA_CHUNK], out=self.values[s:s + _AREA_CHUNK])
            took = True
            if one:
                break
        return took

    def finish(self) -> np.ndarray:
        self.take()
        if self.worker is not None:
            self.worker.result()
        return self.values


class MeshArrays:
    """See the module docstring. Made empty: :func:`~.mesh_build.build_beside` builds it."""

    def __init__(self, v: np.ndarray, tri: np.ndarray):
        if 3 * len(tri) >= 2**31 - 1 or len(v) >= 2**31 - 1:
            raise ValueError(f"meshes over 715M triangles or 2^31 vertices are not supported "
                             f"(got {len(tri)} triangles, {len(v)} vertices)")
        self.v, self.m = v, len(v)
        self.given = tri
        self.areas = AreaChunks(v, tri)
        self.first_corner_area = None

    def build_topology(self) -> None:
        """Everything but the areas (see the module docstring)."""
        tri, self._order = in_local_order(self.given)
        self.tri = tri
        # Corner columns in intp: numpy converts any other index type on every gather.
        self.t0, self.t1, self.t2 = (tri[:, i].astype(np.intp) for i in range(3))
        # The flat corner array shifted by one, wrapped in each triangle.
        flat = tri.ravel()
        nxt = np.empty_like(flat)
        nxt[:-1] = flat[1:]
        nxt[2::3] = flat[::3]
        self.tri_next = nxt.reshape(-1, 3)
        # The (data, indptr) of a matrix with one entry per vertex row (see the band graph's sums).
        self.one_per_vertex = np.ones(self.m), np.arange(self.m + 1, dtype=np.int32)
        used = np.zeros(self.m, bool)
        for t in (self.t0, self.t1, self.t2):
            used[t] = True
        self.unused = np.flatnonzero(~used)

    def finish_areas(self) -> None:
        """Compute the areas not done yet (on this thread too), then the per-vertex sums; once."""
        if self.first_corner_area is not None:
            return
        area = self.areas.finish()
        # In the given order: sums do not care, and nothing waits for the new order.
        first = self.t0 if self._order is None else self.given[:, 0]
        self.first_corner_area = np.bincount(first, weights=area, minlength=self.m)

    def areas_of(self, triangles: np.ndarray) -> np.ndarray:
        """Areas of ``triangles`` (k,), indices into ``tri``."""
        self.finish_areas()
        return self.areas.values[triangles if self._order is None else self._order[triangles]]

    @cached_property
    def referenced(self) -> np.ndarray:
        mask = np.ones(self.m, bool)
        mask[self.unused] = False
        return mask

    @property
    def hu(self) -> np.ndarray:
        """(3F,) tail of every directed half-edge (interior edges appear twice)."""
        return self.tri.ravel()

    @property
    def hv(self) -> np.ndarray:
        """(3F,) head of every directed half-edge, matching :attr:`hu`."""
        return self.tri_next.ravel()
