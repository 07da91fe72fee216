"""The rig in the UI: ``bpy.ops.reeb.build_armature`` (F3, *Object ▸ Reeb Skeleton*), and its button in
the sidebar's Skeleton section (a sub-panel, "Rig"); a thin wrapper of :func:`reeb_addon.api.build_armature`."""

import bpy
from .. import api
from . import properties
from .operators import ConfirmFromUI, PreferenceDefaults, clear_selected, selected_meshables

WEIGHTS_USED = {"heat": "Blender's automatic weights", "bone heat": "our own bone heat weights",
                "reeb": "weights from the Reeb bands", "none": "no weights"}


def _sources(context):
    """Selected objects with a surface, helpers of the add-on mapped to their source (once each)."""
    out = []
    for ob in selected_meshables(context) + [o.get("reeb_source") for o in context.selected_objects]:
        if ob is not None and api.is_meshable(ob) and not ob.get("reeb_role") and ob not in out:
            out.append(ob)
    return out


class REEB_OT_build_armature(PreferenceDefaults, bpy.types.Operator):
    """Build an armature from the Reeb skeleton of each selected object: a chain of bones per branch, with weights"""

    bl_idname = "reeb.build_armature"
    bl_label = "Build Reeb Rig"
    bl_options = {"REGISTER", "UNDO"}

    bones_per_branch: properties.bones_per_branch()
    weights: properties.rig_weights()
    weight_smoothing: properties.weight_smoothing()
    min_chain_fraction: properties.min_chain_fraction()
    mirror: properties.rig_mirror()
    rig_shared: properties.rig_shared()
    resolution: properties.resolution()
    prune_threshold: properties.prune_threshold()
    lam_auto: properties.lam_auto()
    lam: properties.lam()
    use_modifiers: properties.use_modifiers()

    @classmethod
    def poll(cls, context):
        if context.mode != "OBJECT":
            cls.poll_message_set("A rig is built in Object Mode")
            return False
        if not _sources(context):
            cls.poll_message_set("Select a mesh object (or a curve, text or metaball)")
            return False
        return True

    def execute(self, context):
        self.fill_defaults(context)
        sources = _sources(context)
        wm = context.window_manager
        wm.progress_begin(0, len(sources))
        try:
            done, _ = self.run_each(context, sources, lambda ob: api.build_armature(
                ob, self.bones_per_branch, self.weights, self.resolution, self.prune_threshold, self.lam_value(),
                scene=context.scene, view_layer=context.view_layer, use_modifiers=self.use_modifiers,
                min_chain_fraction=self.min_chain_fraction, mirror=self.mirror, rig_shared=self.rig_shared,
                weight_smoothing=self.weight_smoothing,
                progress=_progress(context, sources.index(ob))))
        finally:
            wm.progress_end()
            if context.workspace is not None:
                context.workspace.status_text_set(None)
        if not done:
            return {"CANCELLED"}
        for rig in done:
            if rig.get("reeb_rig_note"):
                self.report({"WARNING"}, f"'{rig['reeb_source'].name}': {rig['reeb_rig_note']}")
        rig = done[-1]
        chains = sum(name.endswith((".1", ".1.L", ".1.R")) for name in rig.data.bones.keys())
        proxy = rig.get("reeb_rig_proxy", 0) if rig.get("reeb_rig_weights") in ("heat", "bone heat") else 0
        self.report({"INFO"}, f"Reeb rig of {len(done)} object(s); last: {len(rig.data.bones)} bones in {chains} "
                              f"chains, {WEIGHTS_USED.get(rig.get('reeb_rig_weights'), 'no weights')}"
                              + (f" (on a proxy of {proxy:,} vertices)" if proxy else "")
                              + (", smoothed" if self.weight_smoothing > 0
                                 and rig.get("reeb_rig_weights") in ("heat", "bone heat") else ""))
        return {"FINISHED"}


def _progress(context, index: int):
    """``progress(fraction, what)`` for the ``index``-th object: the window's progress cursor and the status
    bar's text (each step of a build is one blocking call, so the status bar says which one is running)."""
    wm, workspace = context.window_manager, context.workspace

    def report(fraction: float, what: str) -> None:
        wm.progress_update(index + fraction)
        if workspace is not None:
            workspace.status_text_set(f"Reeb rig: {what}")

    return report


class REEB_OT_clear_rig(ConfirmFromUI, bpy.types.Operator):
    """Remove the Reeb rigs of the selected objects (or of the selected rigs) with their Armature modifiers
    and vertex groups; each object gets back the parent it had before its rig"""

    bl_idname = "reeb.clear_rig"
    bl_label = "Clear Reeb Rig"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.mode != "OBJECT":
            cls.poll_message_set("A rig is cleared in Object Mode")
            return False
        if not any(api.rig_of(ob.get("reeb_source") or ob) for ob in context.selected_objects):
            cls.poll_message_set("Select an object with a Reeb rig, or the rig")
            return False
        return True

    def execute(self, context):
        return clear_selected(self, context, api.clear_rig, "Reeb rig", "rig(s)")


def menu_entry(self, context):
    self.layout.operator(REEB_OT_build_armature.bl_idname, icon="ARMATURE_DATA")
    self.layout.operator(REEB_OT_clear_rig.bl_idname, icon="X")


class VIEW3D_PT_reeb_rig(bpy.types.Panel):
    """The rig's button under the skeleton's settings (resolution and pruning come from them)."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Reeb"
    bl_label = "Rig"
    bl_parent_id = "VIEW3D_PT_reeb_skeleton"

    def draw(self, context):
        s = context.scene.reeb
        layout = self.layout
        col = layout.column()
        col.use_property_split = True
        col.use_property_decorate = False
        for name in properties.RIG_SETTINGS:
            col.prop(s, name)
        row = layout.row(align=True)
        op = row.operator(REEB_OT_build_armature.bl_idname, icon="ARMATURE_DATA")
        for name in ("resolution", "prune_threshold", "lam_auto", "lam", "use_modifiers") + properties.RIG_SETTINGS:
            setattr(op, name, getattr(s, name))
        row.operator(REEB_OT_clear_rig.bl_idname, text="", icon="X")

    @classmethod
    def register(cls):
        # The menu of every operator is registered before this panel (see registration.py).
        bpy.types.VIEW3D_MT_reeb.append(menu_entry)

    @classmethod
    def unregister(cls):
        bpy.types.VIEW3D_MT_reeb.remove(menu_entry)


CLASSES = (REEB_OT_build_armature, REEB_OT_clear_rig, VIEW3D_PT_reeb_rig)
