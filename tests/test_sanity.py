"""Sanity checks (core/sanity.py): refusals of what no room can be, warnings of what may be wrong."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from presure_addon.core import sanity
from presure_addon.core.errors import PipelineError, ScanFileError
from presure_addon.core.io import Scan
from presure_addon.core.model import CEILING, Ceiling, RoomModel, Wall

SAMPLES = REPO / "sample_scans"
ROOM1 = SAMPLES / "room1_a.txt"  # 4.16 x 3.5 x 2.7 m, written in centimetres


def convert(*args):
    return subprocess.run([sys.executable, "-m", "presure_addon", "convert", *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=300)


def refused(done, *fragments):
    assert done.returncode == 1, done.stderr
    assert len(done.stderr.splitlines()) == 1 and done.stderr.startswith("presure: error: "), done.stderr
    for fragment in fragments:
        assert fragment in done.stderr, done.stderr


# --- refusals, end to end -------------------------------------------------------------------

@pytest.mark.parametrize("units, fragment", [
    ("m", "read in m, the scan spans"),  # 405 x 534 x 280 "m"
    ("mm", "read in mm, the scan spans"),  # 0.405 x 0.534 x 0.28 m
])
def test_a_wrong_unit_is_refused_before_the_pipeline_runs(tmp_path, units, fragment):
    done = convert(ROOM1, "-o", tmp_path / "out", "--units", units)
    limit = "larger than 100 m" if units == "m" else "smaller than 1 m"
    refused(done, f"{ROOM1}: {fragment}", limit, "wrong --units (its magnitudes look like cm)?")
    assert not (tmp_path / "out").exists()


def test_a_wall_taken_for_the_floor_is_refused(tmp_path):
    # y and z swapped: the side wall 1.75 m away becomes the "floor" and the room stands 5.3 m tall.
    refused(convert(ROOM1, "-o", tmp_path / "out", "--axes", "x,z,y"), "tall and only", "give --axes")


def test_a_scan_with_no_floor_below_the_scanner_is_refused(tmp_path):
    refused(convert(ROOM1, "-o", tmp_path / "out", "--axes", "z,y,x"), "no floor found")


# --- warnings, end to end -------------------------------------------------------------------

def test_a_ceiling_seen_over_a_tenth_of_the_room_is_a_warning(tmp_path):
    points = np.loadtxt(ROOM1, skiprows=3)
    truth = np.loadtxt(SAMPLES / "room1.truth.labels", dtype=int)
    keep = (truth != CEILING) | (np.hypot(points[:, 0], points[:, 1]) < 80)  # ceiling within 0.8 m of the rig
    scan = tmp_path / "office.txt"
    np.savetxt(scan, points[keep], fmt="%.2f")
    done = convert(scan, "-o", tmp_path / "out", "-q")
    assert done.returncode == 0, done.stderr
    warnings = json.loads((tmp_path / "out" / "office.report.json").read_text())["warnings"]
    assert [w["code"] for w in warnings] == ["ceiling_barely_seen"]
    assert done.stderr == f"presure: warning: office: {warnings[0]['message']}\n"


def test_the_sample_rooms_draw_no_warning_but_a_coarse_stretch(tmp_path):
    # Room 5's corner behind the chair beside the rig is warned of (tests/test_confidence.py).
    # Room 4's wall 2 is seen edge-on near its first corner: its beams meet the first metre over 30 cm apart,
    # too coarse for doors and windows, and only that is said.
    done = convert(ROOM1, SAMPLES / "room4_a.txt", "--each", "-o", tmp_path, "-q")
    assert done.returncode == 0 and done.stderr.startswith("presure: warning: room4: wall 2 from 0.0")
    assert len(done.stderr.splitlines()) == 1
    assert json.loads((tmp_path / "room1.report.json").read_text())["warnings"] == []
    codes = [w["code"] for w in json.loads((tmp_path / "room4.report.json").read_text())["warnings"]]
    assert codes == ["openings_unresolved"]


# --- the checks on their own ------------------------------------------------------------------

def box_scan(spans, unit, guessed=True, n=2000, seed=0):
    """Points on the faces of a box of `spans` (in `unit`), read in that unit."""
    rng = np.random.default_rng(seed)
    raw = rng.uniform(-0.5, 0.5, (n, 3)) * spans
    face = rng.integers(0, 3, n)
    raw[np.arange(n), face] = np.sign(raw[np.arange(n), face]) * np.asarray(spans, float)[face] / 2
    factor = {"m": 1.0, "cm": 0.01, "mm": 0.001}[unit]
    return Scan(raw * factor, "box.txt", unit, ["x", "y", "z"], {}, unit_guessed=guessed)


def test_a_unit_guessed_near_the_boundary_is_a_warning():
    # Median span 1300: guessed cm (below 1500) within a quarter of the mm boundary.
    warnings = sanity.check_scan(box_scan([1400, 1300, 350], "cm"))
    assert [w["code"] for w in warnings] == ["units_guessed"]
    assert "in mm it would be 1.4 x 1.3 x 0.35 m" in warnings[0]["message"]
    # Median 55 (m, below 60): a 58 m hall, or 0.58 m in cm.
    assert "in cm it would be" in sanity.check_scan(box_scan([58, 55, 6], "m"))[0]["message"]
    assert sanity.check_scan(box_scan([1400, 1300, 350], "cm", guessed=False)) == []  # given, not guessed
    assert sanity.check_scan(box_scan([416, 350, 270], "cm")) == []  # room1: 405, far from 60 and 1500


@pytest.mark.parametrize("spans, unit, limit", [([150, 20, 3], "m", "larger than 100 m"),
                                                 ([800, 600, 250], "mm", "smaller than 1 m")])
def test_the_room_size_limits(spans, unit, limit):
    with pytest.raises(ScanFileError, match=limit):
        sanity.check_scan(box_scan(spans, unit, guessed=False))


def _box_model(length, width, height):
    fp = np.array([[0, 0], [length, 0], [length, width], [0, width]], float)
    return RoomModel(fp, -1.0, [Ceiling(height, fp)], [Wall((k, (k + 1) % 4)) for k in range(4)])


def test_ceiling_cover_counts_the_cells_seen():
    model = _box_model(4, 3, 2.5)  # 16 x 12 cells of 0.25 m
    xs, ys = np.meshgrid(np.arange(0.125, 2, 0.25), np.arange(0.125, 3, 0.25))  # the west half, one a cell
    half = np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, 1.5)])
    assert sanity.ceiling_cover(model, half) == pytest.approx(0.5)
    assert sanity.ceiling_cover(model, np.repeat(half[:1], 50, axis=0)) == pytest.approx(1 / 192)
    labels = np.full(len(half), CEILING)
    assert sanity.check_model(model, half, labels) == []
    corner = half[(half[:, 0] < 1) & (half[:, 1] < 1)]  # 16 cells: 8 %
    assert [w["code"] for w in sanity.check_model(model, corner, labels[:len(corner)])] == ["ceiling_barely_seen"]


@pytest.mark.parametrize("dims, refused_", [((4.0, 3.0, 5.3), True), ((2.0, 1.5, 2.6), False),
                                            ((18.0, 7.0, 4.5), False), ((3.0, 3.0, 3.9), False)])
def test_a_room_taller_than_long_and_than_a_storey_is_refused(dims, refused_):
    model = _box_model(*dims)
    ceiling = np.column_stack([np.random.default_rng(0).uniform([0, 0], dims[:2], (4000, 2)), np.full(4000, 1.5)])
    labels = np.full(4000, CEILING)
    if refused_:
        with pytest.raises(PipelineError, match="tall and only 4.00 m long"):
            sanity.check_model(model, ceiling, labels)
    else:
        assert sanity.check_model(model, ceiling, labels) == []


def test_a_scan_with_no_ceiling_is_a_warning_with_no_height(tmp_path):
    # Room 5 (8.2 x 6.1 m trapezium, 2.85 m high) with every ceiling return taken out of both halves.
    truth = json.loads((SAMPLES / "room5.truth.json").read_text())
    labels = np.loadtxt(SAMPLES / "room5.truth.labels", dtype=int)
    scans, start = [], 0
    for name in truth["scans"]:
        points = np.loadtxt(SAMPLES / name, skiprows=3)
        scans.append(tmp_path / name)
        np.savetxt(scans[-1], points[labels[start:start + len(points)] != CEILING], fmt="%.2f")
        start += len(points)
    done = convert(*scans, "-o", tmp_path / "out", "--name", "room5", "--formats", "json,svg,ifc,html",
                   "--asbuilt", "8.2", "6.1", "2.85", "-q")
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "out" / "room5.report.json").read_text())
    codes = [w["code"] for w in report["warnings"]]
    assert "no_ceiling" in codes and "ceiling_barely_seen" not in codes
    room = report["room"]
    assert room["height"] is None and room["volume"] is None and room["ceilings"] == []
    # The outline does not need the ceiling: every true corner within 2 cm of a modelled one.
    model_corners = np.array(room["footprint"])
    assert max(np.linalg.norm(model_corners - c, axis=1).min() for c in np.array(truth["model"]["footprint"])) < 0.02
    # The walls are drawn to the highest wall return: the true ceiling, give or take its range noise.
    assert abs(room["wall_top_seen"] - 2.85) < 0.05  # within the range noise of the far walls

    assert all(w["height"] == room["wall_top_seen"] for w in room["walls"])
    # The accuracy is the mean of length and width only: the height is not scored.
    assert set(report["assessment"]["accuracy_per_dimension"]) == {"length", "width"}
    assert report["assessment"]["model"]["height"] is None
    ifc = (tmp_path / "out" / "room5.ifc").read_text()
    assert "IFCWALL(" in ifc and "IFCCOVERING(" not in ifc
    assert "height unknown (no ceiling seen" in (tmp_path / "out" / "room5.plan.svg").read_text()
    assert "unknown: no ceiling seen" in (tmp_path / "out" / "room5.report.html").read_text()
    # What it does report, the outline, is as well supported as with the ceiling: the room's confidence is
    # the same room's, scanned whole, within what the slightly other labels move it.
    whole = convert(*(SAMPLES / name for name in truth["scans"]), "-o", tmp_path / "whole", "--name", "room5",
                    "--formats", "json", "-q")
    assert whole.returncode == 0, whole.stderr
    with_ceiling = json.loads((tmp_path / "whole" / "room5.report.json").read_text())["room"]["confidence"]
    assert room["confidence"] == pytest.approx(with_ceiling, abs=0.03) and with_ceiling > 0.5


def test_the_walls_top_is_their_highest_supported_return_not_a_lone_spike():
    from presure_addon.core.modelling import _wall_top_seen

    rng = np.random.default_rng(2)
    corners = np.array([[-2.0, -1.5], [2.0, -1.5], [2.0, 1.5], [-2.0, 1.5]])
    # 2,000 returns on the wall x = 2 from the floor (z = -0.45) up to 2.6 m above it, and one
    # mixed pixel 30 cm higher: the walls stand to 2.6 m.
    wall = np.column_stack([np.full(2000, 2.0), rng.uniform(-1.4, 1.4, 2000), rng.uniform(-0.45, 2.15, 2000)])
    spike = np.array([[2.0, 0.3, 2.45]])
    points = np.vstack([wall, spike])
    top = _wall_top_seen(corners, points[:, :2], points[:, 2], np.ones(len(points), bool), -0.45)
    assert abs(top - 2.6) < 0.01
