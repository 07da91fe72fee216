"""reeb_addon: Reeb skeletons and shape-similarity search for Blender.

The Blender extension registers from here; ``reeb_addon.core`` is usable from
any Python with numpy and scipy, so nothing Blender-specific is imported at
module level.
"""


def register():
    from .ui import registration

    registration.register()


def unregister():
    from .ui import registration

    registration.unregister()
