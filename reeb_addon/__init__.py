"""reeb_addon: Reeb skeletons and shape-similarity search for Blender.

The Blender extension registers from here; ``reeb_addon.core`` is usable from
any Python with numpy and scipy, so nothing Blender-specific is imported at
module level.
"""

__version__ = "0.1.0"  # the one home of the version: pyproject.toml reads it, the manifest is checked against it


def register():
    from .ui import registration

    registration.register()


def unregister():
    from .ui import registration

    registration.unregister()
