"""Register and unregister every class of the add-on, in order."""

from __future__ import annotations

import bpy

from . import asset_operators, asset_shelf, match_operators, operators, panels, preferences, previews, rig_operators

_REGISTERED: list = []


def _classes():
    return [*preferences.CLASSES, *operators.CLASSES, *match_operators.CLASSES, *panels.CLASSES,
            *rig_operators.CLASSES, *asset_shelf.CLASSES, *asset_operators.CLASSES]


def register():
    for cls in _classes():
        bpy.utils.register_class(cls)
        _REGISTERED.append(cls)
    preferences.register_properties()
    bpy.types.VIEW3D_MT_object.append(panels.object_menu)
    bpy.types.ASSETBROWSER_MT_context_menu.append(asset_operators.asset_context_menu)
    for name in match_operators.HANDLERS:
        getattr(bpy.app.handlers, name).append(match_operators.stop_running_work)


def unregister():
    for name in match_operators.HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if match_operators.stop_running_work in handlers:
            handlers.remove(match_operators.stop_running_work)
    bpy.types.ASSETBROWSER_MT_context_menu.remove(asset_operators.asset_context_menu)
    bpy.types.VIEW3D_MT_object.remove(panels.object_menu)
    previews.clear()
    preferences.unregister_properties()
    while _REGISTERED:
        bpy.utils.unregister_class(_REGISTERED.pop())
