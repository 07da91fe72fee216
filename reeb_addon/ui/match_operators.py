"""Similarity search in the UI: Find Similar, Index Library, and acting on a result.

Find Similar and Index Library run in one go from scripts (``execute``). From
the panel (``invoke``) they run as modal operators: a few files or objects per
timer tick, with the progress cursor, a status line and the panel's status
text, and Esc to stop. Stopping closes the work between two files, so the
index keeps every file completed and the next run picks up the rest.
"""

import time

import bpy
from bpy.props import BoolProperty, IntProperty

from .. import api
from ..api import ReebError
from . import previews
from .operators import NO_MESH
from .preferences import library_of

# Work per timer tick before the UI gets its turn again.
_TICK_SECONDS = 0.05


def _search_arguments(s):
    return dict(method=s.method, top_k=s.top_k, resolution=s.resolution, prune_threshold=s.prune_threshold,
                lam=None if s.lam_auto else s.lam, use_modifiers=s.use_modifiers)


def _index_arguments(s):
    return dict(resolution=s.resolution, prune_threshold=s.prune_threshold, lam=None if s.lam_auto else s.lam)


class SteppedWork:
    """A generator of (i, n, name) steps run in one go (scripts) or a tick at a time (modal, Esc to stop).

    Subclasses give ``steps(context)`` (the generator), ``label`` and ``finish(context, value)``.
    """

    label = "Working"

    def execute(self, context):
        self.started = time.perf_counter()
        try:
            steps = self.steps(context)
            with ProgressCursor(context) as step:
                while True:
                    try:
                        step(*next(steps))
                    except StopIteration as done:
                        value = done.value
                        break
        except ReebError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self.finish(context, value)

    def invoke(self, context, event):
        if context.window is None:
            return self.execute(context)
        self.started = time.perf_counter()
        try:
            self._steps = self.steps(context)
        except ReebError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.01, window=context.window)
        self._progress_started = False
        wm.modal_handler_add(self)
        self._say(context, f"{self.label}…")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._steps.close()
            self._end(context)
            self.report({"WARNING"}, f"{self.label} stopped; what was done is kept")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        wm = context.window_manager
        until = time.perf_counter() + _TICK_SECONDS
        try:
            while time.perf_counter() < until:
                i, n, name = next(self._steps)
                if not self._progress_started:
                    wm.progress_begin(0, n)
                    self._progress_started = True
                wm.progress_update(i + 1)
                self._say(context, f"{self.label}: {i + 1}/{n} {bpy.path.basename(str(name))} (Esc to stop)")
        except StopIteration as done:
            self._end(context)
            return self.finish(context, done.value)
        except ReebError as exc:
            self._end(context)
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return {"RUNNING_MODAL"}

    def _say(self, context, text):
        context.scene.reeb.status = text
        if context.workspace is not None:
            context.workspace.status_text_set(text)
        if context.area is not None:
            context.area.tag_redraw()

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        if self._progress_started:
            wm.progress_end()
        context.scene.reeb.status = ""
        if context.workspace is not None:
            context.workspace.status_text_set(None)


class ProgressCursor:
    """The progress cursor for work run in one go (harmless in background mode)."""

    def __init__(self, context):
        self.wm = context.window_manager
        self.begun = False

    def __enter__(self):
        def step(i, n, _name):
            if not self.begun:
                self.wm.progress_begin(0, n)
                self.begun = True
            self.wm.progress_update(i + 1)
        return step

    def __exit__(self, *exc):
        if self.begun:
            self.wm.progress_end()


class REEB_OT_find_similar(SteppedWork, bpy.types.Operator):
    """Rank the shapes of the chosen library by their Reeb graph path dissimilarity to the active object"""

    bl_idname = "reeb.find_similar"
    bl_label = "Find Similar Shapes"
    bl_options = {"REGISTER", "UNDO"}
    label = "Searching"

    @classmethod
    def poll(cls, context):
        if not api.is_meshable(context.active_object):
            cls.poll_message_set(NO_MESH)
            return False
        return True

    def steps(self, context):
        s = context.scene.reeb
        return api.find_similar_steps(context.active_object, library_of(s), **_search_arguments(s))

    def finish(self, context, matches):
        s = context.scene.reeb
        ob = context.active_object
        s.results.clear()
        for m in matches:
            row = s.results.add()
            row.name = m.name
            row.dissimilarity = m.dissimilarity
            row.tier = m.tier
            row.source = m.source if m.object is not None else bpy.path.basename(m.library_path)
            row.object_name = m.object.name if m.object is not None else ""
            row.library_path = m.library_path
            row.preview_key = previews.ensure(m)
        s.result_index = 0
        s.query_name = ob.name
        s.result_seconds = time.perf_counter() - self.started
        self.report({"INFO"}, f"{len(matches)} match(es) for '{ob.name}' in {s.result_seconds:.2f} s" +
                    (f"; best: {matches[0].name} ({matches[0].dissimilarity:.4f})" if matches else ""))
        return {"FINISHED"}


class REEB_OT_index_library(SteppedWork, bpy.types.Operator):
    """Bring the shape index of the chosen asset library or folder up to date (only changed files are read)"""

    bl_idname = "reeb.index_library"
    bl_label = "Index Library"
    bl_options = {"REGISTER"}
    label = "Indexing"

    @classmethod
    def poll(cls, context):
        s = context.scene.reeb
        if s.library_kind == "COLLECTION":
            cls.poll_message_set("Collections need no index: choose an asset library or a folder")
            return False
        if not (s.asset_library if s.library_kind == "ASSET_LIBRARY" else s.library_folder):
            cls.poll_message_set("Choose an asset library" if s.library_kind == "ASSET_LIBRARY" else
                                 "Choose a library folder")
            return False
        return True

    def steps(self, context):
        s = context.scene.reeb
        return api.index_library_steps(library_of(s), **_index_arguments(s))

    def finish(self, context, report):
        for path, reason in report.failed.items():
            self.report({"WARNING"}, f"unreadable: {reason}")
        for msg in report.messages:
            self.report({"WARNING"}, msg)
        self.report({"INFO"}, f"{report.summary()} in {time.perf_counter() - self.started:.2f} s")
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
        if row is None or not row.library_path.lower().endswith(".blend"):
            cls.poll_message_set("Select a result from a .blend library")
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
    """Rows of the last search: preview, name, D, source; rows after the endpoint index marked as such."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        row = layout.row(align=True)
        icon_id = previews.icon_id(item.preview_key)
        if icon_id:
            row.label(text=item.name, icon_value=icon_id)
        else:
            row.label(text=item.name, icon="OBJECT_DATA" if item.object_name else "ASSET_MANAGER")
        sub = row.row()
        sub.active = item.tier == 0
        sub.label(text=f"{item.dissimilarity:.4f}" + ("" if item.tier == 0 else " ·"))
        row.label(text=item.source)


CLASSES = (REEB_OT_find_similar, REEB_OT_index_library, REEB_OT_select_match, REEB_OT_import_match, REEB_UL_matches)
