"""A SICK PLS and a Pololu Maestro served on pseudo-terminals: capture without the hardware.

Each device is a real serial path (os.openpty) that a program opens with pyserial, served by a
thread. A pty ignores line settings, but on Linux its master side reads the speed the host set
on the slave, so the simulated PLS behaves like a device at another rate: to it, what the host
sends is garbage; to the host, what it sends is garbage. With `pace`, telegrams take the time
they would on the line (8E1). POSIX only.

Linux ptys clear PARENB, so even parity cannot be checked, and recent kernels answer EINVAL to a
tcsetattr whose only change is PARENB. So whenever no host has a port open the simulator parks
its line at 1200 baud, a rate no PLS session uses: the host's open always changes the speed.
"""
from __future__ import annotations

import errno
import os
import random
import select
import termios
import threading
import time
import tty
from collections import Counter, deque

import numpy as np

from .faults import Faults
from .measurement import DAZZLE, MAX_RANGE_CM, PROTECTIVE_FIELD, WARNING_FIELD, encode_fan
from .pls import (BAUD_CODES, BITS_PER_BYTE, INSTALLATION_MODE, MODE_CHANGE, PASSWORD, SCAN_REQUESTS,
                  STREAM_ALL_VALUES, VALUES_ON_REQUEST)
from .servo import PulseMap
from .telegram import (ACK, BAD_CHECKSUM, DEVICE_TO_HOST, HOST_TO_DEVICE, NAK, REJECTED, REPLY_OFFSET,
                       build_telegram, take_telegram)

SPEEDS = {getattr(termios, f"B{rate}"): rate for rate in BAUD_CODES if hasattr(termios, f"B{rate}")}
STATUS = 0x10  # the healthy status byte of the LMS examples; the PLS's is not documented
OUT_OF_RANGE_CM = (5105, 5110)  # what PLS units were seen to report for no return
STREAM_MODES = (STREAM_ALL_VALUES, 0x20)  # CARMEN streams a PLS's 1-degree fans with 20h
TELEGRAM_GAP_S = 0.05  # the device drops a telegram whose bytes pause longer (6 ms on the line)


class PtyDevice:
    """One device on a pseudo-terminal, served by a thread until `stop` or `vanish`."""

    def __init__(self):
        self._master, slave = os.openpty()
        tty.setraw(slave)  # no echo or line editing, whatever the host sets
        self.path = os.ttyname(slave)
        os.close(slave)  # the path stays while the master is open; a hang-up shows the host left
        os.set_blocking(self._master, False)
        self._park_line()
        self._poll = select.poll()
        self._poll.register(self._master, select.POLLIN)
        self._host_present = False
        self._stopping = threading.Event()
        self._vanishing = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=f"sim {self.path}", daemon=True)
        self._closed = False

    def start(self):
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stopping.set()
        self._join_and_close()

    def vanish(self) -> None:
        """The port disappears, as when a USB adapter is unplugged: its path is gone."""
        self._vanishing.set()
        self._join_and_close()

    @property
    def vanished(self) -> bool:
        return self._vanishing.is_set()

    def host_baud(self) -> int | None:
        return SPEEDS.get(termios.tcgetattr(self._master)[4])

    def receive(self, data: bytes) -> None:
        raise NotImplementedError

    def tick(self) -> None:
        """Called every few milliseconds while a host has the port open: time-driven output."""

    def host_left(self) -> None:
        """The host closed the port; the device keeps its state, as a real one would."""

    def _serve(self) -> None:
        # Only this thread touches the descriptor while it runs, so it is never closed under it.
        while not (self._stopping.is_set() or self._vanishing.is_set()):
            events = dict(self._poll.poll(2))
            if events.get(self._master, 0) & select.POLLHUP:
                if self._host_present:
                    self._host_present = False
                    self._park_line()
                    self.host_left()
                time.sleep(0.002)  # poll returns at once while nobody has the port open
                continue
            self._host_present = True
            if events:
                try:
                    data = os.read(self._master, 4096)
                except OSError as err:
                    if err.errno != errno.EIO:  # EIO: the host closed the port just now
                        raise
                    continue
                self.receive(data)
            self.tick()
        if self._vanishing.is_set():
            self._close()

    def _write(self, data: bytes) -> None:
        try:
            os.write(self._master, data)
        except BlockingIOError:
            pass  # the host is not reading and its buffer is full: the bytes are lost, as on a wire
        except OSError as err:
            if err.errno != errno.EIO:  # EIO: the host closed the port just now
                raise

    def _park_line(self) -> None:
        attributes = termios.tcgetattr(self._master)
        attributes[4] = attributes[5] = termios.B1200
        termios.tcsetattr(self._master, termios.TCSANOW, attributes)

    def _join_and_close(self) -> None:
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join()
        self._close()

    def _close(self) -> None:
        if not self._closed:
            self._closed = True
            os.close(self._master)


class SimulatedServo:
    """The servo horn: follows the Maestro's pulse at a limited speed."""

    def __init__(self, pulse: PulseMap = PulseMap(), slew_deg_per_s: float = 120.0):
        self.pulse = pulse
        self.slew_deg_per_s = slew_deg_per_s
        self._lock = threading.Lock()
        self._from = self._to = 0.0
        self._since = time.monotonic()

    def set_pulse_us(self, pulse_us: float) -> None:
        with self._lock:
            now = time.monotonic()
            self._from = self._angle_at(now)
            self._to = float(np.clip(self.pulse.angle_deg(pulse_us), -90.0, 90.0))
            self._since = now

    def angle_deg(self) -> float:
        with self._lock:
            return self._angle_at(time.monotonic())

    def _angle_at(self, now: float) -> float:
        travel = (now - self._since) * self.slew_deg_per_s
        delta = self._to - self._from
        return self._to if abs(delta) <= travel else self._from + np.sign(delta) * travel


class SimulatedMaestro(PtyDevice):
    """A Maestro's command port: compact protocol set target, get moving state, get errors."""

    SIZES = {0x84: 4, 0x93: 1, 0xA1: 1}
    PROTOCOL_ERROR = 1 << 4  # the Maestro's "serial protocol error" bit

    def __init__(self, servo: SimulatedServo, channel: int = 0):
        super().__init__()
        self.servo = servo
        self.channel = channel
        self._command = bytearray()
        self._errors = 0

    def receive(self, data: bytes) -> None:
        for byte in data:
            if byte & 0x80:  # a command byte; an unfinished command before it is an error
                if self._command:
                    self._errors |= self.PROTOCOL_ERROR
                self._command = bytearray([byte])
            elif self._command:
                self._command.append(byte)
            else:
                self._errors |= self.PROTOCOL_ERROR
            self._run()

    def host_left(self) -> None:
        self._command.clear()

    def _run(self) -> None:
        size = self.SIZES.get(self._command[0]) if self._command else None
        if size is None:
            if self._command:
                self._errors |= self.PROTOCOL_ERROR
                self._command.clear()
            return
        if len(self._command) < size:
            return
        command, args = self._command[0], self._command[1:]
        self._command = bytearray()
        if command == 0x84:
            target = args[1] | args[2] << 7  # quarter-microseconds; 0 switches the output off
            if args[0] == self.channel and target:
                self.servo.set_pulse_us(target / 4)
        elif command == 0x93:
            self._write(b"\x00")  # no speed or acceleration limit is set: targets are reached at once
        else:
            self._write(self._errors.to_bytes(2, "little"))
            self._errors = 0


class SimulatedPLS(PtyDevice):
    """The PLS protocol over a pty: mode changes with password, baud changes, fans on request or streamed.

    `ranges` gives the fan (metres, inf = no return) for the servo's angle at the moment of the
    measurement, from `half` 0 or 1 of the room (the platform turned by hand in between).
    """

    def __init__(self, ranges, servo: SimulatedServo, faults: Faults = Faults(), pace: bool = True,
                 scan_period_s: float = 0.04, accepted_requests=SCAN_REQUESTS, dazzle: float = 0.0,
                 warning_field_cm: int = 0, protective_field_cm: int = 0, password: bytes = PASSWORD):
        super().__init__()
        self.ranges = ranges
        self.servo = servo
        self.faults = faults
        self.pace = pace
        self.scan_period_s = scan_period_s  # the PLS's scan rate is not documented; 25 Hz assumed
        self.accepted_requests = tuple(accepted_requests)
        self.dazzle = dazzle
        self.warning_field_cm = warning_field_cm
        self.protective_field_cm = protective_field_cm
        self.password = password  # a used unit's may have been changed
        self.baud = faults.baud
        self.half = 0
        self.fans_sent = 0
        self.injected = Counter()  # faults injected so far, by name
        self._rng = random.Random(faults.seed)
        self._beam_rng = np.random.default_rng(faults.seed)
        self._received = bytearray()
        self._received_at = 0.0
        self._streaming = False
        self._installation = False
        self._silent = False
        self._outbox = deque()  # (due time, bytes, baud to switch to once sent)
        self._line_free_at = 0.0
        self._next_fan_at = 0.0

    # -- receiving ---------------------------------------------------------------------------

    def receive(self, data: bytes) -> None:
        if self._silent or self.host_baud() != self.baud:
            return  # at the wrong rate the UART sees framing errors, never a telegram
        now = time.monotonic()
        if self._received and now - self._received_at > TELEGRAM_GAP_S:
            self._received.clear()
        self._received += data
        self._received_at = now
        while (telegram := take_telegram(self._received, HOST_TO_DEVICE)) is not None:
            if telegram is BAD_CHECKSUM:
                self._send([bytes([NAK])])
            elif self._rng.random() < self.faults.nak:
                self._send([bytes([NAK])])
                self.injected["nak"] += 1
            else:
                self._answer(telegram)
            if self._silent or self.vanished:
                return

    def _answer(self, telegram) -> None:
        payload, baud_after = self._reply(telegram)
        if payload is not None:
            parts = [bytes([ACK]), build_telegram(payload, DEVICE_TO_HOST)]
            ack, reply = self.faults.damage(parts, self._rng, self.injected)
            self._send([ack, reply], baud_after)

    def _reply(self, telegram):
        """(reply payload or None when the device goes silent or away, baud to switch to after it)."""
        if telegram.command == MODE_CHANGE and telegram.data:
            return self._mode_change(telegram.data[0], telegram.data[1:])
        if telegram.payload in self.accepted_requests:
            return self._fan_payload(), None
        return bytes([REJECTED, STATUS]), None

    def _mode_change(self, submode: int, rest: bytes):
        if submode == INSTALLATION_MODE:
            self._installation = rest == self.password
            return _mode_reply(self._installation), None
        if submode in STREAM_MODES or submode == VALUES_ON_REQUEST:
            self._streaming = submode != VALUES_ON_REQUEST
            self._installation = False
            return _mode_reply(True), None
        rate = {code: rate for rate, code in BAUD_CODES.items()}.get(submode)
        if rate is None:
            return bytes([REJECTED, STATUS]), None
        return _mode_reply(self._installation), rate if self._installation else None

    def _fan_payload(self):
        if self.faults.vanish_after is not None and self.fans_sent >= self.faults.vanish_after:
            self._vanishing.set()
            return None
        if self.faults.silent_after is not None and self.fans_sent >= self.faults.silent_after:
            self._silent = True
            return None
        self.fans_sent += 1
        return encode_fan(self._words(self.ranges.ranges_m(self.servo.angle_deg(), self.half)),
                          STATUS)

    def _words(self, ranges_m: np.ndarray) -> np.ndarray:
        finite = np.isfinite(ranges_m)
        cm = np.round(np.where(finite, ranges_m, 0.0) * 100.0)
        no_return = ~finite | (cm > MAX_RANGE_CM)
        cm = np.where(no_return, self._beam_rng.choice(OUT_OF_RANGE_CM, cm.shape), np.maximum(cm, 1))
        words = cm.astype(np.uint16)
        near = ~no_return
        words[near & (cm < self.warning_field_cm)] |= WARNING_FIELD
        words[near & (cm < self.protective_field_cm)] |= PROTECTIVE_FIELD
        words[self._beam_rng.random(cm.shape) < self.dazzle] |= DAZZLE
        return words

    def host_left(self) -> None:
        self._received.clear()
        self._outbox.clear()  # nobody is listening: what was on its way is lost

    # -- sending -----------------------------------------------------------------------------

    def tick(self) -> None:
        now = time.monotonic()
        if self._streaming and not self._silent and not self._outbox and now >= self._next_fan_at:
            self._next_fan_at = now + self.scan_period_s
            payload = self._fan_payload()
            if payload is not None:
                self._send(self.faults.damage([build_telegram(payload, DEVICE_TO_HOST)], self._rng, self.injected))
        while self._outbox and self._outbox[0][0] <= now and not self.vanished:
            _, data, baud_after = self._outbox.popleft()
            if self.host_baud() != self.baud:
                data = bytes(self._rng.randrange(256) for _ in data)  # the host hears noise
            self._write(data)
            if baud_after:
                self.baud = baud_after

    def _send(self, parts, baud_after=None) -> None:
        """Queue parts (e.g. ACK, then telegram) to arrive when the line would have carried them."""
        for index, data in enumerate(parts):
            if not data:
                continue
            line = len(data) * BITS_PER_BYTE / self.baud if self.pace else 0.0
            due = max(time.monotonic(), self._line_free_at) + line
            self._line_free_at = due
            self._outbox.append((due, data, baud_after if index == len(parts) - 1 else None))


def _mode_reply(success: bool) -> bytes:
    return bytes([MODE_CHANGE + REPLY_OFFSET, 0x00 if success else 0x01, STATUS])


class DeviceSimulator:
    """The rig on two pseudo-terminals: a PLS at `scanner_path`, a Maestro at `servo_path`."""

    def __init__(self, ranges, faults: Faults = Faults(), pace: bool = True, pulse: PulseMap = PulseMap(),
                 channel: int = 0, slew_deg_per_s: float = 120.0, **pls_options):
        self.servo = SimulatedServo(pulse, slew_deg_per_s)
        self.maestro = SimulatedMaestro(self.servo, channel)
        self.pls = SimulatedPLS(ranges, self.servo, faults, pace, **pls_options)
        self.scanner_path = self.pls.path
        self.servo_path = self.maestro.path

    def turn_platform(self) -> int:
        """Turn the platform by hand (~180 deg) to scan the room's other half; returns the half now scanned."""
        self.pls.half = 1 - self.pls.half
        return self.pls.half

    def start(self) -> "DeviceSimulator":
        self.maestro.start()
        self.pls.start()
        return self

    def stop(self) -> None:
        self.pls.stop()
        self.maestro.stop()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
