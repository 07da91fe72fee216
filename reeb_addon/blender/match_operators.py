"""Similarity search in the UI: Find Similar, Index Library, and acting on a result."""

import bpy
from bpy.props import BoolProperty, IntProperty

from .. import api
from .mesh_io import ReebError, is_meshable
from .operators import NO_MESH, _ReebOperator


def _library_of(settings):
    if settings.library_kind == "COLLECTION":
        if settings.library_collection is None:
            raise ReebError("Choose a library collection")
        return settings.library_collection
    if not settings.asset_library:
        raise ReebError("Choose an asset library")
    return settings.asset_library


def _progress(context):
    wm = context.window_manager
    state = {"begun": False}

    def step(i, n, _name):
        if not state["begun"]:
            wm.progress_begin(0, n)
            state["begun"] = True
        wm.progress_update(i + 1)

    def end():
        if state["begun"]:
            wm.progress_end()

    return step, end


class REEB_OT_find_similar(_ReebOperator, bpy.types.Operator):
    """Rank the shapes of the chosen library by their Reeb graph path dissimilarity to the active object"""

    bl_idname = "reeb.find_similar"
    bl_label = "Find Similar Shapes"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if not is_meshable(context.active_object):
            cls.poll_message_set(NO_MESH)
            return False
        return True

    def execute(self, context):
        s = context.scene.reeb
        ob = context.active_object
        step, end = _progress(context)
        try:
            matches = api.find_similar(ob, _library_of(s), method=s.method, top_k=s.top_k,
                                       resolution=s.resolution, prune_threshold=s.prune_threshold,
                                       lam=None if s.lam_auto else s.lam, use_modifiers=s.use_modifiers,
                                       progress=step)
        except ReebError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        finally:
            end()
        s.results.clear()
        for m in matches:
            row = s.results.add()
            row.name = m.name
            row.dissimilarity = m.dissimilarity
            row.source = m.source if m.object is not None else bpy.path.basename(m.library_path)
            row.object_name = m.object.name if m.object is not None else ""
            row.library_path = m.library_path
        s.result_index = 0
        s.query_name = ob.name
        self.report({"INFO"}, f"{len(matches)} match(es) for '{ob.name}'" +
                    (f"; best: {matches[0].name} ({matches[0].dissimilarity:.4f})" if matches else ""))
        return {"FINISHED"}


class REEB_OT_index_library(bpy.types.Operator):
    """Bring the shape index of the chosen asset library up to date (only changed files are read)"""

    bl_idname = "reeb.index_library"
    bl_label = "Index Asset Library"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        s = context.scene.reeb
        if s.library_kind != "ASSET_LIBRARY" or not s.asset_library:
            cls.poll_message_set("Choose an asset library")
            return False
        return True

    def execute(self, context):
        s = context.scene.reeb
        step, end = _progress(context)
        try:
            report = api.index_library(s.asset_library, s.resolution, s.prune_threshold,
                                       None if s.lam_auto else s.lam, progress=step)
        except ReebError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        finally:
            end()
        for path, reason in report.failed.items():
            self.report({"WARNING"}, f"unreadable: {bpy.path.basename(path)}: {reason}")
        for msg in report.messages:
            self.report({"WARNING"}, msg)
        self.report({"INFO"}, report.summary())
        return {"FINISHED"}


def _current(context):
    s = context.scene.reeb
    if not (0 <= s.result_index < len(s.results)):
        return None
    return s.results[s.result_index]


def _chosen(op, context):
    """The result row the operator names (``index``), made the active row; else the active row."""
    if op.index >= 0:
        context.scene.reeb.result_index = op.index
    return _current(context)


class REEB_OT_select_match(bpy.types.Operator):
    """Select the matched object of a collection library (and frame it in the 3D view)"""

    bl_idname = "reeb.select_match"
    bl_label = "Select Match"
    bl_options = {"REGISTER", "UNDO"}

    index: IntProperty(name="Result", default=-1, description="Row of the results (-1: the active row)")

    @classmethod
    def poll(cls, context):
        if not context.scene.reeb.results:
            cls.poll_message_set("Run Find Similar first")
            return False
        return True

    def execute(self, context):
        row = _chosen(self, context)
        ob = bpy.data.objects.get(row.object_name) if row and row.object_name else None
        if ob is None or ob.name not in context.view_layer.objects:
            self.report({"ERROR"}, "That result is not an object of this scene (use Link/Append for assets)")
            return {"CANCELLED"}
        for other in context.selected_objects:
            other.select_set(False)
        ob.select_set(True)
        context.view_layer.objects.active = ob
        if context.area is not None and context.area.type == "VIEW_3D":
            bpy.ops.view3d.view_selected()
        return {"FINISHED"}


class REEB_OT_import_match(bpy.types.Operator):
    """Link (or append) the matched asset into the scene"""

    bl_idname = "reeb.import_match"
    bl_label = "Link Match"
    bl_options = {"REGISTER", "UNDO"}

    index: IntProperty(name="Result", default=-1)
    link: BoolProperty(name="Link", default=True, description="Link the asset (off: append a local copy)")

    @classmethod
    def poll(cls, context):
        row = _current(context)
        if row is None or not row.library_path:
            cls.poll_message_set("Select an asset library result")
            return False
        return True

    def execute(self, context):
        row = _chosen(self, context)
        try:
            ob = api.bring_asset(api.Match(row.name, row.dissimilarity, row.source, library_path=row.library_path),
                                 link=self.link, scene=context.scene)
        except (ReebError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, f"{'Linked' if self.link else 'Appended'} '{ob.name}'")
        return {"FINISHED"}


class REEB_UL_matches(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        row = layout.row(align=True)
        row.label(text=item.name, icon="OBJECT_DATA" if item.object_name else "ASSET_MANAGER")
        row.label(text=f"{item.dissimilarity:.4f}")
        row.label(text=item.source)


CLASSES = (REEB_OT_find_similar, REEB_OT_index_library, REEB_OT_select_match, REEB_OT_import_match, REEB_UL_matches)
MENU_ITEMS = [REEB_OT_find_similar.bl_idname, REEB_OT_index_library.bl_idname]
