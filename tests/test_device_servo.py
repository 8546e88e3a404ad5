"""The servo interface and the Maestro compact protocol, on real pseudo-terminals."""
import os
import threading
import time

import pytest

from presure_addon.device.errors import DeviceError
from presure_addon.device.servo import MaestroServo, PulseMap, ServoSettings, open_servo
from presure_addon.device.simulator import SimulatedMaestro, SimulatedServo
from test_device_rig import open_descriptors


def test_pulse_map_default_and_reversed():
    assert [PulseMap().pulse_us(a) for a in (-90, 0, 45, 90)] == [1000, 1500, 1750, 2000]
    assert PulseMap(2000, 1000).pulse_us(-90) == 2000
    assert PulseMap(900, 2100).angle_deg(1500) == 0
    with pytest.raises(ValueError):
        PulseMap().pulse_us(91)


def test_set_target_bytes_on_the_wire():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    written = bytearray()

    def answer():  # a minimal Maestro: record everything, answer the two queries
        while len(written) < 6:
            data = os.read(master, 100)
            written.extend(data)
            os.write(master, b"".join({0xA1: b"\x00\x00", 0x93: b"\x00"}.get(b, b"") for b in data))

    responder = threading.Thread(target=answer, daemon=True)
    responder.start()
    with MaestroServo(ServoSettings(port=path, channel=3, settle_s=0.0, slew_deg_per_s=1e6)) as servo:
        servo.move_to(0.0)
    responder.join(2)
    os.close(master)
    os.close(slave)
    # get errors; set target 1500 us = 6000 quarter-us = 0x70, 0x2E in 7-bit halves; get moving state
    assert bytes(written) == bytes([0xA1, 0x84, 3, 0x70, 0x2E, 0x93])


def test_the_simulated_maestro_moves_the_simulated_servo_at_its_speed():
    horn = SimulatedServo(slew_deg_per_s=900.0)
    with_maestro = SimulatedMaestro(horn, channel=0).start()
    try:
        settings = ServoSettings(port=with_maestro.path, settle_s=0.0, slew_deg_per_s=1e6)
        with MaestroServo(settings) as servo:
            servo.move_to(45.0)
            assert horn.angle_deg() < 45.0  # the horn is still travelling: 45 deg take 50 ms
            time.sleep(0.08)
            assert horn.angle_deg() == pytest.approx(45.0)
            settings = ServoSettings(port=with_maestro.path, settle_s=0.02, slew_deg_per_s=900.0)
        with MaestroServo(settings) as servo:
            servo.move_to(-45.0)  # waits for the travel the first time: the start angle is unknown
            assert horn.angle_deg() == pytest.approx(-45.0)
        assert open_descriptors(with_maestro.path) == 0
    finally:
        with_maestro.stop()


def test_a_silent_port_is_a_clear_error_naming_it():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    try:
        with pytest.raises(DeviceError, match=f"^{path}: no reply from the Maestro to 'get errors'"):
            MaestroServo(ServoSettings(port=path), reply_timeout_s=0.05)
        assert open_descriptors(path) == 1  # only the test's own end
    finally:
        os.close(master)
        os.close(slave)


def test_unknown_controllers_and_missing_ports_are_clear_errors():
    with pytest.raises(DeviceError, match="unknown servo controller 'ssc32'"):
        open_servo(ServoSettings(kind="ssc32", port="/dev/x"))
    with pytest.raises(DeviceError, match="^/dev/no-such-maestro: cannot open serial port"):
        open_servo(ServoSettings(port="/dev/no-such-maestro"))
