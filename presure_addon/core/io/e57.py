"""E57 files (ASTM E2807) -> every scan's points in the file's common frame, with its station.

Read through pye57's binding of libE57Format, imported only when an E57 file
is read, so the rest of the core runs without it. Each scan in data3D is
moved by its pose (rotation quaternion, translation) into the file's frame;
the pose's translation is where that scan's scanner stood. Cartesian and
spherical coordinates are read; points flagged invalid are dropped. A pose that is
not finite is refused, also one written as a text libE57 reads as 0 ('nan').
Per-point extras, when every scan has them: 'intensity' (float32, the file's
own scale), 'red', 'green', 'blue' (float32, 0-1 over the file's colour
limits) and the scan grid 'row', 'column' (int32).
"""
import math
import struct
import xml.etree.ElementTree as ElementTree

import numpy as np

from ..errors import ScanFileError
from .scanner_cloud import StationCloud

_CARTESIAN = ("cartesianX", "cartesianY", "cartesianZ")
_SPHERICAL = ("sphericalRange", "sphericalAzimuth", "sphericalElevation")
_COLOURS = {"colorRed": "red", "colorGreen": "green", "colorBlue": "blue"}
_GRID = {"rowIndex": "row", "columnIndex": "column"}
# Buffer types libE57 fills. Row and column can exceed 65535: 'q' (int64), as pye57's binding
# fills a C long ('l') as 32-bit even where long is 64-bit.
_BUFFER_TYPES = {**dict.fromkeys(_CARTESIAN + _SPHERICAL, "d"), "intensity": "f",
                 **dict.fromkeys(_COLOURS, "f"), **dict.fromkeys(_GRID, "q"),
                 "cartesianInvalidState": "b", "sphericalInvalidState": "b"}
_MOVE_ROWS = 1 << 16  # rows of points posed at a time (1.5 MB of float64 each way)


def read_e57(path):
    """StationCloud of every scan in the E57 file at `path`; one-line ScanFileError if it cannot be read."""
    try:
        from pye57 import libe57
        from pye57.scan_header import ScanHeader
    except ImportError:
        raise ScanFileError(path, "reading E57 needs the pye57 package, which is not installed "
                            "(the extension has no pye57 wheel for this platform)") from None
    try:
        image = libe57.ImageFile(str(path), "r")
    except libe57.E57Exception as err:
        raise ScanFileError(path, f"not a readable E57 file: {_first_line(err)}") from None
    try:
        data3d = image.root()["data3D"] if image.root().isDefined("data3D") else None
        if data3d is None or data3d.childCount() == 0:
            raise ScanFileError(path, "E57 file holds no scans (data3D is empty)")
        headers = [ScanHeader(data3d[k]) for k in range(data3d.childCount())]
        _require_finite_pose_texts(path)
        return _read_scans(path, image, libe57, headers)
    except libe57.E57Exception as err:
        raise ScanFileError(path, f"E57 data cannot be read: {_first_line(err)}") from None
    finally:
        image.close()


def _read_scans(path, image, libe57, headers):
    """Every scan read straight into one set of arrays (no per-scan copies to concatenate)."""
    shared = set.intersection(*(set(h.point_fields) for h in headers))
    optional = [f for f in ("intensity", *_COLOURS, *_GRID) if f in shared]
    total = sum(h.point_count for h in headers)
    points = np.empty((total, 3))
    extra = {name: np.empty(total, np.float32) for name in ("intensity", *_COLOURS) if name in optional}
    extra.update({name: np.empty(total, np.int32) for name in _GRID if name in optional})
    station_index = np.empty(total, np.uint16)
    stations = []
    filled = 0
    for index, header in enumerate(headers):
        kept = _read_one(path, image, libe57, header, index, optional, points[filled:], extra, filled)
        rotation, station = _pose(path, header, index)
        _move(points[filled:filled + kept], rotation, station)
        station_index[filled:filled + kept] = index
        stations.append(station)
        filled += kept
    names = {**_COLOURS, **_GRID}
    return StationCloud(points=points[:filled],
                        extra={names.get(name, name): values[:filled] for name, values in extra.items()},
                        stations=np.array(stations, float), station_index=station_index[:filled])


def _move(block, rotation, station, rows=_MOVE_ROWS):
    """Rotate and shift `block` (N, 3) in place, `rows` at a time: each piece is rotated into one reused
    buffer and shifted back while both are in cache, with no scan-sized temporaries."""
    rotate = not np.array_equal(rotation, np.eye(3))
    buffer = np.empty((min(rows, len(block)), 3))
    for start in range(0, len(block), rows):
        piece = block[start:start + rows]
        if rotate:
            rotated = buffer[:len(piece)]
            np.matmul(piece, rotation.T, out=rotated)
            np.add(rotated, station, out=piece)
        else:
            piece += station


def _read_one(path, image, libe57, header, index, optional, out, extra, offset):
    """Read scan `index` into `out` (its points, scanner frame) and `extra` from `offset`; returns its point count.

    Cartesian coordinates land straight in the (N, 3) rows through strided buffers; points flagged
    invalid are then squeezed out.
    """
    fields = set(header.point_fields)
    if set(_CARTESIAN) <= fields:
        coordinates, invalid = _CARTESIAN, "cartesianInvalidState"
    elif set(_SPHERICAL) <= fields:
        coordinates, invalid = _SPHERICAL, "sphericalInvalidState"
    else:
        raise ScanFileError(path, f"E57 scan {index} has neither cartesian nor spherical coordinates "
                            f"(fields: {', '.join(sorted(fields))})")
    count = header.point_count
    rows = out[:count]
    buffers = libe57.VectorSourceDestBuffer()
    arrays = {}

    def add(name, array, stride=0):
        arrays[name] = array
        buffers.append(libe57.SourceDestBuffer(image, name, array, count, True, True, stride))

    if coordinates is _CARTESIAN:
        flat = rows.reshape(-1)
        for axis, name in enumerate(_CARTESIAN):
            add(name, flat[axis:], rows.strides[0])
    else:
        for name in _SPHERICAL:
            add(name, np.empty(count, _BUFFER_TYPES[name]))
    for name in optional:
        # Intensity and colours land in their float32 targets (libE57 converts integers to float: colours are
        # then scaled in place); the grid indices go through int64 buffers (see _BUFFER_TYPES).
        direct = name not in _GRID
        add(name, extra[name][offset:offset + count] if direct else np.empty(count, _BUFFER_TYPES[name]))
    if invalid in fields:
        add(invalid, np.empty(count, _BUFFER_TYPES[invalid]))
    reader = header.points.reader(buffers)
    try:
        got = reader.read() if count else 0
    finally:
        reader.close()
    if got != count:
        raise ScanFileError(path, f"E57 scan {index} promises {count} points but its data holds {got}")
    if coordinates is _SPHERICAL:
        rng, azimuth, elevation = (arrays[name] for name in _SPHERICAL)
        rows[:, 0] = rng * np.cos(elevation) * np.cos(azimuth)
        rows[:, 1] = rng * np.cos(elevation) * np.sin(azimuth)
        rows[:, 2] = rng * np.sin(elevation)
    prototype = libe57.StructureNode(header.points.prototype())
    for name in optional:
        target = extra[name][offset:offset + count]
        if name in _COLOURS:
            low, high = _limits(path, libe57, prototype.get(name), index)
            if low:
                target -= np.float32(low)
            target *= np.float32(1 / max(high - low, 1))
        elif name in _GRID:
            target[:] = arrays[name]
    if invalid not in arrays:
        return count
    keep = arrays[invalid] == 0
    kept = int(np.count_nonzero(keep))
    rows[:kept] = rows[keep]
    for name in optional:
        extra[name][offset:offset + kept] = extra[name][offset:offset + count][keep]
    return kept


def _pose(path, header, index):
    """(rotation matrix, translation) taking scan `index` into the file's frame; identity without a pose."""
    if not header.has_pose():
        return np.eye(3), np.zeros(3)
    pose = header["pose"]
    w, x, y, z = (pose["rotation"][axis].value() for axis in "wxyz") if pose.isDefined("rotation") else (1, 0, 0, 0)
    translation = np.array([pose["translation"][axis].value() for axis in "xyz"], float) \
        if pose.isDefined("translation") else np.zeros(3)
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    if not (np.isfinite(norm) and norm > 0 and np.isfinite(translation).all()):
        raise ScanFileError(path, f"E57 scan {index} has an unusable pose (rotation {w, x, y, z}, "
                            f"translation {tuple(translation)})")
    w, x, y, z = np.array([w, x, y, z]) / norm
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return rotation, translation


def _require_finite_pose_texts(path):
    """Refuse a pose value written as a text that is not a finite number ('nan', 'inf'): libE57
    reads those as 0, which would put that station silently at the origin. Read from the file's
    XML section (E57 header: its physical offset and logical length; every page ends in a 4-byte
    checksum, skipped), which libE57 has already found well formed."""
    with open(path, "rb") as f:
        data = f.read(48)
        xml_offset, xml_length, page_size = struct.unpack_from("<QQQ", data, 24)
        f.seek(xml_offset)
        raw = f.read(xml_length + (xml_length // (page_size - 4) + 2) * 4)
    text, at = bytearray(), 0
    position = xml_offset
    while len(text) < xml_length and at < len(raw):
        take = min((position // page_size + 1) * page_size - 4 - position, xml_length - len(text))
        text += raw[at:at + take]
        at, position = at + take + 4, position + take + 4
    root = ElementTree.fromstring(bytes(text))
    namespace = root.tag[:root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    for index, scan in enumerate(root.findall(f"{namespace}data3D/{namespace}vectorChild")):
        for part in scan.findall(f"{namespace}pose/*"):
            for axis in part:
                value = (axis.text or "").strip()
                try:
                    finite = not value or math.isfinite(float(value))
                except ValueError:
                    finite = False
                if not finite:
                    raise ScanFileError(path, f"E57 scan {index} has an unusable pose: its {part.tag[len(namespace):]} "
                                        f"{axis.tag[len(namespace):]} is {value!r}, not a finite number")


def _limits(path, libe57, node, index):
    """(minimum, maximum) a colour field can hold, from its prototype node, as the buffers read it."""
    kind = node.type()
    if kind == libe57.NodeType.E57_SCALED_INTEGER:  # the buffers hold scaled values
        typed = libe57.ScaledIntegerNode(node)
        return float(typed.scaledMinimum()), float(typed.scaledMaximum())
    if kind == libe57.NodeType.E57_INTEGER:
        typed = libe57.IntegerNode(node)
    elif kind == libe57.NodeType.E57_FLOAT:
        typed = libe57.FloatNode(node)
    else:
        raise ScanFileError(path, f"E57 scan {index}: colour field {node.elementName()} is not a number")
    return float(typed.minimum()), float(typed.maximum())


def _first_line(err):
    return str(err).strip().splitlines()[0]
