"""A room from several stations (issue 13): registered clouds, one room, each point seen from its own station.

The simulated Room 5 (trapezium, pillar, two windows, a door, table and chairs) is scanned by the
thesis rig from three places in it (core/simulate/stations.py), each a full turn (two halves) at
its own height and heading, and written as one E57 in the simulator's world frame, every half
with its true pose: the file is registered and the pipeline must not register it again. The truth
is the simulator's room in that world frame; the model's frame is levelled and centred on the
station the report names (`registration.centred_on`), so a model point p is the world point
p + that station (the world is level: the levelling's turn is 0.004 degrees, 0.4 mm at 6 m). The figures:
`.venv/bin/python benchmarks/bench_pipeline.py stations`.
"""
import functools
import json

import numpy as np
import pytest

from presure_addon.core import geometry2d as g2
from presure_addon.core.errors import ParameterError, ScanFileError
from presure_addon.core.io import Scan, read_scan
from presure_addon.core.labels import label_points
from presure_addon.core.model import CEILING, CLUTTER, COLUMN, FLOOR, NOISE, WALL
from presure_addon.core.pipeline import Pipeline, PipelineParams
from presure_addon.core.simulate.room_classes import ROOM_CLASSES
from presure_addon.core.simulate.rooms import get_room
from presure_addon.core.simulate.stations import L_OFFICE_STATIONS, ROOM5_STATIONS, scan_from_stations
from conftest import layered_model, simulated
from test_cli import run
from test_readers_e57_las import patched_e57, write_e57, write_las

STRUCTURE = (FLOOR, CEILING, WALL, COLUMN)


@functools.lru_cache(maxsize=None)
def three_stations():
    """Room 5, and its six halves from three stations as E57 scans ({points, rotation, origin}) and true labels."""
    room = get_room("room5")
    halves = scan_from_stations(room, ROOM5_STATIONS)
    return room, [{"points": h.points, "rotation": h.rotation, "origin": h.origin} for h in halves], \
        [h.labels for h in halves]


def converted(folder, order=(0, 1, 2, 3, 4, 5)):
    """(room, Pipeline result, true labels in the file's order, the station the model is centred on)
    of the E57 with its halves in `order`."""
    room, scans, labels = three_stations()
    folder.mkdir(parents=True, exist_ok=True)
    path = write_e57(folder / "room5_stations.e57", [scans[k] for k in order])
    result = Pipeline([read_scan(path)]).run_all()
    centre = scans[order[result.report["registration"]["centred_on"]]]["origin"]
    return room, result, np.concatenate([labels[k] for k in order]), centre


@pytest.fixture(scope="module")
def from_three_stations(tmp_path_factory):
    return converted(tmp_path_factory.mktemp("stations"))


def in_world(model_xy, centre):
    return np.asarray(model_xy) + centre[:2]


def test_three_stations_in_one_e57_are_one_room_as_simulated(from_three_stations):
    room, result, true, centre = from_three_stations
    model, truth = result.model, room.truth_model()
    footprint = in_world(model.footprint, centre)
    corners = [np.linalg.norm(truth.footprint - c, axis=1).min() for c in footprint]
    # The single-station targets (docs/benchmarks.md: IoU >= 0.99, corners <= 1.5 cm, height <= 1 cm;
    # Room 5 from one station: 0.9972, 0.75 cm, 0.33 cm). Measured here: 0.9986, 0.29 cm, 0.30 cm.
    assert len(footprint) == 4 and not model.partial
    assert g2.polygon_iou(footprint, truth.footprint) >= 0.995
    assert np.median(corners) <= 0.01 and max(corners) <= 0.015
    assert abs(model.height - room.height) <= 0.01  # the rig's range bias is 3 mm
    assert abs(model.floor_z - (-centre[2])) <= 0.01  # the floor 0.45 m below that station
    pillar = room.truth_model().columns[0].polygon
    assert [g2.polygon_iou(in_world(c.polygon, centre), pillar) > 0.5 for c in model.columns] == [True]
    labels = result.labels
    # Noise recall and structure lost, as the benchmark scores them (targets >= 97 %, <= 0.5 %;
    # measured 0.986 and 0.0016).
    assert np.mean(labels[true == NOISE] == NOISE) >= 0.97
    assert np.mean(labels[np.isin(true, STRUCTURE)] == NOISE) <= 0.005
    report = result.report
    assert "rotation_deg" not in report["registration"] and report["registration"]["from_file"] is True
    assert [s["position_m"] for s in report["stations"][::2]] == [list(p) for p, _ in ROOM5_STATIONS]
    assert sum(s["points"] for s in report["stations"]) == len(labels)


def test_returns_seen_through_the_windows_and_the_door_are_noise(from_three_stations):
    """A return 0.2 m beyond the true walls is outside the walls' labelling tolerance (3.5 cm + 0.6 %
    of its range) unless measured from over 27.5 m, and the model's walls are within 1.5 cm of the
    true ones: what the simulator puts outside (a corridor 1.8 m deep behind the door, a facade 12 m
    beyond the windows) is all noise, from whichever station it was seen."""
    room, result, true, centre = from_three_stations
    world = in_world(result.points[:, :2], centre)
    footprint = room.truth_model().footprint
    beyond = ~g2.point_in_polygon(world, footprint) & (g2.distance_to_boundary(world, footprint) > 0.2)
    seen_from = result.report["stations"]
    assert beyond.sum() > 1000  # the beams the blinds, the glass and the door let out
    assert np.all(result.labels[beyond] == NOISE)
    assert len({int(s) for s in np.repeat(np.arange(len(seen_from)), [s["points"] for s in seen_from])[beyond]}) == 6


def test_doors_and_windows_are_found_from_every_station(from_three_stations):
    room, result, _, centre = from_three_stations
    truth = []
    for opening in room.openings:
        p, t, _ = room.wall_frame(opening.wall)
        truth.append((opening.wall, "door" if opening.kind == "door" else "window",
                      p + t * opening.t0, p + t * opening.t1, opening.z0, opening.z1))
    found = [(o.wall, o.kind, in_world(o.start, centre), in_world(o.end, centre), o.sill, o.head)
             for o in result.model.openings]
    assert sorted((w, k) for w, k, *_ in found) == sorted((w, k) for w, k, *_ in truth)
    ends, heights = [], []
    for wall, kind, a, b, sill, head in truth:
        _, _, fa, fb, fsill, fhead = next(f for f in found if f[:2] == (wall, kind)
                                          and min(np.linalg.norm(f[2] - a), np.linalg.norm(f[3] - a)) < 0.5)
        ends += sorted([np.linalg.norm(fa - a), np.linalg.norm(fb - a)])[:1] + \
            sorted([np.linalg.norm(fa - b), np.linalg.norm(fb - b)])[:1]
        heights += [abs(fsill - sill)] + [abs(fhead - head)]
    # Room 5 from its one station, as two halves (docs/benchmarks.md, bench_openings.py 3 4): ends median
    # 2.5 cm, worst 5.4 cm, each within one beam spacing. From three stations
    # every window end is seen square from one of them: measured median 0.2 cm, worst 7.7 cm (the
    # door's ends); sill and head worst 10 cm, the door's head, where the report gives 6.4 cm between beams.
    assert np.median(ends) <= 0.02 and max(ends) <= 0.08
    assert max(heights) <= 0.105


def test_the_room_does_not_depend_on_which_station_the_file_lists_first(tmp_path, from_three_stations):
    _, ours, _, centre = from_three_stations
    order = (4, 5, 2, 3, 0, 1)
    _, theirs, _, their_centre = converted(tmp_path, order)
    # Either way the model is centred on the station by the window wall, nearest the room's middle.
    assert np.array_equal(centre, their_centre) and list(centre) == list(ROOM5_STATIONS[0][0])
    a, b = in_world(ours.model.footprint, centre), in_world(theirs.model.footprint, their_centre)
    # Only the fitting stages' random sample of 150,000 of the 150,031 returns differs (drawn in the
    # file's order): measured 0.2 mm between the outlines, the same height, one label in 150,031.
    assert max(np.linalg.norm(a - c, axis=1).min() for c in b) <= 0.001
    assert abs(ours.model.height - theirs.model.height) <= 0.001
    assert abs((ours.model.floor_z + centre[2]) - (theirs.model.floor_z + their_centre[2])) <= 0.001
    # The same label for the same return (the points come in the file's order).
    sizes = [len(s["points"]) for s in three_stations()[1]]
    starts = np.cumsum([0] + sizes)
    reordered = np.concatenate([ours.labels[starts[k]:starts[k + 1]] for k in order])
    assert np.mean(reordered == theirs.labels) >= 0.9999


def test_an_l_is_the_l_whichever_of_its_stations_the_file_lists_first():
    """The L office (room_classes.py, its heavy-tailed rig) from where its legs meet, which sees the
    whole L, and from the far leg, which does not. The footprint is what the model's centre station
    sees as outermost, so the pipeline centres on the station nearest the middle of what they saw:
    listed second, it is still the one. Single-station L office (docs/benchmarks.md, registered
    halves): IoU 0.990, corners 0.58-0.63 cm; measured here 0.9984 and 0.32 cm, in either order."""
    l_office = ROOM_CLASSES["l_office"]
    room = l_office.build()
    halves = scan_from_stations(room, L_OFFICE_STATIONS, rig=l_office.rig)
    truth = room.truth_model()
    for order in ((0, 1, 2, 3), (2, 3, 0, 1)):
        chosen = [halves[k] for k in order]
        scan = Scan(np.vstack([h.points @ h.rotation.T + h.origin for h in chosen]), "l_office.e57", "m",
                    ["x", "y", "z"], {}, stations=np.array([h.origin for h in chosen]),
                    station_index=np.repeat(np.arange(4), [len(h.points) for h in chosen]).astype(np.uint16))
        result = Pipeline([scan]).run_all()
        centre = chosen[result.report["registration"]["centred_on"]].origin
        assert list(centre) == list(L_OFFICE_STATIONS[0][0])
        footprint = in_world(result.model.footprint, centre)
        corners = [np.linalg.norm(truth.footprint - c, axis=1).min() for c in footprint]
        assert len(footprint) == 6 and g2.polygon_iou(footprint, truth.footprint) >= 0.995
        assert max(corners) <= 0.015 and abs(result.model.height - room.height) <= 0.01


def test_a_station_left_without_points_takes_no_part(from_three_stations):
    """A station can keep no points (read_scan's max_points drops a small scan, or every point of a
    scan is flagged invalid): 50 m away, it is neither refused as another room nor the centre."""
    room, scans, _ = three_stations()
    _, result, _, centre = from_three_stations
    scan = Scan(np.vstack([s["points"] @ s["rotation"].T + s["origin"] for s in scans]), "with_empty.e57", "m",
                ["x", "y", "z"], {}, stations=np.array([s["origin"] for s in scans] + [[50.0, 0.0, 0.45]]),
                station_index=np.repeat(np.arange(6), [len(s["points"]) for s in scans]).astype(np.uint16))
    with_empty = Pipeline([scan]).run_all()
    assert with_empty.report["stations"][6]["points"] == 0
    assert scans[with_empty.report["registration"]["centred_on"]]["origin"].tolist() == list(centre)
    # The same room as from the file without it (which holds the points to about 20 microns).
    assert np.abs(with_empty.model.footprint - result.model.footprint).max() <= 0.0005


def test_a_floor_return_is_judged_along_the_beam_from_its_own_station():
    """Hand-computed: a station 0.1 m above the frame's origin (0.55 m above the floor at z = -0.45)
    sees the floor at plan (4, 0) from range sqrt(4**2 + 0.5335**2) = 4.0354 m, under a tolerance of
    3.5 cm + 0.6 % of that = 5.921 cm. Along its beam the floor band is 1 cm + 5.921 cm x 0.5335 / 4.0354
    = 1.783 cm; from a station at the origin it would be 1 cm + 5.921 cm x 0.4335 / 4.0354 = 1.636 cm.
    A return 1.65 cm above the floor is floor seen from its own station, clutter from the origin's."""
    point = np.array([[4.0, 0.0, -0.45 + 0.0165]])
    ranges = np.linalg.norm(point - [0.0, 0.0, 0.1], axis=1)
    assert ranges[0] == pytest.approx(4.03542, abs=1e-5)
    keep = np.ones(1, bool)
    assert label_points(point, ranges, keep, layered_model(), station_z=np.array([0.1])).tolist() == [FLOOR]
    assert label_points(point, ranges, keep, layered_model()).tolist() == [CLUTTER]


def test_the_halves_of_one_station_with_their_poses_are_not_registered_again(tmp_path):
    """Room 5's sample halves as the simulator posed them (the second turned by 180 - 4.1 degrees and
    shifted by 1.8 cm): the file's registration is the truth, so the room is as simulated."""
    sim = simulated("room5")
    path = write_e57(tmp_path / "room5.e57", [{"points": h.points, "rotation": h.rotation, "origin": h.origin}
                                               for h in sim.halves])
    result = Pipeline([read_scan(path)]).run_all()
    registration = result.report["registration"]
    assert registration == {"from_file": True, "stations": 2, "centred_on": registration["centred_on"]}
    centre = sim.halves[registration["centred_on"]].origin
    truth = sim.room.truth_model()
    assert g2.polygon_iou(in_world(result.model.footprint, centre), truth.footprint) >= 0.995
    assert abs(result.model.height - truth.ceilings[0].height) <= 0.01


def test_several_registered_files_with_their_stations_are_one_room(tmp_path):
    """The first station's turn as an E57 (which records it), the other two as LAS files with
    --station each: the room is the one the single E57 of all three gives."""
    room, scans, _ = three_stations()
    write_e57(tmp_path / "first.e57", scans[:2])
    args = []
    for k in (1, 2):
        world = np.vstack([s["points"] @ s["rotation"].T + s["origin"] for s in scans[2 * k:2 * k + 2]])
        write_las(tmp_path / f"station{k}.las", world, np.zeros(len(world), np.uint16), scale=0.001)
        args += ["--station", *map(str, ROOM5_STATIONS[k][0])]
    files = [tmp_path / n for n in ("first.e57", "station1.las", "station2.las")]
    done = run("convert", *files, "--registered", *args, "-o", tmp_path / "out", "--name", "room5")
    assert done.returncode == 0, done.stderr
    assert "4 stations registered in the files" in done.stdout  # the E57 holds two halves
    report = json.loads((tmp_path / "out" / "room5.report.json").read_text())
    assert [s["scan"] for s in report["stations"]] == [str(f) for f in (files[0], files[0], files[1], files[2])]
    stations = [scans[0]["origin"], scans[1]["origin"], *(np.array(p) for p, _ in ROOM5_STATIONS[1:])]
    footprint = in_world(np.array(report["room"]["footprint"]), stations[report["registration"]["centred_on"]])
    truth = room.truth_model()
    corners = [np.linalg.norm(truth.footprint - c, axis=1).min() for c in footprint]
    assert g2.polygon_iou(footprint, truth.footprint) >= 0.995 and max(corners) <= 0.015
    assert abs(report["room"]["height"] - room.height) <= 0.01
    labels = np.loadtxt(tmp_path / "out" / "room5.labels.txt", dtype=int)
    assert len(labels) == sum(len(s["points"]) for s in scans)


def refused(done, *words):
    assert done.returncode == 1, done.stderr
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("presure: error: ")
    for word in words:
        assert word in done.stderr, done.stderr


def test_stations_of_two_rooms_50_m_apart_are_refused_in_one_line(tmp_path):
    room5, room2 = simulated("room5").halves[0], simulated("room2").halves[0]
    path = write_e57(tmp_path / "two_rooms.e57", [
        {"points": room5.points, "rotation": room5.rotation, "origin": room5.origin},
        {"points": room2.points, "rotation": room2.rotation, "origin": room2.origin + [50.0, 0.0, 0.0]}])
    refused(run("convert", path, "-o", tmp_path / "out"), str(path), "station 1 at (50.12, 1.75, 0.45) m",
            "saw nothing of each other's surroundings", "one room")
    assert not (tmp_path / "out").exists()
    with pytest.raises(ScanFileError, match="nearest return 31.8 m away"):  # room2's far wall from room5's station
        Pipeline([read_scan(path)]).run_all()


def test_a_station_pose_of_nan_is_refused_naming_the_file(tmp_path):
    """libE57 reads a pose value written as 'nan' as 0: the station would move to the origin unseen.
    Both halves of the second station stand at x = 1.6; the first of them, scan 2, is named."""
    good = write_e57(tmp_path / "good.e57", three_stations()[1][:4]).read_bytes()
    third = good.index(b'<x type="Float">', [m for m in range(len(good)) if good.startswith(b"<translation", m)][2])
    start = third + len(b'<x type="Float">')
    value = good[start:good.index(b"<", start)]
    assert float(value) == ROOM5_STATIONS[1][0][0] and len(value) >= 3  # the third half's station, x = 1.6
    bad = tmp_path / "nan.e57"
    bad.write_bytes(patched_e57(good, good[start - 16:start + len(value) + 1],
                                good[start - 16:start] + b"nan".ljust(len(value)) + b"<"))
    refused(run("convert", bad, "-o", tmp_path / "out"), f"{bad}: E57 scan 2 has an unusable pose: its "
            "translation x is 'nan', not a finite number")


def test_bad_stations_and_flags_are_one_line_errors(tmp_path):
    room, scans, _ = three_stations()
    e57 = write_e57(tmp_path / "first.e57", scans[:2])
    world = scans[2]["points"] @ scans[2]["rotation"].T + scans[2]["origin"]
    las = write_las(tmp_path / "second.las", world, np.zeros(len(world), np.uint16), scale=0.001)
    out = tmp_path / "out"
    refused(run("convert", e57, las, "--registered", "--station", "nan", "4.8", "0.55", "-o", out),
            f"{las}: station (nan, 4.8, 0.55) is not a finite position")
    refused(run("convert", e57, las, "--registered", "-o", out),
            f"one --station per file that records none, in order ({las}): 0 given for 1")
    refused(run("convert", e57, las, "-o", out), f"{e57}: 2 stations registered in the file's frame",
            "give --registered")
    refused(run("convert", e57, "--station", "1", "2", "0.5", "-o", out), "the file records its 2 stations")
    refused(run("convert", e57, las, "--registered", "--each", "-o", out), "give one")
    assert not out.exists()
    with pytest.raises(ParameterError, match="one station per scan: 1 given for 2"):
        Pipeline([read_scan(e57), read_scan(las)], PipelineParams(registered=True, stations=((0.0, 0.0, 0.0),)))
