"""Editing operators on the active room's model: split a wall, merge two walls, type a wall's length
or thickness, and repair a model whose controls were deleted or copied.

Each reads the model as it stands in the scene (moved corners and heights included), makes the edit
in the core (core/editing.py) and rebuilds the linked model from the result, so every corner stays
shared by its walls, the floor and the ceilings, and corners and walls are renumbered in order
around the room. `wall` is a wall object's ``presure_wall`` index, `corner` a corner's
``presure_corner`` index, so scripts can call them too.
"""
import bpy
from bpy.props import FloatProperty, IntProperty

from ..blender import scene_model
from ..blender import room as rooms
from ..core import editing
from ..core.model import WALL_THICKNESS
from .ops import RoomOperator, report_failure
from .props import active_room


class _EditOperator(RoomOperator):
    def execute(self, context):
        room = active_room(context)
        try:
            model = scene_model.scene_model(room, context.evaluated_depsgraph_get())
            scene_model.rebuild(room, self.edit(model))
        except Exception as err:  # the operator's boundary: a report, never a traceback in the UI
            return report_failure(self, err)
        self.report({"INFO"}, self.done(room))
        return {"FINISHED"}


class PRESURE_OT_insert_corner(_EditOperator, bpy.types.Operator):
    """Split a wall with a new corner; the floor, the ceilings and both new walls follow it"""

    bl_idname, bl_label = "presure.insert_corner", "Insert Corner"
    wall: IntProperty(name="Wall", min=0, description="Index of the wall to split (presure_wall)")
    fraction: FloatProperty(name="Fraction", default=0.5, min=0.0, max=1.0, subtype="FACTOR",
                            description="Where along the wall, from its first corner")

    def edit(self, model):
        return editing.insert_corner(model, self.wall, self.fraction)

    def done(self, room):
        return f"Wall {self.wall} split at {self.fraction:.0%}: {len(rooms.parts(room, 'presure_corner'))} corners"


class PRESURE_OT_remove_corner(_EditOperator, bpy.types.Operator):
    """Remove a corner: the two walls that meet there become one"""

    bl_idname, bl_label = "presure.remove_corner", "Remove Corner"
    corner: IntProperty(name="Corner", min=0, description="Index of the corner to remove (presure_corner)")

    def edit(self, model):
        return editing.remove_corner(model, self.corner)

    def done(self, room):
        return f"Corner {self.corner} removed: {len(rooms.parts(room, 'presure_corner'))} corners"


class PRESURE_OT_set_wall_length(_EditOperator, bpy.types.Operator):
    """Type a wall's length: its far corner moves along it and every angle is kept"""

    bl_idname, bl_label = "presure.set_wall_length", "Set Wall Length"
    wall: IntProperty(name="Wall", min=0, description="Index of the wall (presure_wall)")
    length: FloatProperty(name="Length", default=1.0, min=0.01, subtype="DISTANCE", unit="LENGTH")

    def invoke(self, context, event):
        wall = rooms.wall_object(active_room(context), self.wall)
        if wall is not None:
            self.length = float(wall.get("length", self.length))
        return context.window_manager.invoke_props_dialog(self)

    def edit(self, model):
        return editing.set_wall_length(model, self.wall, self.length)

    def done(self, room):
        return f"Wall {self.wall} is {self.length:.3f} m long"


class PRESURE_OT_set_wall_thickness(bpy.types.Operator):
    """Set a wall's thickness, built outward of its scanned face (a scan from inside cannot see it)"""

    bl_idname, bl_label = "presure.set_wall_thickness", "Set Wall Thickness"
    bl_options = {"REGISTER", "UNDO"}
    wall: IntProperty(name="Wall", min=0, description="Index of the wall (presure_wall)")
    thickness: FloatProperty(name="Thickness", default=WALL_THICKNESS, min=0.001, soft_max=1.0,
                             subtype="DISTANCE", unit="LENGTH")

    @classmethod
    def poll(cls, context):
        room = active_room(context)
        return room is not None and bool(rooms.parts(room, "presure_wall"))

    def execute(self, context):
        room = active_room(context)
        wall = rooms.wall_object(room, self.wall)
        if wall is None:
            self.report({"ERROR"}, f"{room.name}: wall {self.wall} does not exist")
            return {"CANCELLED"}
        wall["thickness"] = float(self.thickness)
        wall.update_tag()  # a custom property does not tag the depsgraph itself
        self.report({"INFO"}, f"{wall.name} is {self.thickness:.3f} m thick")
        return {"FINISHED"}


class PRESURE_OT_repair_model(bpy.types.Operator):
    """Rebuild the model's links from the surviving corners after a corner or wall was deleted or copied"""

    bl_idname, bl_label = "presure.repair_model", "Repair Model"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        room = active_room(context)
        return room is not None and bool(scene_model.problems(room))

    def execute(self, context):
        room = active_room(context)
        faults = scene_model.problems(room)
        try:
            model = scene_model.repair(room, context.evaluated_depsgraph_get())
        except Exception as err:
            return report_failure(self, err)
        self.report({"INFO"}, f"Repaired ({'; '.join(faults)}): {len(model.footprint)} corners, "
                              f"{len(model.walls)} walls")
        return {"FINISHED"}


CLASSES = (PRESURE_OT_insert_corner, PRESURE_OT_remove_corner, PRESURE_OT_set_wall_length,
           PRESURE_OT_set_wall_thickness, PRESURE_OT_repair_model)
