"""The convert command end to end, through a real subprocess, and its handling of bad input."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO
from presure_addon.core import geometry2d as g2

SAMPLES = REPO / "sample_scans"


def run(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "presure_addon", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("room", ["room2", "room5"])
def test_convert_writes_report_and_labels_matching_the_truth(tmp_path, room):
    truth = json.loads((SAMPLES / f"{room}.truth.json").read_text())
    scans = [SAMPLES / s for s in truth["scans"]]
    asbuilt = truth["asbuilt"]
    out = run("convert", *scans, "-o", tmp_path, "--asbuilt", asbuilt["length"], asbuilt["width"],
              asbuilt["height"])
    assert out.returncode == 0, out.stderr
    report = json.loads((tmp_path / f"{room}.report.json").read_text())
    for key in ("noise_percent", "clutter_percent", "timings_s", "assessment"):
        assert key in report
    assert report["points"]["raw"] == sum(truth["points"])
    assert report["points"]["clean"] <= report["points"]["raw"]
    room_ = report["room"]
    for key in ("footprint", "floor_z", "height", "ceilings", "columns", "length", "width", "floor_area",
                "volume", "partial"):
        assert key in room_
    assert g2.polygon_area(np.array(room_["footprint"])) > 0  # counter-clockwise
    assert g2.polygon_iou(np.array(room_["footprint"]), np.array(truth["model"]["footprint"])) > 0.99
    assert report["assessment"]["accuracy_percent"] > 99.5
    assert room_["partial"] == (not truth["full"])
    assert ("registration" in report) == truth["full"]
    labels = np.loadtxt(tmp_path / f"{room}.labels.txt", dtype=int)
    true_labels = np.loadtxt(SAMPLES / f"{room}.truth.labels", dtype=int)
    assert len(labels) == len(true_labels) and set(np.unique(labels)) <= set(range(6))
    assert np.mean(labels == true_labels) > 0.9
    assert report["timings_s"]["total"] > 0 and "modelling" in report["timings_s"]


def test_sample_scans_are_what_the_simulator_makes(tmp_path):
    from presure_addon.core.simulate.samples import simulate, write_sample

    write_sample(simulate("room1", seed=1), tmp_path)
    for name in ("room1_a.txt", "room1.truth.labels", "room1.truth.json"):
        assert (tmp_path / name).read_bytes() == (SAMPLES / name).read_bytes(), name


def test_folder_converts_each_room_and_reports_failures_without_stopping(tmp_path):
    scans = tmp_path / "scans"
    scans.mkdir()
    (scans / "good.txt").write_bytes((SAMPLES / "room1_a.txt").read_bytes())
    (scans / "broken.txt").write_text("1 2 3\n4 5\n")
    out = run("convert", scans, "-o", tmp_path / "out")
    assert out.returncode == 1
    assert (tmp_path / "out" / "good.report.json").exists()
    assert not (tmp_path / "out" / "broken.report.json").exists()
    assert "broken" in out.stderr and "Traceback" not in out.stderr


def _bad_inputs(tmp):
    empty = tmp / "empty.txt"
    empty.write_text("")
    binary = tmp / "binary.txt"
    binary.write_bytes(bytes(range(256)) * 40)
    middle = tmp / "middle.txt"
    middle.write_text("1 2 3\n" * 200 + "1 two 3\n" + "1 2 3\n" * 10)
    nan = tmp / "nan.txt"
    nan.write_text("1 2 3\n" * 200 + "nan 2 3\n")
    short = tmp / "short.txt"
    short.write_text("1 2\n" * 200)
    absurd = tmp / "absurd.txt"
    absurd.write_text("1e9 2 3\n" * 200)
    few = tmp / "few.txt"
    few.write_text("1 2 3\n" * 5)
    flat = tmp / "flat.txt"  # enough points but no room in them
    rng = np.random.default_rng(0)
    np.savetxt(flat, np.column_stack([rng.uniform(0, 3, 500), rng.uniform(0, 3, 500), np.zeros(500)]))
    return [(empty, None), (binary, None), (middle, ":201"), (nan, ":201"), (short, ":1"), (absurd, None),
            (few, None), (flat, None), (tmp / "missing.txt", None)]


@pytest.mark.parametrize("case", range(9))
def test_bad_input_gives_one_line_error_and_no_output(tmp_path, case):
    path, where = _bad_inputs(tmp_path)[case]
    out_dir = tmp_path / "out"
    out = run("convert", path, "-o", out_dir)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("presure: error:"), out.stderr
    assert path.name in lines[0]
    if where:
        assert where in lines[0]
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_a_second_scan_from_another_room_is_refused(tmp_path):
    out = run("convert", SAMPLES / "room4_a.txt", SAMPLES / "room5_b.txt", "-o", tmp_path / "out")
    assert out.returncode == 1 and "does not fit" in out.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.parametrize("args, message", [
    (["--formats", "json,dwg"], "unknown format"),
    (["--asbuilt", "0", "3", "2.7"], "as-built length"),
    (["--axes", "x,x,z"], "axes"),
    (["--radius", "-2"], "radius"),
    (["--range-noise", "0", "0.003"], "range noise"),
    (["--range-noise", "0.01", "5"], "range noise"),
])
def test_bad_parameters_are_refused_in_one_line(tmp_path, args, message):
    out = run("convert", SAMPLES / "room1_a.txt", "-o", tmp_path / "out", *args)
    assert out.returncode != 0
    assert message in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_range_noise_sets_what_the_noise_stage_tolerates(tmp_path):
    """A scanner quoted as noisier keeps more of the returns that stray from their surface."""
    kept = {}
    for a, b in (("0.005", "0.0015"), ("0.02", "0.006")):
        out = run("convert", SAMPLES / "room4_a.txt", SAMPLES / "room4_b.txt", "-o", tmp_path / a,
                  "--range-noise", a, b)
        assert out.returncode == 0, out.stderr
        kept[a] = json.loads((tmp_path / a / "room4.report.json").read_text())["points"]["clean"]
    assert kept["0.02"] > kept["0.005"]


def test_axes_mapping_reads_a_scan_recorded_in_the_sensor_frame(tmp_path):
    pts = np.loadtxt(SAMPLES / "room1_a.txt", skiprows=3)
    # The sensor lies on its side: its y is the rig's z, its z the rig's -y.
    sensor = np.column_stack([pts[:, 0], pts[:, 2], -pts[:, 1]])
    path = tmp_path / "sensor.txt"
    np.savetxt(path, sensor, fmt="%.1f")
    out = run("convert", path, "-o", tmp_path / "out", "--axes", "x,-z,y")
    assert out.returncode == 0, out.stderr
    report = json.loads((tmp_path / "out" / "sensor.report.json").read_text())
    assert abs(report["room"]["height"] - 2.70) < 0.02
