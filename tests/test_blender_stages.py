"""Stage operators on real bpy: each stage's result, figures, non-destructive results, undo, errors, jobs."""
import numpy as np
import pytest
from blender_fixtures import addon, bpy, fresh_file, sample_scans  # noqa: F401  (fixtures)

from presure_addon.blender import points, stages
from presure_addon.blender import room as rooms
from presure_addon.core.model import NOISE
from presure_addon.ui import jobs

pytestmark = pytest.mark.usefixtures("fresh_file")


def import_room(paths):
    bpy.ops.presure.import_scan(filepath=str(paths[0]), second_half=str(paths[1]) if len(paths) > 1 else "")
    return bpy.context.scene.presure.room


def stage_objects(room):
    return {o["presure_stage"]: o for o in rooms.parts(room, "presure_stage")}


def test_each_stage_in_order_adds_its_own_result(sample_scans, capfd):
    room = import_room(sample_scans["room1"])
    bpy.ops.presure.remove_noise()
    noise = stage_objects(room)["noise"]
    labels = points.read_attribute(noise, "label")
    assert len(labels) == len(room.users_collection[0].objects[f"{room.name} scan A"].data.vertices)
    assert 0 < np.count_nonzero(labels == NOISE) < len(labels) / 5
    assert stages.stored_figures(room, "noise")["noise_percent"] > 0
    assert "Noise:" in capfd.readouterr().out  # the operator's INFO report

    bpy.ops.presure.register_halves()  # one scan: figures only, no new object
    assert set(stage_objects(room)) == {"noise"} and "one scan" in capfd.readouterr().out

    bpy.ops.presure.remove_clutter()
    clutter = stages.stored_figures(room, "surfacing")
    assert 0 < clutter["clutter_percent_points"] < 100 and "surfacing" in stage_objects(room)

    bpy.ops.presure.model_room()
    assert set(stage_objects(room)) == {"noise", "surfacing", "modelling"}  # earlier results kept
    labels = {o["presure_label"] for o in rooms.parts(room, "presure_label")}
    assert labels == {"floor", "ceiling", "wall", "door", "window"}  # room1's door and windows (its truth)
    assert room["height"] == pytest.approx(stages.stored_figures(room, "modelling")["height"])

    settings = bpy.context.scene.presure
    settings.use_asbuilt = True
    settings.asbuilt_length, settings.asbuilt_width, settings.asbuilt_height = 4.0, 3.0, 2.6
    bpy.ops.presure.assess()
    assert 50 < stages.stored_figures(room, "assessment")["accuracy_percent"] <= 100
    assert "accuracy" in capfd.readouterr().out


def test_the_scanners_range_noise_is_a_panel_setting(sample_scans):
    room = import_room(sample_scans["room1"])
    settings = bpy.context.scene.presure
    clean = []
    for base, per_metre in ((0.005, 0.0015), (0.02, 0.006)):
        settings.range_noise_base, settings.range_noise_per_metre = base, per_metre
        bpy.ops.presure.remove_noise()
        clean.append(stages.stored_figures(room, "noise")["clean"])
    assert clean[1] > clean[0]  # a noisier scanner: more returns within its noise of their surface


def test_run_all_on_two_halves(sample_scans):
    room = import_room(sample_scans["room4"])
    assert bpy.ops.presure.run_all() == {"FINISHED"}
    assert set(stage_objects(room)) == {"noise", "registration", "surfacing", "modelling"}
    registered = stage_objects(room)["registration"]
    assert set(points.read_attribute(registered, "source")) == {0, 1}
    assert abs(stages.stored_figures(room, "registration")["rotation_deg"]) > 0
    assert len([o for o in rooms.parts(room, "presure_label") if o["presure_label"] == "ceiling"]) == 2
    assert "height_2" in room


def test_run_all_reports_the_warnings_and_keeps_them_for_the_panel(sample_scans, capfd):
    room = import_room(sample_scans["room4"])
    capfd.readouterr()
    assert bpy.ops.presure.run_all() == {"FINISHED"}
    out = capfd.readouterr().out
    warnings = stages.stored_warnings(room)
    # room4's halves share two parallel walls only: the shift along them is not fixed by anything they share
    assert any(w.startswith("the second half's shift along the bearing") for w in warnings)
    assert all(w in out for w in warnings)  # each one a WARNING report of the operator
    bpy.ops.presure.remove_noise()  # a stage before the assessment: the last assessment's warnings stay
    assert stages.stored_warnings(room) == warnings


def test_model_room_drops_the_last_assessment_s_warnings_and_the_next_assessment_stores_them(sample_scans):
    room = import_room(sample_scans["room4"])
    assert bpy.ops.presure.run_all() == {"FINISHED"}
    warnings = stages.stored_warnings(room)
    assert any(w.startswith("the second half's shift along the bearing") for w in warnings)  # as above
    assert bpy.ops.presure.model_room() == {"FINISHED"}
    # A new model: the warnings were of the old one (its walls, its footprint), so none are shown.
    assert stages.stored_warnings(room) == [] and "presure_warnings" not in room
    assert bpy.ops.presure.assess() == {"FINISHED"}
    assert stages.stored_warnings(room) == warnings  # the same scans and model: the same warnings again


def test_rerunning_a_stage_replaces_only_its_result(sample_scans):
    room = import_room(sample_scans["room1"])
    bpy.ops.presure.remove_clutter()
    first = stage_objects(room)["surfacing"].name
    bpy.context.scene.presure.noise_method = "histogram"
    bpy.ops.presure.remove_noise()
    assert stage_objects(room)["surfacing"].name == first
    assert stages.stored_figures(room, "noise")["method"] == "histogram"
    assert len(stage_objects(room)) == 2


def test_stage_operator_is_undoable(sample_scans):
    room_name = import_room(sample_scans["room1"]).name
    bpy.ops.ed.undo_push(message="imported")
    bpy.ops.presure.model_room("EXEC_DEFAULT", True)  # True: push an undo step, as the UI does
    assert "Floor" in bpy.data.objects
    bpy.ops.ed.undo()
    assert "Floor" not in bpy.data.objects and "presure_figures" not in bpy.data.objects[room_name]
    bpy.ops.ed.redo()
    assert "Floor" in bpy.data.objects
    assert all("UNDO" in op.bl_options for op in (bpy.types.PRESURE_OT_remove_noise, bpy.types.PRESURE_OT_run_all))


def test_a_failing_stage_is_a_report_and_leaves_the_scene_as_it_was(tmp_path):
    flat = np.random.default_rng(0).uniform((-2, -2, -1), (2, 2, -1), (300, 3))  # a floor and nothing else
    path = tmp_path / "floor_only.txt"
    np.savetxt(path, flat)
    bpy.ops.presure.import_scan(filepath=str(path), units="m")
    before = sorted(bpy.data.objects.keys()), sorted(bpy.data.meshes.keys())
    with pytest.raises(RuntimeError) as err:
        bpy.ops.presure.model_room()
    message = str(err.value)
    assert "Traceback" not in message and "Unexpected" not in message and len(message.splitlines()) == 1
    assert (sorted(bpy.data.objects.keys()), sorted(bpy.data.meshes.keys())) == before
    assert "presure_figures" not in bpy.context.scene.presure.room


def test_the_background_job_behind_the_operators(sample_scans):
    """What the modal operator runs on its worker thread, called headless."""
    from presure_addon.core.io import read_scan

    scans = [read_scan(sample_scans["room1"][0])]
    params = {"noise_method": "neighbourhood", "clutter_method": "structure", "radius": None, "asbuilt": None}
    seen = []
    job = jobs.Job(jobs.run_stages(scans, params, ("noise", "modelling")))
    job.progress = lambda fraction, message="": seen.append(fraction) or jobs.Job.progress(job, fraction, message)
    job.start()
    assert job.finished.wait(120) and job.error is None
    assert [o.stage for o in job.result] == ["noise", "modelling"]
    assert job.result[1].model is not None and seen == sorted(seen) and seen[-1] == 1.0

    cancelled = jobs.Job(jobs.run_stages(scans, params, ("noise",)))
    cancelled.cancelled = True
    cancelled.run()
    assert isinstance(cancelled.error, jobs.Cancelled)


def test_operators_need_a_room_with_scans():
    assert not bpy.ops.presure.run_all.poll()
    rooms.new_room("Empty", bpy.context.scene.collection)
    assert not bpy.ops.presure.remove_noise.poll()
