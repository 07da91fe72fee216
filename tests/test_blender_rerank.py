"""Find Similar with re-ranking by the results' neighbourhoods, from the sidebar as an artist clicks it
(the factory file's window, the 3D view's sidebar region: ``temp_override``)."""

import pytest

bpy = pytest.importorskip("bpy")

from blender_helpers import mesh_object, select_only  # noqa: E402
from file_helpers import write_off  # noqa: E402
from reeb_addon import shapes  # noqa: E402

pytestmark = pytest.mark.blender


def test_find_similar_with_reranking_from_the_sidebar(sidebar, addon, tmp_path):
    folder = tmp_path / "shapes"
    folder.mkdir()
    for i in range(8):
        write_off(folder / f"f{i}.off", *shapes.figure(2 + i % 4, 0.15 * (i // 4), spacing=0.1, seed=i))
    s = bpy.context.scene.reeb
    s.library_kind, s.library_folder, s.top_k = "FOLDER", str(folder), 5
    from reeb_addon.core.parameters import DEFAULT_RERANK

    assert s.method == "fused" and s.rerank is DEFAULT_RERANK is True   # the default of core/parameters.py
    query = mesh_object("Query", *shapes.figure(3, 0.0, spacing=0.1, seed=1))
    select_only(query)
    rows = {}
    for on in (True, False):
        assert sidebar("reeb.find_similar", rerank=on) == {"FINISHED"}
        rows[on] = [(r.name, r.dissimilarity) for r in s.results]
        assert len(rows[on]) == 5 and rows[on][0][0] == "f1"
        assert [d for _, d in rows[on]] == sorted(d for _, d in rows[on])
    assert "rerank" in bpy.ops.reeb.find_similar.get_rna_type().properties.keys()   # in the redo panel too
    plain = addon.api.find_similar(query, str(folder), top_k=5, rerank=False)
    assert [m.name for m in plain] == [n for n, _ in rows[False]]      # the rows hold D as float32
    assert [m.dissimilarity for m in plain] == pytest.approx([d for _, d in rows[False]], rel=1e-6)
    reranked = addon.api.find_similar(query, str(folder), top_k=5, rerank=True)
    assert [m.name for m in reranked] == [n for n, _ in rows[True]]
    assert [m.dissimilarity for m in reranked] == pytest.approx([d for _, d in rows[True]], rel=1e-6, abs=1e-7)
    with pytest.raises(addon.api.ReebError, match="fused"):
        addon.api.find_similar(query, str(folder), method="paper", rerank=True)

    from test_blender_addon import _RecordingLayout

    for method, shown in (("fused", True), ("paper", False)):
        s.method = method
        log = []
        addon.ui.panels.VIEW3D_PT_reeb_match.draw(type("P", (), {"layout": _RecordingLayout(log)})(), bpy.context)
        assert (("prop", "rerank") in log) == shown


def test_reranked_a_reposed_or_reexported_query_keeps_its_own_source_first(sidebar, addon, tmp_path):
    """Re-ranking (on by default) favours a well-connected class; it must not push the asset a query
    came from below its siblings. A folder of five-, four- and six-limbed figures, several of each; the
    queries: one of them re-posed (its limbs bent further, moved, scaled) and one re-exported through
    Blender's OBJ exporter. Clicked in the sidebar with re-ranking on, each one's source is first."""
    import numpy as np

    folder = tmp_path / "figures"
    folder.mkdir()
    rng = np.random.default_rng(21)
    for limbs in (4, 5, 6):
        for i in range(4):
            write_off(folder / f"limbs{limbs}_{i}.off",
                      *shapes.figure(limbs, 0.2 * i, spacing=0.09, seed=10 * limbs + i, articulation=0.6))
    s = bpy.context.scene.reeb
    s.library_kind, s.library_folder, s.top_k = "FOLDER", str(folder), 5
    v, t = shapes.figure(5, 0.2 * 2 + 0.5, spacing=0.09, seed=52, articulation=0.6)   # limbs5_2, bent further
    reposed = mesh_object("Reposed", shapes.random_similarity(v, rng, (0.5, 2.0)), t)
    select_only(reposed)
    assert sidebar("reeb.find_similar", rerank=True) == {"FINISHED"}
    assert s.results[0].name == "limbs5_2", [(r.name, r.dissimilarity) for r in s.results]
    plain = addon.api.find_similar(reposed, str(folder), top_k=5, rerank=False)
    assert plain[0].name == "limbs5_2"                               # first by D too: re-ranking kept it
    source = mesh_object("Source", *shapes.figure(6, 0.2, spacing=0.09, seed=61, articulation=0.6))
    select_only(source)
    bpy.ops.wm.obj_export(filepath=str(tmp_path / "export.obj"), export_selected_objects=True)
    bpy.data.objects.remove(source)
    bpy.ops.wm.obj_import(filepath=str(tmp_path / "export.obj"))
    exported = bpy.context.selected_objects[0]
    select_only(exported)
    assert sidebar("reeb.find_similar", rerank=True) == {"FINISHED"}
    assert s.results[0].name == "limbs6_1" and s.results[0].dissimilarity < 0.05, \
        [(r.name, r.dissimilarity) for r in s.results]
