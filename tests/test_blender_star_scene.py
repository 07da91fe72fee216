"""The limb count a Reeb skeleton knows best, through Blender: a scene of star figures with 3, 4, 5 and 6
arms (5 of each, random rigid motion and scale), queried by a re-posed 5-armed one, ranks five 5-armed
figures first with the default (fused) method."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_helpers import mesh_object  # noqa: E402
from reeb_addon import shapes  # noqa: E402

pytestmark = pytest.mark.blender


def _posed_star(arm_count, length, thickness, arm_angles, rng, spacing=0.05):
    """A ball with ``arm_count`` two-segment arms; arm i leaves the ball in the plane and turns its outer
    segment by ``arm_angles[i]`` (radians) about a random axis perpendicular to it: a pose of the star."""
    a = 2 * np.pi * np.arange(arm_count) / arm_count
    out = np.c_[np.cos(a), np.sin(a), np.zeros(arm_count)]                  # (arms, 3) in the plane
    side = np.cross(out, rng.normal(size=(arm_count, 3)))
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    turn = np.asarray(arm_angles)[:, None]
    shoulder, elbow = 0.3 * out, (0.3 + 0.5 * length) * out
    hand = elbow + 0.5 * length * (np.cos(turn) * out + np.sin(turn) * side)
    joints = np.concatenate([shoulder, elbow, elbow, hand]).reshape(2, 2, arm_count, 3)   # (segment, end, arm, 3)
    capsules = [(joints[s, 0, i], joints[s, 1, i]) for s in range(2) for i in range(arm_count)]
    return shapes.implicit_mesh(
        lambda p: shapes.smooth_union([shapes.sd_sphere(p, (0, 0, 0), 0.35)]
                                      + [shapes.sd_capsule(p, u, w, thickness) for u, w in capsules], 0.05),
        joints.reshape(-1, 3).min(0) - 0.5, joints.reshape(-1, 3).max(0) + 0.5, spacing)


def test_a_reposed_five_armed_star_finds_the_five_armed_ones_first(scene, addon):
    rng = np.random.default_rng(2026)
    library = bpy.data.collections.new("Stars")
    scene.collection.children.link(library)
    for arm_count in (3, 4, 5, 6):
        for i in range(5):
            angles = rng.uniform(-0.4, 0.4, arm_count)
            v, t = _posed_star(arm_count, rng.uniform(0.9, 1.2), rng.uniform(0.09, 0.13), angles, rng)
            mesh_object(f"star{arm_count}_{i}", shapes.random_similarity(v, rng, (0.3, 3.0)), t, collection=library)
    v, t = _posed_star(5, 1.05, 0.11, rng.uniform(0.8, 1.2, 5) * rng.choice([-1, 1], 5), rng)   # arms bent hard
    query = mesh_object("query", shapes.random_similarity(v, rng, (0.3, 3.0)), t)
    names = [m.name for m in addon.api.find_similar(query, library, top_k=5)]
    assert len(names) == 5 and all(n.startswith("star5_") for n in names), names
