"""Blender extension root: the add-on lives in the ``reeb_addon`` package beside this file.

``from bl_ext.<repo>.reeb_addon import api`` (or ``core``) reaches the package's
modules without repeating its name; they are imported on first use.
"""

from .reeb_addon import register, unregister  # noqa: F401


def __getattr__(name):
    if name in ("api", "core", "shapes"):
        import importlib

        return importlib.import_module(f"{__name__}.reeb_addon.{name}")
    raise AttributeError(name)
