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
    assert s.method == "fused" and s.rerank is False                # the default of core/parameters.py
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
