"""Headless: the `presure` Blender command and `python -m presure_addon convert --formats blend`."""
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from blender_fixtures import addon, box_model, bpy, fresh_file, sample_scans  # noqa: F401  (fixtures)

import presure_addon
from presure_addon.blender import measure
from presure_addon.blender import room as rooms
from presure_addon.blender.blend_writer import write_blend
from presure_addon.core.errors import PresureError

pytestmark = pytest.mark.usefixtures("fresh_file")
ROOT = Path(__file__).resolve().parents[1]


def test_presure_command_is_registered_and_answers_help(capsys):
    assert presure_addon._cli_handles  # bpy.utils.register_cli_command("presure", ...) handle
    assert presure_addon.run_cli_command(["--help"]) == 0
    assert "blender --command presure" in capsys.readouterr().out


def test_bad_arguments_return_an_error_code_without_traceback(capsys, tmp_path):
    assert presure_addon.run_cli_command(["convert", str(tmp_path / "missing.txt"), "-o", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "missing.txt" in err and "Traceback" not in err


def test_convert_to_blend_writes_the_full_linked_model(sample_scans, tmp_path):
    (scan,) = sample_scans["room1"]
    out = tmp_path / "out"
    assert presure_addon.run_cli_command(["convert", str(scan), "-o", str(out), "--formats", "blend,json",
                                          "--name", "office", "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["office.blend", "office.report.json"]
    bpy.ops.wm.open_mainfile(filepath=str(out / "office.blend"), load_ui=False)
    room = bpy.data.objects["office"]
    assert room["presure_room"] == "office" and room["height"] > 2
    labels = sorted(o["presure_label"] for o in rooms.parts(room, "presure_label"))
    assert labels.count("floor") == 1 and labels.count("ceiling") >= 1 and labels.count("wall") >= 4
    assert [o["presure_scan"] for o in rooms.parts(room, "presure_scan")] == ["A"]
    assert room["presure_figures"]["noise"]["noise_percent"] > 0
    assert measure.dimensions_shown(room)
    before = measure.dimensions(room, bpy.context.evaluated_depsgraph_get())
    rooms.set_height(room, room["height"] + 0.5)
    after = measure.dimensions(room, bpy.context.evaluated_depsgraph_get())
    assert after["volume"] > before["volume"] and not bpy.app.autoexec_fail


def test_python_module_convert_with_the_bpy_module(sample_scans, tmp_path):
    (scan,) = sample_scans["room1"]
    run = subprocess.run([sys.executable, "-m", "presure_addon", "convert", str(scan), "-o", str(tmp_path),
                          "--formats", "blend"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "room1.blend").stat().st_size > 0  # NAME_a.txt -> room NAME


def test_write_blend_failure_leaves_no_file(tmp_path):
    model = box_model()
    result = SimpleNamespace(model=model, points=np.zeros((3, 3)), labels=np.zeros(3, np.uint8),
                             source=np.zeros(3, np.uint8), report={"scans": ["a.txt"]}, stages={})
    target = tmp_path / "missing_dir" / "room.blend"
    with pytest.raises(PresureError, match="cannot write"):
        write_blend(result, target, "room")
    assert not (tmp_path / "missing_dir").exists()
    write_blend(result, tmp_path / "room.blend", "room")
    assert [p.name for p in tmp_path.iterdir()] == ["room.blend"]


def test_the_package_and_its_cli_import_without_bpy():
    code = "import sys, presure_addon, presure_addon.cli; assert 'bpy' not in sys.modules"
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0
