"""Operators: scan import, one per stage plus Run all, and the model's view tools.

Long operators follow one pattern (`_JobOperator`): `prepare` reads Blender data
and returns the bpy-free work (ui/jobs.py), `finish` writes its result. From the
UI (invoke, file browser, drag and drop) the work runs on a worker thread while
a timer-driven modal loop shows progress, so Blender never blocks for more than
the reading and writing of Blender data; from scripts and the redo panel it runs
inline. Core errors become operator reports; nothing in Blender changes before
the work succeeded.
"""
import os
import traceback

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..blender import figures, measure, rollback, scene_model, stages
from ..blender import room as rooms
from ..convert import room_name
from ..core.errors import PresureError
from . import jobs
from .props import active_room

SCAN_GLOB = "*.txt;*.asc;*.xyz;*.pts;*.csv;*.ply;*.pcd;*.e57;*.las;*.laz"
ASCII_GLOB = "*.txt;*.asc;*.xyz;*.pts;*.csv"
CLOUD_GLOB = "*.ply;*.pcd"
SCANNER_GLOB = "*.e57;*.las;*.laz"


class _JobOperator:
    bl_options = {"REGISTER", "UNDO"}

    run_in_background: BoolProperty(options={"HIDDEN", "SKIP_SAVE"})

    def prepare(self, context):
        """Main thread: read what the work needs from Blender; returns work(progress)."""
        raise NotImplementedError

    def finish(self, context, result):
        """Main thread: turn the work's result into Blender data; returns the status-bar message."""
        raise NotImplementedError

    def invoke(self, context, event):
        self.run_in_background = True
        return self.execute(context)

    def execute(self, context):
        try:
            work = self.prepare(context)
        except Exception as err:
            return self._fail(err)
        if self.run_in_background and not self.is_repeat() and not bpy.app.background:
            return self._start(context, work)
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            result = work(lambda fraction, message="": wm.progress_update(int(fraction * 100)))
        except Exception as err:
            return self._fail(err)
        finally:
            wm.progress_end()
        return self._finish(context, result)

    def _start(self, context, work):
        # Reached from invoke, or from execute after the file browser / drop popup: Blender keeps an
        # operator alive that returns RUNNING_MODAL with a modal handler from execute too.
        self._job = jobs.Job(work).start()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, 100)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.cancelled = True
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        wm = context.window_manager
        wm.progress_update(int(self._job.fraction * 100))
        context.workspace.status_text_set(f"PreSuRe: {self._job.message} ({self._job.fraction:.0%}), Esc to cancel")
        if not self._job.finished.is_set():
            return {"RUNNING_MODAL"}
        self._stop(context)
        if self._job.error is not None:
            return self._fail(self._job.error)
        return self._finish(context, self._job.result)

    def cancel(self, context):
        """Blender ends the modal run (e.g. a file is opened): drop the job's result."""
        self._job.cancelled = True
        self._stop(context)

    def _stop(self, context):
        context.window_manager.event_timer_remove(self._timer)
        context.window_manager.progress_end()
        context.workspace.status_text_set(None)

    def _finish(self, context, result):
        try:
            with rollback.new_data_removed_on_error():
                message = self.finish(context, result)
        except Exception as err:
            return self._fail(err)
        self.report({"INFO"}, message)
        return {"FINISHED"}

    def _fail(self, err):
        return report_failure(self, err)


def report_failure(operator, err):
    """One report line for what stopped `operator`; returns {"CANCELLED"}."""
    if isinstance(err, jobs.Cancelled):
        operator.report({"WARNING"}, "Cancelled")
    elif isinstance(err, (PresureError, OSError)):
        operator.report({"ERROR"}, str(err))
    else:  # a bug: report it in one line, keep the trace in the console for the bug report
        traceback.print_exception(err)
        operator.report({"ERROR"}, f"Unexpected {type(err).__name__}: {err}")
    return {"CANCELLED"}


class PRESURE_OT_import_scan(_JobOperator, bpy.types.Operator, ImportHelper):
    """Import a laser scan (SICK ASCII, PLY, PCD, E57, LAS, LAZ) as a point object in a new room"""

    bl_idname = "presure.import_scan"
    bl_label = "Import Scan"

    filter_glob: StringProperty(default=SCAN_GLOB, options={"HIDDEN"})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})
    units: EnumProperty(name="Units", items=[
        ("auto", "Automatic", "Guess from the size of the room"),
        ("m", "Metres", ""), ("cm", "Centimetres", ""), ("mm", "Millimetres", "")])
    axes: StringProperty(name="Axes", description='Axis mapping applied after units, e.g. "x,z,-y"; empty = as is')
    second_half: StringProperty(name="Second Half", subtype="FILE_PATH",
                                description="Scan of the other half of the room (scan B), optional")
    add_to_room: BoolProperty(name="Add to Active Room",
                              description="Import as scan B of the active room instead of starting a new room")

    def invoke(self, context, event):
        self.run_in_background = True
        if self.filepath or self.files:  # dropped on the viewport: only ask for the options
            return self.invoke_popup(context)
        return ImportHelper.invoke(self, context, event)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        for name in ("units", "axes", "second_half", "add_to_room"):
            layout.prop(self, name)

    def paths(self):
        chosen = [os.path.join(self.directory, f.name) for f in self.files if f.name] or [self.filepath]
        return [p for p in chosen + [bpy.path.abspath(self.second_half)] if p and p != "//"]

    def prepare(self, context):
        paths = self.paths()
        room = active_room(context) if self.add_to_room else None
        if self.add_to_room and room is None:
            raise PresureError("No active room to add the scan to")
        if not paths:
            raise PresureError("No scan file chosen")
        if len(stages.scans_of(room) if room else []) + len(paths) > 2:
            raise PresureError("A room has at most two scans: the two halves A and B")
        self._room_name = room.name if room else None  # a name: objects may not outlive a modal run
        return jobs.read_scans(paths, self.units, self.axes.strip())

    def finish(self, context, scans):
        room = bpy.data.objects.get(self._room_name) if self._room_name else None
        if room is None:
            room = rooms.new_room(room_name(scans[0].path), context.scene.collection)
        made = stages.add_scans(room, scans)
        context.scene.presure.room = room
        count = sum(len(s.points) for s in scans)
        return f"Imported {count:,} points into {room.name} ({', '.join(o.name for o in made)})"


class _StageOperator(_JobOperator):
    runs = ()  # the stages this operator runs, in order

    replace_edits: BoolProperty(name="Replace Edits", options={"SKIP_SAVE"},
                                description="Fit a new model even though the room's model has been edited")

    @classmethod
    def poll(cls, context):
        room = active_room(context)
        return room is not None and bool(stages.scans_of(room))

    def invoke(self, context, event):
        self.run_in_background = True
        if self._discards_edits(context):
            self.replace_edits = True  # what the confirmation runs with
            return context.window_manager.invoke_confirm(
                self, event, title="Replace the edited model?", confirm_text="Replace",
                message="Model Room fits a new model, and the edits to this one are lost")
        return self.execute(context)

    def _discards_edits(self, context):
        room = active_room(context)
        return "modelling" in self.runs and not self.replace_edits and room is not None \
            and scene_model.is_edited(room)

    def prepare(self, context):
        room = active_room(context)
        if self._discards_edits(context):
            raise PresureError(f"{room.name}: the model has been edited; Model Room would replace the edits "
                               "(undo them, or run it with Replace Edits)")
        scans = [stages.scan_of(obj) for obj in stages.scans_of(room)]
        settings = context.scene.presure
        self._room_name = room.name
        return jobs.run_stages(scans, settings.pipeline_params(), self.runs, room.name)

    def finish(self, context, outputs):
        room = bpy.data.objects[self._room_name]
        for output in outputs:
            stages.add_stage(room, output)
            for message in output.warnings:  # what may be wrong, each in the Info log as the CLI prints it
                self.report({"WARNING"}, message)
        return " | ".join(figures.summary(output.stage, output.figures) for output in outputs)


class PRESURE_OT_remove_noise(_StageOperator, bpy.types.Operator):
    """Remove noise: mark stray returns; the result is a new point object with noise in red"""

    bl_idname, bl_label, runs = "presure.remove_noise", "Remove Noise", ("noise",)


class PRESURE_OT_register_halves(_StageOperator, bpy.types.Operator):
    """Register halves: bring scan B into scan A's frame; the result is a point object coloured by scan"""

    bl_idname, bl_label, runs = "presure.register_halves", "Register Halves", ("registration",)


class PRESURE_OT_remove_clutter(_StageOperator, bpy.types.Operator):
    """Remove clutter: keep the room's structure; the result is a point object coloured by label"""

    bl_idname, bl_label, runs = "presure.remove_clutter", "Remove Clutter", ("surfacing",)


class PRESURE_OT_model_room(_StageOperator, bpy.types.Operator):
    """Model room: floor, ceilings, walls and columns linked at shared corners"""

    bl_idname, bl_label, runs = "presure.model_room", "Model Room", ("modelling",)


class PRESURE_OT_assess(_StageOperator, bpy.types.Operator):
    """Assess the model: accuracy against the as-built dimensions and the scan"""

    bl_idname, bl_label, runs = "presure.assess", "Assess", ("assessment",)


class PRESURE_OT_run_all(_StageOperator, bpy.types.Operator):
    """Run every stage in order, keeping each stage's result"""

    bl_idname, bl_label, runs = "presure.run_all", "Run All", figures.STAGES


class RoomOperator:
    """An undoable operator on the active room's model: there is one when the room has corners."""
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        room = active_room(context)
        return room is not None and bool(rooms.parts(room, "presure_corner"))


class PRESURE_OT_toggle_dimensions(RoomOperator, bpy.types.Operator):
    """Show or hide the wall lengths and the room height in the viewport"""

    bl_idname, bl_label = "presure.toggle_dimensions", "Dimensions"

    def execute(self, context):
        room = active_room(context)
        shown = not measure.dimensions_shown(room)
        measure.show_dimensions(room, shown)
        dims = measure.update_properties(room, context.evaluated_depsgraph_get())
        self.report({"INFO"}, f"Height {dims['height']:.2f} m, floor area {dims['floor_area']:.2f} m²")
        return {"FINISHED"}


class PRESURE_OT_toggle_ceilings(RoomOperator, bpy.types.Operator):
    """Hide or show the ceilings for a cutaway view into the room"""

    bl_idname, bl_label = "presure.toggle_ceilings", "Cutaway"

    def execute(self, context):
        room = active_room(context)
        measure.set_ceilings_hidden(room, not measure.ceilings_hidden(room))
        return {"FINISHED"}


CLASSES = (PRESURE_OT_import_scan, PRESURE_OT_remove_noise, PRESURE_OT_register_halves, PRESURE_OT_remove_clutter,
           PRESURE_OT_model_room, PRESURE_OT_assess, PRESURE_OT_run_all, PRESURE_OT_toggle_dimensions,
           PRESURE_OT_toggle_ceilings)
