"""Blender scene building: core results -> Blender data (objects, materials, hooks, drivers).

Nothing here runs a stage; every function takes finished core results.
"""
