"""Whole sweeps against the simulated rig over real pseudo-terminals."""
import threading
from dataclasses import replace

import numpy as np
import pytest

from presure_addon.core.errors import ScanFileError
from presure_addon.core.io import read_scan
from presure_addon.core.scan_geometry import polar_to_xyz
from presure_addon.device.measurement import beam_angles
from presure_addon.device.scanfile import Mount, read_polar_log, reconvert
from presure_addon.device.sweep import PanRange, run_sweep
from test_device_rig import (box_simulator, distance_to_box, expected_box_points, fans_in_polar_log, header,
                             open_descriptors, sweep_settings)

FULL_PAN = PanRange(-90, 90, 1)


def test_a_full_sweep_is_the_box_room(tmp_path):
    messages = []
    with box_simulator(noise_m=0.01) as sim:
        settings = sweep_settings(sim, tmp_path / "room.txt", pan=FULL_PAN)
        result = run_sweep(settings, progress=lambda fraction, message: messages.append((fraction, message)))
        ports = (sim.scanner_path, sim.servo_path)
    assert result.complete and result.fans == 181
    scan = read_scan(result.scan_path)
    assert len(scan.points) == result.points == expected_box_points(FULL_PAN)
    assert np.percentile(distance_to_box(scan.points), 99) < 0.04  # 1 cm noise, 1 cm steps
    assert scan.points[:, 2].min() == pytest.approx(-0.45, abs=0.04)
    assert scan.points[:, 2].max() == pytest.approx(2.10, abs=0.04)
    fractions = [fraction for fraction, _ in messages]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    meta = header(result.scan_path)
    assert meta["baud"] == "38400" and meta["second_half"] == "false" and meta["fans"] == "181 of 181"
    assert meta["mount_height_m"] == "0.45" and "PARTIAL" not in meta
    assert fans_in_polar_log(result.polar_path) == 181
    assert not settings.output.with_name("room.partial.txt").exists()
    assert open_descriptors(*ports) == 0


def test_points_are_polar_to_xyz_of_the_logged_ranges(tmp_path):
    with box_simulator() as sim:
        result = run_sweep(sweep_settings(sim, tmp_path / "scan.txt"))
    _, fans = read_polar_log(result.polar_path)
    pan, fan = fans[3]
    beams = beam_angles(180)[fan.valid]
    expected = polar_to_xyz(fan.range_cm[fan.valid] / 100, beams, np.full(beams.shape, pan))
    first = sum(int(f.valid.sum()) for _, f in fans[:3])
    points = np.loadtxt(result.scan_path, comments="#")
    assert np.allclose(points[first:first + len(expected)], expected, atol=6e-5)


def test_second_half_after_turning_the_platform(tmp_path):
    with box_simulator() as sim:
        assert sim.turn_platform() == 1
        result = run_sweep(sweep_settings(sim, tmp_path / "half2.txt", second_half=True))
    points = read_scan(result.scan_path).points
    assert header(result.scan_path)["second_half"] == "true"
    # in its own frame the turned scanner sees the box rotated by 180 deg
    assert np.percentile(distance_to_box(points * [-1, -1, 1]), 99) < 0.01


def test_stream_mode_sweep(tmp_path):
    with box_simulator(scan_period_s=0.005) as sim:
        result = run_sweep(sweep_settings(sim, tmp_path / "s.txt", acquire="stream"))
        assert not sim.pls._streaming  # the stream was stopped at the end
    assert result.complete and result.points == expected_box_points(sweep_settings(sim, tmp_path).pan)
    assert np.percentile(distance_to_box(read_scan(result.scan_path).points), 99) < 0.01


def test_reconvert_with_corrected_mount_parameters(tmp_path):
    with box_simulator(mount_forward_m=0.12) as sim:  # the real optical centre is 12 cm ahead of the axis
        result = run_sweep(sweep_settings(sim, tmp_path / "scan.txt"))
    wrong = read_scan(result.scan_path).points
    fixed_path = tmp_path / "fixed.txt"
    count = reconvert(result.polar_path, fixed_path, Mount(forward_m=0.12))
    fixed = read_scan(fixed_path).points
    assert count == len(fixed) == len(wrong)
    assert np.percentile(distance_to_box(fixed), 99) < 0.01 < np.percentile(distance_to_box(wrong), 99)
    assert header(fixed_path)["mount_forward_m"] == "0.12"


def test_cancel_keeps_a_partial_file_marked_partial(tmp_path):
    cancel = threading.Event()

    def progress(fraction, message):
        if "fan 4 of" in message:
            cancel.set()
            assert "in progress" in header(tmp_path / "scan.partial.txt")["PARTIAL"]  # appended as it goes
            assert fans_in_polar_log(tmp_path / "scan.partial.polar") == 4

    with box_simulator() as sim:
        result = run_sweep(sweep_settings(sim, tmp_path / "scan.txt"), progress=progress, cancel=cancel)
        ports = (sim.scanner_path, sim.servo_path)
    assert not result.complete and result.reason == "cancelled after 4 of 19 fans"
    assert result.scan_path == tmp_path / "scan.partial.txt" and not (tmp_path / "scan.txt").exists()
    assert header(result.scan_path)["PARTIAL"] == "cancelled after 4 of 19 fans"
    assert header(result.scan_path)["fans"] == "4 of 19"
    assert len(read_scan(result.scan_path).points) == result.points > 0
    assert fans_in_polar_log(result.polar_path) == 4
    assert open_descriptors(*ports) == 0


def test_an_unwritable_output_fails_before_touching_the_devices(tmp_path):
    with box_simulator() as sim:
        with pytest.raises(ScanFileError, match="no-such-dir/scan.txt: cannot write the scan here"):
            run_sweep(sweep_settings(sim, tmp_path / "no-such-dir" / "scan.txt"))
        assert sim.pls.baud == 9600  # never switched: nobody talked to it


def test_pan_ranges():
    assert PanRange.parse("-90:90:1").angles().size == 181
    assert PanRange.parse("30:-30:15").angles().tolist() == [30, 15, 0, -15, -30]
    for bad in ("-100:90:1", "0:10:0", "0:10"):
        with pytest.raises(ValueError):
            PanRange.parse(bad).angles()


def test_the_servo_is_waited_for(tmp_path):
    pan = PanRange(-90, 90, 30)
    for host_speed, on_the_box in ((600.0, True), (1e5, False)):  # the simulated servo turns at 600 deg/s
        with box_simulator(slew_deg_per_s=600.0) as sim:
            settings = sweep_settings(sim, tmp_path / f"{host_speed}.txt", pan=pan)
            settings = replace(settings, servo=replace(settings.servo, slew_deg_per_s=host_speed))
            points = read_scan(run_sweep(settings).scan_path).points
        assert (np.percentile(distance_to_box(points), 99) < 0.01) == on_the_box
