"""Near-copies stay near: a folder of one model's exports (written by Blender's own exporters), its
LODs (Blender's Decimate modifier at 50 % and 10 %) and variants, among other shapes. Searched from
the scene object, the model's own files come first at D <= 0.02, in a folder of its exports alone
and in the crowded one alike (the library's local scales never fall below a quarter of the pair scales,
so crowding multiplies a copy's D by at most four)."""

import math

import bpy
import numpy as np
import pytest

pytestmark = pytest.mark.blender

from blender_helpers import mesh_object, select_only  # noqa: E402
from reeb_addon import api, shapes  # noqa: E402
from reeb_addon.core.search.fusion import CHANNELS, PAIR_SCALES, SCALE_FLOOR, channel_distances  # noqa: E402
from reeb_addon.library import indexer  # noqa: E402
from reeb_addon.library.store import ShapeIndex  # noqa: E402


def _model():
    """A four-limbed figure, its triangles joined into quads within 10 degrees of flat (as modelled quads
    are: Blender's default of 40 makes quads whose other diagonal is another surface, see
    bench/storage_invariance.py)."""
    v, t = shapes.figure(4, 0.3, spacing=0.06, seed=5)
    ob = mesh_object("model", v, t)
    select_only(ob)
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.mesh.tris_convert_to_quads(face_threshold=math.radians(10), shape_threshold=math.radians(10))
    bpy.ops.object.mode_set(mode="OBJECT")
    return ob


def _exports(ob, folder):
    """The model as Blender's exporters write it: OBJ (polygons and triangulated), PLY, STL, GLB."""
    select_only(ob)
    writes = {"model_poly.obj": lambda p: bpy.ops.wm.obj_export(filepath=p, export_selected_objects=True),
              "model_tri.obj": lambda p: bpy.ops.wm.obj_export(filepath=p, export_selected_objects=True,
                                                               export_triangulated_mesh=True),
              "model.ply": lambda p: bpy.ops.wm.ply_export(filepath=p, export_selected_objects=True),
              "model.stl": lambda p: bpy.ops.wm.stl_export(filepath=p, export_selected_objects=True),
              "model.glb": lambda p: bpy.ops.export_scene.gltf(filepath=p, use_selection=True, export_format="GLB")}
    for name, write in writes.items():
        write(str(folder / name))
    return [n.rsplit(".", 1)[0] for n in writes]


def _lods(ob, folder):
    """The model decimated to 50 % and 10 % (Blender's Decimate modifier, applied by the OBJ exporter)."""
    names = []
    for ratio in (0.5, 0.1):
        mod = ob.modifiers.new("lod", "DECIMATE")
        mod.ratio = ratio
        select_only(ob)
        name = f"lod_{int(ratio * 100)}"
        bpy.ops.wm.obj_export(filepath=str(folder / f"{name}.obj"), export_selected_objects=True,
                              apply_modifiers=True)
        ob.modifiers.remove(mod)
        names.append(name)
    return names


def _others(folder):
    """Variants of the model (other seeds and poses) and shapes of other kinds, as OBJ files."""
    others = {"variant_pose": shapes.figure(4, 0.6, spacing=0.06, seed=5),
              "variant_seed": shapes.figure(4, 0.3, spacing=0.06, seed=9),
              "five_limbs": shapes.figure(5, 0.3, spacing=0.06, seed=2),
              "torus": shapes.torus(1.0, 0.35, 60, 30),
              "hand": shapes.hand(5, 0.25, 0.2, spacing=0.05, seed=1),
              "spring": shapes.spring(),
              "genus": shapes.genus_surface(2, spacing=0.08)}
    made = [mesh_object(name, v, t) for name, (v, t) in others.items()]
    for other in made:
        select_only(other)
        bpy.ops.wm.obj_export(filepath=str(folder / f"{other.name}.obj"), export_selected_objects=True)
    for other in made:
        bpy.data.objects.remove(other)


def test_a_models_own_files_come_first_near_zero_however_crowded_the_library(addon, tmp_path):
    bpy.ops.wm.read_homefile(use_empty=True)
    ob = _model()
    alone, crowded = tmp_path / "alone", tmp_path / "crowded"
    alone.mkdir()
    crowded.mkdir()
    own = _exports(ob, alone)
    _exports(ob, crowded)
    lods = _lods(ob, crowded)
    _others(crowded)

    shown_alone = {m.name: m.dissimilarity for m in api.find_similar(ob, str(alone), top_k=20)}
    assert set(shown_alone) == set(own)
    assert max(shown_alone.values()) <= 0.02, shown_alone

    ranked = api.find_similar(ob, str(crowded), top_k=20)
    names = [m.name for m in ranked]
    assert set(names[:len(own)]) == set(own), names
    shown = {m.name: m.dissimilarity for m in ranked}
    assert max(shown[n] for n in own) <= 0.02, shown
    # The LODs are the nearest of the rest: the model itself, coarser.
    assert set(names[len(own):len(own) + len(lods)]) == set(lods), names
    # Crowded with near-copies, a file's D is at most 1 / SCALE_FLOOR times its D on the pair scales with
    # the query's own channel weights there: the near-copies' local scales stop at the floor (they were
    # 0 before it), and the weights (core/search/agreement.py) are the same for every entry.
    p = api.objects.parameters()
    query = api.objects.object_descriptor(ob)
    with ShapeIndex(indexer.default_index_path(str(crowded)), p.signature, readonly=True) as idx:
        weights = idx.table()[0].fused.query_weights(query)
        for m in ranked[:len(own)]:
            d = channel_distances(query, idx.descriptor(m.library_path, m.name))
            on_pair_scales = sum(weights[c] * d[c] / PAIR_SCALES[c] for c in CHANNELS) / sum(weights.values())
            assert m.dissimilarity <= on_pair_scales / SCALE_FLOOR + 1e-6, (m.library_path, m.dissimilarity,
                                                                             on_pair_scales)
    assert np.isfinite(list(shown.values())).all()
