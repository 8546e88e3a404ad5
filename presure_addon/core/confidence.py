"""How far the scan supports the model: a confidence in [0, 1] per wall and for the room, and the
warnings of a footprint closed by inference or a cloud reaching beyond the room.

A wall's confidence is the product of three terms, each measured on the returns labelled wall that
lie nearer this wall than any other, away from its corners, the floor and the ceiling:

- seen: the share of the wall's length the scan showed. A return shows the wall for COVER_DEG of
  bearing either side of its beam, as seen from its station (the thesis rig steps 1.3 degrees
  between sweeps, so one missed sweep leaves no gap); a beam within GRAZING_DEG of the wall's
  plane shows nothing (a partial scan's closing line runs through the station); a door or window
  found in the wall counts as seen, since its beams were judged open.
- fit: 1 while the returns' root mean square distance from the modelled wall is at most FIT_OK
  times the scanner's range sigma at their range, falling as FIT_OK over that ratio beyond it
  (returns spread evenly across the whole labelling tolerance would be 1.4-1.6 sigma).
- support: the wall's returns over FULL_SUPPORT, at most 1: fewer fix a line poorly.

The room's confidence is its walls' confidences averaged by length, times the ceiling term: 1 when
the ceiling was seen over at least the share of the footprint below which sanity warns
(sanity.ceiling_cover, MIN_CEILING_COVER), in proportion below it, since then the height rests on
few points. A room whose ceiling was not seen at all reports no height (sanity warns no_ceiling), so
its confidence is its walls' alone: what it does report, the outline, is as well supported as ever.

Warned: `footprint_inferred`, a run of the perimeter no beam showed longer than INFERRED_M or
INFERRED_SHARE of the perimeter (whichever is shorter); `free_space_leaves_room`, floor seen beyond
the footprint (returns at floor height outside it) over at least BEYOND_SHARE of the room's own
floor area, in BEYOND_CELL_M cells: the beams' free space goes on into other rooms or corridors.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geometry2d as g2
from .labels import surface_tolerance
from .model import CEILING, WALL, RoomModel
from .sanity import MIN_CEILING_COVER, ceiling_cover, warning

COVER_DEG = 1.5
GRAZING_DEG = 5.0
FIT_OK = 1.2
FULL_SUPPORT = 50
INFERRED_M = 1.5
INFERRED_SHARE = 0.15
BEYOND_SHARE = 0.3
BEYOND_CELL_M = 0.25
MAX_POINTS = 150_000


@dataclass
class WallEvidence:
    """What the scan shows of one wall: the stretches along it (metres from its first corner)
    no return and no opening showed, its points' RMS distance in range sigmas, their number."""

    length: float
    unseen: list[tuple[float, float]]
    rms_sigma: float
    points: int

    @property
    def seen(self) -> float:
        return 1.0 - sum(b - a for a, b in self.unseen) / self.length if self.length > 0 else 0.0

    @property
    def fit(self) -> float:
        return min(1.0, FIT_OK / self.rms_sigma) if self.points else 0.0

    @property
    def support(self) -> float:
        return min(1.0, self.points / FULL_SUPPORT)

    @property
    def confidence(self) -> float:
        return self.seen * self.fit * self.support


def wall_evidence(model: RoomModel, points, labels, stations, ranges, range_noise) -> list[WallEvidence]:
    """Evidence for each wall of `model` from the labelled points (model frame), each point's
    station (model frame) and range."""
    on_wall = np.flatnonzero(np.asarray(labels) == WALL)
    pts, wall_ranges = np.asarray(points, float)[on_wall], np.asarray(ranges, float)[on_wall]
    tol = surface_tolerance(wall_ranges)
    # A return at the floor or the ceiling shows them, not the wall it is near.
    height = pts[:, 2] - model.floor_z
    between = (height > tol) & (height < model.ceiling_heights(pts[:, :2]) - tol)
    xy, stations, tol = pts[between, :2], np.asarray(stations, float)[on_wall][between, :2], tol[between]
    sigma = range_noise[0] + range_noise[1] * wall_ranges[between]
    distances = np.vstack([g2.distance_to_segment(xy, *_ends(model, k)) for k in range(len(model.walls))])
    nearest = distances.argmin(axis=0) if len(xy) else np.zeros(0, int)
    evidence = []
    for k in range(len(model.walls)):
        a, b = _ends(model, k)
        length = float(np.linalg.norm(b - a))
        along = (b - a) / length
        normal = np.array([-along[1], along[0]])
        mine = nearest == k
        t = (xy[mine] - a) @ along
        across = (xy[mine] - a) @ normal
        beam = xy[mine] - stations[mine]
        reach = np.linalg.norm(beam, axis=1)
        incidence = np.abs(beam @ normal) / np.maximum(reach, 1e-9)  # sine of the beam's angle to the wall
        # A point within its tolerance of a corner lies on both walls there; a beam along the
        # wall's plane (a partial scan's closing line runs through the station) sees no wall.
        shows = (t > tol[mine]) & (t < length - tol[mine]) & (incidence > np.sin(np.radians(GRAZING_DEG)))
        t, across, sig, reach, incidence = t[shows], across[shows], sigma[mine][shows], reach[shows], incidence[shows]
        half = reach * np.tan(np.radians(COVER_DEG)) / incidence
        openings = np.array([sorted(((o.start - a) @ along, (o.end - a) @ along)) for o in model.openings
                             if o.wall == k]).reshape(-1, 2)
        shown = np.vstack([np.column_stack([t - half, t + half]), openings])
        rms = float(np.sqrt(np.mean((across / sig) ** 2))) if len(t) else np.inf
        evidence.append(WallEvidence(length, _gaps(shown, length), rms, int(len(t))))
    return evidence


def _ends(model, k):
    i, j = model.walls[k].corners
    return np.asarray(model.footprint[i], float), np.asarray(model.footprint[j], float)


def _gaps(shown, length) -> list[tuple[float, float]]:
    """The parts of [0, length] that no interval (start, end) of `shown` (k, 2) covers."""
    shown = shown[np.argsort(shown[:, 0])]
    reached = np.maximum.accumulate(np.concatenate([[0.0], shown[:, 1]]))  # covered up to, before each
    starts = np.concatenate([shown[:, 0], [length]])
    return [(float(r), float(min(s, length))) for r, s in zip(reached, starts) if s > r and r < length]


def room_confidence(evidence: list[WallEvidence], ceiling_cover: float | None) -> float:
    """The walls' confidence averaged by length, times the ceiling term (None: no ceiling seen, no height)."""
    lengths = np.array([e.length for e in evidence])
    walls = float(lengths @ np.array([e.confidence for e in evidence]) / lengths.sum())
    return walls if ceiling_cover is None else walls * min(1.0, ceiling_cover / MIN_CEILING_COVER)


def unseen_stretches(model: RoomModel, evidence: list[WallEvidence], reach=0.01) -> list[list[tuple[int, float]]]:
    """Runs of the perimeter no beam showed, as [(wall index, metres unseen)...] in order: an unseen
    stretch that reaches a corner continues on the next wall. A partial scan's closing line, on
    which the station stands, is the scan's extent (`partial`), not a stretch."""
    n = len(evidence)
    pieces = []  # (wall, start, end) in perimeter order
    for k, e in enumerate(evidence):
        if not (model.partial and _through_station(model, k)):
            pieces += [(k, a, b) for a, b in e.unseen]
    runs = []
    for k, a, b in pieces:
        last = runs[-1][-1] if runs else None
        if last and last[0] == (k - 1) % n and last[2] > evidence[last[0]].length - reach and a < reach:
            runs[-1].append((k, a, b))
        else:
            runs.append([(k, a, b)])
    if len(runs) > 1:  # the last run may go on past the first corner
        (k0, a0, _), (k1, _, b1) = runs[0][0], runs[-1][-1]
        if k0 == (k1 + 1) % n and a0 < reach and b1 > evidence[k1].length - reach:
            runs[0] = runs.pop() + runs[0]
    return [[(k, b - a) for k, a, b in run] for run in runs]


def _through_station(model, k, within=0.05) -> bool:
    """The wall's line passes through the station (the frame's origin)."""
    a, b = _ends(model, k)
    return abs(g2.cross(a, b, np.zeros(2))) / float(np.linalg.norm(b - a)) < within


def floor_beyond_share(model: RoomModel, points, ranges) -> float:
    """Area of the BEYOND_CELL_M cells holding a floor-height return outside the footprint (farther
    out than its labelling tolerance), over the footprint's area."""
    pts, ranges = np.asarray(points, float), np.asarray(ranges, float)
    tol = surface_tolerance(ranges)
    at_floor = np.flatnonzero(np.abs(pts[:, 2] - model.floor_z) < tol)
    xy, tol = pts[at_floor, :2], tol[at_floor]
    beyond = ~g2.point_in_polygon(xy, model.footprint)
    beyond[beyond] = g2.distance_to_boundary(xy[beyond], model.footprint) > tol[beyond]
    cells = np.unique(np.floor(xy[beyond] / BEYOND_CELL_M).astype(int), axis=0)
    return len(cells) * BEYOND_CELL_M ** 2 / g2.polygon_area(model.footprint)


@dataclass
class ConfidenceResult:
    walls: list[WallEvidence]
    room: float
    ceiling_cover: float
    floor_beyond: float  # floor_beyond_share
    warnings: list[dict]


def assess_confidence(model: RoomModel, points, labels, stations, ranges, range_noise) -> ConfidenceResult:
    """Confidence and warnings for `model` from the labelled points (model frame), their stations and ranges.

    Of more than MAX_POINTS points every k-th is weighed, so at most MAX_POINTS: in scan order that
    keeps every sweep, and a denser scan shows the same walls and floor."""
    step = -(-len(labels) // MAX_POINTS)
    points, labels, stations, ranges = (np.asarray(a)[::step] for a in (points, labels, stations, ranges))
    evidence = wall_evidence(model, points, labels, stations, ranges, range_noise)
    cover = ceiling_cover(model, np.asarray(points)[np.asarray(labels) == CEILING])
    beyond = floor_beyond_share(model, points, ranges)
    warnings = []
    perimeter = sum(e.length for e in evidence)
    for run in unseen_stretches(model, evidence):
        total = sum(metres for _, metres in run)
        if total > min(INFERRED_M, INFERRED_SHARE * perimeter):
            walls = ", ".join(f"wall {k} ({metres:.2f} of {evidence[k].length:.2f} m)" for k, metres in run
                              if metres >= 0.05)
            warnings.append(warning("footprint_inferred", f"the footprint is closed by inference along {total:.2f} m "
                                    f"that no beam saw: {walls}; the outline there is extrapolated"))
    if beyond >= BEYOND_SHARE:
        warnings.append(warning("free_space_leaves_room", f"floor was seen beyond the footprint over "
                                f"{100 * beyond:.0f} % of the room's area: the cloud may hold several rooms or a "
                                "corridor network; the model is the room around the scanner"))
    return ConfidenceResult(evidence, room_confidence(evidence, cover if model.ceiling_seen else None), cover,
                            beyond, warnings)
