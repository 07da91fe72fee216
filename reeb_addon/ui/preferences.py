"""Add-on preferences (the defaults operators use when a script does not set a value) and scene settings."""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from .. import api
from . import properties

# The add-on's module: this file is <addon>.reeb_addon.ui.preferences.
ADDON_ID = __package__.rsplit(".", 2)[0]


class ReebPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_ID
    __annotations__ = {
        **properties.skeleton_parameters(),
        **properties.rig_parameters(),
        "index_beside_library": BoolProperty(
            name="Index Beside Library", default=False,
            description="Keep each folder's index in the folder itself (.reeb_index.sqlite, shared with the "
                        "command line's --index) instead of your user cache; for libraries you own"),
    }

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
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
        col.prop(self, "in_renders")
        col = layout.column(heading="Rig")
        for name in properties.RIG_SETTINGS:
            col.prop(self, name)
        layout.separator()
        layout.prop(self, "index_beside_library")


class ReebMatchResult(bpy.types.PropertyGroup):
    """One row of the last similarity search (the name is the shape's name)."""

    dissimilarity: FloatProperty(name="Dissimilarity")
    tier: IntProperty(name="Tier", description="0: endpoint count within the tolerance of the query's; "
                      "1: listed after those")
    source: StringProperty(name="Source", description="Collection, or library file the shape comes from")
    object_name: StringProperty(name="Object")
    library_path: StringProperty(name="Library File", subtype="FILE_PATH")
    preview_key: StringProperty(name="Preview")


class ReebSceneSettings(bpy.types.PropertyGroup):
    """What the sidebar panel shows and passes to the operators."""

    __annotations__ = {
        **properties.skeleton_parameters(),
        **properties.rig_parameters(),
        "library_kind": EnumProperty(name="Library", items=[
            ("COLLECTION", "Collection", "Objects of a collection of this file (nested ones included)"),
            ("ASSET_LIBRARY", "Asset Library", "Marked object assets of an asset library from the Preferences"),
            ("FOLDER", "Folder", "A folder of .blend assets and OBJ, PLY, STL, OFF or glTF files"),
        ], default="COLLECTION"),
        "library_collection": PointerProperty(name="Collection", type=bpy.types.Collection),
        "asset_library": StringProperty(name="Asset Library", description="Name of an asset library "
                                        "(Preferences > File Paths)"),
        "library_folder": StringProperty(name="Folder", subtype="DIR_PATH",
                                         description="Folder of shapes (indexed incrementally): absolute, ~ "
                                         "(home), // or relative (to this blend file's folder; to the current "
                                         "directory while it is unsaved)"),
        "method": properties.method(),
        "top_k": properties.top_k(),
        "rerank": properties.rerank(),
        "results": bpy.props.CollectionProperty(type=ReebMatchResult),
        "result_index": IntProperty(default=0),
        "query_name": StringProperty(name="Query"),
        "result_seconds": FloatProperty(name="Search Time"),
        "top_why": StringProperty(name="Why This Match",
                                  description="Which channels of the fused search agree with the top result"),
        "status": StringProperty(name="Status", description="What the running search or indexing is doing"),
    }


def preferences(context=None):
    """The add-on's preferences, or None when it is not enabled (plain scripts)."""
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON_ID)
    return addon.preferences if addon is not None else None


def library_of(settings):
    """The library the scene settings name, or ReebError saying what to choose."""
    if settings.library_kind == "COLLECTION":
        if settings.library_collection is None:
            raise api.ReebError("Choose a library collection")
        return settings.library_collection
    if settings.library_kind == "FOLDER":
        if not settings.library_folder:
            raise api.ReebError("Choose a library folder")
        return api.folder_path(settings.library_folder)
    if not settings.asset_library:
        raise api.ReebError("Choose an asset library")
    return settings.asset_library


CLASSES = (ReebPreferences, ReebMatchResult, ReebSceneSettings)


def register_properties():
    bpy.types.Scene.reeb = PointerProperty(type=ReebSceneSettings)


def unregister_properties():
    del bpy.types.Scene.reeb
