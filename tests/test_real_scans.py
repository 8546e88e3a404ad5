"""The real PCL room scans (two 360-degree scans of one room, from ../shared, not in the repo)."""
import functools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, SHARED_REAL
from presure_addon.core.io import Scan, read_scan
from presure_addon.core.pipeline import Pipeline

SCANS = ("room_scan1", "room_scan2")


@functools.lru_cache(maxsize=None)
def converted_room(name, out_root):
    """The `room` section of the report the CLI writes for one scan."""
    out = subprocess.run([sys.executable, "-m", "presure_addon", "convert",
                          str(SHARED_REAL / "pcl-room-scans" / f"{name}.pcd"), "-o", f"{out_root}/{name}"],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads((Path(out_root) / name / f"{name}.report.json").read_text())["room"]


@pytest.fixture(scope="module")
def out_root(tmp_path_factory):
    if not SHARED_REAL.is_dir():
        pytest.skip(f"real scans not available: {SHARED_REAL} is absent (it ships beside the repo, not in it)")
    return str(tmp_path_factory.mktemp("pcl"))


@pytest.mark.parametrize("name", SCANS)
def test_each_pcl_scan_gives_the_main_room(name, out_root):
    room = converted_room(name, out_root)
    assert not room["partial"] and len(room["footprint"]) == 4
    assert 10.0 < room["length"] < 11.5 and 4.4 < room["width"] < 5.0  # main room about 10.5 x 4.9 m
    assert 2.8 < room["height"] < 3.0
    assert abs(room["floor_z"] + 1.27) < 0.05  # the sensor stood about 1.27 m above the floor
    assert [c["height"] for c in room["ceilings"]] == [room["height"]]  # beams are no ceiling level


def test_the_two_pcl_scans_agree_on_the_room_within_3_cm(out_root):
    # The scans stand about 1.9 m apart, turned by about 40 degrees; the room is the same (issue 10's target).
    first, second = (converted_room(name, out_root) for name in SCANS)
    for key in ("length", "width", "height"):
        assert abs(first[key] - second[key]) < 0.03, (key, first[key], second[key])


def _dimensions(points):
    model = Pipeline([Scan(points, "turned", "m", ["x", "y", "z"], {})]).run_all().model
    return np.array([*model.length_width, model.height])


@pytest.mark.parametrize("degrees", [37.0, -113.0])
def test_turning_a_real_scan_about_the_vertical_changes_the_room_by_under_a_centimetre(degrees, out_root):
    # Nothing physical changes; before the global footprint a turn moved the first scan's length by 9-10 cm.
    points = read_scan(SHARED_REAL / "pcl-room-scans" / "room_scan1.pcd").points
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    turned = points @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T
    assert np.abs(_dimensions(turned) - _dimensions(points)).max() < 0.01


@pytest.mark.parametrize("start, width", [(30.0, 25.0), (100.0, 40.0)])
def test_a_wide_sector_hidden_from_a_real_scan_is_no_partial_scan(start, width, out_root):
    # Something standing beside the rig hides 25-40 degrees of the view: the room is still the room, not
    # half of it closed through the station (an 8.6 m^2 triangle before this was tested).
    points = read_scan(SHARED_REAL / "pcl-room-scans" / "room_scan1.pcd").points
    kept = np.mod(np.degrees(np.arctan2(points[:, 1], points[:, 0])) - start, 360.0) >= width
    model = Pipeline([Scan(points[kept], "occluded", "m", ["x", "y", "z"], {})]).run_all().model
    assert not model.partial
    assert np.abs(np.array([*model.length_width, model.height]) - _dimensions(points)).max() < 0.03
