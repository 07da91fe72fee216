"""Categorised shape sets made by reeb_addon.shapes, for bench/retrieval.py.

:func:`make`: 21 classes of what asset libraries hold. Twelve articulated or
topological classes that differ in structure (bipeds to hexapods, hands,
claws, tori of genus 1-3, snakes) and nine rigid, man-made ones (cups, mugs,
chairs, tables, vases, springs, bearings, glasses, lamps). Members of a class
differ in pose and proportions, and every shape gets a random rotation,
translation and scale (0.1-10), mild noise (Section 5.1's model, σ = 0.1 mean
edge length) and its own mesh resolution (polygonised at 0.8-1.25x the class's
spacing), so nothing but shape identifies a class.

:func:`make_poses`: pose families, one character per class in many poses
(limbs swung, bent to 90 degrees, crossing and touching the body), the case
where an intrinsic descriptor should win. Touching parts fuse in these
implicit meshes (a real posed mesh keeps its parts apart), so this set is
harder on the Reeb skeleton than real pose data would be.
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


def _cup(r, s, handle_kind="round"):
    h, top, bottom = r.uniform(0.8, 1.1), r.uniform(0.45, 0.6), r.uniform(0.3, 0.42)
    profile = [(0.0, 0.0), (bottom, 0.0), (top, h)]
    if handle_kind == "round":
        handle = [lambda p, top=top, h=h: shapes.sd_torus(p, (top + 0.12, 0, 0.55 * h), (0, 1, 0), 0.2, 0.045)]
    else:
        handle = [lambda p, top=top, h=h: shapes.sd_capsule(p, (top, 0, 0.8 * h), (top + 0.3, 0, 0.8 * h), 0.05),
                  lambda p, top=top, h=h: shapes.sd_capsule(p, (top + 0.3, 0, 0.8 * h), (top + 0.3, 0, 0.25 * h), 0.05),
                  lambda p, top=top, h=h: shapes.sd_capsule(p, (top + 0.3, 0, 0.25 * h), (top - 0.02, 0, 0.25 * h), 0.05)]
    return shapes.revolved(profile, 0.045, s * 0.7, extra=handle)


def _mug(r, s):
    h, rad = r.uniform(1.0, 1.3), r.uniform(0.4, 0.5)
    return _cup_like([(0.0, 0.0), (rad, 0.0), (rad, h)], r, s, rad, h)


def _cup_like(profile, r, s, rad, h):
    arm = [lambda p: shapes.sd_capsule(p, (rad, 0, 0.8 * h), (rad + 0.32, 0, 0.8 * h), 0.06),
           lambda p: shapes.sd_capsule(p, (rad + 0.32, 0, 0.8 * h), (rad + 0.32, 0, 0.25 * h), 0.06),
           lambda p: shapes.sd_capsule(p, (rad + 0.32, 0, 0.25 * h), (rad - 0.02, 0, 0.25 * h), 0.06)]
    return shapes.revolved(profile, 0.05, s * 0.7, extra=arm)


def _legs(r, w, d, h, leg):
    return [((sx * (w - leg), sy * (d - leg), h / 2), (leg, leg, h / 2)) for sx in (-1, 1) for sy in (-1, 1)]


def _table(r, s):
    w, d, h = r.uniform(0.9, 1.3), r.uniform(0.5, 0.8), r.uniform(0.7, 0.9)
    leg = r.uniform(0.05, 0.08)
    return shapes.boxes([((0, 0, h), (w, d, 0.05))] + _legs(r, w, d, h, leg), s * 0.8)


def _chair(r, s):
    w, h, back = r.uniform(0.45, 0.55), r.uniform(0.45, 0.55), r.uniform(0.5, 0.8)
    leg = 0.045
    parts = [((0, 0, h), (w, w, 0.04)), ((0, w - 0.03, h + back / 2), (w, 0.03, back / 2))] + _legs(r, w, w, h, leg)
    return shapes.boxes(parts, s * 0.6)


def _vase(r, s):
    h, belly, neck, lip = r.uniform(1.2, 1.6), r.uniform(0.45, 0.6), r.uniform(0.15, 0.22), r.uniform(0.25, 0.35)
    profile = [(0.0, 0.0), (0.25, 0.0), (belly, 0.35 * h), (neck, 0.8 * h), (lip, h)]
    return shapes.revolved(profile, 0.045, s * 0.7)


def _glass(r, s):
    stem, bowl, top = r.uniform(0.35, 0.55), r.uniform(0.3, 0.4), r.uniform(0.25, 0.4)
    profile = [(0.0, 0.0), (0.3, 0.0), (0.04, 0.03), (0.04, stem), (bowl, stem + 0.25), (top, stem + 0.7)]
    return shapes.revolved(profile, 0.035, s * 0.55)


def _lamp(r, s):
    pole, shade = r.uniform(0.9, 1.3), r.uniform(0.35, 0.5)
    profile = [(0.0, 0.0), (0.35, 0.0), (0.35, 0.05), (0.04, 0.08), (0.04, pole)]
    shade_sdf = [lambda p: shapes.sd_revolved(p, [(shade, pole - 0.1), (0.18, pole + 0.35)], 0.05)]
    return shapes.revolved(profile, 0.04, s * 0.7, extra=shade_sdf)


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
    "cup": lambda r, s: _cup(r, s),
    "mug": lambda r, s: _mug(r, s),
    "chair": lambda r, s: _chair(r, s),
    "table": lambda r, s: _table(r, s),
    "vase": lambda r, s: _vase(r, s),
    "spring": lambda r, s: shapes.spring(r.uniform(3, 5), r.uniform(0.4, 0.55), r.uniform(0.25, 0.4),
                                         r.uniform(0.06, 0.09), s * 0.6),
    "bearing": lambda r, s: shapes.bearing(int(r.integers(6, 11)), 1.0, r.uniform(0.14, 0.18), 0.07, s * 0.7),
    "glass": lambda r, s: _glass(r, s),
    "lamp": lambda r, s: _lamp(r, s),
}

# One character per class (limb count, body, limb length); members differ in pose only.
CHARACTERS = {
    "two-legged": dict(limbs=2, body=(1.0, 0.45, 0.4), limb_length=1.2),
    "three-legged": dict(limbs=3, body=(0.8, 0.5, 0.4), limb_length=1.0),
    "four-legged": dict(limbs=4, body=(1.0, 0.45, 0.4), limb_length=1.0),
    "long four-legged": dict(limbs=4, body=(0.8, 0.35, 0.35), limb_length=1.7),
    "five-legged": dict(limbs=5, body=(0.9, 0.5, 0.4), limb_length=0.9),
    "six-legged": dict(limbs=6, body=(1.1, 0.45, 0.35), limb_length=0.8),
    "stout four-legged": dict(limbs=4, body=(1.2, 0.7, 0.6), limb_length=0.7),
    "eight-legged": dict(limbs=8, body=(0.9, 0.6, 0.35), limb_length=1.0),
    "hand": None,
}


def make(per_class: int = 20, seed: int = 0, spacing: float = 0.07, noise: float = 0.1, classes=None):
    """[(class name, vertices, triangles)], per_class shapes of each class (all of CLASSES by default)."""
    rng = np.random.default_rng(seed)
    out = []
    for name in classes or CLASSES:
        maker = CLASSES[name]
        for _ in range(per_class):
            v, t = maker(rng, spacing * rng.uniform(0.8, 1.25))
            out.append((name, *_perturbed(v, t, rng, noise)))
    return out


def _perturbed(v, t, rng, noise):
    v = shapes.random_similarity(v, rng, (0.1, 10.0))
    return shapes.add_noise(v, t, noise, rng), t


def make_poses(per_class: int = 9, seed: int = 1, spacing: float = 0.06, noise: float = 0.1):
    """[(character, vertices, triangles)]: each character of CHARACTERS in ``per_class`` poses."""
    rng = np.random.default_rng(seed)
    out = []
    for name, build in CHARACTERS.items():
        for i in range(per_class):
            pose = i / max(per_class - 1, 1)          # straight to fully bent
            if build is None:
                v, t = shapes.hand(5, 0.28 + 0.1 * rng.uniform(-1, 1), pose, spacing=spacing * 0.6,
                                   seed=int(rng.integers(1 << 30)))
            else:
                v, t = shapes.figure(build["limbs"], pose, spacing=spacing, seed=int(rng.integers(1 << 30)),
                                     limb_length=build["limb_length"], body=build["body"], articulation=1.0)
            out.append((name, *_perturbed(v, t, rng, noise)))
    return out
