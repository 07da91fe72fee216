"""*Find Similar* on an asset of the Asset Browser: its context menu and its sidebar.

The operator ranks an asset library against the asset (:func:`~..api.find_similar_to_asset`, the asset
read from its file, the open file never touched), writes the sidebar's result rows and opens the
"Similar Shapes" asset shelf and the sidebar of the 3D views (:mod:`.asset_shelf`). The asset is
``library_path`` + ``asset_name``, which the menu and the panel fill from ``context.asset``; the library
is ``library`` if set, else the one the browser shows, else the one holding the asset.
"""

import bpy
from bpy.props import StringProperty

from .. import api
from ..core.parameters import AUTO_TOLERANCE
from . import asset_shelf, properties
from .match_operators import SteppedWork, _search_rows_previews

_OPTIONS = ("method", "top_k", "rerank")


def _browser_library(context) -> str:
    """The asset library the Asset Browser of ``context`` shows, when it shows one of the Preferences'."""
    params = getattr(context.space_data, "params", None)
    ref = getattr(params, "asset_library_reference", "")
    return ref if ref and ref not in ("ALL", "LOCAL", "ESSENTIALS", "CUSTOM") else ""


class REEB_OT_find_similar_asset(SteppedWork, bpy.types.Operator):
    """Rank an asset library by shape against this asset and show the results in the "Similar Shapes" \
asset shelf and the sidebar's list"""

    bl_idname = "reeb.find_similar_asset"
    bl_label = "Find Similar Shapes"
    bl_options = {"REGISTER"}
    label = "Searching"

    library_path: StringProperty(name="Asset File", subtype="FILE_PATH",
                                 description="The .blend holding the asset (default: the active asset's)")
    asset_name: StringProperty(name="Asset", description="The object asset (default: the active asset)")
    library: StringProperty(name="Asset Library", description="The asset library to rank (default: the one "
                            "the Asset Browser shows, else the one holding the asset)")
    method: properties.method()
    top_k: properties.top_k()
    rerank: properties.rerank()

    def work(self, context):
        s = context.scene.reeb
        for name in _OPTIONS:
            if not self.properties.is_property_set(name):
                setattr(self, name, getattr(s, name))
        asset = getattr(context, "asset", None)
        if not self.asset_name and asset is not None:
            self.library_path, self.asset_name = asset.full_library_path, asset.name
        if not self.asset_name:
            raise api.ReebError("Choose an object asset in the Asset Browser")
        library = self.library or _browser_library(context) or api.asset_library_of(self.library_path)
        p = api.parameters(s.resolution, s.prune_threshold, None if s.lam_auto else s.lam)
        search = api.find_similar_to_asset_steps(self.library_path, self.asset_name, library, self.method,
                                                 self.top_k, AUTO_TOLERANCE, p,
                                                 rerank=self.rerank and self.method == "fused")
        rows = _search_rows_previews(search, context.scene.name, self.asset_name, self.started)
        return asset_shelf.shown_after(rows, context.scene.name, getattr(context.screen, "name", ""))


def _operator_on(layout, asset):
    op = layout.operator(REEB_OT_find_similar_asset.bl_idname, icon="VIEWZOOM")
    op.library_path, op.asset_name = asset.full_library_path, asset.name
    return op


def _object_asset(context):
    asset = getattr(context, "asset", None)
    return asset if asset is not None and asset.id_type == "OBJECT" else None


def asset_context_menu(self, context):
    """The Asset Browser's context menu entry (``ASSETBROWSER_MT_context_menu``)."""
    asset = _object_asset(context)
    if asset is not None:
        self.layout.separator()
        _operator_on(self.layout, asset)


class ASSETBROWSER_PT_reeb_similar(bpy.types.Panel):
    """The Asset Browser's sidebar: *Find Similar* on the active asset."""

    bl_space_type = "FILE_BROWSER"
    bl_region_type = "TOOL_PROPS"
    bl_label = "Similar Shapes"

    @classmethod
    def poll(cls, context):
        space = context.space_data
        return getattr(space, "browse_mode", "") == "ASSETS" and _object_asset(context) is not None

    def draw(self, context):
        layout, s = self.layout, context.scene.reeb
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(s, "method")
        layout.prop(s, "top_k")
        _operator_on(layout, _object_asset(context))
        if s.results:
            layout.label(text=f"Last: like '{s.query_name}', {len(s.results)} result(s)", icon="ASSET_MANAGER")


CLASSES = (REEB_OT_find_similar_asset, ASSETBROWSER_PT_reeb_similar)
