"""The rig's core (no bpy): bone chains from the pruned skeleton, parents, rolls, and the band weights."""

import numpy as np
import pytest

import meshes
from reeb_addon import shapes
from reeb_addon.core import analyse
from reeb_addon.core.parameters import BONES_PER_BRANCH, MIN_CHAIN_FRACTION
from reeb_addon.core.rig.bones import CHAIN_LIMB, CHAIN_LOOP, rig_layout
from reeb_addon.core.rig.weights import band_weights


STAR_ARMS = {4: [(1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)],                    # tetrahedral
             6: [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]}     # octahedral


def star(arms=6, spacing=0.05):
    """A ball with ``arms`` (4 or 6) straight arms spread evenly in space (an isotropic shape)."""
    tips = [1.3 * np.array(d, float) / np.linalg.norm(d) for d in STAR_ARMS[arms]]

    def sdf(p):
        ds = [shapes.sd_sphere(p, (0, 0, 0), 0.4)] + [shapes.sd_capsule(p, (0, 0, 0), tip, 0.13) for tip in tips]
        return shapes.smooth_union(ds, 0.05)

    return shapes.implicit_mesh(sdf, (-1.5, -1.5, -1.5), (1.5, 1.5, 1.5), spacing)


def _depth_ok(parents):
    """Every parent chain ends at a root (no cycle)."""
    for b in range(len(parents)):
        seen, p = set(), b
        while p >= 0:
            if p in seen:
                return False
            seen.add(p)
            p = parents[p]
    return True


def _on_polyline(points, polyline, tol):
    a, b = polyline[:-1], polyline[1:]
    d = b - a
    t = np.clip(((points[:, None] - a[None]) * d[None]).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0, 1)
    return np.linalg.norm(a[None] + t[..., None] * d[None] - points[:, None], axis=-1).min(1) < tol


@pytest.mark.parametrize("per_branch", [1, 3, 5])
def test_a_chain_per_branch_subdivided_evenly_along_it(per_branch):
    v, t = star()
    s = analyse(v, t).skeleton
    rig = rig_layout(s, per_branch, mirror=False)
    size = np.ptp(v, axis=0).max()
    # Every branch long enough for a bone (here all but the root's stub to the ball's centre).
    branches = [b for b in s.branches() if np.linalg.norm(np.diff(s.positions[b], axis=0), axis=1).sum() > 1e-3 * size]
    n_chains = len(rig.chain_kind)
    assert n_chains == len(branches) and s.n_loops == 0
    assert rig.n_bones == 2 + per_branch * n_chains and rig.names[:2] == ["root", "body"]
    assert (rig.chain[:2] == -1).all()
    assert (rig.chain_kind == CHAIN_LIMB).sum() == len(s.endpoints) == 6
    for c in range(n_chains):
        bones = rig.chain_bones(c)
        lengths = np.linalg.norm(rig.tails[bones] - rig.heads[bones], axis=1)
        # Even along the path: the polyline's arc length, split in equal parts (each bone a chord of one part).
        nodes = [b for b in branches if {b[0], b[-1]} == {rig.chain_start[c], rig.chain_end[c]}][0]
        poly = s.positions[nodes]
        arc = np.linalg.norm(np.diff(poly, axis=0), axis=1).sum()
        assert lengths.sum() <= arc + 1e-9 and lengths.min() > 0.5 * arc / per_branch
        joints = np.concatenate([rig.heads[bones], rig.tails[bones[-1:]]])
        assert _on_polyline(joints, poly, 1e-9 * size).all()
        assert np.array_equal(rig.parents[bones[1:]], bones[:-1]) and rig.connected[bones[1:]].all()
        assert all(name == f"{rig.chain_kind[c]}.{c:02d}.{i + 1}" for i, name in
                   enumerate(np.array(rig.names)[bones]))
    # Each endpoint is the tip of its chain.
    for end in s.endpoints:
        c = rig.chain_of_endpoint(int(end))
        assert c >= 0 and np.allclose(rig.tails[rig.chain_bones(c)[-1]], s.positions[end])
    assert _depth_ok(rig.parents)


def test_chains_hang_from_the_chain_arriving_at_their_start():
    v, t = meshes.articulated("figure4", 8000)
    s = analyse(v, t).skeleton
    rig = rig_layout(s, 3, mirror=False)
    for c in range(len(rig.chain_kind)):
        first = rig.chain_bones(c)[0]
        parent = rig.parents[first]
        if rig.chain_start[c] == s.root:
            assert parent == 1 and np.allclose(rig.heads[1], s.positions[s.root])
        else:
            assert rig.chain_end[rig.chain[parent]] == rig.chain_start[c]
            assert np.allclose(rig.tails[parent], rig.heads[first])
    assert _depth_ok(rig.parents) and list(rig.parents).count(-1) == 1


def test_the_chains_below_a_chain_and_the_chain_of_each_node():
    v, t = meshes.articulated("figure4", 8000)
    s = analyse(v, t).skeleton
    rig = rig_layout(s, 3)
    n = len(rig.chain_kind)
    for c in range(n):
        # d hangs below c when walking up from d's first bone reaches c's bones.
        walk = {d for d in range(n) if any(rig.chain[b] == c for b in _ancestors(rig.parents, rig.chain_bones(d)[0]))}
        assert set(rig.chains_below(c).tolist()) == {c} | walk
    node_chain = rig.node_chain()
    assert node_chain.shape == (s.n_nodes,) and node_chain[s.root] == -1
    tips = rig.chain_end >= 0
    assert np.array_equal(node_chain[rig.chain_end[tips]], np.flatnonzero(tips))     # a chain's tip is its own
    for k in range(s.n_nodes):                      # the chain of a bone that carries the node's weight
        assert node_chain[k] in rig.chain[rig.node_bones[k].indices]

def _ancestors(parents, b):
    out = []
    while b >= 0:
        out.append(b)
        b = parents[b]
    return out


def test_rolls_are_one_reference_axis_per_chain():
    v, t = meshes.articulated("figure6", 8000)
    s = analyse(v, t).skeleton
    rig = rig_layout(s, 4)
    d = rig.tails - rig.heads
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    assert np.allclose(np.linalg.norm(rig.z_axes, axis=1), 1) and np.abs((rig.z_axes * d).sum(1)).max() < 1e-9
    for c in range(len(rig.chain_kind)):
        bones = rig.chain_bones(c)
        # z axes of one chain lie in the planes spanned by their bone and one shared reference axis.
        z, dd = rig.z_axes[bones], d[bones]
        normals = np.cross(dd, z)
        ref = np.linalg.svd(normals)[2][-1]           # the direction every normal is perpendicular to
        assert np.abs(normals @ ref).max() < 1e-6
        assert (z @ ref > 0).all() or (z @ ref < 0).all()     # one side of the reference, never flipped


@pytest.mark.parametrize("genus", [1, 2, 3])
def test_loops_become_two_chains_that_meet_never_a_parent_cycle(genus):
    v, t = meshes.genus(genus)
    s = analyse(v, t).skeleton
    assert s.n_loops == genus
    rig = rig_layout(s, 3)
    loops = np.flatnonzero(rig.chain_kind == CHAIN_LOOP)
    whole = rig_layout(s, 3, min_chain_fraction=0.0)
    assert len(np.flatnonzero(whole.chain_kind == CHAIN_LOOP)) == 2 * genus and 0 < len(loops) <= 2 * genus
    size = np.linalg.norm(np.ptp(s.positions, axis=0))
    for layout, near in ((whole, 1e-9), (rig, MIN_CHAIN_FRACTION.default * size)):
        # Halves pair up at one meeting point each; a half too short for bones leaves its twin ending
        # within that length of the tip of the chain arriving at the loop's other junction.
        loop = np.flatnonzero(layout.chain_kind == CHAIN_LOOP)
        tips = layout.tails[[layout.chain_bones(c)[-1] for c in range(len(layout.chain_kind))]]
        dist = np.linalg.norm(tips[loop][:, None] - tips[None], axis=-1)
        dist[np.arange(len(loop)), loop] = np.inf
        assert (dist.min(1) < near).all()
    assert _depth_ok(rig.parents)


def test_bones_per_branch_has_one_home_and_bounds():
    assert BONES_PER_BRANCH.default == 3 and BONES_PER_BRANCH.minimum == 1
    v, t = star(4, spacing=0.08)
    s = analyse(v, t).skeleton
    for bad in (0, 2.5, "x", BONES_PER_BRANCH.maximum + 1):
        with pytest.raises(ValueError, match="bones per branch"):
            rig_layout(s, bad)


def test_band_weights_cover_every_vertex_and_follow_the_limbs():
    v, t = star(6, spacing=0.04)
    a = analyse(v, t)
    s = a.skeleton
    rig = rig_layout(s, 3)
    w = band_weights(s, rig, v, a.field)
    assert w.shape == (len(v), rig.n_bones)
    assert np.allclose(np.asarray(w.sum(1)).ravel(), 1.0) and (w.data > 0).all()
    # A vertex far out on an arm is weighted to that arm's chain only.
    ends = s.positions[s.endpoints]
    nearest_end = np.argmin(np.linalg.norm(v[:, None] - ends[None], axis=-1), axis=1)
    radius = np.linalg.norm(v, axis=1)
    for i, end in enumerate(s.endpoints):
        chain = rig.chain_of_endpoint(int(end))
        on_arm = (nearest_end == i) & (radius > 0.8)
        share = np.asarray(w[on_arm][:, rig.chain_bones(chain)].sum(1)).ravel()
        assert on_arm.sum() > 50 and share.min() > 0.999
    # Weights change smoothly: neighbours across a level curve differ little.
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    jump = abs(w[edges[:, 0]] - w[edges[:, 1]]).max(axis=1).toarray().ravel()
    assert np.quantile(jump, 0.99) < 0.5


def test_band_weights_of_unused_vertices_and_several_parts():
    v, t = star(4, spacing=0.08)
    v2 = np.concatenate([v, v + [4.0, 0, 0], [[9.0, 9.0, 9.0]]])     # two parts and a stray vertex
    t2 = np.concatenate([t, t + len(v)])
    a = analyse(v2, t2)
    s = a.skeleton
    rig = rig_layout(s, 2)
    w = band_weights(s, rig, v2, a.field)
    assert np.allclose(np.asarray(w.sum(1)).ravel(), 1.0)
    # The root bone alone has no parent; the body bone hangs from it, the two parts from the body bone.
    assert rig.names[:2] == ["root", "body"] and (rig.parents == -1).sum() == 1 and rig.parents[1] == 0
    assert (rig.parents == 1).sum() >= 2


def test_mirrored_chains_are_named_left_and_right_with_mirrored_bones_and_rolls():
    v, t = star(6, spacing=0.08)
    v = v + [0.3, 0.0, 0.0]                          # the mirror plane through the mesh's centre, not the origin
    s = analyse(v, t).skeleton
    rig = rig_layout(s, 3, points=v)
    x0 = 0.5 * (v[:, 0].min() + v[:, 0].max())
    names = rig.names
    left = [n for n in names if n.endswith(".L")]
    assert len(left) == 3 and sorted(n[:-2] + ".R" for n in left) == sorted(n for n in names if n.endswith(".R"))
    flip = np.array([-1.0, 1.0, 1.0])
    for name in left:
        a, b = names.index(name), names.index(name[:-2] + ".R")
        assert rig.tails[a, 0] > x0 and rig.tails[a, 0] > rig.heads[a, 0]              # +x is .L
        assert np.allclose((rig.heads[a] - [x0, 0, 0]) * flip, rig.heads[b] - [x0, 0, 0])
        assert np.allclose((rig.tails[a] - [x0, 0, 0]) * flip, rig.tails[b] - [x0, 0, 0])
        assert np.allclose(rig.z_axes[a] * flip, rig.z_axes[b])
        assert names[rig.parents[a]] == {True: "body"}.get(rig.parents[a] == 1, names[rig.parents[b]][:-2] + ".L")
    # Chains on the plane (the ±y and ±z arms) and the body and root bones lie in it.
    centre = [i for i, n in enumerate(names) if not n.endswith((".L", ".R"))]
    assert len(centre) == 2 + 4 * 3
    assert np.allclose(rig.heads[centre, 0], x0) and np.allclose(rig.tails[centre, 0], x0)
    assert np.allclose(rig.z_axes[centre, 0], 0.0)
    # Off: no names with a side; a shape with no mirror plane (the tetrahedral star): none either.
    assert not any(n.endswith((".L", ".R")) for n in rig_layout(s, 3, mirror=False, points=v).names)
    v4, t4 = star(4, spacing=0.08)
    assert not any(n.endswith((".L", ".R")) for n in rig_layout(analyse(v4, t4).skeleton, 3, points=v4).names)


def test_a_root_at_the_floor_that_deforms_nothing():
    v, t = meshes.articulated("figure4", 8000)
    a = analyse(v, t)
    rig = rig_layout(a.skeleton, 3, points=v)
    assert rig.names[0] == "root" and not rig.deform[0] and rig.deform[1:].all()
    assert np.isclose(rig.heads[0, 2], v[:, 2].min()) and np.isclose(rig.tails[0, 2], v[:, 2].min())
    assert np.allclose(rig.heads[0, :2], rig.heads[1, :2]) and rig.heads[1, 2] > rig.heads[0, 2]
    assert rig.node_bones[:, 0].nnz == 0                 # no node (so no vertex) weighs on the root
    w = band_weights(a.skeleton, rig, v, a.field)
    assert w[:, 0].nnz == 0 and np.allclose(np.asarray(w.sum(1)).ravel(), 1.0)


def test_no_chain_shorter_than_the_minimum_fraction():
    assert MIN_CHAIN_FRACTION.minimum == 0.0 and 0.0 < MIN_CHAIN_FRACTION.default < MIN_CHAIN_FRACTION.maximum
    v, t = meshes.articulated("figure6", 8000)
    s = analyse(v, t).skeleton
    size = np.linalg.norm(np.ptp(s.positions, axis=0))
    counts = []
    for fraction in (0.0, 0.1, 0.3):
        rig = rig_layout(s, 3, min_chain_fraction=fraction)
        lengths = np.array([np.linalg.norm(rig.tails[b] - rig.heads[b], axis=1).sum()
                            for b in map(rig.chain_bones, range(len(rig.chain_kind)))])
        assert lengths.min() >= fraction * size * 0.9       # bones are chords of the chain's polyline
        assert _depth_ok(rig.parents) and (rig.parents[2:] >= 1).all()
        counts.append(len(lengths))
    assert counts[0] > counts[1] > counts[2]
    for bad in (-0.1, 0.6, "x"):
        with pytest.raises(ValueError, match="minimum chain length"):
            rig_layout(s, 3, min_chain_fraction=bad)


def test_joints_go_where_a_polyline_bends():
    """A chain of known bends (a polyline turning 70 degrees at 0.35 and 50 at 0.75 of its length, jittered):
    the joints lie at the bends, not at the thirds; a straight chain keeps its equal bones."""
    from reeb_addon.core.rig import bones

    rng = np.random.default_rng(3)
    s = np.linspace(0.0, 1.0, 81)
    turn = np.where(s < 0.35, 0.0, np.radians(70)) + np.where(s < 0.75, 0.0, np.radians(50))
    step = np.stack([np.cos(turn), np.sin(turn), np.zeros_like(s)], 1)[:-1] * np.diff(s)[:, None]
    bent = np.concatenate([[[0.0, 0.0, 0.0]], np.cumsum(step, axis=0)]) + rng.normal(0, 0.004, (81, 3))
    straight = np.stack([s, np.zeros_like(s), np.zeros_like(s)], 1) + rng.normal(0, 0.004, (81, 3))
    chains = [bones._Chain(CHAIN_LIMB, 0, 1, p, np.arange(81), 0.0) for p in (bent, straight)]
    lines = bones._Polylines.of(chains, 3, 1.0)
    ends = lines.joint_arcs()
    length = lines.length
    bent_joints, straight_joints = ends[1:3] / length[0], ends[5:7] / length[1]
    assert np.abs(bent_joints - [0.35, 0.75]).max() < 0.02
    assert np.allclose(straight_joints, [1 / 3, 2 / 3])
    assert ends[0] == 0 and ends[3] == length[0] and ends[4] == 0 and ends[7] == length[1]


def _limb_misfit(s, layout):
    """Per limb chain: the farthest of its skeleton nodes from its bones, a share of the chain's length."""
    node_chain = layout.node_chain()
    out = []
    for c in np.flatnonzero(layout.chain_kind == CHAIN_LIMB):
        b = layout.chain_bones(c)
        p, h, d = s.positions[node_chain == c], layout.heads[b], layout.tails[b] - layout.heads[b]
        t = np.clip(((p[:, None] - h[None]) * d[None]).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0, 1)
        gap = np.linalg.norm(h[None] + t[..., None] * d[None] - p[:, None], axis=-1).min(1)
        out.append(gap.max() / np.linalg.norm(d, axis=1).sum())
    return np.array(out)


@pytest.mark.parametrize("name", ["man", "hand", "elephant", "figure"])
def test_joints_at_the_bends_fit_the_limbs_better_than_equal_arcs(name, real_mesh, monkeypatch):
    """On real meshes and a figure with bent knees: the bones follow the limbs' skeleton closer with joints
    at its bends than at equal arc lengths (the farthest node from the bones, summed over the limbs), every
    bone at least half its even share, the same bones."""
    from reeb_addon.core.rig import bones

    v, t = shapes.figure(4, 0.0) if name == "figure" else real_mesh(name)
    s = analyse(v, t).skeleton
    at_bends = rig_layout(s, 3, mirror=False)
    monkeypatch.setattr(bones, "BEND_DEVIATION", np.inf)      # no bend found: equal arc lengths
    even = rig_layout(s, 3, mirror=False)
    assert at_bends.names == even.names
    ours, equal = _limb_misfit(s, at_bends), _limb_misfit(s, even)
    assert ours.sum() < 0.9 * equal.sum(), (ours, equal)
    for c in range(len(at_bends.chain_kind)):
        b = at_bends.chain_bones(c)
        lengths = np.linalg.norm(at_bends.tails[b] - at_bends.heads[b], axis=1)
        assert lengths.min() >= 0.5 * bones.BEND_GAP * lengths.sum() / len(b)


def test_weights_carried_from_a_proxy_interpolate_on_its_surface():
    """A figure's QEM proxy: weights linear in position on the proxy come back to every vertex as the
    proxy's values at the vertex's closest point on it (against every triangle tried, by brute force, on a
    sample), and rows of a partition of unity stay one."""
    from reeb_addon.core.rig.proxy import carried_weights, closest_barycentric, heat_proxy

    v, t = shapes.figure(4, 0.5, spacing=0.035)
    pv, pt = heat_proxy(v, t, 4000)
    assert 3000 < len(pv) < 5000 and len(pv) < len(v) / 3
    lo, hi = pv.min(0), pv.max(0)
    linear = (pv - lo) / (hi - lo)                                  # three weights linear in x, y, z
    weights = np.concatenate([linear, 1.0 - linear], axis=1) / 3.0  # rows summing to 1
    carried = carried_weights(v, pv, pt, weights).toarray()
    assert carried.shape == (len(v), 6) and np.allclose(carried.sum(1), 1.0)
    sample = np.random.default_rng(0).choice(len(v), 200, replace=False)
    b, d = closest_barycentric(v[sample][:, None, :], pv[pt][None])        # every proxy triangle
    best = np.argmin(d, axis=1)
    nearest = np.einsum("sk,skd->sd", b[np.arange(len(sample)), best], pv[pt[best]])
    err = np.abs(carried[sample, :3] - (nearest - lo) / (hi - lo) / 3.0).max(axis=1)
    # The closest triangle is sought among the nearest centroids' few: exact but for rare near-ties.
    assert (err < 1e-6).mean() >= 0.95 and err.max() < 2e-3


# Our own bone heat (core/rig/heat.py).

def _bar(rings=41, around=16):
    """A closed tube along x from -1 to 1 (radius 0.2, ``rings`` rings of ``around`` vertices, a fan at each end:
    well-shaped triangles, so its heat is well conditioned) and its two bones meeting at x = 0."""
    x = np.linspace(-1.0, 1.0, rings)
    a = np.linspace(0.0, 2 * np.pi, around, endpoint=False)
    ring = np.stack([np.zeros_like(a), 0.2 * np.cos(a), 0.2 * np.sin(a)], axis=1)
    v = np.concatenate([ring + [xi, 0, 0] for xi in x] + [[[-1.1, 0, 0], [1.1, 0, 0]]])
    r, k = np.meshgrid(np.arange(rings - 1), np.arange(around), indexing="ij")
    p0, p1 = r * around + k, r * around + (k + 1) % around
    q0, q1 = p0 + around, p1 + around
    side = np.concatenate([np.stack([p0, p1, q1], -1).reshape(-1, 3), np.stack([p0, q1, q0], -1).reshape(-1, 3)])
    first, last = len(v) - 2, len(v) - 1
    k = np.arange(around)
    caps = np.concatenate([np.stack([np.full(around, first), (k + 1) % around, k], -1),
                           np.stack([np.full(around, last), (rings - 1) * around + k,
                                     (rings - 1) * around + (k + 1) % around], -1)])
    t = np.concatenate([side, caps])
    return v, t, np.array([[-1.0, 0, 0], [0.0, 0, 0]]), np.array([[0.0, 0, 0], [1.0, 0, 0]])


def test_bone_heat_rows_sum_to_one_and_a_two_bone_bar_bends_smoothly():
    from reeb_addon.core.rig.heat import bone_heat

    v, t, heads, tails = _bar()
    steps = []
    w = bone_heat(v, t, heads, tails, progress=lambda done, total: steps.append((done, total))).toarray()
    assert steps == [(1, 2), (2, 2)]
    assert np.abs(w.sum(axis=1) - 1).max() < 1e-12 and (w >= 0).all()
    first = w[:, 0]
    assert (first[v[:, 0] < -0.6] > 0.999).all() and (first[v[:, 0] > 0.6] < 1e-3).all()
    # Smooth across the joint: each ring one weight (the tube is round), falling along x, a half at the joint,
    # no step between rings above a quarter, and the fall from 0.95 to 0.05 spread over more than two radii.
    rings = first[:-2].reshape(-1, 16)
    assert np.ptp(rings, axis=1).max() < 1e-9
    profile, x = rings[:, 0], v[:-2:16, 0]
    assert (np.diff(profile) <= 1e-12).all() and abs(profile[len(x) // 2] - 0.5) < 1e-9
    assert np.abs(np.diff(profile)).max() < 0.25
    assert x[profile < 0.05].min() - x[profile > 0.95].max() > 0.4
    # The same tube as a soup (every triangle its own corners) heats as its welded surface.
    soup = bone_heat(v[t].reshape(-1, 3), np.arange(3 * len(t)).reshape(-1, 3), heads, tails).toarray()
    assert np.abs(soup - w[t.ravel()]).max() < 1e-12


def test_bone_heat_is_the_same_at_any_scale_and_a_vertex_on_a_bone_takes_it():
    from reeb_addon.core.rig.heat import bone_heat

    v, t, heads, tails = _bar(21, 12)
    # A third bone from a surface vertex inward: that vertex lies on its segment.
    on = int(np.argmin(np.abs(v[:, 0] + 0.5) + np.abs(v[:, 1]) + np.abs(v[:, 2] - 0.2)))
    heads = np.vstack([heads, v[on]])
    tails = np.vstack([tails, v[on] * [1, 1, 0.5]])
    w = bone_heat(v, t, heads, tails).toarray()
    assert w[on, 2] > 0.99
    for scale, shift in ((0.02, (3.0, -1.0, 2.0)), (200.0, (-50.0, 0.0, 7.0))):
        moved = bone_heat(v * scale + shift, t, heads * scale + shift, tails * scale + shift).toarray()
        assert np.abs(moved - w).max() < 1e-9, scale


def test_a_segment_is_blocked_where_it_leaves_the_mesh():
    from reeb_addon.core.rig.heat import segments_blocked

    v, t = shapes.implicit_mesh(lambda p: shapes.smooth_union([shapes.sd_sphere(p, (-0.6, 0, 0), 0.4),
                                                               shapes.sd_sphere(p, (0.6, 0, 0), 0.4)], 0.01),
                                (-1.1, -0.5, -0.5), (1.1, 0.5, 0.5), 0.05)
    right = int(np.argmax(np.where(v[:, 0] < 0, v[:, 0], -np.inf)))   # the left ball's point nearest the right one
    starts = np.array([v[right], v[right], [-0.6, 0.0, 0.0]])
    ends = np.array([[0.6, 0.0, 0.0], [-0.6, 0.0, 0.0], [-0.5, 0.1, 0.0]])
    assert segments_blocked(v, t, starts, ends).tolist() == [True, False, False]


def test_a_sliver_triangle_leaves_the_heat_finite():
    # A T-junction closed by a flat triangle (vertex 3 on the edge 0-1): its cotangents count 0, not 1e296.
    from reeb_addon.core.rig.heat import bone_heat, cotangent_matrix

    v = np.array([[0, 0, 0], [2, 0, 0], [1, 1, 0.3], [1, 0, 0], [1, -1, 0.3]], float)
    good = np.array([[0, 1, 2], [0, 3, 4], [3, 1, 4]])
    sliver = np.array([[0, 3, 1]])
    with_sliver = cotangent_matrix(v, np.concatenate([good, sliver])).toarray()
    assert np.isfinite(with_sliver).all() and np.abs(with_sliver).max() < 10
    assert np.abs(with_sliver.sum(axis=1)).max() < 1e-12
    w = bone_heat(v, np.concatenate([good, sliver]), np.array([[0.2, 0, 0.1]]), np.array([[1.8, 0, 0.1]]))
    assert np.isfinite(w.toarray()).all() and np.allclose(w.toarray().sum(axis=1), 1.0)


def test_a_pair_whose_bends_fall_either_side_of_the_joint_rule_stays_a_pair():
    # Two limbs mirrored across x = 0, bent at half their length by 23.5 and 21.5 degrees: the joint rule
    # (BEND_DEVIATION) puts a joint at the left one's bend only, so their joints differ; their shapes do not.
    from reeb_addon.core.rig import bones

    s = np.linspace(0.0, 1.0, 81)

    def limb(degrees, sign):
        turn = np.where(s[:-1] < 0.5, 0.0, -np.radians(degrees))
        step = np.stack([np.cos(turn), np.zeros_like(turn), np.sin(turn)], 1) * np.diff(s)[:, None]
        p = np.concatenate([[[0.0, 0.0, 0.0]], np.cumsum(step, axis=0)]) + [0.1, 0.0, 0.0]
        return p * [sign, 1.0, 1.0]

    chains = [bones._Chain(CHAIN_LIMB, 0, 1, limb(a, sign), np.arange(81), 0.0) for a, sign in ((23.5, 1), (21.5, -1))]
    lines = bones._Polylines.of(chains, 3, 1.0)
    assert lines.n.tolist() == [3, 3]
    owner = np.repeat([0, 1], 4)
    may = np.array([True, True])
    by_joints, _ = bones._mirror_pairs(lines.bone_ends()[0], owner, lines.n, 0.0, 0.05, may)
    by_shape, side = bones._mirror_pairs(lines.even_ends(), owner, lines.n, 0.0, 0.05, may)
    assert by_joints.tolist() == [-1, -1]               # what pairing by the joints lost
    assert by_shape.tolist() == [1, 0] and side.tolist() == [".L", ".R"]


# The weights smoothed along the surface (core/rig/smoothing.py).

def _turned_limb_stretch(v, t, rig, w):
    """(edges stretched past 2x or below 0.5x summed over the limbs, the worst stretch): each limb chain turned
    60 degrees at its first bone about the bone's z axis, linear blend skinning of the (m, n deforming) weights."""
    from scipy.spatial.transform import Rotation

    deforming = np.flatnonzero(rig.deform)
    e = np.unique(np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1), axis=0)
    rest = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    edges, worst = 0, 1.0
    for chain in range(len(rig.chain_kind)):
        if rig.chain_kind[chain] != CHAIN_LIMB:
            continue
        first = int(rig.chain_bones(chain)[0])
        below = np.zeros(rig.n_bones, bool)             # the first bone and every bone hanging from it
        for b in range(rig.n_bones):
            p = b
            while p >= 0 and p != first:
                p = int(rig.parents[p])
            below[b] = p == first
        share = w[:, below[deforming]].sum(axis=1)
        turn = Rotation.from_rotvec(np.radians(60.0) * rig.z_axes[first]).as_matrix()
        head = rig.heads[first]
        bent = v + share[:, None] * ((v - head) @ turn.T + head - v)
        r = np.linalg.norm(bent[e[:, 0]] - bent[e[:, 1]], axis=1) / rest
        s = np.maximum(r, 1.0 / np.maximum(r, 1e-12))
        edges += int((s > 2).sum())
        worst = max(worst, float(s.max()))
    return edges, worst


def test_smoothed_heat_weights_bend_a_figure_with_fewer_stretched_edges():
    from reeb_addon.core.rig.heat import bone_heat
    from reeb_addon.core.rig.smoothing import smoothed_weights

    v, t = shapes.figure(3, 0.5, spacing=0.08)
    rig = rig_layout(analyse(v, t).skeleton, 2)
    keep = np.flatnonzero(rig.deform)
    heat = bone_heat(v, t, rig.heads[keep], rig.tails[keep]).toarray()
    smooth = smoothed_weights(v, t, heat, 0.03).toarray()           # the option's value of the bending runs
    assert smooth.shape == heat.shape and (smooth >= 0).all() and np.abs(smooth.sum(axis=1) - 1).max() < 1e-9
    before, after = _turned_limb_stretch(v, t, rig, heat), _turned_limb_stretch(v, t, rig, smooth)
    assert before[0] > 0 and after[0] < 0.5 * before[0], (before, after)
    assert after[1] < before[1], (before, after)
    # Off (tau 0): the weights as they were.
    assert np.abs(smoothed_weights(v, t, heat, 0.0).toarray() - heat).max() < 1e-12


def test_smoothed_weights_are_the_same_at_any_scale_and_of_a_soup_as_of_its_surface():
    from reeb_addon.core.rig.heat import bone_heat
    from reeb_addon.core.rig.smoothing import smoothed_weights

    v, t, heads, tails = _bar(21, 12)
    heat = bone_heat(v, t, heads, tails)
    w = smoothed_weights(v, t, heat, 0.03).toarray()
    assert np.abs(w.sum(axis=1) - 1).max() < 1e-12
    # Smoother across the joint: the largest step between neighbouring rings is lower.
    ring_step = lambda x: np.abs(np.diff(x[:-2, 0].reshape(-1, 12)[:, 0])).max()   # noqa: E731
    assert ring_step(w) < 0.8 * ring_step(heat.toarray())
    for scale, shift in ((0.02, (3.0, -1.0, 2.0)), (200.0, (-50.0, 0.0, 7.0))):
        moved = smoothed_weights(v * scale + shift, t, heat, 0.03).toarray()
        assert np.abs(moved - w).max() < 1e-9, scale
    soup = smoothed_weights(v[t].reshape(-1, 3), np.arange(3 * len(t)).reshape(-1, 3), heat.toarray()[t.ravel()], 0.03)
    assert np.abs(soup.toarray() - w[t.ravel()]).max() < 1e-9
