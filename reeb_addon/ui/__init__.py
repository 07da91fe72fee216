"""The Blender UI: operators, the sidebar panels and menu, preferences and scene settings, registration.

It sits on top of :mod:`reeb_addon.api`; nothing below it imports from here.
"""
