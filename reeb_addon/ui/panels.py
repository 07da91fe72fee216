"""The "Reeb" tab of the 3D viewport sidebar (Field, Skeleton, Match, the active object's figures)
and the *Object ▸ Reeb Skeleton* menu."""

from __future__ import annotations

import bpy

from .. import api
from .match_operators import import_label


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
# The field operator stores the descriptor on the way, with the panel's resolution and pruning.
FIELD_OPERATOR_SETTINGS = FIELD_SETTINGS + ("resolution", "prune_threshold")
SKELETON_SETTINGS = ("resolution", "prune_threshold", "marker_size", "in_renders") + FIELD_SETTINGS


def _split(layout):
    """Labels beside their fields, no animation dots: these are settings, not animatable properties."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    return layout


def _button(layout, settings, names, idname, icon, **kw):
    op = layout.operator(idname, icon=icon, **kw)
    for name in names:
        setattr(op, name, getattr(settings, name))
    return op


class VIEW3D_PT_reeb_field(_ReebPanel, bpy.types.Panel):
    bl_label = "Field"
    bl_parent_id = "VIEW3D_PT_reeb"

    def draw(self, context):
        layout, s = _split(self.layout), context.scene.reeb
        for name in FIELD_SETTINGS:
            row = layout.row()
            row.active = name != "lam" or not s.lam_auto
            row.prop(s, name)
        _button(layout, s, FIELD_OPERATOR_SETTINGS, "reeb.compute_field", "COLOR")


class VIEW3D_PT_reeb_skeleton(_ReebPanel, bpy.types.Panel):
    bl_label = "Skeleton"
    bl_parent_id = "VIEW3D_PT_reeb"

    def draw(self, context):
        layout = _split(self.layout)
        s = context.scene.reeb
        for name in SKELETON_SETTINGS[:4]:
            layout.prop(s, name)
        row = layout.row(align=True)
        _button(row, s, SKELETON_SETTINGS, "reeb.build_skeleton", "OUTLINER_OB_CURVE")
        row.operator("reeb.clear_skeleton", text="", icon="TRASH")
        layout.operator("reeb.clear_data", icon="X")


LIBRARY_PROPERTY = {"COLLECTION": "library_collection", "FOLDER": "library_folder"}


class VIEW3D_PT_reeb_match(_ReebPanel, bpy.types.Panel):
    bl_label = "Match"
    bl_parent_id = "VIEW3D_PT_reeb"

    def draw(self, context):
        s = context.scene.reeb
        layout = _split(self.layout)
        layout.prop(s, "library_kind")
        if s.library_kind == "ASSET_LIBRARY":
            layout.prop_search(s, "asset_library", context.preferences.filepaths, "asset_libraries")
        else:
            layout.prop(s, LIBRARY_PROPERTY[s.library_kind])
        layout.prop(s, "method")
        if s.method == "fused":
            layout.prop(s, "rerank")
        layout.prop(s, "top_k")
        row = layout.row(align=True)
        op = row.operator("reeb.find_similar", icon="VIEWZOOM")
        op.method, op.top_k, op.rerank, op.use_modifiers = s.method, s.top_k, s.rerank, s.use_modifiers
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
    if s.top_why:
        # Why this match: which channels of the fused search put the top result near the query.
        box = layout.box()
        box.label(text=f"Why '{s.results[0].name}':", icon="QUESTION")
        for part in s.top_why.split("; "):
            box.label(text=part)
    row = layout.row(align=True)
    row.operator("reeb.select_match", icon="RESTRICT_SELECT_OFF")
    current = s.results[s.result_index] if 0 <= s.result_index < len(s.results) else None
    label = import_label(current) if current is not None and current.library_path else "Import"
    row.operator("reeb.import_match", text=label, icon="IMPORT")


class VIEW3D_MT_reeb(bpy.types.Menu):
    """Every operator of the add-on (also in F3 search)."""

    bl_label = "Reeb Skeleton"
    bl_idname = "VIEW3D_MT_reeb"

    def draw(self, context):
        layout = self.layout
        for idname in ("reeb.compute_field", "reeb.build_skeleton", "reeb.clear_skeleton", "reeb.clear_data",
                       "reeb.find_similar", "reeb.index_library"):
            layout.operator(idname)


def object_menu(self, context):
    self.layout.separator()
    self.layout.menu(VIEW3D_MT_reeb.bl_idname)


CLASSES = (VIEW3D_PT_reeb, VIEW3D_PT_reeb_field, VIEW3D_PT_reeb_skeleton, VIEW3D_PT_reeb_match, VIEW3D_MT_reeb)
