"""Blender data glue: mesh in (mesh_io), attributes and curves out (field_attributes, skeleton_objects).

It sits between :mod:`reeb_addon.core` and the library / API layers and imports neither.
"""
