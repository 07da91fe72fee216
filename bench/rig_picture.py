"""The rig on real meshes (Debian's libcgal-demo data, see real_meshes.py): the checks of
tests/test_blender_rig.py printed per mesh, and a picture of a character at rest and posed, with its bones.

    .venv/bin/python bench/rig_picture.py [--meshes man armadillo camel ...] [--picture man] [--out bench/out]

Per mesh and weighting: bones, chains, endpoints, the farthest endpoint from its chain's tip, whether every
bone is inside the mesh's bounds, the rest-pose error (over the size), and for each limb chain bent by 90
degrees the share of moved vertices (by more than 1 % of the size) nearer to that limb's endpoint than
to any other: in space (the test's measure) and along the surface (geodesic, Dijkstra over the mesh
edges), which real figures need: a hanging hand lies nearer in space to the thigh than the foot does.
The picture (Workbench) is written to ``<out>/rig.png``; docs/images/rig.png is a copy.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, ".."))

# name: (x, z) rotation in degrees that stands the model up facing -y (as in gallery.py)
UPRIGHT = {"man": (0, 0), "armadillo": (90, 180), "camel": (90, 90), "cow": (90, 0), "elephant": (90, 0),
           "hand": (0, 0), "dino": (90, 0), "bear": (90, 0), "pig": (90, 0), "elk": (90, 0)}


def limb_chains(rig):
    chains = {}
    for bone in rig.data.bones:
        if bone.name.startswith("limb."):
            chains.setdefault(bone.name.rsplit(".", 1)[0], []).append(bone.name)
    return {k: sorted(v, key=lambda n: int(n.rsplit(".", 1)[1])) for k, v in chains.items()}


def geodesic_nearest(vertices, triangles, sources):
    """(m,) index of the nearest of ``sources`` (vertex ids) along the mesh's edges."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    w = np.maximum(np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1), 1e-12)
    g = sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(len(vertices),) * 2).tocsr()
    return np.argmin(dijkstra(g, directed=False, indices=sources), axis=0)


def check(ob, rig, analysis, triangles):
    """The test's figures for one rigged object, and two that tell the weights from the measure: how many
    moved vertices lie outside the bands of the bent chain and the chains hanging from it (the weights'
    leaks), and where along the chain (0 its junction, 1 its tip) the vertices counted against it lie."""
    from reeb_addon.blender.armature_objects import evaluated_positions
    from reeb_addon.core.rig.bones import rig_layout

    v = np.empty(3 * len(ob.data.vertices), np.float32)
    ob.data.vertices.foreach_get("co", v)
    rest = v.reshape(-1, 3)
    size = float(np.ptp(rest, axis=0).max())
    s = analysis.skeleton
    ends = s.positions[s.endpoints]
    limbs = limb_chains(rig)
    tips = np.array([rig.data.bones[c[-1]].tail_local for c in limbs.values()]).reshape(-1, 3)
    tip_gap = float(np.linalg.norm(tips[:, None] - ends[None], axis=-1).min(axis=0).max()) if len(ends) else 0.0
    lo, hi = rest.min(0) - 1e-6 * size, rest.max(0) + 1e-6 * size
    joints = np.array([p for b in rig.data.bones for p in (b.head_local, b.tail_local)])
    inside = bool(((joints >= lo) & (joints <= hi)).all())
    rest_error = float(np.abs(evaluated_positions(ob) - rest).max()) / size
    nearest = np.argmin(np.linalg.norm(rest[:, None] - ends[None], axis=-1), axis=1)
    at_ends = np.argmin(np.linalg.norm(rest[None] - ends[:, None], axis=-1), axis=1)
    along = geodesic_nearest(rest.astype(np.float64), triangles, at_ends)
    layout = rig_layout(s, 3)
    vertex_chain = layout.node_chain()[s.vertex_node]
    along_chain = layout.node_distance[s.vertex_node]
    shares, surface, outside, place = [], [], 0, []
    for chain in limbs.values():
        end = int(np.argmin(np.linalg.norm(ends - np.array(rig.data.bones[chain[-1]].tail_local), axis=1)))
        pb = rig.pose.bones[chain[0]]
        pb.rotation_mode = "XYZ"
        pb.rotation_euler = (np.pi / 2, 0.0, 0.0)
        moved = np.linalg.norm(evaluated_positions(ob) - rest, axis=1) > 0.01 * size
        pb.rotation_euler = (0.0, 0.0, 0.0)
        shares.append((nearest[moved] == end).mean() if moved.any() else 0.0)
        c = int(layout.chain[layout.names.index(chain[0])])
        outside += int((~np.isin(vertex_chain[moved], layout.chains_below(c))).sum())
        bones = layout.chain_bones(c)
        start = layout.node_distance[layout.chain_start[c]]
        length = np.linalg.norm(layout.tails[bones] - layout.heads[bones], axis=1).sum()
        if shares[-1] < 0.9:
            place.append((along_chain[moved & (nearest != end)] - start) / length)
        surface.append((along[moved] == end).mean() if moved.any() else 0.0)
        if os.environ.get("RIG_DETAIL"):
            print("   ", chain[0], ends[end].round(3), int(moved.sum()), round(shares[-1], 3),
                  np.bincount(nearest[moved], minlength=len(ends)))
    return dict(bones=len(rig.data.bones), chains=len({b.name.rsplit(".", 1)[0] for b in rig.data.bones}) - 1,
                endpoints=len(ends), tip_gap=tip_gap / size, inside=inside, rest_error=rest_error,
                worst_limb=min(shares) if shares else float("nan"), limbs_over_90=sum(x >= 0.9 for x in shares),
                worst_surface=min(surface) if surface else float("nan"),
                surface_over_90=sum(x >= 0.9 for x in surface), outside=outside,
                against_place=float(np.median(np.concatenate(place))) if place else float("nan"))


def bone_mesh(name, rig, material):
    """The rig's bones in their current pose as octahedra (Workbench draws no armatures in renders)."""
    import bpy

    from reeb_addon.blender.mesh_io import new_mesh

    verts, faces = [], []
    for pb in rig.pose.bones:
        head, tail = np.array(rig.matrix_world @ pb.head), np.array(rig.matrix_world @ pb.tail)
        axis = tail - head
        length = np.linalg.norm(axis)
        if length == 0:
            continue
        d = axis / length
        a = np.cross(d, [0, 0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0, 0])
        a /= np.linalg.norm(a)
        b = np.cross(d, a)
        w = 0.1 * length
        mid = head + 0.15 * axis
        base = len(verts)
        verts += [head, mid + w * a, mid + w * b, mid - w * a, mid - w * b, tail]
        ring = [1, 2, 3, 4]
        for i in range(4):
            j, k = ring[i], ring[(i + 1) % 4]
            faces += [[base, base + k, base + j], [base + 5, base + j, base + k]]
    mesh = new_mesh(name, np.array(verts), np.array(faces))
    mesh.materials.append(material)
    ob = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(ob)
    ob.show_in_front = True
    return ob


def _turn(rig, name, world_axis, degrees):
    """Rotate pose bone ``name`` about an axis given in the armature's space."""
    from mathutils import Quaternion, Vector

    pb = rig.pose.bones[name]
    local = pb.bone.matrix_local.to_3x3().inverted() @ Vector(world_axis)
    pb.rotation_mode = "QUATERNION"
    pb.rotation_quaternion = Quaternion(local.normalized(), np.radians(degrees))


def _middle_joint(rig, chain, first):
    """The bone of ``chain`` after ``first`` whose head (a joint at a bend of the skeleton: a knee, an elbow)
    lies nearest the middle of the stretch from ``first``'s head to the chain's tip."""
    bones = rig.data.bones
    middle = 0.5 * (np.array(bones[chain[first]].head_local) + np.array(bones[chain[-1]].tail_local))
    return min(chain[first + 1:], key=lambda n: np.linalg.norm(np.array(bones[n].head_local) - middle))


def pose(rig):
    """An upright figure (z up, facing -y) posed as an artist would, every bend in the picture's plane (the
    front view) so it shows: arms raised sideways at the shoulder and bent up at the elbow, one leg lifted
    sideways with its knee bent, the head turned. The elbow and the knee are the joints the rig put at the
    skeleton's bends (the joint nearest the limb's middle); each arm's first bone runs from the chest's
    junction to the shoulder, each leg's from the pelvis to the hip and thigh. Limbs are told apart by where
    their chains start and end; short branches (fingers) are left alone."""
    bones = rig.data.bones
    root_z = bones["root"].head_local[2]
    size = max(np.ptp([b.head_local[i] for b in bones]) for i in range(3))
    legs = []
    for chain in limb_chains(rig).values():
        start, tip = np.array(bones[chain[0]].head_local), np.array(bones[chain[-1]].tail_local)
        if np.linalg.norm(tip - start) < 0.2 * size or len(chain) < 3:
            continue
        side = np.sign(tip[0] - start[0]) or 1.0
        if tip[2] > start[2] + 0.05 * size:                         # the head
            _turn(rig, chain[0], (0, 0, 1), 25)
        elif tip[2] < root_z + 0.15 * size:                         # a leg: it ends at the floor
            knee = np.array(bones[_middle_joint(rig, chain, 0)].head_local)
            legs.append((float(np.linalg.norm(knee - 0.5 * (start + tip))), side, chain))
        else:                                                       # an arm: its first bone runs to the shoulder
            _turn(rig, chain[1], (0, 1, 0), -side * 55)
            _turn(rig, _middle_joint(rig, chain, 1), (0, 1, 0), -side * 70)
    if legs:                    # one leg lifted sideways, its knee bent: the one jointed nearest its middle
        _, side, chain = min(legs, key=lambda leg: leg[0])
        _turn(rig, chain[0], (0, 1, 0), -side * 35)
        _turn(rig, _middle_joint(rig, chain, 0), (0, 1, 0), side * 80)


def picture(name, mesh, out):
    import bpy

    from reeb_addon import api, demo
    from reeb_addon.blender.mesh_io import new_mesh_object

    bpy.ops.wm.read_homefile(use_empty=True)
    v, t = mesh
    rx, rz = UPRIGHT.get(name, (0, 0))
    skin = bpy.data.materials.new("Skin")
    skin.diffuse_color = (0.80, 0.72, 0.62, 1.0)
    bone_colour = bpy.data.materials.new("Bones")
    bone_colour.diffuse_color = (1.00, 0.20, 0.75, 1.0)
    placed = []
    for k, posed in enumerate((False, True)):
        ob = new_mesh_object(f"{name} {'posed' if posed else 'rest'}", demo.normalise(v), t, smooth=True)
        ob.data.materials.append(skin)
        ob.rotation_euler = (np.radians(rx), 0.0, np.radians(rz))
        ob.location = (2.4 * (k - 0.5), 0.0, 0.0)
        rig = api.build_armature(ob, weights=True)
        if posed:
            pose(rig)
        bpy.context.view_layer.update()
        bone_mesh(f"{ob.name} bones", rig, bone_colour)
        placed.append((ob, rig))
    path = os.path.join(out, "rig.png")
    demo.render(path, width=1200, height=700, color_type="MATERIAL")
    return path, placed[1][1]["reeb_rig_weights"]


def main():
    import bpy

    import real_meshes
    from reeb_addon import api
    from reeb_addon.blender.mesh_io import new_mesh_object, read_object
    from reeb_addon.core import analyse

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--meshes", nargs="*", default=["man", "armadillo", "camel", "cow", "elephant", "dino"])
    ap.add_argument("--picture", default="man")
    ap.add_argument("--out", default=os.path.join(HERE, "out"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    meshes = real_meshes.load(tuple(dict.fromkeys(args.meshes + [args.picture])))
    print("| mesh | vertices | weights | bones | chains | endpoints | tip gap / size | bones inside "
          "| rest error / size | limbs >= 90 % (space) | worst | limbs >= 90 % (surface) | worst "
          "| moved outside the limb's bands | counted against, place along the limb |")
    print("|---|--:|---|--:|--:|--:|--:|---|--:|--:|--:|--:|--:|--:|--:|")
    for name in args.meshes:
        if name not in meshes:
            continue
        for weights in ("AUTO", "REEB"):
            bpy.ops.wm.read_homefile(use_empty=True)
            ob = new_mesh_object(name, *meshes[name])
            rig = api.build_armature(ob, weights=weights)
            a = analyse(read_object(ob, use_modifiers=False).vertices, meshes[name][1], channels=False)
            c = check(ob, rig, a, meshes[name][1])
            place = "–" if np.isnan(c["against_place"]) else f"{c['against_place']:.2f}"
            print(f"| {name} | {len(ob.data.vertices):,} | {rig['reeb_rig_weights']} | {c['bones']} | {c['chains']} "
                  f"| {c['endpoints']} | {c['tip_gap']:.1e} | {'yes' if c['inside'] else 'NO'} | "
                  f"{c['rest_error']:.1e} | {c['limbs_over_90']} of {c['endpoints']} | {c['worst_limb']:.2f} | "
                  f"{c['surface_over_90']} of {c['endpoints']} | {c['worst_surface']:.2f} | {c['outside']} "
                  f"| {place} |")
            sys.stdout.flush()
    if args.picture in meshes:
        path, used = picture(args.picture, meshes[args.picture], args.out)
        print(f"wrote {path} ({args.picture}, weights: {used})")


if __name__ == "__main__":
    main()
