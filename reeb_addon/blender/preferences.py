"""Add-on preferences (the defaults operators use when a script does not set a value) and scene settings."""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from ..core import DEFAULT_PRUNE_THRESHOLD, DEFAULT_RESOLUTION

# The add-on's module: this file is <addon>.reeb_addon.blender.preferences.
ADDON_ID = __package__.rsplit(".", 2)[0]


def _skeleton_props(cls):
    """The parameters shared by preferences, scene settings and operators."""
    cls.__annotations__.update({
        "resolution": IntProperty(name="Resolution", description="Number of level bands R (the paper uses 22)",
                                  default=DEFAULT_RESOLUTION, min=2, max=512, soft_max=64),
        "prune_threshold": FloatProperty(
            name="Pruning", description="Branches carrying less than this share of the surface area are removed",
            default=DEFAULT_PRUNE_THRESHOLD, min=0.0, max=1.0, soft_max=0.1, precision=3, subtype="FACTOR"),
        "lam_auto": BoolProperty(name="Automatic λ", description="Choose the mixture weight from the data "
                                 "(Section 5 of the paper)", default=True),
        "lam": FloatProperty(name="λ", description="Weight of the Euclidean term in the mixture distance",
                             default=0.5, min=0.0, max=1.0, subtype="FACTOR"),
        "use_modifiers": BoolProperty(name="Use Modifiers", description="Use the mesh with modifiers applied",
                                      default=False),
        "marker_size": FloatProperty(name="Marker Size", description="Size of the endpoint markers (1 = 2% of "
                                     "the object's radius)", default=1.0, min=0.01, soft_max=5.0),
    })
    return cls


@_skeleton_props
class ReebPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_ID
    __annotations__ = {}

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.label(text="Defaults for operators run from scripts or F3 search")
        col = layout.column()
        col.prop(self, "resolution")
        col.prop(self, "prune_threshold")
        col.prop(self, "lam_auto")
        sub = col.row()
        sub.active = not self.lam_auto
        sub.prop(self, "lam")
        col.prop(self, "use_modifiers")
        col.prop(self, "marker_size")


class ReebMatchResult(bpy.types.PropertyGroup):
    """One row of the last similarity search (the name is the shape's name)."""

    dissimilarity: FloatProperty(name="Dissimilarity")
    source: StringProperty(name="Source", description="Collection, or library file the shape comes from")
    object_name: StringProperty(name="Object")
    library_path: StringProperty(name="Library File", subtype="FILE_PATH")


@_skeleton_props
class ReebSceneSettings(bpy.types.PropertyGroup):
    """What the sidebar panel shows and passes to the operators."""

    __annotations__ = {
        "library_kind": EnumProperty(name="Library", items=[
            ("COLLECTION", "Collection", "Objects of a collection of this file (nested ones included)"),
            ("ASSET_LIBRARY", "Asset Library", "Marked object assets of an asset library from the Preferences"),
        ], default="COLLECTION"),
        "library_collection": PointerProperty(name="Collection", type=bpy.types.Collection),
        "asset_library": StringProperty(name="Asset Library", description="Name of an asset library "
                                        "(Preferences > File Paths)"),
        "method": EnumProperty(name="Method", items=[
            ("paper", "Paper", "Greedy endpoint correspondence of the paper (Algorithm 2)"),
            ("optimal", "Optimal", "Minimum-cost correspondence with a cost for unmatched endpoints"),
        ], default="paper"),
        "top_k": IntProperty(name="Results", default=10, min=1, max=200),
        "results": bpy.props.CollectionProperty(type=ReebMatchResult),
        "result_index": IntProperty(default=0),
        "query_name": StringProperty(name="Query"),
    }


def preferences(context=None):
    """The add-on's preferences, or None when it is not enabled (plain scripts)."""
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON_ID)
    return addon.preferences if addon is not None else None


CLASSES = (ReebPreferences, ReebMatchResult, ReebSceneSettings)


def register_properties():
    bpy.types.Scene.reeb = PointerProperty(type=ReebSceneSettings)


def unregister_properties():
    del bpy.types.Scene.reeb
