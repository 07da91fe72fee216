"""The "Reeb" tab of the 3D viewport sidebar: Field, Skeleton, Match and the active object's figures."""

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


class VIEW3D_PT_reeb_field(_ReebPanel, bpy.types.Panel):
    bl_label = "Field"
    bl_parent_id = "VIEW3D_PT_reeb"

    def draw(self, context):
        s = context.scene.reeb
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "lam_auto")
        row = layout.row()
        row.active = not s.lam_auto
        row.prop(s, "lam")
        layout.prop(s, "use_modifiers")
        op = layout.operator("reeb.compute_field", icon="COLOR")
        op.lam_auto, op.lam, op.use_modifiers = s.lam_auto, s.lam, s.use_modifiers


class VIEW3D_PT_reeb_skeleton(_ReebPanel, bpy.types.Panel):
    bl_label = "Skeleton"
    bl_parent_id = "VIEW3D_PT_reeb"

    def draw(self, context):
        s = context.scene.reeb
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "resolution")
        layout.prop(s, "prune_threshold")
        layout.prop(s, "marker_size")
        row = layout.row(align=True)
        op = row.operator("reeb.build_skeleton", icon="OUTLINER_OB_CURVE")
        op.resolution, op.prune_threshold, op.marker_size = s.resolution, s.prune_threshold, s.marker_size
        op.lam_auto, op.lam, op.use_modifiers = s.lam_auto, s.lam, s.use_modifiers
        row.operator("reeb.clear_skeleton", text="", icon="TRASH")


CLASSES = [VIEW3D_PT_reeb, VIEW3D_PT_reeb_field, VIEW3D_PT_reeb_skeleton]


class VIEW3D_PT_reeb_match(_ReebPanel, bpy.types.Panel):
    bl_label = "Match"
    bl_parent_id = "VIEW3D_PT_reeb"

    def draw(self, context):
        s = context.scene.reeb
        layout = self.layout
        layout.use_property_split = True
        layout.prop(s, "library_kind")
        if s.library_kind == "COLLECTION":
            layout.prop(s, "library_collection")
        else:
            layout.prop_search(s, "asset_library", context.preferences.filepaths, "asset_libraries")
        layout.prop(s, "method")
        layout.prop(s, "top_k")
        row = layout.row(align=True)
        row.operator("reeb.find_similar", icon="VIEWZOOM")
        if s.library_kind == "ASSET_LIBRARY":
            row.operator("reeb.index_library", text="", icon="FILE_REFRESH")
        if s.results:
            layout.label(text=f"Like '{s.query_name}':")
            layout.template_list("REEB_UL_matches", "", s, "results", s, "result_index", rows=5)
            row = layout.row(align=True)
            row.operator("reeb.select_match", icon="RESTRICT_SELECT_OFF")
            op = row.operator("reeb.import_match", text="Link", icon="LINKED")
            op.link = True
            op = row.operator("reeb.import_match", text="Append", icon="APPEND_BLEND")
            op.link = False


CLASSES.append(VIEW3D_PT_reeb_match)
