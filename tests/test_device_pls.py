"""The PLS client against the simulated PLS over real pseudo-terminals."""
import os
import time

import pytest
import serial

from presure_addon.device.errors import DeviceError
from presure_addon.device.faults import Faults
from presure_addon.device.pls import SCAN_REQUESTS, NoReply, PLSClient, Rejected, Timing
from presure_addon.device.telegram import build_telegram
from test_device_rig import FAST, box_simulator, open_descriptors


def test_connect_finds_the_power_on_rate_and_switches_to_38400():
    with box_simulator() as sim, PLSClient(sim.scanner_path, FAST) as pls:
        assert pls.connect(38400) == 38400
        assert sim.pls.baud == 38400 and sim.pls.host_baud() == 38400
        fan = pls.request_fan()
    assert len(fan.words) == 180 and fan.status == 0x10
    assert open_descriptors(sim.scanner_path) == 0


@pytest.mark.parametrize("device_baud, target", [(19200, 38400), (38400, 9600), (500000, 500000)])
def test_connect_probes_for_a_device_at_another_rate(device_baud, target):
    with box_simulator(Faults(baud=device_baud)) as sim, PLSClient(sim.scanner_path, FAST) as pls:
        assert pls.connect(target) == target
        assert sim.pls.baud == target
        assert len(pls.request_fan().words) == 180


def test_500k_is_only_probed_when_asked_for():
    with box_simulator(Faults(baud=500000)) as sim, PLSClient(sim.scanner_path, FAST) as pls:
        with pytest.raises(NoReply, match=f"{sim.scanner_path}: no SICK device answers at 9600, 38400, 19200 baud"):
            pls.connect(38400)


def test_a_changed_password_is_a_clear_error():
    with box_simulator(password=b"SICK_XYZ") as sim, PLSClient(sim.scanner_path, FAST) as pls:
        with pytest.raises(DeviceError, match="refused the installation password SICK_PLS"):
            pls.connect(38400)
        assert pls.connect(9600) == 9600  # staying at 9600 needs no password


def test_the_other_form_of_the_request_is_tried_when_one_is_rejected():
    with box_simulator(accepted_requests=[SCAN_REQUESTS[1]]) as sim, PLSClient(sim.scanner_path, FAST) as pls:
        pls.connect(9600)
        assert len(pls.request_fan().words) == 180
    with box_simulator(accepted_requests=[]) as sim, PLSClient(sim.scanner_path, FAST) as pls:
        pls.connect(9600)
        with pytest.raises(Rejected, match="rejected request measured values"):
            pls.request_fan()


def test_streamed_fans_follow_the_servo():
    with box_simulator(scan_period_s=0.01) as sim, PLSClient(sim.scanner_path, FAST) as pls:
        pls.connect(38400)
        pls.start_stream()
        sim.servo.set_pulse_us(1000)  # -90 deg: the beam at 90 deg meets the wall at y = -3
        fan = pls.read_streamed_fan()
        assert fan.range_cm[90] == 300
        pls.stop_stream()
        assert pls.request_fan().range_cm[90] == 300


def test_unsolicited_stream_at_connect_is_tolerated():
    with box_simulator(scan_period_s=0.005) as sim:
        sim.pls._streaming = True  # left streaming by an earlier session
        with PLSClient(sim.scanner_path, FAST) as pls:
            pls.connect(38400)
            assert len(pls.request_fan().words) == 180


def test_pacing_takes_the_line_time_of_the_baud_rate():
    with box_simulator(pace=True) as sim, PLSClient(sim.scanner_path, Timing(baud_settle_s=0.01)) as pls:
        pls.connect(38400)
        start = time.monotonic()
        pls.request_fan()
        assert time.monotonic() - start >= 370 * 11 / 38400  # 106 ms for a 180-value fan


def test_nobody_answering_is_a_clear_error_and_releases_the_port():
    master, slave = os.openpty()  # a port with nothing behind it
    path = os.ttyname(slave)
    os.close(slave)
    try:
        with PLSClient(path, FAST) as pls:
            with pytest.raises(NoReply, match=f"^{path}: no SICK device answers"):
                pls.connect(38400)
        assert open_descriptors(path) == 0
    finally:
        os.close(master)


def test_a_missing_port_is_a_clear_error():
    with pytest.raises(DeviceError, match="^/dev/no-such-port: cannot open serial port"):
        PLSClient("/dev/no-such-port")


def test_a_host_telegram_with_a_bad_crc_gets_a_nak():
    with box_simulator() as sim:
        with serial.Serial(sim.scanner_path, 9600, parity=serial.PARITY_EVEN, timeout=0.5) as port:
            bad = bytearray(build_telegram(b"\x20\x25"))
            bad[-1] ^= 1
            port.write(bad)
            assert port.read(1) == b"\x15"
            port.write(build_telegram(b"\x20\x25"))
            assert port.read(10) == b"\x06" + bytes.fromhex("02 80 03 00 A0 00 10 16 0A")
            port.write(build_telegram(b"\x77\x00"))  # a command the simulated PLS does not know
            assert port.read(9)[1:] == build_telegram(b"\x92\x10", 0x80)


def test_fan_ranges_are_the_simulated_room_in_cm():
    with box_simulator() as sim, PLSClient(sim.scanner_path, FAST) as pls:
        pls.connect(38400)
        sim.servo.set_pulse_us(1500)  # forward: the beam at 89.5 deg meets the +x wall at 4 m
        fan = pls.request_fan()
    assert abs(int(fan.range_cm[89]) - 400) <= 1
    assert fan.range_cm[0] == 45  # straight down at the floor, 0.45 m below


def test_dazzle_and_field_flags_reach_the_host():
    with box_simulator(dazzle=0.5, warning_field_cm=100, protective_field_cm=50) as sim:
        with PLSClient(sim.scanner_path, FAST) as pls:
            pls.connect(38400)
            fan = pls.request_fan()  # forward: the lowest beams meet the floor within 0.5 m
    near = fan.range_cm < 100
    assert near.any() and (fan.warning_field == near).all()
    assert (fan.protective_field == (fan.range_cm < 50)).all()
    assert 40 < fan.dazzle.sum() < 140 and not fan.valid[fan.dazzle].any()


def test_a_half_degree_fan():
    with box_simulator(values=361) as sim, PLSClient(sim.scanner_path, FAST) as pls:
        pls.connect(38400)
        sim.servo.set_pulse_us(1500)
        fan = pls.request_fan()
    assert len(fan.words) == 361 and fan.range_cm[0] == 45 and fan.range_cm[180] == 400
