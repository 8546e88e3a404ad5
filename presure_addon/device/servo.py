"""The pan servo: a small interface, with the Pololu Maestro (compact protocol) as first controller.

A controller only knows the pulse it outputs, not where the servo horn is, so `move_to` returns
after the controller reports its target reached plus a wait for the servo to travel and settle.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import serial

from .errors import DeviceError
from .port import PortOwner, open_port, port_failures


@dataclass(frozen=True)
class PulseMap:
    """Linear pulse width: `min_us` at -90 deg, `max_us` at +90 deg (swap them to reverse the servo)."""

    min_us: float = 1000.0
    max_us: float = 2000.0

    def pulse_us(self, angle_deg: float) -> float:
        if not -90.0 <= angle_deg <= 90.0:
            raise ValueError(f"servo angle {angle_deg} outside -90..90 deg")
        return self.min_us + (angle_deg + 90.0) / 180.0 * (self.max_us - self.min_us)

    def angle_deg(self, pulse_us: float) -> float:
        return (pulse_us - self.min_us) / (self.max_us - self.min_us) * 180.0 - 90.0


@dataclass(frozen=True)
class ServoSettings:
    kind: str = "maestro"
    port: str = ""
    channel: int = 0
    pulse: PulseMap = field(default_factory=PulseMap)
    settle_s: float = 0.3  # after travel: a heavy scanner on a hobby servo swings a little when it stops
    slew_deg_per_s: float = 60.0  # a conservative loaded hobby-servo speed: travel time = angle / this


class Servo(Protocol):
    port: str

    def move_to(self, angle_deg: float) -> None:
        """Return once the servo stands still at `angle_deg`."""

    def close(self) -> None:
        ...


class MaestroServo(PortOwner):
    """A Pololu Maestro channel driven over its command port with the compact protocol."""

    SET_TARGET = 0x84  # channel, target low 7 bits, target high 7 bits; target in quarter-microseconds
    GET_MOVING_STATE = 0x93  # reply: 1 byte, 1 while a speed/acceleration limit still ramps an output
    GET_ERRORS = 0xA1  # reply: 2 bytes; used to check the Maestro is there
    MOVING_TIMEOUT_S = 20.0

    def __init__(self, settings: ServoSettings, reply_timeout_s: float = 0.5):
        self.port = settings.port
        self.settings = settings
        self._angle = None  # unknown until the first move
        # The USB command port ignores the rate; 9600 8N1 suits the Maestro's TTL port in auto-baud.
        self._serial = open_port(settings.port, 9600, serial.PARITY_NONE, reply_timeout_s)
        try:
            self._query(bytes([self.GET_ERRORS]), 2, "get errors")
        except DeviceError:
            self._serial.close()
            raise

    def move_to(self, angle_deg: float) -> None:
        target = round(self.settings.pulse.pulse_us(angle_deg) * 4)
        command = bytes([self.SET_TARGET, self.settings.channel, target & 0x7F, (target >> 7) & 0x7F])
        with port_failures(self.port, "setting the servo target"):
            self._serial.write(command)
        deadline = time.monotonic() + self.MOVING_TIMEOUT_S
        while self._query(bytes([self.GET_MOVING_STATE]), 1, "get moving state")[0]:
            if time.monotonic() > deadline:
                raise DeviceError(self.port, f"Maestro still moving after {self.MOVING_TIMEOUT_S:.0f} s")
        travel = 180.0 if self._angle is None else abs(angle_deg - self._angle)
        time.sleep(self.settings.settle_s + travel / self.settings.slew_deg_per_s)
        self._angle = angle_deg

    def _query(self, command: bytes, size: int, what: str) -> bytes:
        with port_failures(self.port, f"asking the Maestro to {what}"):
            self._serial.reset_input_buffer()
            self._serial.write(command)
            reply = self._serial.read(size)
        if len(reply) != size:
            raise DeviceError(self.port, f"no reply from the Maestro to '{what}' (is this its command port, "
                                         "in serial mode USB Dual Port or USB Chained?)")
        return reply


SERVO_KINDS = {"maestro": MaestroServo}


def open_servo(settings: ServoSettings) -> Servo:
    try:
        kind = SERVO_KINDS[settings.kind]
    except KeyError:
        raise DeviceError(settings.port, f"unknown servo controller '{settings.kind}' "
                                         f"(known: {', '.join(SERVO_KINDS)})") from None
    return kind(settings)
