"""Sanity checks that turn implausible point data into one-line ScanFileErrors."""
import numpy as np

from ..errors import ScanFileError

MIN_POINTS = 100
MAX_COORDINATE_M = 1e5  # 100 km: anything larger is corrupt data or wrong units


def require_finite(path, xyz, table):
    bad = np.flatnonzero(~np.isfinite(xyz).all(axis=1))
    if bad.size:
        line, suffix = table.where(bad[0])
        axis = int(np.flatnonzero(~np.isfinite(xyz[bad[0]]))[0])
        raise ScanFileError(path, f"{'xyz'[axis]} is {xyz[bad[0], axis]}, not a finite number{suffix}", line)


def require_enough(path, count):
    if count < MIN_POINTS:
        raise ScanFileError(path, f"only {count} points; a room scan needs at least {MIN_POINTS}")


def require_room_sized(path, points, table):
    """No coordinate beyond MAX_COORDINATE_M and not all points identical (points in metres)."""
    bad = np.flatnonzero((np.abs(points) > MAX_COORDINATE_M).any(axis=1))
    if bad.size:
        line, suffix = table.where(bad[0])
        value = points[bad[0]][np.argmax(np.abs(points[bad[0]]))]
        raise ScanFileError(path, f"coordinate {value:g} m is beyond {MAX_COORDINATE_M:g} m; "
                            f"wrong units or corrupt data{suffix}", line)
    if not np.ptp(points, axis=0).any():
        raise ScanFileError(path, f"all {len(points)} points are identical (zero extent)")
