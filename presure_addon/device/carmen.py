"""Ranges for the simulated PLS replayed from real SICK 2D scans in a CARMEN log.

FLASER lines (`FLASER n r_1 .. r_n x y theta ...`, ranges in metres) are served one per fan in
log order, wrapping at the end. The replay gives the simulator real range statistics (noise,
max-range readings, clutter), not a room's geometry: the pan angle and the room half are ignored.
"""
from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np

from ..core.errors import ScanFileError
from .measurement import MeasurementFormatError, beam_angles


def read_flaser(path) -> np.ndarray:
    """Ranges (scans, n) in metres of all FLASER lines."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    scans = []
    try:
        with opener(path, "rt", encoding="ascii", errors="replace") as lines:
            for number, line in enumerate(lines, 1):
                if not line.startswith("FLASER "):
                    continue
                fields = line.split()
                count = int(fields[1])
                scans.append([float(value) for value in fields[2:2 + count]])
                if len(scans[-1]) != count:
                    raise ScanFileError(path, f"FLASER line announces {count} ranges", number)
    except (OSError, EOFError) as err:
        raise ScanFileError(path, f"cannot read ({err})") from None
    except ValueError as err:
        raise ScanFileError(path, f"not a FLASER line ({err})", number) from None
    if not scans or len({len(scan) for scan in scans}) != 1:
        raise ScanFileError(path, "needs FLASER lines, all with the same number of ranges")
    return np.array(scans)


class CarmenReplay:
    def __init__(self, path, max_range_m: float = 50.0):
        self.scans = read_flaser(path)
        try:
            self.beams_deg = beam_angles(self.scans.shape[1])
        except MeasurementFormatError as err:
            raise ScanFileError(path, f"cannot replay as a PLS: {err}") from None
        self.max_range_m = max_range_m
        self._next = 0

    def ranges_m(self, pan_deg: float, half: int = 0) -> np.ndarray:
        ranges = self.scans[self._next % len(self.scans)].copy()
        self._next += 1
        # CARMEN logs the laser's maximum (81.83 m in these logs) for no return
        ranges[(ranges >= self.max_range_m) | (ranges <= 0)] = np.inf
        return ranges
