"""Confidence per wall and per room, and the warnings of a footprint closed by inference or a cloud
that reaches beyond the room (core/confidence.py), against the simulator's truth."""
import dataclasses
import functools
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO, scans_of
from presure_addon.core import geometry2d as g2
from presure_addon.core.confidence import FIT_OK, WallEvidence, assess_confidence, unseen_stretches
from presure_addon.core.io import read_scan
from presure_addon.core.model import CEILING, WALL, RoomModel, Wall
from presure_addon.core.noise import RANGE_NOISE
from presure_addon.core.pipeline import Pipeline, PipelineParams
from presure_addon.core.simulate.rooms import Box, Opening, SimRoom, _desk
from presure_addon.core.simulate.samples import simulate
from presure_addon.core.simulate.scanner import RigParams, levelled_frame

SAMPLES = REPO / "sample_scans"


@functools.lru_cache(maxsize=None)
def run(name):
    truth = json.loads((SAMPLES / f"{name}.truth.json").read_text())
    pipe = Pipeline([read_scan(SAMPLES / s) for s in truth["scans"]])
    result = pipe.run_all()
    return pipe, result, RoomModel.from_dict(truth["model"])


def confidence_codes(report):
    """The codes of the warnings this module's evidence raises, in order (registration, openings and sanity
    warn of other things in the same list)."""
    return [w["code"] for w in report["warnings"] if w["code"] in ("footprint_inferred", "free_space_leaves_room")]


def inputs(pipe, result):
    """What assess_confidence reads: every point, its label, its station and its range."""
    return result.points, result.labels, np.array(pipe.origins)[result.source], pipe._ranges()


def wall_on(model, a, b, within=0.05):
    """Index of the model's wall running along the true wall a-b (both ends within `within` of its line)."""
    for k, wall in enumerate(model.walls):
        p, q = model.footprint[wall.corners[0]], model.footprint[wall.corners[1]]
        mid = (p + q) / 2
        if g2.distance_to_segment(mid[None], a, b)[0] < within and abs(np.linalg.norm(q - p) - np.linalg.norm(b - a)) < 0.1:
            return k
    raise AssertionError(f"no wall along {a} - {b}")


def assess(model, points, labels, stations, ranges):
    return assess_confidence(model, points, labels, stations, ranges, RANGE_NOISE)


def without(mask, points, labels, stations, ranges):
    return points[~mask], labels[~mask], stations[~mask], ranges[~mask]


def near_stretch(points, a, b, start, end, reach=0.3):
    """Points within `reach` in plan of the true wall a-b between `start` and `end` metres along it."""
    along = (b - a) / np.linalg.norm(b - a)
    t = (points[:, :2] - a) @ along
    return (g2.distance_to_segment(points[:, :2], a, b) < reach) & (t >= start) & (t <= end)


# Room 4's wall at the end of the L's leg, 4.1 m, no door or window in it (a window's span counts
# as seen by the beams it was found with, whatever points are taken away): in full view of the
# station, nothing tall before it.
ROOM4_WALL = (np.array([2.3866, 3.7422]), np.array([-1.651, 4.4547]))


def test_a_wall_in_full_view_has_high_confidence_and_the_room_too():
    pipe, result, truth = run("room4")
    confidence = pipe.confidence
    k = wall_on(result.model, *ROOM4_WALL)
    # Returns every 1.3 degrees along its whole length, a few centimetres of scatter, thousands of
    # points: each term near 1, corners aside.
    assert confidence.walls[k].confidence >= 0.9
    assert result.report["room"]["walls"][k]["confidence"] == round(confidence.walls[k].confidence, 3)
    # Every wall of the L is seen from the middle of the room and the ceiling all over it.
    assert result.report["room"]["confidence"] >= 0.9
    # nothing inferred, no free space beyond the room (the end of a wall seen edge-on from the station is
    # too coarsely sampled for doors and windows: openings_unresolved, which says nothing of the outline)
    assert confidence_codes(result.report) == []


def test_the_closing_line_of_a_partial_scan_has_low_confidence():
    pipe, result, truth = run("room1")
    # The truth's footprint is the part the scan covers: its edge on x = 0 is the line through
    # the scanner the scan ends on, which no beam can see.
    fp = truth.footprint
    closing = next(k for k in range(len(fp)) if abs(fp[k][0]) < 1e-3 and abs(fp[(k + 1) % len(fp)][0]) < 1e-3)
    k = wall_on(result.model, fp[closing], fp[(closing + 1) % len(fp)])
    walls = result.report["room"]["walls"]
    assert walls[k]["confidence"] <= 0.3 and not walls[k]["observed"]
    assert all(w["confidence"] >= 0.9 for j, w in enumerate(walls) if j != k)
    # Its stretch is the scan's extent, flagged by `partial`: not a warning.
    assert result.report["room"]["partial"] and result.report["warnings"] == []
    # A quarter of the outline (3.5 of 15.1 m) is inferred: the room's confidence is about 0.77.
    assert result.report["room"]["confidence"] == pytest.approx(1 - 3.5 / 15.08, abs=0.03)


def test_confidence_falls_as_a_growing_stretch_of_a_wall_is_hidden():
    pipe, result, _ = run("room4")
    data = inputs(pipe, result)
    a, b = ROOM4_WALL
    k = wall_on(result.model, a, b)
    length = np.linalg.norm(b - a)
    seen = []
    for share in (0.0, 0.2, 0.4, 0.6, 0.8, 1.0):
        hidden = near_stretch(data[0], a, b, -1.0, share * length)
        evidence = assess(result.model, *without(hidden, *data)).walls[k]
        seen.append(evidence.confidence)
        # The share hidden is the share no return shows (a return covers about 8 cm beside it here).
        assert evidence.seen == pytest.approx(1 - share, abs=0.04)
    assert all(later < earlier for earlier, later in zip(seen, seen[1:]))
    assert seen[-1] == 0.0


def test_the_room_loses_a_hidden_walls_share_of_its_confidence():
    pipe, result, _ = run("room4")
    data = inputs(pipe, result)
    a, b = ROOM4_WALL
    before = assess(result.model, *data)
    after = assess(result.model, *without(near_stretch(data[0], a, b, -1.0, 99.0), *data))
    # The wall is 4.1 of the L's 27.8 m of walls, each seen whole: the length-weighted mean loses
    # that share, and at most 0.3 m more of each neighbour, hidden with it near the corners.
    total = sum(e.length for e in before.walls)
    assert 4.1 / total - 0.005 <= before.room - after.room <= (4.1 + 0.6) / total + 0.005


def test_a_ceiling_seen_over_little_of_the_room_lowers_its_confidence():
    pipe, result, _ = run("room1")
    data = inputs(pipe, result)
    before = assess(result.model, *data)
    # Room 1's ceiling kept over the first 0.9 m of its 4.04 m from the scanner: 4 of its 16 columns
    # of 0.25 m cells, a quarter, below the 30 % the ceiling term asks for: it is 0.25 / 0.3.
    far_ceiling = (data[1] == CEILING) & (data[0][:, 0] >= 0.9)  # short of the cells' edge at 1 m
    after = assess(result.model, *without(far_ceiling, *data))
    assert after.room == pytest.approx(before.room * 0.25 / 0.3, abs=0.02)
    assert before.ceiling_cover > 0.95


def test_a_wall_modelled_off_its_points_loses_fit():
    pipe, result, _ = run("room4")
    model = result.model
    k = wall_on(model, *ROOM4_WALL)
    i, j = model.walls[k].corners
    p, q = model.footprint[i], model.footprint[j]
    outward = np.array([(q - p)[1], -(q - p)[0]]) / np.linalg.norm(q - p)
    moved = model.footprint.copy()
    moved[[i, j]] += 0.04 * outward
    evidence = assess(dataclasses.replace(model, footprint=moved), *inputs(pipe, result)).walls[k]
    # 4 cm is two range sigmas at 3 m (0.01 + 0.003 * 3 = 1.9 cm): the RMS passes FIT_OK sigmas.
    assert evidence.rms_sigma > 1.5 and evidence.fit < 0.85
    assert pipe.confidence.walls[k].fit == 1.0


def test_the_terms_by_hand():
    wall = WallEvidence(length=4.0, unseen=[(0.0, 1.0), (3.5, 4.0)], rms_sigma=2 * FIT_OK, points=25)
    assert (wall.seen, wall.fit, wall.support) == (0.625, 0.5, 0.5)
    assert wall.confidence == pytest.approx(0.625 * 0.5 * 0.5)
    assert WallEvidence(4.0, [], 0.8, 3000).confidence == 1.0


def test_unseen_stretches_run_on_round_corners():
    square = RoomModel(np.array([[1, -2], [5, -2], [5, 2], [1, 2]], float), -1.0, [],
                       [Wall((k, (k + 1) % 4)) for k in range(4)])
    evidence = [WallEvidence(4.0, [(0.0, 0.5), (2.0, 2.5)], 1.0, 500), WallEvidence(4.0, [], 1.0, 500),
                WallEvidence(4.0, [(3.0, 4.0)], 1.0, 500), WallEvidence(4.0, [(0.0, 1.0), (3.2, 4.0)], 1.0, 500)]
    # Wall 2's last metre runs on into wall 3's first; wall 3's last 0.8 m into wall 0's first 0.5 m.
    runs = unseen_stretches(square, evidence)
    assert [[(k, round(m, 3)) for k, m in run] for run in runs] == [[(3, 0.8), (0, 0.5)], [(0, 0.5)],
                                                                    [(2, 1.0), (3, 1.0)]]


def test_a_stretch_no_beam_saw_is_a_warning_naming_the_wall():
    pipe, result, _ = run("room4")
    data = inputs(pipe, result)
    a, b = ROOM4_WALL
    k = wall_on(result.model, a, b)
    short = assess(result.model, *without(near_stretch(data[0], a, b, 1.5, 2.5), *data))
    assert short.warnings == []  # 1 m: below 1.5 m
    long = assess(result.model, *without(near_stretch(data[0], a, b, 0.8, 3.3), *data))
    assert [w["code"] for w in long.warnings] == ["footprint_inferred"]
    message = long.warnings[0]["message"]
    assert f"wall {k} (" in message
    metres = float(message.split("along ")[1].split(" m")[0])
    assert metres == pytest.approx(2.5, abs=0.15)


def test_room5s_corners_behind_a_chair_are_warned_and_really_unseen():
    pipe, result, _ = run("room5")
    warnings = result.report["warnings"]
    # Chair backs 0.6-0.9 m from the rig hide the corners beyond them from floor to ceiling, in both halves.
    assert confidence_codes(result.report) == ["footprint_inferred"] * 2
    # Independently of the labels: hardly any input point lies within 0.2 m of the unseen stretches.
    model = result.model
    for evidence, wall in zip(pipe.confidence.walls, model.walls):
        p, q = model.footprint[wall.corners[0]], model.footprint[wall.corners[1]]
        for start, end in evidence.unseen:
            if end - start >= 1.0:
                inner = near_stretch(result.points, p, q, start + 0.15, end - 0.15, reach=0.2)
                assert np.count_nonzero(inner) <= 2


def two_rooms(gap=2.0):
    """Two 5 x 4.4 m offices side by side; the partition has an opening `gap` wide under a lintel."""
    fp = np.array([[0, 0], [10.0, 0], [10.0, 4.4], [0, 4.4]], float)
    lo, hi = 2.2 - gap / 2, 2.2 + gap / 2
    partition = [Box((5.0, lo / 2), (0.1, lo), 0.0, 2.7, label=WALL),
                 Box((5.0, (hi + 4.4) / 2), (0.1, 4.4 - hi), 0.0, 2.7, label=WALL),
                 Box((5.0, 2.2), (0.1, gap), 2.1, 2.7, label=WALL)]
    return SimRoom("two_rooms", "Two offices side by side", fp, 2.7, np.array([2.4, 2.0, 0.45]), 20.0, full=True,
                   furniture=partition + _desk(1.2, 0.5, 0.0), openings=[Opening(0, 1.0, 3.0, 0.9, 2.1, "blinds")],
                   turn_error_deg=2.0, turn_offset=(0.02, -0.03))


def corridors():
    """An office with wide doors on three sides, each into a corridor."""
    fp = np.array([[0, 0], [5.0, 0], [5.0, 4.4], [0, 4.4]], float)
    return SimRoom("corridors", "Office opening into corridors on three sides", fp, 2.7, np.array([2.4, 2.0, 0.45]),
                   20.0, full=True, furniture=_desk(1.2, 0.5, 0.0),
                   openings=[Opening(1, 1.0, 3.4, 0.0, 2.3, "door"), Opening(2, 1.0, 3.6, 0.0, 2.3, "door"),
                             Opening(3, 0.8, 3.2, 0.0, 2.3, "door")], turn_error_deg=2.0, turn_offset=(0.02, -0.03))


@pytest.mark.parametrize("room", [two_rooms(), corridors()], ids=["two rooms", "corridors"])
def test_a_cloud_reaching_into_other_spaces_is_a_warning(room):
    result = Pipeline(scans_of(simulate(room, seed=7))).run_all()
    # The model is the room around the scanner, 5 x 4.4 m ...
    assert result.model.length_width == pytest.approx((5.0, 4.4), abs=0.05)
    # ... and the floor beyond it, seen through the openings, is over a third of its area.
    assert confidence_codes(result.report) == ["free_space_leaves_room"]


def test_a_door_into_a_corridor_is_not_several_rooms():
    # The sample rooms and the room classes with the widest view beyond: Room 1's door beside the
    # scanner, a 2.6 m opening into a corridor, a glazed wall (floor seen beyond: 19 %, 11 %, 8 %).
    for name in ("room1", "room2", "room3", "room4", "room5"):
        assert "free_space_leaves_room" not in [w["code"] for w in run(name)[1].report["warnings"]]
    from presure_addon.core.simulate.room_classes import ROOM_CLASSES
    for name in ("wide_opening", "glass_wall"):
        room_class = ROOM_CLASSES[name]
        sim = simulate(room_class.build(), seed=room_class.seeds[0], rig=room_class.rig)
        codes = [w["code"] for w in Pipeline(scans_of(sim)).run_all().report["warnings"]]
        assert "free_space_leaves_room" not in codes, name


def test_each_warning_is_one_line_on_stderr(tmp_path):
    sim = simulate(two_rooms(), seed=7)
    files = []
    for k, half in enumerate(sim.halves):
        files.append(tmp_path / f"two_rooms_{'ab'[k]}.txt")
        np.savetxt(files[-1], half.points, fmt="%.4f")
    done = subprocess.run([sys.executable, "-m", "presure_addon", "convert", *map(str, files), "--units", "m",
                           "-o", str(tmp_path / "out"), "-q"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    warnings = json.loads((tmp_path / "out" / "two_rooms.report.json").read_text())["warnings"]
    assert done.stderr == "".join(f"presure: warning: two_rooms: {w['message']}\n" for w in warnings)
    assert confidence_codes({"warnings": warnings}) == ["free_space_leaves_room"]


def test_the_second_pcl_scan_looks_into_the_adjoining_spaces(real_dir):
    # Both stations stand in the main room; the second looks through its wide openings into the
    # spaces beyond (README, Real scans), where a third of the room's area more floor is seen.
    for name, warned in (("room_scan1", False), ("room_scan2", True)):
        pipe = Pipeline([read_scan(real_dir / "pcl-room-scans" / f"{name}.pcd")])
        codes = [w["code"] for w in pipe.run_all().report["warnings"]]
        assert ("free_space_leaves_room" in codes) == warned, name


def true_inputs(sim):
    """What assess_confidence reads, from the simulator alone: every return in SCAN_A's levelled frame
    (the truth model's), its true label, its half's true station and its range."""
    to_a, origin_a = levelled_frame(sim.halves[0].rotation), sim.halves[0].origin
    points = np.vstack([(h.points @ h.rotation.T + h.origin - origin_a) @ to_a.T for h in sim.halves])
    stations = np.vstack([np.repeat([(h.origin - origin_a) @ to_a.T], len(h.points), axis=0) for h in sim.halves])
    ranges = np.concatenate([np.linalg.norm(h.points, axis=1) for h in sim.halves])
    return points, sim.labels, stations, ranges


def test_a_denser_scan_weighs_the_same():
    # Room 5 from the thesis rig and from one twice as fine both ways (half the pan and beam steps:
    # four times the returns, beyond the MAX_POINTS that are weighed), scored on the true model with
    # the true labels, so only confidence's weighing of the returns is under test. Room 5's chair
    # backs hide parts of three walls, so their `seen` is well below 1 and moves if fewer sweeps or
    # one half's returns were weighed.
    thesis, fine = (simulate("room5", seed=0, rig=rig) for rig in (RigParams(), RigParams(pan_steps=281, beam_step_deg=0.5)))
    coarse, dense = (assess(sim.truth, *true_inputs(sim)) for sim in (thesis, fine))
    assert len(fine.labels) > max(150_000, 3.5 * len(thesis.labels))
    assert min(w.confidence for w in coarse.walls) < 0.7
    # Measured: room 0.807 (thesis) vs 0.812 (fine), walls within 0.014. The finer rig does see a
    # little more wall between the chair backs, and the thesis rig alone moves a wall by up to 0.02
    # between seeds, hence the bounds; weighing only the first MAX_POINTS returns (half A and part of
    # half B) instead of every k-th gives room 0.70 and walls up to 0.22 off.
    assert dense.room == pytest.approx(coarse.room, abs=0.015)
    assert [w.confidence for w in dense.walls] == pytest.approx([w.confidence for w in coarse.walls], abs=0.03)


def test_confidence_does_not_depend_on_where_the_cloud_s_origin_is():
    pipe, _, _ = run("room1")
    scan = read_scan(SAMPLES / "room1_a.txt")
    moved = dataclasses.replace(scan, points=scan.points + [2.5, 1.4, 0.3])
    again = Pipeline([moved], PipelineParams(stations=((2.5, 1.4, 0.3),)))
    again.run_all()
    assert again.confidence.room == pytest.approx(pipe.confidence.room, abs=1e-6)
    assert [w.confidence for w in again.confidence.walls] == pytest.approx([w.confidence for w in pipe.confidence.walls],
                                                                          abs=1e-6)
