"""Two retrieval sets that are not saturated: several subjects per class, strong poses, LODs and noise.

The bench's first three sets (bench/sets.py: ``gen``, ``pose``, ``real-pose``) hold one subject per
class re-posed or one generator per class, and the fused default's first tier is .95-.99 on them: every
change looks alike there. These two are built from the same material (the real CGAL meshes of
bench/real_meshes.py, the generated families of bench/dataset.py, poses along each mesh's own Reeb
skeleton as bench/real_poses.py bends them) but ask more:

* ``hard-pose`` (:func:`make_pose_only`): a pose-only library, each real character a class of its own
  (:data:`CHARACTERS`: humanoids, quadrupeds, a hand), :data:`POSE_MEMBERS` members each: the rest pose
  and strong re-poses (every limb up to :data:`STRONG_ANGLE` degrees), each member also at a lower level
  of detail or with noise (:func:`variant`). Telling one quadruped from another in any pose is what the
  intrinsic channels (spectrum, HKS, paths) are for; the extrinsic ones (SH, D2) see the pose.
* ``mixed`` (:func:`make_mixed`): a mixed library of :data:`MIXED_CLASSES` classes of
  :data:`MIXED_MEMBERS` members, articulated and rigid: a class is a *kind* of shape with several
  subjects (``quadruped`` = camel, cow, elephant, dino, bear, pig, elk, lion, bull, triceratops;
  ``humanoid`` = armadillo, man, homer, mannequin-devil; ``hand`` = the real hand re-posed and generated
  hands), the real ones re-posed, and generated rigid and topological kinds with their own variety
  (cups, mugs, chairs, tables, vases, springs, bearings, glasses, lamps, tori, double tori, snakes,
  hexapods). Here the extrinsic channels carry the rigid kinds.

Every member gets a random rotation, translation and scale (0.1-10), as on the other sets. The real
meshes are first brought to at most :data:`BASE_FACES` triangles (quadric decimation,
``fast_simplification``), so the two sets describe in a few minutes; a member's LOD takes
:data:`LOD_KEEP` of those, its noise is :data:`NOISE` of the mean edge length (Section 5.1's model).
All the randomness comes from one seed per set; nothing here was tuned to what the descriptors do
beyond the one check the issue asks for (the fused default's first tier below 0.9 on ``mixed``).
"""

from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import dataset  # noqa: E402
import real_meshes  # noqa: E402
import real_poses  # noqa: E402
from reeb_addon import shapes  # noqa: E402
from reeb_addon.core import analyse  # noqa: E402

HUMANOIDS = ("armadillo", "man", "homer", "mannequin-devil")
QUADRUPEDS = ("camel", "cow", "elephant", "dino", "bear", "pig", "elk", "lion", "bull", "triceratops")
CHARACTERS = HUMANOIDS + QUADRUPEDS + ("hand",)
GENERATED = ("cup", "mug", "chair", "table", "vase", "spring", "bearing", "glass", "lamp", "torus",
             "double torus", "snake", "hexapod")
MIXED_CLASSES = ("quadruped", "humanoid", "hand") + GENERATED
POSE_MEMBERS = 8
MIXED_MEMBERS = 8
STRONG_ANGLE = 120.0
BASE_FACES = 6000
LOD_KEEP = (0.3, 0.6)
NOISE = (0.1, 0.3)


def decimated(v, t, faces: int):
    """(vertices, triangles) of ``v``, ``t`` reduced to about ``faces`` triangles (unchanged if fewer)."""
    import fast_simplification

    if len(t) <= faces:
        return v, t
    pv, pt = fast_simplification.simplify(np.asarray(v, np.float32), np.asarray(t, np.int64),
                                          target_count=int(faces))
    return np.asarray(pv, np.float64), np.asarray(pt, np.int64)


def variant(v, t, rng):
    """One of: as it is, a lower level of detail (LOD_KEEP of the faces), or noise (NOISE edge lengths)."""
    kind = rng.integers(3)
    if kind == 1:
        return decimated(v, t, int(len(t) * rng.uniform(*LOD_KEEP)))
    if kind == 2:
        return shapes.add_noise(v, t, rng.uniform(*NOISE), rng), t
    return v, t


class _Subject:
    """A real mesh at BASE_FACES with its limbs (for re-posing along its own skeleton)."""

    def __init__(self, v, t):
        self.v, self.t = decimated(v, t, BASE_FACES)
        a = analyse(self.v, self.t, channels=False)
        self.skeleton, self.limbs = a.skeleton, real_poses.limbs(a.skeleton, a.endpoint_nodes)

    def member(self, rng, rest: bool = False):
        v = self.v if rest else real_poses.repose(self.v, self.skeleton, self.limbs, rng, STRONG_ANGLE)
        v, t = variant(v, self.t, rng)
        return shapes.random_similarity(v, rng, (0.1, 10.0)), t


def _subjects(names):
    return {name: _Subject(v, t) for name, (v, t) in real_meshes.load(names).items()}


def make_pose_only(members: int = POSE_MEMBERS, seed: int = 11):
    """[(character, vertices, triangles)]: each of CHARACTERS in its rest pose and members - 1 strong poses."""
    rng = np.random.default_rng(seed)
    out = []
    for name, subject in _subjects(CHARACTERS).items():
        for i in range(members):
            out.append((name, *subject.member(rng, rest=i == 0)))
    return out


def make_mixed(members: int = MIXED_MEMBERS, seed: int = 12):
    """[(class, vertices, triangles)]: MIXED_CLASSES, ``members`` each (see the module docstring)."""
    rng = np.random.default_rng(seed)
    subjects = _subjects(HUMANOIDS + QUADRUPEDS + ("hand",))
    out = []
    for kind, names in (("quadruped", QUADRUPEDS), ("humanoid", HUMANOIDS)):
        have = [n for n in names if n in subjects]
        for i in range(members):          # the subjects in turn, each re-posed: several animals make a kind
            out.append((kind, *subjects[have[i % len(have)]].member(rng)))
    for i in range(members):              # the real hand re-posed, and generated hands of their own spread
        if i % 2 == 0 and "hand" in subjects:
            out.append(("hand", *subjects["hand"].member(rng)))
        else:
            v, t = shapes.hand(5, rng.uniform(0.2, 0.4), rng.uniform(0, 0.8), spacing=0.04,
                               seed=int(rng.integers(1 << 30)))
            out.append(("hand", *_placed(v, t, rng)))
    for kind in GENERATED:
        maker = dataset.CLASSES[kind]
        for _ in range(members):
            v, t = maker(rng, 0.07 * rng.uniform(0.8, 1.25))
            out.append((kind, *_placed(v, t, rng)))
    return out


def _placed(v, t, rng):
    v, t = variant(v, t, rng)
    return shapes.random_similarity(v, rng, (0.1, 10.0)), t


MAKERS = {"hard-pose": make_pose_only, "mixed": make_mixed}
