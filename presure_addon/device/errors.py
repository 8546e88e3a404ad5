"""Errors of the capture path: each names the port and what failed, on one line."""
from __future__ import annotations

from ..core.errors import PresureError


class DeviceError(PresureError):
    """A serial device that could not be opened, answered wrongly or not at all."""

    def __init__(self, port, message):
        self.port = str(port)
        self.message = message
        super().__init__(f"{self.port}: {message}")


class SweepFailed(DeviceError):
    """A sweep that stopped on a device error; what it captured is in `partial_path`."""

    def __init__(self, port, message, partial_path):
        self.partial_path = partial_path
        super().__init__(port, message)
