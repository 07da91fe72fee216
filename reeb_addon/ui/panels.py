"""The "Reeb" tab of the 3D viewport sidebar (Field, Skeleton, Match, the active object's figures)
and the *Object ▸ Reeb Skeleton* menu."""

from __future__ import annotations

import bpy

from .. import api


class _ReebPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Reeb"


class VIEW3D_PT_reeb(_ReebPanel, bpy.types.Panel):
    bl_label = "Reeb Skeleton"

    def draw(self, context):
        ob = context.active_object
        layout = self.layout
        if ob is None:
            layout.label(text="No active object", icon="INFO")
            return
        stats = api.stats_of(ob)
        col = layout.column(align=True)
        col.label(text=ob.name, icon="OBJECT_DATA")
        if stats is None:
            col.label(text="No skeleton yet")
            return
        for label, key, fmt in (("Vertices", "vertices", "{:,}"), ("λ", "lambda", "{:.3f}"),
                                ("Nodes", "nodes", "{}"), ("Endpoints", "endpoints", "{}"),
                                ("Loops", "loops", "{}"), ("Time", "seconds", "{:.3f} s")):
            row = col.row()
            row.label(text=label)
            row.label(text=fmt.format(stats[key]))


FIELD_SETTINGS = ("lam_auto", "lam", "use_modifiers")
SKELETON_SETTINGS = ("resolution", "prune_threshold", "marker_size") + FIELD_SETTINGS


def _settings_and_button(layout, settings, names, idname, icon):
    """The scene settings ``names`` as fields, then the operator's button carrying their values."""
    layout.use_property_split = True
    for name in names:
        row = layout.row()
        row.active = name != "lam" or not settings.lam_auto
        row.prop(settings, name)
    return _button(layout, settings, names, idname, icon)


def _button(layout, settings, names, idname, icon, **kw):
    op = layout.operator(idname, icon=icon, **kw)
    for name in names:
        setattr(op, name, getattr(settings, name))
    return op


class VIEW3D_PT_reeb_field(_ReebPanel, bpy.types.Panel):
    bl_label = "Field"
    bl_parent_id = "VIEW3D_PT_reeb"

    def draw(self, context):
        _settings_and_button(self.layout, context.scene.reeb, FIELD_SETTINGS, "reeb.compute_field", "COLOR")


class VIEW3D_PT_reeb_skeleton(_ReebPanel, bpy.types.Panel):
    bl_label = "Skeleton"
    bl_parent_id = "VIEW3D_PT_reeb"

    def draw(self, context):
        layout = self.layout
        s = context.scene.reeb
        layout.use_property_split = True
        for name in SKELETON_SETTINGS[:3]:
            layout.prop(s, name)
        row = layout.row(align=True)
        _button(row, s, SKELETON_SETTINGS, "reeb.build_skeleton", "OUTLINER_OB_CURVE")
        row.operator("reeb.clear_skeleton", text="", icon="TRASH")


LIBRARY_PROPERTY = {"COLLECTION": "library_collection", "FOLDER": "library_folder"}


class VIEW3D_PT_reeb_match(_ReebPanel, bpy.types.Panel):
    bl_label = "Match"
    bl_parent_id = "VIEW3D_PT_reeb"

    def draw(self, context):
        s = context.scene.reeb
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "library_kind")
        if s.library_kind == "ASSET_LIBRARY":
            layout.prop_search(s, "asset_library", context.preferences.filepaths, "asset_libraries")
        else:
            layout.prop(s, LIBRARY_PROPERTY[s.library_kind])
        layout.prop(s, "method")
        layout.prop(s, "top_k")
        row = layout.row(align=True)
        row.operator("reeb.find_similar", icon="VIEWZOOM")
        if s.library_kind != "COLLECTION":
            row.operator("reeb.index_library", text="", icon="FILE_REFRESH")
        if s.status:
            layout.label(text=s.status, icon="TIME")
        if s.results:
            _draw_results(layout, s)


def _draw_results(layout, s):
    layout.label(text=f"Like '{s.query_name}': {len(s.results)} result(s) in {s.result_seconds:.2f} s")
    layout.template_list("REEB_UL_matches", "", s, "results", s, "result_index", rows=5)
    if any(r.tier for r in s.results):
        layout.label(text="· endpoint count outside the index: listed after the others", icon="INFO")
    row = layout.row(align=True)
    row.operator("reeb.select_match", icon="RESTRICT_SELECT_OFF")
    op = row.operator("reeb.import_match", text="Link", icon="LINKED")
    op.link = True
    op = row.operator("reeb.import_match", text="Append", icon="APPEND_BLEND")
    op.link = False


class VIEW3D_MT_reeb(bpy.types.Menu):
    """Every operator of the add-on (also in F3 search)."""

    bl_label = "Reeb Skeleton"
    bl_idname = "VIEW3D_MT_reeb"

    def draw(self, context):
        layout = self.layout
        for idname in ("reeb.compute_field", "reeb.build_skeleton", "reeb.clear_skeleton", "reeb.find_similar",
                       "reeb.index_library"):
            layout.operator(idname)


def object_menu(self, context):
    self.layout.separator()
    self.layout.menu(VIEW3D_MT_reeb.bl_idname)


CLASSES = (VIEW3D_PT_reeb, VIEW3D_PT_reeb_field, VIEW3D_PT_reeb_skeleton, VIEW3D_PT_reeb_match, VIEW3D_MT_reeb)
