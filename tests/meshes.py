"""Meshes the tests share (made by reeb_addon.shapes), cached per session."""

from functools import lru_cache

import numpy as np

from reeb_addon import shapes


@lru_cache(maxsize=None)
def genus(g: int):
    if g == 0:
        return shapes.uv_sphere(1.0, 64, 32)
    if g == 1:
        return shapes.torus(1.0, 0.35, 100, 100)
    return shapes.genus_surface(g, spacing=0.05)


@lru_cache(maxsize=None)
def hidden_handle():
    return shapes.handle_in_one_band(spacing=0.02)


@lru_cache(maxsize=None)
def articulated(kind: str, faces: int = 25_600):
    """Articulated test shapes with about ``faces`` triangles."""
    makers = {
        "figure3": lambda s: shapes.figure(3, 0.2, spacing=s),
        "figure4": lambda s: shapes.figure(4, 0.5, spacing=s),
        "figure6": lambda s: shapes.figure(6, 0.8, spacing=s),
        "hand": lambda s: shapes.hand(5, 0.3, 0.2, spacing=s * 0.7),
    }
    make = makers[kind]
    probe = 0.08
    v, t = make(probe)
    return make(probe * np.sqrt(len(t) / faces))


ARTICULATED = ("figure3", "figure4", "figure6", "hand")
