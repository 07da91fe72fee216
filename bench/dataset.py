"""A categorised shape set made by reeb_addon.shapes: 12 classes that differ in structure.

Members of a class differ in pose and proportions, and every shape gets a
random rotation, translation and scale (0.1-10), mild noise (Section 5.1's
model, σ = 0.1 mean edge length) and its own mesh resolution (polygonised at
0.8-1.25x the class's spacing), so nothing but structure identifies a class.
"""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from reeb_addon import shapes  # noqa: E402


def _snake(rng, spacing):
    k = 6
    pts = np.cumsum(np.c_[np.ones(k), rng.normal(0, 0.5, k), rng.normal(0, 0.3, k)], axis=0)
    return shapes.tube(pts, 0.18, spacing=spacing)


CLASSES = {
    "biped": lambda r, s: shapes.figure(2, r.uniform(0, 0.8), spacing=s, seed=int(r.integers(1 << 30)),
                                       articulation=1.0),
    "tripod": lambda r, s: shapes.figure(3, r.uniform(0, 0.8), spacing=s, seed=int(r.integers(1 << 30)),
                                       articulation=1.0),
    "quadruped": lambda r, s: shapes.figure(4, r.uniform(0, 0.8), spacing=s, seed=int(r.integers(1 << 30)),
                                       articulation=1.0),
    "pentapod": lambda r, s: shapes.figure(5, r.uniform(0, 0.8), spacing=s, seed=int(r.integers(1 << 30)),
                                       articulation=1.0),
    "hexapod": lambda r, s: shapes.figure(6, r.uniform(0, 0.8), spacing=s, seed=int(r.integers(1 << 30)),
                                       articulation=1.0),
    "long-legged": lambda r, s: shapes.figure(4, r.uniform(0, 0.6), spacing=s, seed=int(r.integers(1 << 30)),
                                              limb_length=1.7, articulation=1.0),
    "hand": lambda r, s: shapes.hand(5, r.uniform(0.25, 0.35), r.uniform(0, 0.6), spacing=s * 0.6,
                                     seed=int(r.integers(1 << 30))),
    "claw": lambda r, s: shapes.hand(3, r.uniform(0.4, 0.55), r.uniform(0, 0.6), spacing=s * 0.6,
                                     seed=int(r.integers(1 << 30))),
    "torus": lambda r, s: shapes.genus_surface(1, spacing=s * 0.7, hole=r.uniform(0.35, 0.55)),
    "double torus": lambda r, s: shapes.genus_surface(2, spacing=s * 0.7, hole=r.uniform(0.35, 0.55)),
    "triple torus": lambda r, s: shapes.genus_surface(3, spacing=s * 0.7, hole=r.uniform(0.35, 0.55)),
    "snake": lambda r, s: _snake(r, s * 0.6),
}


def make(per_class: int = 20, seed: int = 0, spacing: float = 0.07, noise: float = 0.1):
    """[(class name, vertices, triangles)], per_class shapes of each class."""
    rng = np.random.default_rng(seed)
    out = []
    for name, maker in CLASSES.items():
        for _ in range(per_class):
            v, t = maker(rng, spacing * rng.uniform(0.8, 1.25))
            v = shapes.random_similarity(v, rng, (0.1, 10.0))
            v = shapes.add_noise(v, t, noise, rng)
            out.append((name, v, t))
    return out
