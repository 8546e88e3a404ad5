"""Doors, windows and glass found in the walls, against the simulator's truth (its openings moved into
SCAN_A's levelled frame by the simulator's own poses, never by the detector)."""
import functools

import numpy as np
import pytest

from conftest import scans_of
from presure_addon.core.model import NOISE, WALL, RoomModel
from presure_addon.core.openings import _Station
from presure_addon.core.pipeline import Pipeline
from presure_addon.core.simulate.openings import OPENING_ROOMS, edge_spacing
from presure_addon.core.simulate.rooms import get_room
from presure_addon.core.simulate.raycast import build_scene, first_hits
from presure_addon.core.simulate.samples import simulate
from presure_addon.core.simulate.scanner import RigParams, levelled_frame

# A scan places an edge no closer than its beams sample the wall (edge_spacing, from the rig's nominal steps and
# the true geometry, not from the detector): the 3 cm holds where beams meet the wall 3 cm apart or less,
# and an edge is within two spacings anywhere (benchmarks/bench_openings.py: typically within one).
TARGET_M = 0.03
SPACINGS = 2.0
RIGS = {"thesis": RigParams(), "fine": RigParams(pan_steps=281, beam_step_deg=0.5)}  # fine: twice as fine both ways


@functools.lru_cache(maxsize=None)
def converted(name, seed=3, rig="thesis"):
    room = OPENING_ROOMS[name]() if name in OPENING_ROOMS else get_room(name)
    sim = simulate(room, seed=seed, rig=RIGS[rig])
    return sim, Pipeline(scans_of(sim)).run_all()


def matched(found, truth):
    """Each true opening with the found one nearest to it, if its ends are within a metre in all: by place, not
    by wall index (the found footprint may number its walls from another corner)."""
    pairs, left = [], list(found)
    for t in truth:
        if left:
            f = min(left, key=lambda f: np.linalg.norm(f.start - t.start) + np.linalg.norm(f.end - t.end))
            if np.linalg.norm(f.start - t.start) + np.linalg.norm(f.end - t.end) <= 1.0:
                pairs.append((t, f))
                left.remove(f)
    return pairs


def resolvable(sim, rig="thesis"):
    """The true openings whose ends the rig's beams meet at most 30 cm apart (the smallest opening side)."""
    return [t for t in sim.truth.openings
            if max(edge_spacing(sim.truth, t, RIGS[rig])[e] for e in ("start", "end")) <= 0.3]


@pytest.mark.parametrize("name", ["glass_office", "partial_lab", "room1", "room4", "room5"])
def test_every_opening_found_once_with_its_kind(name):
    sim, result = converted(name)
    truth, found = resolvable(sim), result.model.openings
    pairs = matched(found, truth)
    assert len(pairs) == len(truth) == len(found)  # every opening, no spurious ones (furniture, unseen stretches)
    assert len({id(f) for _, f in pairs}) == len(found)
    for t, f in pairs:
        assert f.kind == t.kind, (t, f)


def seen_edge_errors(name, rig):
    """(edge, error, true spacing) of every edge the detector says it saw, over the true openings it found."""
    sim, result = converted(name, rig=rig)
    rows = []
    for t, f in matched(result.model.openings, sim.truth.openings):
        spacing = edge_spacing(sim.truth, t, RIGS[rig])
        errors = {"start": np.linalg.norm(f.start - t.start), "end": np.linalg.norm(f.end - t.end),
                  "sill": abs(f.sill - t.sill), "head": abs(f.head - t.head)}
        rows += [(edge, errors[edge], spacing[edge]) for edge in errors
                 if edge not in f.unseen and not (edge == "sill" and t.kind == "door")]
    return rows


@pytest.mark.parametrize("rig", RIGS)
@pytest.mark.parametrize("name", ["glass_office", "partial_lab", "room1", "room3", "room4", "room5"])
def test_seen_edges_within_3_cm_or_two_beam_spacings(name, rig):
    rows = seen_edge_errors(name, rig)
    assert len(rows) >= 6
    for edge, error, spacing in rows:
        assert error <= max(TARGET_M, SPACINGS * spacing), (edge, error, spacing)


def test_a_finer_rig_places_the_near_edges_within_3_cm():
    # room4's station sees every wall within 4.5 m; at half a degree its beams meet them at most 6 cm apart
    rows = seen_edge_errors("room4", "fine")
    near = [error for _, error, spacing in rows if spacing <= 2 * TARGET_M]
    assert len(near) >= 0.8 * len(rows) and max(near) <= TARGET_M


def test_an_edge_hidden_behind_furniture_is_reported_unseen_and_reached():
    sim, result = converted("glass_office")
    # the desk and chair before the first window hide the wall below its sill from the station
    (t, f), = [(t, f) for t, f in matched(result.model.openings, sim.truth.openings)
               if t.wall == 0 and t.kind == "window" and t.sill > 0.9]
    assert "sill" in f.unseen
    assert abs(f.sill - t.sill) <= 0.05  # the opening reaches at least its lowest open beam


def truly_seen_share(sim, scene, opening, edge, beside=0.05, step=0.025):
    """The share of a true opening's edge along which some station of the simulation has a clear line of
    sight to the wall just beyond it (`beside` outside the opening, every `step` along the edge), ray cast
    against the simulator's own scene from its true stations within each half's field: the truth of
    whether the edge could be seen, with nothing from the detector."""
    to_a, origin_a = levelled_frame(sim.halves[0].rotation), sim.halves[0].origin
    a = sim.truth.footprint[sim.truth.walls[opening.wall].corners[0]]
    along = (opening.end - opening.start) / np.linalg.norm(opening.end - opening.start)
    t0, t1 = float((opening.start - a) @ along), float((opening.end - a) @ along)
    if edge in ("start", "end"):
        z = np.arange(opening.sill + step / 2, opening.head, step)
        t = np.full(len(z), t0 - beside if edge == "start" else t1 + beside)
    else:
        t = np.arange(t0 + step / 2, t1, step)
        z = np.full(len(t), opening.sill - beside if edge == "sill" else opening.head + beside)
    targets = np.column_stack([a + t[:, None] * along, sim.truth.floor_z + z]) @ to_a + origin_a  # to_a: a yaw
    seen = np.zeros(len(targets), bool)
    for half in sim.halves:
        towards = targets - half.origin
        distance = np.linalg.norm(towards, axis=1)
        in_field = (towards @ half.rotation)[:, 0] >= 0  # a half scans the half-space ahead of its scanner
        ranges, labels, _ = first_hits(scene, half.origin, towards / distance[:, None])
        seen |= in_field & (labels == WALL) & (ranges > distance - 0.03)  # nothing before the wall (skirting aside)
    return float(seen.mean())


@pytest.mark.parametrize("name", ["glass_office", "partial_lab", "room1", "room3", "room4", "room5"])
def test_edges_reported_unseen_are_no_more_than_the_truly_hidden_ones(name):
    # Truly hidden: the wall beyond the edge is in clear sight along less than a quarter of it. Measured on
    # these rooms (seed 3, thesis rig): of 62 edges 2 are truly hidden (glass_office's sill behind a desk,
    # nothing of it in sight; room5's door end behind a chair, 15 %) and 1 is reported unseen (that sill);
    # the other partly hidden edges (room5's door start 39 %, room3's 57 %) are reported seen.
    sim, result = converted(name)
    scene = build_scene(sim.room)
    pairs = matched(result.model.openings, sim.truth.openings)
    assert len(pairs) == len(result.model.openings) >= 2  # every opening found is a true one
    edges = [(t, f, edge) for t, f in pairs for edge in ("start", "end", "sill", "head")
             if not (edge == "sill" and t.kind == "door")]
    hidden = {(id(f), edge) for t, f, edge in edges if truly_seen_share(sim, scene, t, edge) < 0.25}
    reported = {(id(f), edge) for _, f, edge in edges if edge in f.unseen}
    assert len(reported) / len(edges) <= len(hidden) / len(edges)
    assert reported <= hidden  # and each edge reported unseen is one the truth hides


def test_stretches_too_coarse_to_tell_are_named_not_guessed():
    sim, result = converted("room3")
    # room3's window wall runs 18 m from a station 2.6 m off it: past about 5 m its beams meet it over 30 cm
    # apart, and the three windows there can't be told from the wall between them
    far = [t for t in sim.truth.openings if t.kind == "window" and edge_spacing(sim.truth, t, RIGS["thesis"])["start"] > 0.3]
    assert len(far) == 3
    assert not [f for f in result.model.openings if any(np.linalg.norm(f.start - t.start) < 1.0 for t in far)]
    # the found wall on the true window wall's line (the found footprint may number its walls otherwise)
    (window_wall,) = {t.wall for t in far}
    a, b = sim.truth.footprint[list(sim.truth.walls[window_wall].corners)]
    found = result.model
    k = min(range(len(found.walls)), key=lambda k: sum(np.linalg.norm(found.footprint[list(found.walls[k].corners)]
                                                                        - end, axis=1).min() for end in (a, b)))
    coarse = [w for w in result.report["warnings"] if w["code"] == "openings_unresolved"]
    assert any(w["message"].startswith(f"wall {k} from") for w in coarse)


def test_glass_doors_and_doors_behind_furniture():
    sim, result = converted("glass_office")
    kinds = {(t.wall, t.kind): f for t, f in matched(result.model.openings, sim.truth.openings)}
    # the glazed door returns nothing at all; the door behind the low chest shows only its upper part
    assert kinds[(1, "door")].sill == 0.0 and kinds[(2, "door")].sill == 0.0
    assert abs(kinds[(1, "door")].width - 0.9) < 0.07 and abs(kinds[(2, "door")].width - 0.9) < 0.07


def test_points_seen_through_openings_stay_noise():
    _, result = converted("glass_office")
    # the station stands at (2.3, 2.0) in the 5.2 x 4.1 m room: its farthest corner is 3.6 m away, so what lies
    # beyond 4.5 m was seen through the door, the blinds or the glass
    far = np.linalg.norm(result.points[:, :2], axis=1) > 4.5
    assert far.sum() > 50 and np.all(result.labels[far] == NOISE)


def test_openings_round_trip_through_the_report():
    _, result = converted("room4")
    room = result.report["room"]
    assert len(room["openings"]) == 3
    for entry in room["openings"]:
        assert {"kind", "wall", "start", "end", "sill", "head", "spacing"} <= set(entry) <= {
            "kind", "wall", "start", "end", "sill", "head", "spacing", "unseen"}
        assert entry["kind"] in ("door", "window") and 0 <= entry["wall"] < len(room["walls"])
    back = RoomModel.from_dict(room)
    assert [o.kind for o in back.openings] == [o["kind"] for o in room["openings"]]


@pytest.mark.parametrize("pan_deg, beam_deg", [(1.286, 1.0), (1.0, 0.25), (0.2, 1.0), (0.5, 0.5)])
def test_a_stations_two_grid_steps_are_measured_from_its_beams(pan_deg, beam_deg):
    # A hand-built grid of beams: fans every pan_deg of bearing, beams every beam_deg of elevation within
    # 60 degrees of the horizon, returns 3 m away; the steps it measures are the grid's.
    bearing, elevation = np.meshgrid(np.radians(np.arange(-90, 90, pan_deg)), np.radians(np.arange(-60, 60, beam_deg)))
    directions = np.column_stack([(np.cos(elevation) * np.cos(bearing)).ravel(),
                                  (np.cos(elevation) * np.sin(bearing)).ravel(), np.sin(elevation).ravel()])
    station = _Station(3.0 * directions, np.zeros(3), (0.01, 0.003))
    assert np.degrees(station.pan_step) == pytest.approx(pan_deg, rel=0.01)
    assert np.degrees(station.beam_step) == pytest.approx(beam_deg, rel=0.01)
