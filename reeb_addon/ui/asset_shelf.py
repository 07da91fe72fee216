"""The "Similar Shapes" asset shelf of the 3D viewport: the last search's results from asset libraries.

Blender draws the shelf, its previews (the assets' own) and its drag and drop: dragging a shape into the
viewport is Blender's own asset drop, which brings it in by its library's Import Method, under the
cursor, with snapping and undo (the shelf sets no drag operator of its own and allows dragging). The
shelf only chooses which assets it shows (``asset_poll``: exactly the rows of the last search whose
file and name are an asset's ``full_library_path`` and ``name``); its header line says what they were
ranked against. The sidebar's list stays the ordered view, with D.
"""

from __future__ import annotations

import bpy

from .. import api

SHELF_IDNAME = "VIEW3D_AST_reeb_similar"
_cache = {"key": None, "assets": frozenset()}


def _rows_key(s):
    rows = s.results
    ends = (rows[0].library_path, rows[0].name, rows[-1].library_path, rows[-1].name) if len(rows) else ()
    return s.id_data.session_uid, len(rows), s.query_name, s.result_seconds, ends


def _library_of(path: str) -> str:
    try:
        return api.asset_library_of(path)
    except api.ReebError:
        return ""


def shown_assets(scene) -> frozenset:
    """The (file, name) keys (:func:`~..api.asset_key`) of the last search's rows that are assets of an
    asset library of the Preferences (what a shelf can show)."""
    if scene is None or getattr(scene, "reeb", None) is None:
        return frozenset()
    s = scene.reeb
    key = _rows_key(s)
    if _cache["key"] != key:
        _cache["assets"] = frozenset(api.asset_key(r.library_path, r.name) for r in s.results
                                     if r.library_path.lower().endswith(".blend") and _library_of(r.library_path))
        _cache["key"] = key
    return _cache["assets"]


def header_text(scene) -> str:
    """What the shelf was ranked against: the query and the library."""
    s = scene.reeb
    shown = [r for r in s.results if api.asset_key(r.library_path, r.name) in shown_assets(scene)]
    if not shown:
        return ""
    libraries = sorted({_library_of(r.library_path) for r in shown})
    return (f"Similar to '{s.query_name}' in {', '.join(libraries)}: {len(shown)} shape(s) "
            "(ordered, with D, in the sidebar's Reeb tab)")


class VIEW3D_AST_reeb_similar(bpy.types.AssetShelf):
    """The last search's results from asset libraries; drag one into the viewport"""

    bl_idname = SHELF_IDNAME
    bl_label = "Similar Shapes"
    bl_space_type = "VIEW_3D"
    bl_options = {"DEFAULT_VISIBLE"}
    filter_object = True

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT" and bool(shown_assets(context.scene))

    @classmethod
    def asset_poll(cls, asset):
        if asset.id_type != "OBJECT":
            return False
        return api.asset_key(asset.full_library_path, asset.name) in shown_assets(bpy.context.scene)


class VIEW3D_HT_reeb_similar_shelf(bpy.types.Header):
    """The shelf's header line: what its shapes were ranked against."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "ASSET_SHELF_HEADER"

    @classmethod
    def poll(cls, context):
        shelf = getattr(context, "asset_shelf", None)
        return shelf is not None and shelf.bl_idname == SHELF_IDNAME

    def draw(self, context):
        text = header_text(context.scene)
        if text:
            self.layout.label(text=text, icon="VIEWZOOM")


def show(screen) -> None:
    """Open the asset shelf and the sidebar of every 3D view of ``screen`` (after a search)."""
    for area in (screen.areas if screen is not None else ()):
        if area.type != "VIEW_3D":
            continue
        space = area.spaces.active
        space.show_region_asset_shelf = True
        space.show_region_ui = True
        area.tag_redraw()


def shown_after(work, scene_name: str, screen_name: str):
    """``work`` (a search's steps), then :func:`show` on the screen named when the results it left in the
    scene named are ones the shelf shows; returns what ``work`` returns."""
    result = yield from work
    if shown_assets(bpy.data.scenes.get(scene_name)):
        show(bpy.data.screens.get(screen_name))
    return result


CLASSES = (VIEW3D_AST_reeb_similar, VIEW3D_HT_reeb_similar_shelf)
