"""Operators: thin wrappers of :mod:`reeb_addon.api` for the UI, F3 search and ``bpy.ops.reeb.*``.

None ends in a traceback: whatever an object raises is reported in one line
(a warning when other objects worked, else an error) and the rest go on.
"""

from contextlib import contextmanager

import bpy
from bpy.app.handlers import persistent

from .. import api
from ..api import ReebError
from . import properties
from .preferences import preferences

NO_MESH = "Select a mesh object (or a curve, text or metaball)"


def selected_meshables(context):
    return [ob for ob in context.selected_objects if api.is_meshable(ob)]


class PreferenceDefaults:
    """Defaults from the add-on preferences for every property the caller did not set."""

    def fill_defaults(self, context):
        prefs = preferences(context)
        if prefs is None:
            return
        for name in self.properties.bl_rna.properties.keys():
            if name != "rna_type" and hasattr(prefs, name) and not self.properties.is_property_set(name):
                setattr(self, name, getattr(prefs, name))

    @classmethod
    def poll(cls, context):
        if not selected_meshables(context):
            cls.poll_message_set(NO_MESH)
            return False
        return True

    def run_each(self, context, objects, fn):
        """Apply ``fn`` to each object with progress; report; CANCELLED when nothing worked."""
        wm = context.window_manager
        wm.progress_begin(0, len(objects))
        done, errors = [], []
        try:
            for i, ob in enumerate(objects):
                try:
                    done.append(fn(ob))
                except ReebError as exc:
                    errors.append(str(exc))
                except Exception as exc:  # noqa: BLE001 - an object must never end the operator in a traceback
                    errors.append(one_line(ob.name, exc))
                wm.progress_update(i + 1)
        finally:
            wm.progress_end()
        for msg in errors:
            self.report({"WARNING"} if done else {"ERROR"}, msg)
        return done, errors

    def lam_value(self):
        return None if self.lam_auto else self.lam


def one_line(name: str, exc: Exception) -> str:
    """An unexpected error as one report line naming the object."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"'{name}': {type(exc).__name__}" + (f": {text[:200]}" if text else "")


@contextmanager
def object_mode(context, objects):
    """Object Mode around the body when any of ``objects`` is in Edit Mode (meshes take new attribute
    values there only), then Edit Mode again; the edits are kept, as Tab keeps them."""
    editing = context.mode == "EDIT_MESH" and any(ob.mode == "EDIT" for ob in objects)
    if editing:
        bpy.ops.object.mode_set(mode="OBJECT")
    try:
        yield
    finally:
        if editing:
            bpy.ops.object.mode_set(mode="EDIT")


class REEB_OT_compute_field(PreferenceDefaults, bpy.types.Operator):
    """Store the normalized mixture distance of each selected mesh as an attribute and a colour"""

    bl_idname = "reeb.compute_field"
    bl_label = "Compute Reeb Field"
    bl_options = {"REGISTER", "UNDO"}

    lam_auto: properties.lam_auto()
    lam: properties.lam()
    use_modifiers: properties.use_modifiers()
    resolution: properties.resolution()
    prune_threshold: properties.prune_threshold()

    def execute(self, context):
        self.fill_defaults(context)
        obs = selected_meshables(context)
        with object_mode(context, obs):
            depsgraph = context.evaluated_depsgraph_get()
            done, _ = self.run_each(context, obs, lambda ob: api.compute_field(
                ob, self.lam_value(), self.use_modifiers, depsgraph=depsgraph, resolution=self.resolution,
                prune_threshold=self.prune_threshold))
        if not done:
            return {"CANCELLED"}
        api.show_field_colours(context.screen)
        self.report({"INFO"}, f"Reeb field on {len(done)} object(s), λ = {done[-1].lam:.3f}")
        return {"FINISHED"}


class REEB_OT_build_skeleton(PreferenceDefaults, bpy.types.Operator):
    """Build the Reeb skeleton of each selected object as a curve with endpoint markers"""

    bl_idname = "reeb.build_skeleton"
    bl_label = "Build Reeb Skeleton"
    bl_options = {"REGISTER", "UNDO"}

    __annotations__ = properties.skeleton_parameters()

    def execute(self, context):
        self.fill_defaults(context)
        sources = [ob for ob in selected_meshables(context) if not ob.get("reeb_role")]
        if not sources:
            self.report({"ERROR"}, "The selection holds only skeleton objects: select their source meshes")
            return {"CANCELLED"}
        depsgraph = context.evaluated_depsgraph_get()
        done, _ = self.run_each(context, sources, lambda ob: api.build_skeleton(
            ob, self.resolution, self.prune_threshold, self.lam_value(), self.marker_size,
            self.use_modifiers, scene=context.scene, depsgraph=depsgraph, in_renders=self.in_renders))
        if not done:
            return {"CANCELLED"}
        last = done[-1]
        self.report({"INFO"}, f"Reeb skeleton of {len(done)} object(s); last: {last.descriptor.n_endpoints} "
                              f"endpoints, {last.analysis.skeleton.n_loops} loops")
        return {"FINISHED"}


def clear_selected(op, context, clear, what: str, counted: str):
    """``clear`` (an api function returning a count) on the selected objects' sources, once each; one
    report: how many ``counted`` were removed, a warning when there was no ``what``."""
    sources = {ob.get("reeb_source") or ob for ob in context.selected_objects} - {None}
    try:
        removed = sum(clear(ob) for ob in sources)
    except Exception as exc:  # noqa: BLE001
        op.report({"ERROR"}, one_line("selection", exc))
        return {"CANCELLED"}
    if not removed:
        op.report({"WARNING"}, f"No {what} to clear in the selection")
        return {"CANCELLED"}
    op.report({"INFO"}, f"Removed {removed} {counted}")
    return {"FINISHED"}


class ConfirmFromUI:
    """A destructive operator asks first when invoked from the UI (a button, a menu, F3); scripts calling
    ``bpy.ops`` (EXEC_DEFAULT) run it directly."""

    def invoke(self, context, event):
        return context.window_manager.invoke_confirm(self, event)


class REEB_OT_clear_skeleton(ConfirmFromUI, bpy.types.Operator):
    """Remove the Reeb skeletons of the selected objects (and their markers); their rigs stay"""

    bl_idname = "reeb.clear_skeleton"
    bl_label = "Clear Reeb Skeleton"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if not context.selected_objects:
            cls.poll_message_set("Select an object with a Reeb skeleton")
            return False
        return True

    def execute(self, context):
        return clear_selected(self, context, api.clear_skeleton, "Reeb skeleton", "skeleton object(s)")


class REEB_OT_clear_data(ConfirmFromUI, bpy.types.Operator):
    """Remove everything the add-on stored for the selected objects (field attributes, descriptor, figures,
    skeleton, rig), and skeletons whose source object was deleted"""

    bl_idname = "reeb.clear_data"
    bl_label = "Clear Reeb Data"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        sources = {ob.get("reeb_source") or ob for ob in context.selected_objects} - {None}
        totals = {"attributes": 0, "properties": 0, "skeleton_objects": 0}
        errors = []
        with object_mode(context, sources):          # attributes are removed from meshes in Object Mode
            for ob in sources:
                try:
                    for key, n in api.clear_data(ob).items():
                        totals[key] += n
                except Exception as exc:  # noqa: BLE001
                    errors.append(str(exc) if isinstance(exc, ReebError) else one_line(ob.name, exc))
        orphans = api.clear_orphaned_skeletons()
        totals["skeleton_objects"] += orphans
        for msg in errors:
            self.report({"WARNING"}, msg)
        if not any(totals.values()):
            self.report({"WARNING"} if not errors else {"ERROR"}, "No Reeb data in the selection, and no "
                        "skeleton whose source is gone")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Removed {totals['attributes']} field attribute(s), {totals['properties']} stored "
                              f"value(s), {totals['skeleton_objects']} skeleton object(s) "
                              f"({orphans} orphaned)")
        return {"FINISHED"}


@persistent
def clear_left_behind(*_args):
    """After a change or an undo: the skeletons, markers and rigs of a deleted source go with it (they
    would keep it, and its mesh, in the file)."""
    if any("reeb_source" in ob for ob in bpy.data.objects):
        api.clear_orphaned_skeletons()


HANDLERS = ("depsgraph_update_post", "undo_post", "redo_post")


CLASSES = (REEB_OT_compute_field, REEB_OT_build_skeleton, REEB_OT_clear_skeleton, REEB_OT_clear_data)
