"""Sweeps of the core's simulated rooms through the simulated PLS and Maestro over real ptys."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from presure_addon.core.io import read_scan
from presure_addon.core.simulate.rooms import get_room
from presure_addon.core.simulate.scanner import RigParams, scan_half
from presure_addon.device.ranges import RoomRanges
from presure_addon.device.rehearsal import capture_simulated_room
from presure_addon.device.simulator import DeviceSimulator
from presure_addon.device.sweep import PanRange, run_sweep
from test_device_rig import header, open_descriptors, sweep_settings

FULL_PAN = PanRange(-90, 90, 1)
COARSE_PAN = PanRange(-90, 90, 6)  # room4's scene is ten times room1's: keep the test short


def _returns(room, half, pan):
    """Beams of a sweep that return, cast at the nominal pan angles (the servo lands within
    0.25 us of its pulse, so a beam grazing an edge may differ: compare to 0.1 %)."""
    ranges = RoomRanges(room)
    return sum(int(np.isfinite(ranges.ranges_m(angle, half)).sum()) for angle in pan.angles())


def _near_core_simulation(points, room, half, pan):
    """Median distance from each captured point to the core's own simulated scan of that half."""
    core = scan_half(room, half, seed=0, rig=RigParams(pan_steps=len(pan.angles()))).points
    return float(np.median(cKDTree(core).query(points)[0]))


def test_room1_sweep_loads_and_is_the_room(tmp_path):
    room = get_room("room1")
    with DeviceSimulator(RoomRanges(room), pace=False, slew_deg_per_s=1e5) as sim:
        result = run_sweep(sweep_settings(sim, tmp_path / "room1.txt", pan=FULL_PAN))
        ports = (sim.scanner_path, sim.servo_path)
    assert result.complete and open_descriptors(*ports) == 0
    scan = read_scan(result.scan_path)
    assert len(scan.points) == result.points == pytest.approx(_returns(room, 0, FULL_PAN), rel=1e-3)
    floor, ceiling = np.percentile(scan.points[:, 2], [2, 98])
    assert floor == pytest.approx(-0.45, abs=0.08) and ceiling == pytest.approx(2.70 - 0.45, abs=0.08)
    x, y = scan.points[:, 0], scan.points[:, 1]  # the 4.16 x 3.5 m room, the station against its x = 0 wall
    inside = (x > -0.12 - 0.1) & (x < 4.16 - 0.12 + 0.1) & (np.abs(y) < 1.75 + 0.1)
    assert inside.mean() > 0.9  # the rest left through the glass and the door, as in the core's simulation
    assert _near_core_simulation(scan.points, room, 0, FULL_PAN) < 0.03


def test_room4_both_halves(tmp_path):
    room = get_room("room4")
    paths = capture_simulated_room("room4", tmp_path, pan=COARSE_PAN)
    assert [p.name for p in paths] == ["room4_a.txt", "room4_b.txt"]
    assert header(paths[0])["second_half"] == "false" and header(paths[1])["second_half"] == "true"
    for half, path in enumerate(paths):
        points = read_scan(path).points
        assert len(points) == int(header(path)["points"]) == pytest.approx(_returns(room, half, COARSE_PAN), rel=1e-3)
        assert _near_core_simulation(points, room, half, COARSE_PAN) < 0.03
