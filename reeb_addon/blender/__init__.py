"""Blender glue: mesh in (mesh_io), attributes and curves out (field_attributes, skeleton_objects),
operators, panels and preferences, and their registration."""
