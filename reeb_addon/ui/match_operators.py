"""Similarity search in the UI: Find Similar, Index Library, and acting on a result.

Find Similar and Index Library run in one go from scripts (``execute``). From
the panel (``invoke``) they run as modal operators: steps (a file, an object,
a preview) per timer tick of at most ``_TICK_SECONDS``, with the progress
cursor, a status line and the panel's status text, and Esc to stop. Stopping
closes the work between two steps, so the index keeps every file completed
and the next run picks up the rest. Between ticks the work holds no Blender
data, only names (the query's descriptor is taken at ``invoke``); loading a
file or an undo stops it (``cancel`` ends timer, cursor and status text).
"""

import logging
import time

import bpy
from bpy.app.handlers import persistent
from bpy.props import EnumProperty, IntProperty

from .. import api
from ..api import ReebError
from ..core.parameters import AUTO_TOLERANCE
from . import asset_shelf, previews, properties
from .operators import NO_MESH, one_line
from .preferences import library_of

# Work per timer tick before the UI gets its turn again.
_TICK_SECONDS = 0.05
# Bumped when a file is loaded or an undo step restored: modal work begun before stops at its next event.
_EPOCH = [0]


@persistent
def stop_running_work(*_args):
    _EPOCH[0] += 1


HANDLERS = ("load_pre", "undo_pre")


def _index_arguments(s):
    return dict(resolution=s.resolution, prune_threshold=s.prune_threshold, lam=None if s.lam_auto else s.lam)


_LOG = logging.getLogger(__name__)


def _failure(exc) -> str:
    """The one line to report; the log gets the traceback of what is not a ReebError."""
    if isinstance(exc, ReebError):
        return str(exc)
    _LOG.error("%s", one_line("search", exc), exc_info=exc)
    return one_line("search", exc)


class SteppedWork:
    """Work as a generator of (i, n, name) steps, run in one go (scripts) or a tick at a time (modal).

    Subclasses give ``work(context)``: checks and takes what it needs from the
    context now (ReebError when it cannot start), and returns the generator,
    whose value at the end is the (level, message) to report. The generator
    must hold no Blender data between steps (names only).
    """

    label = "Working"
    _timer = None
    _work = None
    _progress_started = False

    def execute(self, context):
        self.started = time.perf_counter()
        try:
            work = self.work(context)
            with ProgressCursor(context) as step:
                while True:
                    try:
                        step(*next(work))   # (i, n, name)
                    except StopIteration as done:
                        return self._report_end(done.value)
        except Exception as exc:  # noqa: BLE001 - reported in one line, never a traceback
            return self.failed(context, exc)

    def failed(self, context, exc):
        """Report a failure in one line (the work's own ``failed`` may first undo what it showed)."""
        self.report({"ERROR"}, _failure(exc))
        return {"CANCELLED"}

    def invoke(self, context, event):
        if context.window is None:
            return self.execute(context)
        started = self.begin(context)
        if started == {"RUNNING_MODAL"}:
            context.window_manager.modal_handler_add(self)
        return started

    def begin(self, context):
        """What ``invoke`` does before handing the operator to the window manager: the work, its timer."""
        self.started = time.perf_counter()
        try:
            self._work = self.work(context)
        except Exception as exc:  # noqa: BLE001
            return self.failed(context, exc)
        self._epoch = _EPOCH[0]
        self._scene_name = context.scene.name
        self._timer = context.window_manager.event_timer_add(0.01, window=context.window)
        self._progress_started = False
        self._say(context, f"{self.label}…")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if self.stale():
            self.cancel(context)
            self.report({"WARNING"}, f"{self.label} stopped: the file changed (load or undo)")
            return {"CANCELLED"}
        if event.type == "ESC":
            self.cancel(context)
            self.report({"WARNING"}, f"{self.label} stopped; what was done is kept")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        return self.tick(context)

    def stale(self) -> bool:
        """Whether a file was loaded or an undo step restored since the work began."""
        return self._epoch != _EPOCH[0]

    def tick(self, context):
        """Run steps for up to ``_TICK_SECONDS``; what ``modal`` does on a timer event."""
        wm = context.window_manager
        until = time.perf_counter() + _TICK_SECONDS
        try:
            while time.perf_counter() < until:
                step = next(self._work)
                if not self._progress_started:
                    wm.progress_begin(0, _PROGRESS_UNITS)
                    self._progress_started = True
                wm.progress_update(_progress(step))
                self._say(context, f"{self.label}: {_step_text(step)} (Esc to stop)")
        except StopIteration as done:
            self._work = None
            self.cancel(context)
            return self._report_end(done.value)
        except Exception as exc:  # noqa: BLE001
            self.cancel(context)
            return self.failed(context, exc)
        return {"RUNNING_MODAL"}

    def cancel(self, context):
        """End the work: close its generator (the index keeps what is done), timer, cursor, status text."""
        work, self._work = self._work, None
        if work is not None:
            try:
                work.close()
            except Exception:  # noqa: BLE001 - ending must not fail on a step's cleanup
                pass
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        if self._progress_started:
            wm.progress_end()
            self._progress_started = False
        scene = bpy.data.scenes.get(getattr(self, "_scene_name", ""))
        if scene is not None:
            scene.reeb.status = ""
        if context.workspace is not None:
            context.workspace.status_text_set(None)

    def _report_end(self, value):
        level, message = value
        self.report({level}, message)
        return {"FINISHED"}

    def _say(self, context, text):
        scene = bpy.data.scenes.get(self._scene_name)
        if scene is not None:
            scene.reeb.status = text
        if context.workspace is not None:
            context.workspace.status_text_set(text)
        for area in (context.screen.areas if context.screen is not None else ()):
            if area.type == "VIEW_3D":       # the sidebar shows the status line (a modal has no area of its own)
                area.tag_redraw()


_PROGRESS_UNITS = 1000


def _progress(step) -> int:
    """The cursor's position for a step (i, n, name): a share of the work (n is 0 while folders are listed)."""
    i, n, _name = step
    return int(_PROGRESS_UNITS * min(i + 1, n) / n) if n > 0 else 0


def _step_text(step) -> str:
    i, n, name = step
    phase = getattr(step, "phase", "")             # the library's steps say listing / checking / describing
    count = f"{i + 1}/{n}" if n > 0 else f"{i + 1}"
    return " ".join(part for part in (phase, count, bpy.path.basename(str(name))) if part)


class ProgressCursor:
    """The progress cursor for work run in one go (harmless in background mode)."""

    def __init__(self, context):
        self.wm = context.window_manager
        self.begun = False

    def __enter__(self):
        def step(*values):
            if not self.begun:
                self.wm.progress_begin(0, _PROGRESS_UNITS)
                self.begun = True
            self.wm.progress_update(_progress(values))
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

    method: properties.method()
    top_k: properties.top_k()
    rerank: properties.rerank()
    use_modifiers: properties.use_modifiers()

    @classmethod
    def poll(cls, context):
        if not api.is_meshable(context.active_object):
            cls.poll_message_set(NO_MESH)
            return False
        return True

    def work(self, context):
        """The query's descriptor now; then the search, the result rows and their previews as steps."""
        s = context.scene.reeb
        for name in ("method", "top_k", "rerank", "use_modifiers"):   # the panel's unless the redo panel set one
            if not self.properties.is_property_set(name):
                setattr(self, name, getattr(s, name))
        ob = context.active_object
        p = api.parameters(s.resolution, s.prune_threshold, None if s.lam_auto else s.lam)
        query = api.object_descriptor(ob, p.resolution, p.prune_threshold, p.lam, self.use_modifiers)
        search = api.search_steps(query, library_of(s), self.method, self.top_k, AUTO_TOLERANCE, p, self.use_modifiers,
                                  exclude=[ob], rerank=self.rerank and self.method == "fused")
        rows = _search_rows_previews(search, context.scene.name, ob.name, self.started)
        return asset_shelf.shown_after(rows, context.scene.name, getattr(context.screen, "name", ""))

    def failed(self, context, exc):
        """A failed search leaves no old results listed as if they were its own; the report says why."""
        s = context.scene.reeb
        s.results.clear()
        s.query_name = ""
        s.top_why = ""
        return super().failed(context, exc)


def _search_rows_previews(search, scene_name: str, query_name: str, started: float):
    matches = yield from search
    _write_rows(bpy.data.scenes[scene_name].reeb, matches, query_name)
    for k in range(len(matches)):
        yield k, len(matches), "preview"
        results = _results_of(scene_name)
        if results is None or k >= len(results):
            break                                    # the scene or its rows changed meanwhile
        results[k].preview_key = previews.ensure(_row_match(results[k]))
    s = bpy.data.scenes[scene_name].reeb
    s.result_seconds = time.perf_counter() - started
    best = f"; best: {matches[0].name} ({matches[0].dissimilarity:.4f})" if matches else ""
    unread = getattr(matches, "unread", "")        # a folder's files of formats not read, by extension
    return ("WARNING" if unread else "INFO",
            f"{len(matches)} match(es) for '{query_name}' in {s.result_seconds:.2f} s{best}"
            + (f"; {unread}" if unread else ""))


def _results_of(scene_name):
    scene = bpy.data.scenes.get(scene_name)
    return scene.reeb.results if scene is not None else None


def _write_rows(s, matches, query_name):
    s.results.clear()
    for m in matches:
        row = s.results.add()
        row.name = m.name
        row.dissimilarity = m.dissimilarity
        row.tier = m.tier
        row.source = m.source if m.object is not None else bpy.path.basename(m.library_path)
        row.object_name = m.object.name if m.object is not None else ""
        row.library_path = m.library_path
        row.preview_key = ""
    s.result_index = 0
    s.query_name = query_name
    s.top_why = matches[0].why if matches else ""


def _row_match(row):
    ob = bpy.data.objects.get(row.object_name) if row.object_name else None
    return api.Match(row.name, row.dissimilarity, row.source, object=ob, library_path=row.library_path,
                     tier=row.tier)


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

    def work(self, context):
        s = context.scene.reeb
        return self._indexing(api.index_library_steps(library_of(s), **_index_arguments(s)))

    def _indexing(self, steps):
        report = yield from steps
        if report.failed:
            first = next(iter(report.failed.values()))
            more = f" (and {len(report.failed) - 1} more; see the system console)" if len(report.failed) > 1 else ""
            self.report({"WARNING"}, f"{len(report.failed)} file(s) unreadable: {first}{more}")
            for reason in report.failed.values():
                print(f"reeb_addon: unreadable: {reason}")
        for msg in report.messages:
            self.report({"WARNING"}, msg)
        level = "WARNING" if report.unread_formats() else "INFO"     # files of formats not read are named
        return level, f"{report.summary()} in {time.perf_counter() - self.started:.2f} s"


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


def _frame_selected(context):
    """Frame the selection in the 3D view's main region (the sidebar's region has no view to frame)."""
    areas = [context.area] if context.area is not None and context.area.type == "VIEW_3D" else \
        [a for a in (context.screen.areas if context.screen else []) if a.type == "VIEW_3D"]
    for area in areas:
        region = next((r for r in area.regions if r.type == "WINDOW"), None)
        if region is not None:
            with context.temp_override(area=area, region=region):
                bpy.ops.view3d.view_selected()
            return True
    return False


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
            self.report({"ERROR"}, "That result is not an object of this scene (bring library shapes in "
                                   "with Link, Append or Import)")
            return {"CANCELLED"}
        if ob.hide_get() or not ob.visible_get():
            self.report({"WARNING"}, f"'{ob.name}' is hidden: it is selected but not shown")
        for other in context.selected_objects:
            other.select_set(False)
        ob.select_set(True)
        context.view_layer.objects.active = ob
        try:
            _frame_selected(context)
        except RuntimeError as exc:   # a view that cannot frame (e.g. locked to the camera) is no failure
            self.report({"INFO"}, f"Selected '{ob.name}'; not framed ({str(exc).splitlines()[0][:120]})")
        return {"FINISHED"}


_METHOD_NAMES = {"LINK": "Link", "APPEND": "Append", "APPEND_REUSE": "Append (Reuse Data)", "PACK": "Pack"}
_METHOD_ITEMS = [("LIBRARY", "Library's Import Method", "The Import Method of the asset library (Preferences > "
                  "File Paths); Append (Reuse Data) for other folders")] + \
    [(m, _METHOD_NAMES[m], f"{_METHOD_NAMES[m]} the asset") for m in api.import_methods()]


def import_label(row) -> str:
    """What the import button does for ``row``: the Import Method of its library, or a mesh import."""
    if not row.library_path.lower().endswith(".blend"):
        return "Import Mesh"
    method = api.asset_import_method(row.library_path)
    return {"LINK": "Link", "APPEND": "Append", "APPEND_REUSE": "Append", "PACK": "Pack"}.get(method, "Import")


class REEB_OT_import_match(bpy.types.Operator):
    """Bring the matched shape into the active collection at the 3D cursor: a .blend asset by its library's
    Import Method (or the one chosen), a mesh file as a new mesh object"""

    bl_idname = "reeb.import_match"
    bl_label = "Import Match"
    bl_options = {"REGISTER", "UNDO"}

    index: IntProperty(name="Result", default=-1)
    method: EnumProperty(name="Import Method", items=_METHOD_ITEMS, default="LIBRARY",
                         description="How a .blend asset comes in")

    @classmethod
    def poll(cls, context):
        row = _current(context)
        if row is None or not row.library_path:
            cls.poll_message_set("Select a result from an asset library or a folder (collection results are "
                                 "already in the file: use Select)")
            return False
        return True

    def execute(self, context):
        row = _chosen(self, context)
        if row is None or not row.library_path:
            self.report({"ERROR"}, "Select a result from an asset library or a folder")
            return {"CANCELLED"}
        match = api.Match(row.name, row.dissimilarity, row.source, library_path=row.library_path)
        try:
            ob, reused = api.bring_asset(match, None if self.method == "LIBRARY" else self.method,
                                         collection=context.collection, location=context.scene.cursor.location)
        except Exception as exc:  # noqa: BLE001 - one line, never a traceback
            self.report({"ERROR"}, _failure(exc))
            return {"CANCELLED"}
        for other in context.selected_objects:
            other.select_set(False)
        if any(o == ob for o in context.view_layer.objects):   # not when the collection is excluded
            ob.select_set(True)
            context.view_layer.objects.active = ob
        how = "linked" if ob.library is not None else "in the scene"
        self.report({"INFO"}, f"'{ob.name}' {how}" + (" (reusing what was brought in before)" if reused else ""))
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
