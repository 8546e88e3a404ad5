"""Measured-value telegrams (reply B0h) of a PLS: one fan of ranges in cm with flag bits.

Payload: B0h, count word (bits 0-9 number of values, bit 13 partial scan, bits 14-15 unit,
00 = cm, the only unit a PLS sends), one value word per beam in ascending beam angle, status.
Value word (CARMEN, BeeSoft and Arduino PLS decoders agree): bits 0-12 range in cm,
bit 13 dazzle, bit 14 warning field violated, bit 15 protective field violated.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SCAN_REPLY = 0xB0
RANGE_MASK = 0x1FFF
DAZZLE = 0x2000
WARNING_FIELD = 0x4000
PROTECTIVE_FIELD = 0x8000
MAX_RANGE_CM = 5000  # 50 m; a PLS reports no return as values just above (5105, 5110 seen)
NO_RETURN_CM = 0x1FFF  # the LMS code for "no stop signal"; also above MAX_RANGE_CM
COUNT_MASK = 0x03FF
PARTIAL_BIT = 0x2000
UNIT_SHIFT = 14


class MeasurementFormatError(ValueError):
    """A B0h payload with a good CRC whose layout is not a complete PLS fan in cm."""


@dataclass(frozen=True)
class Fan:
    """One fan as the device sent it: raw value words (uint16) and the status byte."""

    words: np.ndarray
    status: int

    @property
    def range_cm(self) -> np.ndarray:
        return self.words & RANGE_MASK

    @property
    def dazzle(self) -> np.ndarray:
        return (self.words & DAZZLE) != 0

    @property
    def warning_field(self) -> np.ndarray:
        return (self.words & WARNING_FIELD) != 0

    @property
    def protective_field(self) -> np.ndarray:
        return (self.words & PROTECTIVE_FIELD) != 0

    @property
    def valid(self) -> np.ndarray:
        """Beams with a usable range: a return within 50 m and not dazzled (glare makes it unreliable)."""
        cm = self.range_cm
        return (cm >= 1) & (cm <= MAX_RANGE_CM) & ~self.dazzle


def encode_fan(words, status: int = 0x10) -> bytes:
    """B0h payload for value words (range cm | flag bits)."""
    words = np.asarray(words, dtype="<u2")
    count = len(words)
    if not 1 <= count <= COUNT_MASK:
        raise ValueError(f"{count} values")
    return bytes([SCAN_REPLY]) + count.to_bytes(2, "little") + words.tobytes() + bytes([status])


def decode_fan(payload: bytes) -> Fan:
    if len(payload) < 4 or payload[0] != SCAN_REPLY:
        raise MeasurementFormatError("not a measured-value telegram")
    count_word = int.from_bytes(payload[1:3], "little")
    count = count_word & COUNT_MASK
    if count_word >> UNIT_SHIFT:
        raise MeasurementFormatError("values not in cm (a PLS sends cm only)")
    if count_word & PARTIAL_BIT:
        raise MeasurementFormatError("partial (interlaced) scan")
    if len(payload) != 4 + 2 * count:
        raise MeasurementFormatError(f"{count} values announced in a {len(payload)}-byte payload")
    words = np.frombuffer(payload, dtype="<u2", count=count, offset=3).astype(np.uint16)
    return Fan(words, payload[-1])


def beam_angles(count: int) -> np.ndarray:
    """Beam angle (deg, 0 = floor .. 180 = ceiling) of each value of a fan of `count` values.

    181 or 361 values span 0..180 inclusive (LMS style, 1 or 0.5 deg). A PLS at 1 deg sends 180
    values, one per degree segment; taking each at its segment's centre (0.5, 1.5 .. 179.5) keeps
    the fan symmetric about forward. No SICK document states the PLS's angles: this is inferred.
    """
    if count == 180:
        return np.arange(180) + 0.5
    if count in (181, 361):
        return np.linspace(0.0, 180.0, count)
    raise MeasurementFormatError(f"{count} values per fan (a PLS sends 180 or 361)")
