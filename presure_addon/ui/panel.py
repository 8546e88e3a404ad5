"""3D View sidebar, tab "PreSuRe": the stages in order, each with its parameters and figures.

Panels only lay out; each draw body is a plain function of (layout, context).
"""
import textwrap
import traceback

import bpy

from ..blender import compat, figures, measure, points, scene_model, stages
from ..blender import room as rooms
from . import edit_ops, ops
from .props import active_room

WARNING_WIDTH = 48  # characters a line of a warning in the sidebar's default width


def draw_main(layout, context):
    layout.prop(context.scene.presure, "room")
    layout.operator(ops.PRESURE_OT_import_scan.bl_idname, icon="IMPORT")
    room = active_room(context)
    if room is not None:
        scans = stages.scans_of(room)
        layout.label(text=", ".join(f"{o['presure_scan']}: {len(o.data.vertices):,} points" for o in scans)
                     or "No scans yet", icon="POINTCLOUD_DATA")
    layout.operator(ops.PRESURE_OT_run_all.bl_idname, icon="PLAY")


def draw_stage(layout, context, stage, operator, parameters=()):
    layout.use_property_split = True
    settings = context.scene.presure
    for name in parameters:
        layout.prop(settings, name)
    layout.operator(operator.bl_idname)
    room = active_room(context)
    if room is not None:
        for text in figures.headline(stage, stages.stored_figures(room, stage)):
            layout.label(text=text, icon="INFO")


def draw_model(layout, context):
    draw_stage(layout, context, "modelling", ops.PRESURE_OT_model_room)
    room = active_room(context)
    if room is None or not rooms.parts(room, "presure_corner"):
        return
    faults = scene_model.problems(room)
    if faults:  # the read-outs below need an intact model
        box = layout.box().column(align=True)
        box.alert = True
        for fault in faults:
            box.label(text=fault, icon="ERROR")
        layout.operator(edit_ops.PRESURE_OT_repair_model.bl_idname, icon="TOOL_SETTINGS")
        return
    column = layout.column(align=True)
    for level in range(len(rooms.level_heights(room))):
        column.prop(room, f'["{rooms.level_key(level)}"]', text="Height" if level == 0 else f"Level {level + 1}")
    if no_ceiling := not room.get(rooms.CEILING_SEEN_KEY, True):
        column.label(text="No ceiling seen: walls drawn to the highest wall point seen", icon="INFO")
    dims = measure.dimensions(room, context.evaluated_depsgraph_get())
    box = layout.box().column(align=True)
    walls = {w.name: w for w in rooms.parts(room, "presure_wall")}
    openings = {}
    for obj in rooms.parts(room, "presure_label"):
        if obj.type == "EMPTY":
            openings.setdefault(obj["wall"], []).append(obj)
    for index, (name, length) in enumerate(dims["walls"]):
        row = box.row(align=True)
        row.label(text=f"{name}: {measure.format_length(context.scene, length)}")
        row.prop(walls[name], '["thickness"]', text="")
        split = row.operator(edit_ops.PRESURE_OT_insert_corner.bl_idname, text="", icon="ADD")
        split.wall, split.fraction = index, 0.5
        row.operator(edit_ops.PRESURE_OT_set_wall_length.bl_idname, text="", icon="DRIVER_DISTANCE").wall = index
        for opening in openings.get(index, []):
            width = measure.format_length(context.scene, measure.opening_of(room, opening).width)
            box.label(text=f"    {opening.name}: {width}", icon="MOD_BOOLEAN")
    box.label(text=f"Floor area: {measure.format_area(context.scene, dims['floor_area'])}")
    box.label(text="Volume: unknown (no ceiling seen)" if no_ceiling
              else f"Volume: {measure.format_volume(context.scene, dims['volume'])}")
    active = context.active_object
    if active is not None and active.type == "EMPTY" and "presure_label" in active:  # a door or window
        column = layout.column(align=True)
        column.label(text=f"{active.name} along its wall (0 to 1), above the floor (m)")
        for key in ("start_fraction", "end_fraction", "sill", "head"):
            column.prop(active, f'["{key}"]', text=key.replace("_", " ").capitalize())
    corner = active
    if corner is not None and "presure_corner" in corner and rooms.room_of(corner) == room:
        layout.operator(edit_ops.PRESURE_OT_remove_corner.bl_idname, icon="REMOVE",
                        text=f"Remove {corner.name}").corner = corner["presure_corner"]
    row = layout.row(align=True)
    row.operator(ops.PRESURE_OT_toggle_dimensions.bl_idname, icon="DRIVER_DISTANCE",
                 depress=measure.dimensions_shown(room))
    row.operator(ops.PRESURE_OT_toggle_ceilings.bl_idname, icon="HIDE_OFF", depress=measure.ceilings_hidden(room))


def draw_assessment(layout, context):
    draw_stage(layout, context, "assessment", ops.PRESURE_OT_assess, ("use_asbuilt",))
    room = active_room(context)
    for message in stages.stored_warnings(room) if room is not None else ():
        column = layout.column(align=True)
        for k, line in enumerate(textwrap.wrap(message, WARNING_WIDTH)):
            column.label(text=line, icon="ERROR" if k == 0 else "BLANK1")
    settings = context.scene.presure
    column = layout.column(align=True)
    column.active = settings.use_asbuilt
    for name in ("asbuilt_length", "asbuilt_width", "asbuilt_height"):
        column.prop(settings, name)


def draw_room_data(layout, context):
    room = active_room(context)
    if room is None:
        return
    layout.use_property_split = True
    layout.prop(room, "name", text="Name")  # the one name every export uses
    for key in rooms.FACILITY_DEFAULTS:
        layout.prop(room, f'["{key}"]', text=key.capitalize())


def draw_display(layout, context):
    mod = points.display_modifier(context.active_object)
    layout.use_property_split = True
    present = {item.name for item in mod.node_group.interface.items_tree}  # a file's older group has fewer
    for socket in (points.SIZE_INPUT, points.BY_SOURCE_INPUT, points.BY_SCAN_COLOUR_INPUT,
                   points.BY_INTENSITY_INPUT, *points.INTENSITY_RANGE_INPUTS):
        if socket in present:
            layout.prop(*compat.modifier_input(mod, points.input_identifier(mod, socket)), text=socket)


def _guarded(draw, layout, context):
    """A panel never raises in draw: a fault shows as one line in the panel, its trace in the console."""
    try:
        draw(layout, context)
    except Exception as err:
        traceback.print_exception(err)
        layout.label(text=f"{type(err).__name__}: {err}", icon="ERROR")


def _panel(idname, label, draw, parent="PRESURE_PT_main", options=(), poll=None):
    body = {"bl_idname": idname, "bl_label": label, "bl_space_type": "VIEW_3D", "bl_region_type": "UI",
            "bl_category": "PreSuRe", "bl_options": set(options),
            "draw": lambda self, context: _guarded(draw, self.layout, context)}
    if parent:
        body["bl_parent_id"] = parent
    if poll:
        body["poll"] = classmethod(lambda cls, context: poll(context))
    return type(idname, (bpy.types.Panel,), body)


def _stage(stage, operator, *parameters):
    return lambda layout, context: draw_stage(layout, context, stage, operator, parameters)


CLASSES = (
    _panel("PRESURE_PT_main", "PreSuRe", draw_main, parent=None),
    _panel("PRESURE_PT_noise", "1  Remove Noise", _stage("noise", ops.PRESURE_OT_remove_noise, "noise_method",
                                                         "range_noise_base", "range_noise_per_metre")),
    _panel("PRESURE_PT_registration", "2  Register Halves", _stage("registration", ops.PRESURE_OT_register_halves)),
    _panel("PRESURE_PT_surfacing", "3  Remove Clutter", _stage("surfacing", ops.PRESURE_OT_remove_clutter,
                                                              "clutter_method", "radius")),
    _panel("PRESURE_PT_modelling", "4  Model Room", draw_model),
    _panel("PRESURE_PT_assessment", "5  Assess", draw_assessment),
    _panel("PRESURE_PT_room_data", "Room Data", draw_room_data, options=("DEFAULT_CLOSED",)),
    _panel("PRESURE_PT_display", "Point Display", draw_display, options=("DEFAULT_CLOSED",),
           poll=lambda context: points.display_modifier(context.active_object) is not None),
)
