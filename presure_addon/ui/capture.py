"""Capture from Blender: the scene's capture settings, the `presure.capture` operator, the Capture panel.

The operator is a `_JobOperator` (ui/ops.py): `prepare` reads the settings on the main thread,
the sweep runs on a worker thread (ui/capture_job.py) while the modal loop shows its progress,
and `finish` imports the scan as a point object into the active room or a new one, through the
same code as File > Import. Esc stops the sweep before its next step. A cancelled or failed
sweep reports one line naming the port, keeps its partial files and leaves the scene as it was.
"""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from ..blender import room as rooms
from ..blender import stages
from ..convert import room_name
from ..core.errors import PresureError
from ..device.servo import SERVO_KINDS
from . import capture_job
from .ops import _JobOperator
from .panel import _panel
from .props import active_room

# Blender 4.5+ warns about a "//" default unless the property says it supports blend-relative paths;
# older versions have no such option (the RNA flag exists exactly when the option does).
BLEND_RELATIVE = ({"PATH_SUPPORTS_BLEND_RELATIVE"}
                  if "is_path_supports_blend_relative" in bpy.types.Property.bl_rna.properties else set())
SERVO_NAMES = {"maestro": ("Pololu Maestro", "Pololu Maestro over its USB command port (compact protocol)")}


def _second_half_changed(self, context):
    """Turning the second half on: it belongs to the room of the first, in a `_b` file."""
    if not self.second_half:
        return
    self.add_to_room = True
    head, sep, tail = self.output.rpartition("_a.")
    if sep and "/" not in tail and "\\" not in tail:
        self.output = f"{head}_b.{tail}"


class PRESURE_PG_capture(bpy.types.PropertyGroup):
    scanner_port: StringProperty(name="Scanner Port", description="The PLS's serial port, e.g. /dev/ttyUSB0 or COM3")
    baud: EnumProperty(name="Baud", description="Session rate after finding the scanner", items=[
        (capture_job.AUTO_BAUD, "Automatic", "Find the scanner's rate, then switch to 38400 baud")] + [
        (rate, rate, "500 kBd needs RS-422 and an FTDI adapter" if rate == "500000" else "")
        for rate in capture_job.BAUD_CHOICES[1:]])
    servo_kind: EnumProperty(name="Servo", description="The servo controller", items=[
        (kind, *SERVO_NAMES.get(kind, (kind.capitalize(), ""))) for kind in SERVO_KINDS])
    servo_port: StringProperty(name="Servo Port", description="The controller's command port, e.g. /dev/ttyACM0")
    servo_channel: IntProperty(name="Channel", default=0, min=0, max=23, description="The servo's Maestro channel")
    pulse_min_us: FloatProperty(name="Pulse at -90°", default=1000.0, min=400.0, max=2600.0,
                                description="Servo pulse width in microseconds at -90° (swap the two to reverse)")
    pulse_max_us: FloatProperty(name="Pulse at +90°", default=2000.0, min=400.0, max=2600.0,
                                description="Servo pulse width in microseconds at +90°")
    settle_s: FloatProperty(name="Settle", default=0.3, min=0.0, soft_max=2.0, subtype="TIME_ABSOLUTE",
                            unit="TIME_ABSOLUTE", description="Wait after each move's travel, in seconds")
    slew_deg_per_s: FloatProperty(name="Slew (°/s)", default=60.0, min=1.0,
                                  description="Servo speed assumed for the travel time")
    pan_start: FloatProperty(name="Start (°)", default=-90.0, min=-90.0, max=90.0, description="First servo angle")
    pan_stop: FloatProperty(name="Stop (°)", default=90.0, min=-90.0, max=90.0,
                            description="Last servo angle (included)")
    pan_step: FloatProperty(name="Step (°)", default=1.0, min=0.01, max=180.0, description="Servo step")
    second_half: BoolProperty(name="Second Half", update=_second_half_changed,
                              description="The platform was turned by about 180° by hand since the first half")
    add_to_room: BoolProperty(name="Add to Active Room",
                              description="Import the sweep as scan B of the active room instead of a new room")
    output: StringProperty(name="Output", subtype="FILE_PATH", default="//capture_a.txt", options=BLEND_RELATIVE,
                           description="The scan file to write; the raw polar log goes beside it (.polar)")

    @classmethod
    def register(cls):  # called by register_class: the addon needs no separate hook
        bpy.types.Scene.presure_capture = PointerProperty(type=cls)

    @classmethod
    def unregister(cls):
        del bpy.types.Scene.presure_capture

    def sweep_settings(self, timing=None):
        """The device layer's SweepSettings (PresureError for a value that cannot work)."""
        output = self.output.strip()
        if output.startswith("//") and not bpy.data.filepath:
            raise PresureError("Save the .blend file first or choose an absolute output path "
                               "('//' means the .blend file's folder)")
        return capture_job.sweep_settings(
            port=self.scanner_port, servo_port=self.servo_port, output=bpy.path.abspath(output) if output else "",
            baud=self.baud, servo_kind=self.servo_kind, servo_channel=self.servo_channel,
            pulse_min_us=self.pulse_min_us, pulse_max_us=self.pulse_max_us, settle_s=self.settle_s,
            slew_deg_per_s=self.slew_deg_per_s, pan_start=self.pan_start, pan_stop=self.pan_stop,
            pan_step=self.pan_step, second_half=self.second_half, timing=timing)


def capture_room(context, settings):
    """The room a capture goes into: the active one (Add to Active Room) or None for a new room."""
    if not settings.add_to_room:
        return None
    room = active_room(context)
    if room is None:
        raise PresureError("No active room to add the scan to (turn off Add to Active Room for a new room)")
    if len(stages.scans_of(room)) >= 2:
        raise PresureError(f"{room.name} already has both halves A and B")
    return room


def add_capture(context, captured, room_name_=None):
    """Main thread: the captured scan as a point object in room `room_name_` or a new room -> message."""
    room = bpy.data.objects.get(room_name_) if room_name_ else None
    if room is None:
        room = rooms.new_room(room_name(captured.scan.path), context.scene.collection)
    made = stages.add_scans(room, [captured.scan])
    context.scene.presure.room = room
    return (f"Captured {len(captured.scan.points):,} points on {captured.port} into {room.name} "
            f"({made[0].name}, {captured.result.scan_path})")


class PRESURE_OT_capture(_JobOperator, bpy.types.Operator):
    """Sweep the SICK PLS on its servo and import the scan into the active room or a new room (Esc cancels)"""

    bl_idname = "presure.capture"
    bl_label = "Capture Sweep"

    running = False  # one capture at a time: both ports are held while it runs

    @classmethod
    def poll(cls, context):
        return not cls.running and getattr(context.scene, "presure_capture", None) is not None

    def prepare(self, context):
        settings = context.scene.presure_capture
        room = capture_room(context, settings)  # before any port is opened
        work = capture_job.capture(settings.sweep_settings())
        self._room_name = room.name if room else None  # a name: objects may not outlive a modal run
        self._cancel = work.cancel
        return work

    def finish(self, context, captured):
        return add_capture(context, captured, self._room_name)

    def _start(self, context, work):
        type(self).running = True
        return super()._start(context, work)

    def modal(self, context, event):
        if event.type == "ESC":
            self._cancel.set()  # checked by the sweep itself, before the next step
        return super().modal(context, event)

    def cancel(self, context):
        self._cancel.set()
        super().cancel(context)

    def _stop(self, context):
        type(self).running = False
        super()._stop(context)

    def _fail(self, err):
        if isinstance(err, capture_job.CaptureCancelled):
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        return super()._fail(err)


def draw_capture(layout, context):
    settings = context.scene.presure_capture
    layout.use_property_split = True
    layout.use_property_decorate = False
    column = layout.column(heading="Scanner")
    column.prop(settings, "scanner_port")
    column.prop(settings, "baud")
    column = layout.column(heading="Servo")
    column.prop(settings, "servo_kind")
    column.prop(settings, "servo_port")
    column.prop(settings, "servo_channel")
    pulses = column.column(align=True)
    pulses.prop(settings, "pulse_min_us")
    pulses.prop(settings, "pulse_max_us")
    timing = column.column(align=True)
    timing.prop(settings, "settle_s")
    timing.prop(settings, "slew_deg_per_s")
    column = layout.column(heading="Sweep", align=True)
    column.prop(settings, "pan_start")
    column.prop(settings, "pan_stop")
    column.prop(settings, "pan_step")
    layout.prop(settings, "second_half")
    layout.prop(settings, "add_to_room")
    layout.prop(settings, "output")
    if PRESURE_OT_capture.running:
        layout.label(text="Capturing… (Esc to cancel)", icon="REC")
    else:
        layout.operator(PRESURE_OT_capture.bl_idname, icon="REC")


PRESURE_PT_capture = _panel("PRESURE_PT_capture", "Capture", draw_capture)
PRESURE_PT_capture.bl_order = -1  # first of the sub-panels: capturing comes before the stages

CLASSES = (PRESURE_PG_capture, PRESURE_OT_capture, PRESURE_PT_capture)

