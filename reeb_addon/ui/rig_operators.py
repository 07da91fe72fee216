"""The rig in the UI: ``bpy.ops.reeb.build_armature`` (F3, *Object ▸ Reeb Skeleton*), and its button in
the sidebar's Skeleton section (a sub-panel, "Rig"); a thin wrapper of :func:`reeb_addon.api.build_armature`."""

import bpy
from bpy.props import EnumProperty, IntProperty

from .. import api
from ..core.parameters import BONES_PER_BRANCH
from . import properties
from .operators import PreferenceDefaults, selected_meshables

WEIGHTS_USED = {"heat": "Blender's automatic weights", "reeb": "weights from the Reeb bands", "none": "no weights"}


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

    bones_per_branch: IntProperty(name="Bones per Branch", description=BONES_PER_BRANCH.description,
                                  default=int(BONES_PER_BRANCH.default), min=int(BONES_PER_BRANCH.minimum),
                                  max=int(BONES_PER_BRANCH.maximum), soft_max=int(BONES_PER_BRANCH.soft_max))
    weights: EnumProperty(name="Weights", default="AUTO",
                          items=[(key, label, text) for key, (label, text) in api.WEIGHT_MODES.items()])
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
        done, _ = self.run_each(context, _sources(context), lambda ob: api.build_armature(
            ob, self.bones_per_branch, self.weights, self.resolution, self.prune_threshold, self.lam_value(),
            scene=context.scene, view_layer=context.view_layer, use_modifiers=self.use_modifiers))
        if not done:
            return {"CANCELLED"}
        for rig in done:
            if rig.get("reeb_rig_note"):
                self.report({"WARNING"}, f"'{rig['reeb_source'].name}': {rig['reeb_rig_note']}")
        rig = done[-1]
        chains = len({name.rsplit(".", 1)[0] for name in rig.data.bones.keys()})
        self.report({"INFO"}, f"Reeb rig of {len(done)} object(s); last: {len(rig.data.bones)} bones in {chains} "
                              f"chains, {WEIGHTS_USED.get(rig.get('reeb_rig_weights'), 'no weights')}")
        return {"FINISHED"}


def menu_entry(self, context):
    self.layout.operator(REEB_OT_build_armature.bl_idname, icon="ARMATURE_DATA")


class VIEW3D_PT_reeb_rig(bpy.types.Panel):
    """The rig's button under the skeleton's settings (resolution and pruning come from them)."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Reeb"
    bl_label = "Rig"
    bl_parent_id = "VIEW3D_PT_reeb_skeleton"

    def draw(self, context):
        s = context.scene.reeb
        op = self.layout.operator(REEB_OT_build_armature.bl_idname, icon="ARMATURE_DATA")
        for name in ("resolution", "prune_threshold", "lam_auto", "lam", "use_modifiers"):
            setattr(op, name, getattr(s, name))

    @classmethod
    def register(cls):
        # The menu of every operator is registered before this panel (see registration.py).
        bpy.types.VIEW3D_MT_reeb.append(menu_entry)

    @classmethod
    def unregister(cls):
        bpy.types.VIEW3D_MT_reeb.remove(menu_entry)


CLASSES = (REEB_OT_build_armature, VIEW3D_PT_reeb_rig)
