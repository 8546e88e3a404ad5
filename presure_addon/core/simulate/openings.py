"""The doors and windows of a simulated room as the scan should find them, and rooms made to test that.

`opening_truth` (samples.simulate puts it in the truth model) turns a
SimRoom's openings (world frame, per footprint edge) into report.json's form in
SCAN_A's levelled frame: the wall index of the truth model's footprint, start and end on the wall line in the wall's
direction, sill and head above the floor; a partial scan keeps the part in
front of the station. `OPENING_ROOMS` are rooms with doors, blinds and clean
glass, furniture before a wall and before a door, for the detector's tests.
"""
from __future__ import annotations

import numpy as np

from .. import geometry2d as g2
from ..model import Opening, RoomModel
from .rooms import Box, Opening as SimOpening, SimRoom, _chair, _desk


def opening_truth(room: SimRoom, truth: RoomModel, to_frame, origin, min_width: float = 0.3) -> list[Opening]:
    """The openings of `room` in the frame of its truth model `truth` (world -> frame: `to_frame` about the
    station `origin`, as samples.simulate moves the truth), in wall order."""
    found = []
    for o in room.openings:
        p, t, _ = room.wall_frame(o.wall)
        ends = np.array([p + o.t0 * t, p + o.t1 * t])
        ends = (ends - origin[:2]) @ to_frame[:2, :2].T
        if not room.full:  # the truth of a partial scan is the part in front of the station (x > 0)
            ends = _clip_segment(ends)
            if ends is None:
                continue
        wall = _wall_on(truth, ends)
        if wall is None or np.linalg.norm(ends[1] - ends[0]) < min_width:
            continue
        kind = "door" if o.z0 <= 0 else "window"  # a glazed door too
        found.append(Opening(kind, wall, ends[0], ends[1], float(o.z0), float(o.z1)))
    return sorted(found, key=lambda o: (o.wall, _along(truth, o)))


def edge_spacing(model: RoomModel, opening: Opening, rig) -> dict[str, float]:
    """How far apart the beams of `rig` (a scanner.RigParams) meet the wall at each edge of a true opening, from
    the station (the origin of the truth's frame) and the rig's nominal steps: along the wall one servo step
    (a fan turned about the vertical moves its foot r^2 / h along a wall h away at horizontal range r), up
    it one beam step ((r^2 + dz^2) / r). No scan places an edge much closer than that."""
    i, j = model.walls[opening.wall].corners
    a, b = model.footprint[i], model.footprint[j]
    along = (b - a) / np.linalg.norm(b - a)
    off = abs(float(along[0] * a[1] - along[1] * a[0]))  # the station's distance from the wall's plane
    pan, beam = np.radians(180.0 / (rig.pan_steps - 1)), np.radians(rig.beam_step_deg)

    def level(point):  # horizontal range from the station
        return np.hypot(float(along @ np.asarray(point)), off)

    centre = level((np.asarray(opening.start) + np.asarray(opening.end)) / 2)
    up = {edge: beam * (centre ** 2 + (z + model.floor_z) ** 2) / centre
          for edge, z in (("sill", opening.sill), ("head", opening.head))}
    return {"start": pan * level(opening.start) ** 2 / off, "end": pan * level(opening.end) ** 2 / off, **up}


def _clip_segment(ends):
    (x0, _), (x1, _) = ends
    if x0 <= 0 and x1 <= 0:
        return None
    if x0 < 0 or x1 < 0:
        s = x0 / (x0 - x1)
        cut = ends[0] + s * (ends[1] - ends[0])
        ends = np.array([cut, ends[1]]) if x0 < 0 else np.array([ends[0], cut])
    return ends


def _wall_on(model, ends, tol=0.01):
    """The wall whose segment holds both ends."""
    for k, wall in enumerate(model.walls):
        a, b = model.footprint[list(wall.corners)]
        if all(g2.distance_to_segment(e[None], a, b)[0] < tol for e in ends):
            return k
    return None


def _along(model, opening):
    a = model.footprint[model.walls[opening.wall].corners[0]]
    return float(np.linalg.norm(np.asarray(opening.start) - a))


def _office_with_glass():
    """5.2 x 4.1 m office, full scan: a door, a window with broken blinds, a clean glass pane, a glass door
    to the floor, a cabinet before one wall and a desk and chair before the door."""
    fp = np.array([[0, 0], [5.2, 0], [5.2, 4.1], [0, 4.1]], float)
    furniture = _desk(2.0, 0.45, 0.0) + _chair(2.0, 1.1, 90.0)
    furniture += [Box((5.0, 2.4), (0.4, 1.6), 0.0, 1.9, 0.0),  # tall cabinet against the east wall: no opening
                  Box((0.8, 3.8), (0.9, 0.5), 0.0, 0.75, 0.0)]  # low chest before the door's lower half
    return SimRoom(
        "glass_office", "office with a door, blinds, clean glass and a glazed door",
        fp, 2.70, np.array([2.3, 2.0, 0.45]), 0.0, full=True, furniture=furniture,
        openings=[SimOpening(0, 0.9, 2.7, 0.95, 2.15, "blinds"), SimOpening(0, 3.4, 4.6, 0.85, 2.2, "glass"),
                  SimOpening(2, 3.6, 4.5, 0.0, 2.05, "door"), SimOpening(1, 0.4, 1.3, 0.0, 2.1, "glass"),
                  SimOpening(3, 1.2, 2.6, 1.0, 2.0, "glass")],
        radiators=False, turn_error_deg=2.4, turn_offset=(0.01, -0.006), usage="Office",
    )


def _partial_lab():
    """A partial scan from against the short wall of a 9 x 4.6 m lab: windows along one side, glass on the
    far wall, a door, desks before the windows' lower parts."""
    fp = np.array([[0, 0], [9.0, 0], [9.0, 4.6], [0, 4.6]], float)
    furniture = []
    for x in (2.0, 5.5):
        furniture += _desk(x, 0.45, 0.0) + _chair(x, 1.1, 90.0)
    return SimRoom(
        "partial_lab", "partial scan of a lab: blinds along one side, far glass, a door",
        fp, 2.85, np.array([0.15, 2.3, 0.45]), 0.0, full=False, furniture=furniture,
        openings=[SimOpening(0, 1.2, 2.8, 0.95, 2.25, "blinds"), SimOpening(0, 4.6, 6.4, 0.95, 2.25, "blinds"),
                  SimOpening(1, 1.0, 3.0, 0.9, 2.3, "glass"), SimOpening(2, 2.0, 2.9, 0.0, 2.1, "door")],
        usage="Laboratory",
    )


OPENING_ROOMS = {"glass_office": _office_with_glass, "partial_lab": _partial_lab}
