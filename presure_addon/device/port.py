"""Opening serial ports, and turning the OS's serial failures into one-line DeviceErrors."""
from __future__ import annotations

from contextlib import contextmanager

import serial

from .errors import DeviceError

try:
    import termios
    PORT_FAILURES = (serial.SerialException, OSError, termios.error)
except ImportError:  # Windows has no termios; pyserial raises the other two there
    PORT_FAILURES = (serial.SerialException, OSError)


def open_port(port: str, baud: int, parity: str, timeout: float) -> serial.Serial:
    try:
        return serial.Serial(port, baud, bytesize=serial.EIGHTBITS, parity=parity,
                             stopbits=serial.STOPBITS_ONE, timeout=timeout)
    except (*PORT_FAILURES, ValueError) as err:
        raise DeviceError(port, f"cannot open serial port ({err})") from None


@contextmanager
def port_failures(port: str, what: str):
    """An unplugged adapter or a vanished pty surfaces as a DeviceError naming the port."""
    try:
        yield
    except PORT_FAILURES as err:
        raise DeviceError(port, f"serial port failed while {what} (unplugged or gone?): {err}") from None


class PortOwner:
    """A device client holding one open serial port in `_serial`: a context manager that closes it."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        self._serial.close()
