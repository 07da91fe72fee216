"""Python API for scripts, in Blender or headless (``import bpy`` in background mode).

Functions take objects and return results; they raise :class:`ReebError`
(a ``ValueError``) with a reason worded for the user when an object cannot
be used. The operators of the add-on are thin wrappers around them.

    import bpy
    from reeb_addon import api        # installed: from bl_ext.user_default.reeb_addon import api
    ob = bpy.data.objects["Suzanne"]
    field = api.compute_field(ob)     # attribute "reeb_field" + colour "reeb_field_color"
    result = api.build_skeleton(ob, resolution=22)
    print(result.descriptor.n_endpoints, result.analysis.skeleton.n_loops)
    api.clear_data(ob)                # field attributes, stored descriptor, skeleton

One module per concept, every name here: :mod:`.field` (the field on a mesh),
:mod:`.skeleton` (skeleton objects, figures, clearing), :mod:`.search` (ranking
libraries, the matches), :mod:`.rig` (the armature), :mod:`.asset_query` (an asset
of an asset library as the query), and :mod:`.objects`, what
they share (the checked parameters, an object's analysis and cached descriptor).
"""

from ..blender.asset_links import import_methods
from ..blender.mesh_io import is_meshable
from ..errors import ReebError
from .asset_query import (asset_descriptor, asset_key, asset_library_of, find_similar_to_asset,
                          find_similar_to_asset_steps)
from .field import FieldResult, compute_field, show_field_colours
# Beside __all__, the names the single-module API had and scripts may use: the cache's property names,
# the skeleton's radii, cached_descriptor, asset_library_path.
from .objects import (DESCRIPTOR_KEY_PROP, DESCRIPTOR_PROP, STATS_PROP, cached_descriptor,  # noqa: F401
                      object_descriptor, parameters)
from .rig import WEIGHT_MODES, build_armature, clear_rig, rig_of
from .search import (Match, asset_import_method, asset_library_path, bring_asset, folder_path,  # noqa: F401
                     find_similar, find_similar_steps, index_library, index_library_steps, match_preview,
                     search_steps)
from .skeleton import (BEVEL_FRACTION, MARKER_FRACTION, SkeletonResult, build_skeleton,  # noqa: F401
                       clear_data, clear_orphaned_skeletons, clear_skeleton, skeleton_objects_of, stats_of)

__all__ = [
    "ReebError", "FieldResult", "SkeletonResult", "compute_field", "build_skeleton", "clear_skeleton",
    "clear_data", "clear_orphaned_skeletons", "object_descriptor",
    "skeleton_objects_of", "stats_of", "Match", "find_similar", "find_similar_steps", "search_steps",
    "index_library", "index_library_steps", "folder_path", "bring_asset", "asset_import_method", "import_methods",
    "asset_descriptor", "asset_key", "asset_library_of", "find_similar_to_asset", "find_similar_to_asset_steps",
    "show_field_colours", "parameters", "is_meshable", "match_preview", "build_armature", "rig_of", "clear_rig", "WEIGHT_MODES",
]
