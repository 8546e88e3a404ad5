"""Exports that need no Blender: the 2D as-built plan (SVG), IFC4 and the HTML report.

Pure core like `presure_addon.core`: never import bpy here. The glTF export and
the renders use Blender and live in `presure_addon.blender`.
"""
