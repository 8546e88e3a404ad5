"""Blender UI: properties (props), operators (ops), sidebar panels (panel), import menu and file handler (menus).

Each module exposes a CLASSES tuple; addon.register() registers them all.
"""
