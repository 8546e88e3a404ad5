"""E57 and LAS/LAZ readers (issue 13): stations, poses, the scan grid, intensity and colour, bad files.

Every file is written here: E57 by pye57 from the simulator's scans and their poses (or the real
PCL scans), LAS/LAZ by laspy, bad files by cutting or patching good ones. The truth is what was
written: the simulator's points moved by its poses (the quaternions come from scipy, not from the
reader), the stations it stood at, the intensities and colours drawn here.
"""
import json
import struct

import laspy
import numpy as np
import pye57
import pytest
from scipy.spatial.transform import Rotation

from conftest import simulated
from presure_addon.core.errors import ParameterError, ScanFileError
from presure_addon.core.io import read_scan
from test_cli import run

RNG = np.random.default_rng(13)


def refused_in_one_line(folder, cases):
    """Each {file name: (content, message)}: written, read, refused in one line naming the file."""
    for name, (content, message) in cases.items():
        path = folder / name
        path.write_bytes(content)
        with pytest.raises(ScanFileError, match=message) as caught:
            read_scan(path)
        assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value), name


def write_e57(path, scans):
    """scans: dicts of 'points' (scanner frame), 'rotation' (3x3, scanner -> file) and 'origin', plus
    optional per-point 'intensity', 'rgb' (uint8), 'row'/'column', 'invalid'."""
    with pye57.E57(str(path), mode="w") as e57:
        for scan in scans:
            p = np.asarray(scan["points"], float)
            data = {"cartesianX": p[:, 0], "cartesianY": p[:, 1], "cartesianZ": p[:, 2]}
            if "intensity" in scan:
                data["intensity"] = scan["intensity"]
            if "rgb" in scan:
                data.update(colorRed=scan["rgb"][:, 0], colorGreen=scan["rgb"][:, 1], colorBlue=scan["rgb"][:, 2])
            if "row" in scan:
                data.update(rowIndex=scan["row"], columnIndex=scan["column"])
            if "invalid" in scan:
                data["cartesianInvalidState"] = scan["invalid"].astype(np.int8) * 2
            x, y, z, w = Rotation.from_matrix(scan["rotation"]).as_quat()
            e57.write_scan_raw(data, rotation=np.array([w, x, y, z]), translation=np.asarray(scan["origin"], float))
    return path


def simulated_scans(name):
    """The simulator's halves with drawn intensity and colour: E57 scans and their truth."""
    scans = []
    for half in simulated(name).halves:
        n = len(half.points)
        scans.append({"points": half.points, "rotation": half.rotation, "origin": half.origin,
                      "intensity": RNG.uniform(0, 1, n).astype(np.float32),
                      "rgb": RNG.integers(0, 256, (n, 3)).astype(np.uint8)})
    return scans


def in_file_frame(scan):
    return scan["points"] @ scan["rotation"].T + scan["origin"]


def test_multi_station_e57_comes_back_in_the_common_frame_with_its_stations(tmp_path):
    scans = simulated_scans("room5")  # two stations: the second turned by about 180 degrees and shifted
    read = read_scan(write_e57(tmp_path / "room5.e57", scans))
    assert read.unit == "m" and len(read.stations) == 2
    assert read.points == pytest.approx(np.concatenate([in_file_frame(s) for s in scans]), abs=2e-5)
    assert read.stations == pytest.approx(np.array([s["origin"] for s in scans]), abs=1e-12)
    assert np.array_equal(read.station_index, np.repeat([0, 1], [len(s["points"]) for s in scans]))
    assert read.station_index.dtype == np.uint16 and read.points.dtype == np.float64
    # Each point's range from its own station is what the scanner measured in its own frame.
    ranges = np.linalg.norm(read.points - read.stations[read.station_index], axis=1)
    assert ranges == pytest.approx(np.concatenate([np.linalg.norm(s["points"], axis=1) for s in scans]), abs=2e-5)
    assert np.array_equal(read.extra["intensity"], np.concatenate([s["intensity"] for s in scans]))
    assert read.extra["intensity"].dtype == np.float32
    rgb = np.concatenate([s["rgb"] for s in scans]) / 255.0
    got = np.column_stack([read.extra[c] for c in ("red", "green", "blue")])
    assert got == pytest.approx(rgb, abs=1e-6) and got.dtype == np.float32


def test_e57_grid_and_invalid_points(tmp_path):
    rows, columns = np.meshgrid(np.arange(40), np.arange(60_000, 60_030), indexing="ij")  # beyond int16
    n = rows.size
    points = RNG.uniform((-4, -3, -1.4), (4, 3, 1.3), (n, 3))
    invalid = RNG.random(n) < 0.1
    scan = {"points": points, "rotation": np.eye(3), "origin": np.zeros(3), "row": rows.ravel(),
            "column": columns.ravel(), "invalid": invalid}
    read = read_scan(write_e57(tmp_path / "grid.e57", [scan]))
    assert read.points == pytest.approx(points[~invalid], abs=1e-5)
    assert np.array_equal(read.extra["row"], rows.ravel()[~invalid])
    assert np.array_equal(read.extra["column"], columns.ravel()[~invalid])
    assert read.stations.tolist() == [[0.0, 0.0, 0.0]] and "intensity" not in read.extra


def test_real_pcl_scan_written_to_e57_reads_back_equal(tmp_path, real_dir):
    pcd = read_scan(real_dir / "pcl-room-scans" / "room_scan1.pcd", units="m")
    turn = Rotation.from_euler("z", 40, degrees=True).as_matrix()
    scan = {"points": pcd.points, "rotation": turn, "origin": np.array([1.9, -0.4, 0.0])}
    read = read_scan(write_e57(tmp_path / "room_scan1.e57", [scan]))
    assert len(read.points) == len(pcd.points)
    assert read.points == pytest.approx(pcd.points @ turn.T + scan["origin"], abs=2e-6)
    assert read.stations == pytest.approx(np.array([[1.9, -0.4, 0.0]]))


def test_axes_and_subsampling_keep_stations_with_their_points(tmp_path):
    scans = simulated_scans("room5")
    path = write_e57(tmp_path / "room5.e57", scans)
    turned = read_scan(path, axes="y,-x,z", max_points=5000)
    swap = np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], float)
    assert turned.stations == pytest.approx(np.array([s["origin"] for s in scans]) @ swap.T)
    assert len(turned.points) == len(turned.station_index) == len(turned.extra["red"]) == 5000
    ranges = np.linalg.norm(turned.points - turned.stations[turned.station_index], axis=1)
    assert set(np.unique(turned.station_index)) == {0, 1}
    seen = np.concatenate([np.linalg.norm(s["points"], axis=1) for s in scans])
    assert np.isin(np.round(ranges, 4), np.round(seen, 4)).all()  # each point keeps its own station


def write_las(path, points, intensity, rgb=None, scale=0.0001):
    header = laspy.LasHeader(point_format=3 if rgb is not None else 1, version="1.2")
    header.scales, header.offsets = [scale] * 3, np.floor(points.min(axis=0))
    las = laspy.LasData(header)
    las.x, las.y, las.z = points[:, 0], points[:, 1], points[:, 2]
    las.intensity = intensity
    if rgb is not None:
        las.red, las.green, las.blue = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    las.write(str(path))
    return path


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_las_and_laz_round_trip_with_intensity_and_colour(tmp_path, suffix):
    half = simulated("room1").halves[0]
    points = half.points @ half.rotation.T + half.origin  # a registered cloud, as LAS holds
    n = len(points)
    intensity = RNG.integers(0, 65536, n).astype(np.uint16)
    rgb = RNG.integers(0, 65536, (n, 3)).astype(np.uint16)
    read = read_scan(write_las(tmp_path / f"room1{suffix}", points, intensity, rgb))
    assert read.points == pytest.approx(points, abs=0.00005 + 1e-9)  # half the scale step
    assert read.stations is None and read.station_index is None  # LAS records no scanner position
    assert np.array_equal(read.extra["intensity"], intensity.astype(np.float32))
    got = np.column_stack([read.extra[c] for c in ("red", "green", "blue")])
    assert got == pytest.approx(rgb / 65535.0, abs=1e-6)


def test_las_colours_stored_as_8_bit_are_read_as_8_bit(tmp_path):
    points = RNG.uniform((-4, -3, -1.4), (4, 3, 1.3), (500, 3))
    rgb = RNG.integers(0, 256, (500, 3)).astype(np.uint16)
    read = read_scan(write_las(tmp_path / "eight.las", points, np.zeros(500, np.uint16), rgb))
    assert read.extra["green"] == pytest.approx(rgb[:, 1] / 255.0, abs=1e-6)
    no_colour = read_scan(write_las(tmp_path / "grey.las", points, np.zeros(500, np.uint16)))
    assert set(no_colour.extra) == {"intensity"}


def test_files_are_recognised_by_their_signature(tmp_path):
    points = RNG.uniform((-4, -3, -1.4), (4, 3, 1.3), (500, 3))
    e57 = write_e57(tmp_path / "scan.e57", [{"points": points, "rotation": np.eye(3), "origin": np.zeros(3)}])
    las = write_las(tmp_path / "scan.las", points, np.zeros(500, np.uint16))
    for path, renamed in ((e57, "e57_scan.dat"), (las, "las_scan.dat")):
        moved = path.rename(tmp_path / renamed)
        assert read_scan(moved).points == pytest.approx(points, abs=1e-4)


def crc32c(data):
    """CRC-32C (Castagnoli), as E57 pages carry it: written here from the polynomial, not taken from libE57."""
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0x82F63B78 if crc & 1 else crc >> 1
        table.append(crc)
    crc = 0xFFFFFFFF
    for byte in data:
        crc = table[(crc ^ byte) & 0xFF] ^ (crc >> 8)
    return crc ^ 0xFFFFFFFF


def patched_e57(data, old, new):
    """The E57 bytes with every `old` replaced by `new` (same length) and the changed pages' checksums redone."""
    assert len(old) == len(new) and old in data
    data = bytearray(data)
    pages = set()
    at = data.find(old)
    while at >= 0:
        data[at:at + len(old)] = new
        pages |= {at // 1024, (at + len(new) - 1) // 1024}
        at = data.find(old, at + 1)
    for page in pages:
        start = page * 1024
        data[start + 1020:start + 1024] = struct.pack(">I", crc32c(bytes(data[start:start + 1020])))
    return bytes(data)


@pytest.fixture
def good_e57(tmp_path):
    points = RNG.uniform((-4, -3, -1.4), (4, 3, 1.3), (1000, 3))
    return write_e57(tmp_path / "good.e57", [{"points": points, "rotation": np.eye(3), "origin": np.zeros(3)}])


def test_bad_e57_files_are_one_line_errors(tmp_path, good_e57):
    data = good_e57.read_bytes()
    first_x = read_scan(good_e57).points[0, 0]  # stored as a float32 in the binary section
    cases = {
        "empty.e57": (b"", "empty file"),
        "cut.e57": (data[:len(data) // 2], "not a readable E57 file: size in file header not same as actual"),
        "lying.e57": (patched_e57(data, b'recordCount="1000"', b'recordCount="1400"'),
                      "E57 scan 0 promises 1400 points but its data holds 1000"),
        "fields.e57": (patched_e57(data, b"cartesianX", b"cartesianQ"),
                       "neither cartesian nor spherical coordinates \\(fields: cartesianQ, cartesianY"),
        "nan.e57": (patched_e57(data, struct.pack("<f", first_x), struct.pack("<f", np.nan)),
                    r"x is nan, not a finite number \(point 1\)"),
        "checksum.e57": (data[:3000] + bytes([data[3000] ^ 0xFF]) + data[3001:], "checksum"),
        "text.e57": (b"x y z\n" * 300, "not a readable E57 file"),
    }
    refused_in_one_line(tmp_path, cases)


def test_e57_without_scans(tmp_path):
    with pye57.E57(str(tmp_path / "none.e57"), mode="w"):
        pass
    with pytest.raises(ScanFileError, match="holds no scans"):
        read_scan(tmp_path / "none.e57")


def test_implausible_points_are_refused_as_from_every_reader(tmp_path):
    same = np.tile([1.0, 2.0, 0.5], (500, 1))
    with pytest.raises(ScanFileError, match="all 500 points are identical"):
        read_scan(write_e57(tmp_path / "same.e57", [{"points": same, "rotation": np.eye(3), "origin": np.zeros(3)}]))
    far = RNG.uniform((-4, -3, -1.4), (4, 3, 1.3), (500, 3))
    far[321] = [2e5, 0, 0]  # 200 km: beyond any room
    with pytest.raises(ScanFileError, match=r"coordinate 200000 m is beyond .* \(point 322\)"):
        read_scan(write_las(tmp_path / "far.las", far, np.zeros(500, np.uint16), scale=0.01))
    with pytest.raises(ScanFileError, match="only 50 points"):
        read_scan(write_las(tmp_path / "few.las", far[:50], np.zeros(50, np.uint16)))


def test_bad_las_files_are_one_line_errors(tmp_path):
    points = RNG.uniform((-4, -3, -1.4), (4, 3, 1.3), (1000, 3))
    las = write_las(tmp_path / "good.las", points, np.zeros(1000, np.uint16)).read_bytes()
    laz = write_las(tmp_path / "good.laz", points, np.zeros(1000, np.uint16)).read_bytes()
    count_at = 107  # LAS 1.2 header: legacy number of point records, uint32
    assert struct.unpack_from("<I", las, count_at)[0] == 1000
    format_at = 104  # point data format id, uint8
    # The LASzip VLR: a 54-byte record header (user id "laszip encoded" at byte 2), then the compressor, uint16.
    compressor_at = laz.index(b"laszip encoded") - 2 + 54
    assert struct.unpack_from("<H", laz, compressor_at)[0] in (2, 3)  # pointwise-chunked or layered-chunked
    cases = {
        "cut.las": (las[:-280], "truncated: header promises 1000 points but only 990 are present"),
        "more.las": (las[:count_at] + struct.pack("<I", 1200) + las[count_at + 4:],
                     "truncated: header promises 1200 points but only 1000"),
        "fewer.las": (las[:count_at] + struct.pack("<I", 800) + las[count_at + 4:],
                      "header promises 800 points but the data holds 1000"),
        "format.las": (las[:format_at] + bytes([42]) + las[format_at + 1:], "not a readable LAS/LAZ file"),
        "tiny.las": (las[:200], "not a readable LAS/LAZ file"),
        "cut.laz": (laz[:len(laz) - 2000], "LAZ data cannot be decompressed"),
        "codec.laz": (laz[:compressor_at] + struct.pack("<H", 9) + laz[compressor_at + 2:],
                      "LAZ data cannot be decompressed: Compressor type 9 is not valid"),
        "empty.laz": (b"", "empty file"),
    }
    refused_in_one_line(tmp_path, cases)


def test_units_other_than_metres_are_refused(good_e57):
    with pytest.raises(ParameterError, match="coordinates are metres"):
        read_scan(good_e57, units="cm")


@pytest.mark.parametrize("suffix", [".e57", ".laz"])
def test_convert_accepts_scanner_files(tmp_path, suffix):
    """One station at the origin (the pipeline's default): the room's size comes out as simulated."""
    sim = simulated("room1")
    half = sim.halves[0]
    path = tmp_path / f"room1{suffix}"
    if suffix == ".e57":
        write_e57(path, [{"points": half.points, "rotation": np.eye(3), "origin": np.zeros(3)}])
    else:
        write_las(path, half.points, np.zeros(len(half.points), np.uint16), scale=0.001)
    out = run("convert", path, "-o", tmp_path / "out")
    assert out.returncode == 0, out.stderr
    room = json.loads((tmp_path / "out" / "room1.report.json").read_text())["room"]
    assert room["height"] == pytest.approx(sim.truth.height, abs=0.02)


def test_a_one_station_e57_converts_from_its_recorded_station(tmp_path):
    """room1's scan placed in a site frame (turned about the vertical, 12 m and 30 m away): the file's
    pose is the scanner's station, so the room comes out as from the scan in its own frame."""
    half = simulated("room1").halves[0]
    turn = Rotation.from_euler("z", 37, degrees=True).as_matrix()
    write_e57(tmp_path / "site.e57", [{"points": half.points, "rotation": turn, "origin": [12.0, -30.0, 4.0]}])
    np.savetxt(tmp_path / "own.txt", half.points, fmt="%.5f")
    rooms = {}
    for name in ("site.e57", "own.txt"):
        done = run("convert", tmp_path / name, "-o", tmp_path / "out", "--units", "m")
        assert done.returncode == 0, done.stderr
        rooms[name] = json.loads((tmp_path / "out" / f"{name.split('.')[0]}.report.json").read_text())["room"]
    for key in ("length", "width", "height", "floor_area"):
        assert rooms["site.e57"][key] == pytest.approx(rooms["own.txt"][key], abs=0.002), key


