"""Capture from Blender on real bpy: the Capture panel's settings, `presure.capture` and its job,
over the pty DeviceSimulator (room1, unpaced line, instant servo). The modal loop needs a window,
so the worker-thread path is tested as the operator runs it: the job on a Job thread, then the
finish step on the main thread; from a script the operator itself runs the sweep inline."""
import time

import numpy as np
import pytest
from blender_fixtures import addon, bpy, fresh_file  # noqa: F401  (fixtures)
from test_device_rig import FAST, header, open_descriptors

from presure_addon.blender import room as rooms
from presure_addon.blender import stages
from presure_addon.core.simulate.rooms import get_room
from presure_addon.device.errors import SweepFailed
from presure_addon.device.faults import Faults
from presure_addon.device.ranges import RoomRanges
from presure_addon.device.simulator import DeviceSimulator
from presure_addon.ui import capture, capture_job, jobs

pytestmark = pytest.mark.usefixtures("fresh_file")

PANEL_PROPERTIES = ("scanner_port", "baud", "servo_kind", "servo_port", "servo_channel", "pulse_min_us",
                    "pulse_max_us", "settle_s", "slew_deg_per_s", "pan_start", "pan_stop", "pan_step",
                    "second_half", "add_to_room", "output")


@pytest.fixture
def sim():
    with DeviceSimulator(RoomRanges(get_room("room1"), seed=0), pace=False, slew_deg_per_s=1e5) as simulator:
        yield simulator


def simulator_with(faults):
    return DeviceSimulator(RoomRanges(get_room("room1"), seed=0), faults, pace=False, slew_deg_per_s=1e5)


def set_capture(sim, output, step=10.0, settle_s=0.0, **changes):
    """The Capture panel's settings for the simulator: a coarse sweep, no servo waits."""
    settings = bpy.context.scene.presure_capture
    values = dict(scanner_port=sim.scanner_path, servo_port=sim.servo_path, output=str(output), pan_step=step,
                  settle_s=settle_s, slew_deg_per_s=1e5)
    for name, value in (values | changes).items():
        setattr(settings, name, value)
    return settings


def scene_state():
    return (set(bpy.data.objects.keys()), set(bpy.data.collections.keys()), set(bpy.data.meshes.keys()))


def run_job(work, cancel_at=None, cancel=None):
    """The job as the operator's modal loop runs it: on a worker thread, polled from this one."""
    job = jobs.Job(work).start()
    while not job.finished.wait(0.002):
        if cancel_at and cancel_at in job.message:
            cancel(job)
            cancel_at = None
    return job


def test_panel_operator_and_settings_are_registered():
    panel = bpy.types.PRESURE_PT_capture
    assert (panel.bl_parent_id, panel.bl_category, panel.bl_space_type, panel.bl_region_type) == (
        "PRESURE_PT_main", "PreSuRe", "VIEW_3D", "UI")
    assert "UNDO" in bpy.types.PRESURE_OT_capture.bl_options and bpy.ops.presure.capture.poll()
    settings = bpy.context.scene.presure_capture
    assert set(PANEL_PROPERTIES) <= set(settings.bl_rna.properties.keys())
    assert (settings.baud, settings.servo_kind, settings.servo_channel) == ("auto", "maestro", 0)
    assert (settings.pulse_min_us, settings.pulse_max_us, settings.pan_start, settings.pan_stop,
            settings.pan_step) == (1000, 2000, -90, 90, 1)
    assert [item.identifier for item in settings.bl_rna.properties["baud"].enum_items] == [
        "auto", "9600", "19200", "38400", "500000"]


def test_settings_become_the_sweep_settings(tmp_path):
    settings = bpy.context.scene.presure_capture
    settings.scanner_port, settings.servo_port = "/dev/ttyUSB0", "/dev/ttyACM0"
    settings.output = str(tmp_path / "o_a.txt")
    settings.servo_channel, settings.pulse_min_us, settings.pulse_max_us = 3, 2000, 1000
    settings.pan_start, settings.pan_stop, settings.pan_step, settings.baud = 45, -45, 5, "9600"
    sweep = settings.sweep_settings()
    assert (sweep.port, sweep.baud, sweep.servo.port, sweep.servo.channel) == ("/dev/ttyUSB0", 9600, "/dev/ttyACM0", 3)
    assert (sweep.servo.pulse.min_us, sweep.servo.pulse.max_us, str(sweep.pan)) == (2000, 1000, "45:-45:5")
    settings.baud = "auto"
    assert settings.sweep_settings().baud == 38400
    settings.second_half = True  # the other half: into the active room, a `_b` file
    assert settings.add_to_room and settings.output.endswith("o_b.txt") and settings.sweep_settings().second_half


def test_capture_imports_a_scan_object_into_a_new_room_and_undo_removes_it(sim, tmp_path):
    set_capture(sim, tmp_path / "office_a.txt")
    bpy.ops.ed.undo_push(message="before capture")
    bpy.ops.presure.capture("EXEC_DEFAULT", True)  # a script: the sweep runs inline; True: push an undo step
    assert open_descriptors(sim.scanner_path, sim.servo_path) == 0
    count = int(header(tmp_path / "office_a.txt")["points"])
    assert count == len(np.loadtxt(tmp_path / "office_a.txt", comments="#")) > 1000
    assert not (tmp_path / "office_a.partial.txt").exists()
    room = bpy.context.scene.presure.room
    assert rooms.is_room(room) and room.name == "office"
    (scan,) = stages.scans_of(room)
    assert scan.name == "office scan A" and scan["path"] == str(tmp_path / "office_a.txt") and scan["unit"] == "m"
    assert len(scan.data.vertices) == count and scan.name in rooms.collection_of(room).objects
    bpy.ops.ed.undo()
    assert "office" not in bpy.data.objects and "office scan A" not in bpy.data.objects
    bpy.ops.ed.redo()
    assert len(bpy.data.objects["office scan A"].data.vertices) == count


def test_second_half_job_and_finish_add_scan_b_to_the_active_room(sim, tmp_path):
    set_capture(sim, tmp_path / "office_a.txt")
    bpy.ops.presure.capture()
    settings = set_capture(sim, tmp_path / "office_a.txt", second_half=True)  # -> office_b.txt, active room
    work = capture_job.capture(settings.sweep_settings(timing=FAST))
    room = capture.capture_room(bpy.context, settings)
    job = run_job(work)
    assert job.error is None and job.fraction == pytest.approx(capture_job.SWEEP_SHARE)
    assert open_descriptors(sim.scanner_path, sim.servo_path) == 0
    message = capture.add_capture(bpy.context, job.result, room.name)
    assert message.startswith(f"Captured {job.result.result.points:,} points on {sim.scanner_path} into office")
    assert [o["presure_scan"] for o in stages.scans_of(room)] == ["A", "B"]
    assert len(stages.scans_of(room)[1].data.vertices) == job.result.result.points
    assert header(tmp_path / "office_b.txt")["second_half"] == "true"
    with pytest.raises(RuntimeError, match="already has both halves"):  # refused before opening any port
        bpy.ops.presure.capture()


@pytest.mark.parametrize("how", ["esc", "job"])
def test_cancel_keeps_the_partial_file_and_leaves_the_scene_unchanged(sim, tmp_path, how):
    settings = set_capture(sim, tmp_path / "office_a.txt", step=2.0, settle_s=0.01)
    before = scene_state()
    work = capture_job.capture(settings.sweep_settings(timing=FAST))
    # "esc": the operator's own Esc handling sets work.cancel; "job": the Job's cancel flag (as _JobOperator)
    stop = (lambda job: work.cancel.set()) if how == "esc" else (lambda job: setattr(job, "cancelled", True))
    job = run_job(work, cancel_at="fan 5 of 91", cancel=stop)
    assert isinstance(job.error, capture_job.CaptureCancelled)
    message = str(job.error)  # what the operator reports, as a warning
    assert "\n" not in message and message.startswith(f"{sim.scanner_path}: capture cancelled after ")
    partial = tmp_path / "office_a.partial.txt"
    assert f"partial scan kept in {partial}" in message
    assert header(partial)["PARTIAL"].startswith("cancelled after ")
    assert "# PARTIAL: cancelled after" in partial.read_text()
    assert 5 <= job.error.result.fans < 91 and not (tmp_path / "office_a.txt").exists()
    assert open_descriptors(sim.scanner_path, sim.servo_path) == 0
    assert scene_state() == before


def test_a_scanner_that_stops_answering_is_one_line_naming_the_port(tmp_path):
    with simulator_with(Faults.parse("silent-after=4")) as sim:
        set_capture(sim, tmp_path / "office_a.txt")
        before = scene_state()
        started = time.monotonic()
        with pytest.raises(RuntimeError) as caught:  # the operator's ERROR report, as a script sees it
            bpy.ops.presure.capture()
        ports = (sim.scanner_path, sim.servo_path)
    assert time.monotonic() - started < 10
    message = str(caught.value).strip()
    assert "\n" not in message and f"{sim.scanner_path}: no valid reply" in message
    assert "partial scan (4 of 19 fans) kept in" in message
    assert header(tmp_path / "office_a.partial.txt")["PARTIAL"].startswith(f"{sim.scanner_path}: no valid reply")
    assert open_descriptors(*ports) == 0 and scene_state() == before


def test_silent_scanner_through_the_job(tmp_path):
    with simulator_with(Faults.parse("silent-after=2")) as sim:
        settings = set_capture(sim, tmp_path / "office_a.txt")
        job = run_job(capture_job.capture(settings.sweep_settings(timing=FAST)))
        ports = (sim.scanner_path, sim.servo_path)
    assert isinstance(job.error, SweepFailed) and job.error.port == sim.scanner_path
    assert job.error.partial_path == tmp_path / "office_a.partial.txt" and job.error.partial_path.exists()
    assert open_descriptors(*ports) == 0


def test_bad_settings_fail_before_any_port_is_opened(tmp_path):
    settings = bpy.context.scene.presure_capture
    before = scene_state()
    with pytest.raises(RuntimeError, match="Save the .blend file first"):  # '//' without a saved file
        bpy.ops.presure.capture()
    settings.output = str(tmp_path / "office_a.txt")
    with pytest.raises(RuntimeError, match="No scanner port chosen"):
        bpy.ops.presure.capture()
    settings.scanner_port, settings.servo_port = "/dev/nonexistent-pls", "/dev/nonexistent-maestro"
    settings.pan_start, settings.pan_stop, settings.pan_step = 10, 10, 0.01
    settings.pulse_min_us = settings.pulse_max_us = 1500
    with pytest.raises(RuntimeError, match="pulses at -90 and \\+90 deg must differ"):
        bpy.ops.presure.capture()
    settings.pulse_min_us = 1000
    with pytest.raises(RuntimeError, match="^Error: /dev/nonexistent-pls: cannot open serial port"):
        bpy.ops.presure.capture()
    settings.output = str(tmp_path / "no such folder" / "office_a.txt")
    with pytest.raises(RuntimeError, match="no such folder.*cannot write the scan here"):  # before the devices
        bpy.ops.presure.capture()
    settings.add_to_room = True
    with pytest.raises(RuntimeError, match="No active room"):
        bpy.ops.presure.capture()
    assert scene_state() == before and not list(tmp_path.iterdir())
