"""Blender extension root: the add-on lives in the ``reeb_addon`` package beside this file."""

from .reeb_addon import register, unregister  # noqa: F401
