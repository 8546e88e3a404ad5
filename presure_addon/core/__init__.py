"""Pure core of PreSuRe: numpy + scipy only, never bpy.

Data flows one way: file -> points (io) -> stages (noise, registration,
surfacing, modelling) -> RoomModel -> assessment. The Blender layer and the
exporters consume these results and never feed back into them.
"""
