"""Register and unregister every class of the add-on, in order, and the add-on's log: warnings and
failures with their tracebacks on Blender's system console (stderr), everything in ``reeb_addon.log``
in the extension's user folder (an installed extension only)."""

from __future__ import annotations

import logging
import os
import sys

import bpy

from .. import logs
from . import asset_operators, asset_shelf, match_operators, operators, panels, preferences, previews, rig_operators

_REGISTERED: list = []
_LOG_HANDLERS: list = []
LOG_NAME = "reeb_addon.log"


def log_file() -> str | None:
    """The log file in the extension's user folder, or None outside an installed extension."""
    try:
        return os.path.join(bpy.utils.extension_path_user(preferences.ADDON_ID, create=True), LOG_NAME)
    except (ValueError, AttributeError, OSError):
        return None


def _start_log():
    _LOG_HANDLERS.append(logs.add(logging.StreamHandler(sys.stderr), logging.WARNING))
    path = log_file()
    if path is not None:
        _LOG_HANDLERS.append(logs.add(logging.FileHandler(path, encoding="utf-8", delay=True), logging.INFO))


def _classes():
    return [*preferences.CLASSES, *operators.CLASSES, *match_operators.CLASSES, *panels.CLASSES,
            *rig_operators.CLASSES, *asset_shelf.CLASSES, *asset_operators.CLASSES]


def register():
    _start_log()
    for cls in _classes():
        bpy.utils.register_class(cls)
        _REGISTERED.append(cls)
    preferences.register_properties()
    bpy.types.VIEW3D_MT_object.append(panels.object_menu)
    bpy.types.ASSETBROWSER_MT_context_menu.append(asset_operators.asset_context_menu)
    for name in match_operators.HANDLERS:
        getattr(bpy.app.handlers, name).append(match_operators.stop_running_work)
    for name in operators.HANDLERS:
        getattr(bpy.app.handlers, name).append(operators.clear_left_behind)


def unregister():
    for names, handler in ((match_operators.HANDLERS, match_operators.stop_running_work),
                           (operators.HANDLERS, operators.clear_left_behind)):
        for name in names:
            handlers = getattr(bpy.app.handlers, name)
            if handler in handlers:
                handlers.remove(handler)
    bpy.types.ASSETBROWSER_MT_context_menu.remove(asset_operators.asset_context_menu)
    bpy.types.VIEW3D_MT_object.remove(panels.object_menu)
    previews.clear()
    preferences.unregister_properties()
    while _REGISTERED:
        bpy.utils.unregister_class(_REGISTERED.pop())
    while _LOG_HANDLERS:
        logs.remove(_LOG_HANDLERS.pop())
