"""The smoothing scaled by the bones' lengths (core/rig/smoothing.py, ``bone_lengths``): the experiment of issue 26
that bench/rig_bend.py --per-bone measures (docs/BENCHMARKS.md, "A diffusion length per bone")."""

import numpy as np

from test_core_rig import _bar


def _heat_of_bar():
    from reeb_addon.core.rig.heat import bone_heat, cotangent_matrix

    v, t, heads, tails = _bar(21, 12)
    return v, t, bone_heat(v, t, heads, tails).toarray(), cotangent_matrix(v, t)


def test_bone_scaled_stiffness_is_the_stiffness_times_one_squared_length_when_the_bones_agree():
    from reeb_addon.core.rig.smoothing import bone_scaled_stiffness

    v, t, heat, c = _heat_of_bar()
    same = bone_scaled_stiffness(c, heat, np.array([0.3, 0.3]))
    assert abs(same - 0.09 * c).max() < 1e-12
    mixed = bone_scaled_stiffness(c, heat, np.array([0.1, 1.0]))
    assert abs(mixed - mixed.T).max() < 1e-12 and np.abs(np.asarray(mixed.sum(axis=1))).max() < 1e-12
    # The harmonic mean leans to the short bone: the short bone's side conducts ~0.01, the long one's ~1.
    off = -mixed.tocoo()
    keep = off.row != off.col
    x = v[off.row[keep], 0]
    ratio = off.data[keep] / -c.tocoo().data[(c.tocoo().row != c.tocoo().col)]
    assert ratio[x < -0.6].max() < 0.02 and ratio[x > 0.6].min() > 0.5
    # At the joint, where both bones weigh, the mean is harmonic (~0.02), not arithmetic (~0.5).
    assert ratio[np.abs(x) < 0.1].max() < 0.1
    # A bone of infinite length has no say: the other bone's length everywhere.
    assert abs(bone_scaled_stiffness(c, heat, np.array([np.inf, 0.3])) - 0.09 * c).max() < 1e-12


def test_smoothing_by_bone_length_keeps_rows_scale_free_and_blends_short_bones_less():
    from reeb_addon.core.rig.smoothing import smoothed_weights

    v, t, heat, _ = _heat_of_bar()
    long_bones = smoothed_weights(v, t, heat, 1.0, np.array([1.0, 1.0])).toarray()
    short_bones = smoothed_weights(v, t, heat, 1.0, np.array([0.1, 0.1])).toarray()
    for w in (long_bones, short_bones):
        assert (w >= 0).all() and np.abs(w.sum(axis=1) - 1).max() < 1e-12
    change = lambda w: np.abs(w - heat).max()            # noqa: E731
    assert change(short_bones) < 0.5 * change(long_bones), (change(short_bones), change(long_bones))
    # The same weights at any object size, the lengths scaled with the object.
    for scale in (0.02, 200.0):
        moved = smoothed_weights(v * scale + 3.0, t, heat, 1.0, np.array([1.0, 1.0]) * scale).toarray()
        assert np.abs(moved - long_bones).max() < 1e-9, scale
