"""Live room dimensions (thesis Fig. 7.3) and the ceiling cutaway (Fig. 7.4).

`dimensions` reads the evaluated model, so the numbers follow every corner or
height edit. `show_dimensions` adds dimension objects whose geometry nodes
draw a line and its length between two control empties, so the shown value
updates live without Python (it survives reopening with auto-run off).
"""
import math

import bpy
import numpy as np

from ..core.model import Opening
from . import compat, materials, units
from . import room as rooms
from .nodes import new_geometry_group
from .points import input_identifier

NODE_GROUP = "PreSuRe Dimension"


def dimensions(room, depsgraph):
    """Current height, wall lengths, floor area and volume of the room's model (metres); volume
    None where no ceiling was seen (the height is then the walls' drawn top)."""
    inverse = room.matrix_world.inverted()
    corners = {obj["presure_corner"]: inverse @ obj.matrix_world.translation
               for obj in rooms.parts(room, "presure_corner")}

    def face_area(obj):
        return obj.evaluated_get(depsgraph).data.polygons[0].area

    walls = sorted(rooms.parts(room, "presure_wall"), key=lambda w: w["presure_wall"])
    lengths = [((corners[w["corners"][1]] - corners[w["corners"][0]]).to_2d()).length for w in walls]
    by_label = {}
    for obj in rooms.parts(room, "presure_label"):
        by_label.setdefault(obj["presure_label"], []).append(obj)
    columns = [(face_area(c), _height_of(room, c["presure_level"])) for c in by_label.get("column", [])]
    ceilings = [(face_area(c), _height_of(room, c["presure_level"])) for c in by_label.get("ceiling", [])]
    floor_area = sum(face_area(f) for f in by_label.get("floor", [])) - sum(a for a, _ in columns)
    return {
        "height": float(room.get("height", 0.0)),
        "walls": [(w.name, length) for w, length in zip(walls, lengths)],
        "floor_area": floor_area,
        "volume": (sum(a * h for a, h in ceilings) - sum(a * h for a, h in columns)
                   if room.get(rooms.CEILING_SEEN_KEY, True) else None),
    }


def opening_of(room, obj):
    """The door or window `obj` as it stands: its ends at their fractions of its wall as the wall's
    corners are now (room space), its sill and head above the floor."""
    wall = rooms.wall_object(room, obj["wall"])
    # Corners are untransformed children of the room: their location is room space, evaluated or not.
    ends = {c["presure_corner"]: np.array(c.location[:2])
            for c in rooms.parts(room, "presure_corner") if c["presure_corner"] in tuple(wall["corners"])}
    a, b = (ends[k] for k in wall["corners"])
    return Opening(obj["presure_label"], int(obj["wall"]), a + obj["start_fraction"] * (b - a),
                   a + obj["end_fraction"] * (b - a), float(obj["sill"]), float(obj["head"]))


def refresh_opening(room, obj):
    """Write a door's or window's ends and size as plan figures (they travel into glTF extras)."""
    opening = opening_of(room, obj)
    obj["start"], obj["end"] = np.round(opening.start, 4).tolist(), np.round(opening.end, 4).tolist()
    obj["width"], obj["height"] = round(opening.width, 4), round(opening.height, 4)


def openings_of(room):
    return [opening_of(room, o) for o in sorted(rooms.parts(room, "presure_label"), key=lambda o: o.name)
            if o.type == "EMPTY"]


def _height_of(room, level):
    return float(room.get(rooms.level_key(level), 0.0))


def format_length(scene, value_m):
    unit = scene.unit_settings
    return units.format_length(value_m, unit.system, unit.length_unit, unit.scale_length)


def format_area(scene, value_m2):
    return units.format_area(value_m2, scene.unit_settings.system, scene.unit_settings.scale_length)


def format_volume(scene, value_m3):
    return units.format_volume(value_m3, scene.unit_settings.system, scene.unit_settings.scale_length)


def update_properties(room, depsgraph):
    """Write the current dimensions into the custom properties (they travel into glTF extras)."""
    dims = dimensions(room, depsgraph)
    for name, length in dims["walls"]:
        bpy.data.objects[name]["length"] = round(length, 4)
    for obj in rooms.parts(room, "presure_label"):
        if obj.type == "EMPTY":  # a door or window
            refresh_opening(room, obj)
            continue
        faces = obj.evaluated_get(depsgraph).data.polygons[:len(obj.data.polygons)]  # not a wall's Solidify
        obj["area"] = round(sum(p.area for p in faces), 4)
    room["floor_area"] = round(dims["floor_area"], 4)
    if dims["volume"] is None:
        room.pop("volume", None)
    else:
        room["volume"] = round(dims["volume"], 4)
    return dims


def show_dimensions(room, shown=True):
    """Add (or remove) dimension objects: one per wall on the floor, one for the room height."""
    rooms.remove_objects(rooms.parts(room, "presure_dimension"))
    if not shown:
        return []
    corners = {obj["presure_corner"]: obj for obj in rooms.parts(room, "presure_corner")}
    centre = np.mean([c.location[:2] for c in corners.values()], axis=0)
    made = []
    for wall in sorted(rooms.parts(room, "presure_wall"), key=lambda w: w["presure_wall"]):
        i, j = wall["corners"]
        # Start at j so the upright text faces into a counter-clockwise room.
        made.append(_dimension(room, f"{wall.name} length", corners[j], corners[i], centre))
    under_main = [(corner, top) for corner in (corners[k] for k in sorted(corners))
                  for top in rooms.parts(room, "presure_level")
                  if top["presure_level"] == 0 and top.type == "EMPTY" and _follows(top, corner)]
    if under_main:  # the first corner under the highest ceiling shows the room height
        made.append(_dimension(room, "Room height", *under_main[0], centre))
    return made


def dimensions_shown(room):
    return bool(rooms.parts(room, "presure_dimension"))


def _follows(level_point, corner):
    """True if `level_point`'s x driver reads `corner` (the ceiling point above it)."""
    if corner is None or level_point.animation_data is None:
        return False
    return any(v.targets[0].id == corner for fc in level_point.animation_data.drivers
               for v in fc.driver.variables)


def _dimension(room, name, start, end, centre):
    mesh = bpy.data.meshes.new(name)
    obj = bpy.data.objects.new(name, mesh)
    obj.parent = room
    rooms.collection_of(room).objects.link(obj)
    obj["presure_dimension"] = name
    mod = obj.modifiers.new(NODE_GROUP, "NODES")
    mod.node_group = dimension_node_group()
    mid = (np.array(start.location[:2]) + np.array(end.location[:2])) / 2
    inward = centre - mid
    inward = inward / (np.linalg.norm(inward) or 1.0) * 0.15
    unit = bpy.context.scene.unit_settings
    factor, decimals, text = units.length_display(unit.system, unit.length_unit, unit.scale_length)
    for socket, value in (("Start", start), ("End", end), ("Offset", (*inward, 0.02)), ("Scale", factor),
                          ("Decimals", decimals), ("Unit", text)):
        compat.set_modifier_input(mod, input_identifier(mod, socket), value)
    return obj


def set_ceilings_hidden(room, hidden):
    """Cutaway view: hide every ceiling of the room in the viewport and the render."""
    for obj in rooms.parts(room, "presure_label"):
        if obj["presure_label"] == "ceiling":
            obj.hide_set(hidden)
            obj.hide_render = hidden


def ceilings_hidden(room):
    ceilings = [o for o in rooms.parts(room, "presure_label") if o["presure_label"] == "ceiling"]
    return bool(ceilings) and all(o.hide_get() for o in ceilings)


def dimension_node_group():
    """Line from Start to End (+ Offset) and its length as upright text at the middle.

    The length is also stored as the point attribute "length" so scripts and
    tests can read the shown value from the evaluated mesh.
    """
    group = bpy.data.node_groups.get(NODE_GROUP)
    if group is not None and "Unit" in {i.name for i in group.interface.items_tree}:
        return group  # (a file from before the unit inputs gets a new group beside its old one)
    group, sockets, group_in, group_out = new_geometry_group(NODE_GROUP, [
        ("Start", "NodeSocketObject"), ("End", "NodeSocketObject"), ("Offset", "NodeSocketVector"),
        ("Text Size", "NodeSocketFloat"), ("Scale", "NodeSocketFloat"), ("Decimals", "NodeSocketInt"),
        ("Unit", "NodeSocketString")])
    sockets["Text Size"].default_value, sockets["Scale"].default_value = 0.2, 1.0
    sockets["Decimals"].default_value, sockets["Unit"].default_value = 2, "m"
    nodes, link = group.nodes, group.links.new

    def node(kind, **settings):
        new = nodes.new(kind)
        for key, value in settings.items():
            compat.set_node_option(new, key, value)
        return new

    def vector_math(operation, a, b):
        math_node = node("ShaderNodeVectorMath", operation=operation)
        link(a, math_node.inputs[0])
        link(b, math_node.inputs[1])
        return math_node

    ends = []
    for socket in ("Start", "End"):
        info = node("GeometryNodeObjectInfo", transform_space="RELATIVE")
        link(group_in.outputs[socket], info.inputs["Object"])
        ends.append(vector_math("ADD", info.outputs["Location"], group_in.outputs["Offset"]).outputs[0])
    line = node("GeometryNodeCurvePrimitiveLine")
    link(ends[0], line.inputs["Start"])
    link(ends[1], line.inputs["End"])
    line_mesh = node("GeometryNodeCurveToMesh")
    link(line.outputs["Curve"], line_mesh.inputs["Curve"])

    length = vector_math("DISTANCE", ends[0], ends[1]).outputs["Value"]
    shown = node("ShaderNodeMath", operation="MULTIPLY")  # in the scene's display unit
    link(length, shown.inputs[0])
    link(group_in.outputs["Scale"], shown.inputs[1])
    number = node("FunctionNodeValueToString")
    link(shown.outputs[0], number.inputs["Value"])
    link(group_in.outputs["Decimals"], number.inputs["Decimals"])

    # The number ends just left of the middle and the unit starts just right of it: two texts,
    # so no string join (whose multi-input order differs between Blender versions) is needed.
    def text_part(string, align_x, shift):
        glyphs = node("GeometryNodeStringToCurves", align_x=align_x, align_y="BOTTOM_BASELINE")
        link(string, glyphs.inputs["String"])
        link(group_in.outputs["Text Size"], glyphs.inputs["Size"])
        offset = node("ShaderNodeMath", operation="MULTIPLY")
        link(group_in.outputs["Text Size"], offset.inputs[0])
        offset.inputs[1].default_value = shift
        at = node("ShaderNodeCombineXYZ")
        link(offset.outputs[0], at.inputs["X"])
        moved = node("GeometryNodeTransform")
        link(glyphs.outputs["Curve Instances"], moved.inputs["Geometry"])
        link(at.outputs["Vector"], moved.inputs["Translation"])
        return moved.outputs["Geometry"]
    parts = node("GeometryNodeJoinGeometry")
    link(text_part(number.outputs["String"], "RIGHT", -0.15), parts.inputs["Geometry"])
    link(text_part(group_in.outputs["Unit"], "LEFT", 0.15), parts.inputs["Geometry"])
    realized = node("GeometryNodeRealizeInstances")
    link(parts.outputs["Geometry"], realized.inputs["Geometry"])
    filled = node("GeometryNodeFillCurve")
    link(realized.outputs["Geometry"], filled.inputs["Curve"])

    direction = node("ShaderNodeSeparateXYZ")
    link(vector_math("SUBTRACT", ends[1], ends[0]).outputs[0], direction.inputs["Vector"])
    angle = node("ShaderNodeMath", operation="ARCTAN2")
    link(direction.outputs["Y"], angle.inputs[0])
    link(direction.outputs["X"], angle.inputs[1])
    rotation = node("ShaderNodeCombineXYZ")
    rotation.inputs["X"].default_value = math.pi / 2  # upright
    link(angle.outputs[0], rotation.inputs["Z"])
    middle = node("ShaderNodeVectorMath", operation="SCALE")
    link(vector_math("ADD", ends[0], ends[1]).outputs[0], middle.inputs[0])
    middle.inputs["Scale"].default_value = 0.5
    placed = node("GeometryNodeTransform")
    link(filled.outputs["Mesh"], placed.inputs["Geometry"])
    link(middle.outputs[0], placed.inputs["Translation"])
    link(rotation.outputs["Vector"], placed.inputs["Rotation"])

    joined = node("GeometryNodeJoinGeometry")
    link(line_mesh.outputs["Mesh"], joined.inputs["Geometry"])
    link(placed.outputs["Geometry"], joined.inputs["Geometry"])
    dark = node("GeometryNodeSetMaterial")
    dark.inputs["Material"].default_value = materials.material("dimension")
    link(joined.outputs["Geometry"], dark.inputs["Geometry"])
    stored = node("GeometryNodeStoreNamedAttribute", data_type="FLOAT", domain="POINT")
    stored.inputs["Name"].default_value = "length"
    link(dark.outputs["Geometry"], stored.inputs["Geometry"])
    link(length, stored.inputs["Value"])
    link(stored.outputs["Geometry"], group_out.inputs["Geometry"])
    return group
