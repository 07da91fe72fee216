"""Building a mesh's :class:`~.mesh_arrays.MeshArrays` on the second core while the field is computed.

``build_beside(mesh, fn, *args)`` runs ``fn(*args)`` (the field) on this
thread and the mesh's topology, then its triangle areas, on a worker
(:mod:`.threads`). It returns ``fn``'s value once ``fn`` and the topology are
done; the areas go on beside the first slicing, which needs them only for its
component sums (:meth:`~.mesh_arrays.MeshArrays.finish_areas` takes whatever
chunks are left on this thread too). If ``fn`` ends first, this thread takes
area chunks while the worker is still on the topology (a reordering).
Below :data:`PARALLEL_TRIANGLES` triangles everything runs here, in the same
order. Results do not depend on the number of threads.
"""

from __future__ import annotations

import threading

from .mesh_arrays import MeshArrays
from ..mesh.threads import in_background

__all__ = ["build_beside", "built_mesh_arrays", "PARALLEL_TRIANGLES"]

# From this many triangles the worker pays (below, its start and its GIL hand-offs cost more).
PARALLEL_TRIANGLES = 1 << 17


def built_mesh_arrays(v, tri) -> MeshArrays:
    """The mesh arrays of checked ``v`` (m, 3), ``tri`` (F, 3), built (the areas perhaps still going on)."""
    mesh = MeshArrays(v, tri)
    build_beside(mesh, lambda: None)
    return mesh


def build_beside(mesh: MeshArrays, fn, *args):
    """Build ``mesh`` (a new, empty MeshArrays) beside ``fn(*args)``; return ``fn``'s value."""
    topology, topology_built = threading.Event(), []

    def second_core():
        try:
            mesh.build_topology()
            topology_built.append(True)
        finally:
            topology.set()
        mesh.areas.take()

    if len(mesh.given) < PARALLEL_TRIANGLES:
        second_core()
        return fn(*args)
    mesh.areas.worker = in_background(second_core)
    try:
        value = fn(*args)
    except BaseException:
        mesh.areas.worker.exception()  # let the worker finish with these arrays; report fn's error
        raise
    while not topology.is_set() and mesh.areas.take(one=True):
        pass
    topology.wait()
    if not topology_built:
        mesh.areas.worker.result()  # raises the worker's error
    return value
