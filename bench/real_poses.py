"""A real-mesh pose set: the real meshes of bench/real_meshes.py, each re-posed along its own Reeb skeleton.

``make(per_class=9, seed=2)`` -> [(mesh name, vertices, triangles)]: per real mesh
with at least :data:`MIN_LIMBS` endpoints, the mesh itself and ``per_class - 1``
re-posed copies. A copy bends every limb of the mesh's pruned Reeb skeleton
(``reeb_addon.core.analyse``): a limb is the path from an endpoint to the first
junction (a node of degree >= 3, or the root) and its vertices are those the
skeleton maps to the path's nodes. Each limb turns by its own random angle
(up to :data:`MAX_ANGLE` degrees) about an axis through the junction,
perpendicular to the limb, and the turn fades in smoothly (a smoothstep of
the distance from the junction along the limb, over its first
:data:`FALLOFF` of the length), so the surface stays connected and the
junction does not tear. Then a random rotation, translation and scale
(0.1-10), as on the generated sets. Triangles are never changed: a copy is the
same surface, bent, which is what a character library holds.

Bent limbs may pass through each other (nothing checks collisions); the
descriptors do not see self-intersection, since none of them uses an inside.
"""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import real_meshes  # noqa: E402
from reeb_addon import shapes  # noqa: E402
from reeb_addon.core import analyse  # noqa: E402

MIN_LIMBS = 3
MAX_ANGLE = 60.0
FALLOFF = 0.35


def limbs(skeleton, endpoint_nodes):
    """[(junction node, [nodes from the junction's child to the endpoint])] of a pruned skeleton."""
    adjacency = [[] for _ in range(len(skeleton.positions))]
    for a, b in skeleton.edges:
        adjacency[a].append(int(b))
        adjacency[b].append(int(a))
    out = []
    for end in endpoint_nodes:
        path, prev, node = [int(end)], -1, int(end)
        while node == int(end) or (len(adjacency[node]) == 2 and node != skeleton.root):
            ahead = [n for n in adjacency[node] if n != prev]
            if len(ahead) != 1:
                break
            prev, node = node, ahead[0]
            path.append(node)
        if len(path) > 1:
            out.append((path[-1], path[:-1][::-1]))      # the junction, then the limb from it to the tip
    return out


def repose(v, skeleton, limb_list, rng, max_angle: float = MAX_ANGLE):
    """A copy of ``v`` (m, 3) with every limb bent about its junction, by up to ``max_angle`` degrees
    (see the module docstring)."""
    out = v.copy()
    for junction, path in limb_list:
        j = skeleton.positions[junction]
        tip = skeleton.positions[path[-1]]
        direction = tip - j
        length = np.linalg.norm(direction)
        if not length > 0:
            continue
        direction /= length
        axis = np.cross(direction, rng.normal(size=3))
        angle = np.radians(rng.uniform(-max_angle, max_angle))
        members = np.flatnonzero(np.isin(skeleton.vertex_node, path))
        s = np.clip((v[members] - j) @ direction / (FALLOFF * length), 0, 1)
        fade = s * s * (3 - 2 * s)
        # Each vertex turns by its own fraction of the angle (Rodrigues' formula, per-vertex angles).
        theta = angle * fade
        a = axis / np.linalg.norm(axis)
        p = v[members] - j
        cos, sin = np.cos(theta)[:, None], np.sin(theta)[:, None]
        out[members] = j + p * cos + np.cross(a, p) * sin + a * (p @ a)[:, None] * (1 - cos)
    return out


def make(per_class: int = 9, seed: int = 2, names=real_meshes.NAMES):
    """[(name, vertices, triangles)]: each real mesh with >= MIN_LIMBS endpoints, and its re-posed copies."""
    rng = np.random.default_rng(seed)
    out = []
    for name, (v, t) in real_meshes.load(names).items():
        a = analyse(v, t, channels=False)
        limb_list = limbs(a.skeleton, a.endpoint_nodes)
        if len(a.endpoint_nodes) < MIN_LIMBS:
            continue
        for i in range(per_class):
            posed = v if i == 0 else repose(v, a.skeleton, limb_list, rng)
            out.append((name, shapes.random_similarity(posed, rng, (0.1, 10.0)), t))
    return out
