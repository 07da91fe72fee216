"""The benches' torus and genus-2 surface of about ``n`` vertices; imports no bench."""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from reeb_addon import shapes  # noqa: E402


def torus_of(n):
    k = int(round(np.sqrt(n)))
    return shapes.torus(1.0, 0.35, k, k)


def genus2_of(n):
    # Vertex count of the implicit genus-2 surface scales as 1 / spacing².
    probe = 0.06
    v, _ = shapes.genus_surface(2, spacing=probe)
    spacing = probe * np.sqrt(len(v) / n)
    return shapes.genus_surface(2, spacing=spacing)
