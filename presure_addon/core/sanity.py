"""Sanity checks on a room: refusals for what no room can be, warnings for what may be wrong.

A refusal is a ScanFileError or PipelineError (one line, exit 1): a scan larger than 100 m or smaller than 1 m
in the units it was read in (a wrong --units), or a model taller than it is long and taller
than a storey (the up axis is wrong: --axes), or registered stations that are not of one room
(check_stations). A scan with no floor below the scanner is refused by the levelling. A warning is a
{code, message} dict that the report lists and the command line prints: a unit guessed near the
magnitude where detect_units changes its guess, no ceiling seen (the height is unknown), a ceiling
seen over little of the room.
"""
from __future__ import annotations

import numpy as np

from . import geometry2d as g2
from .errors import PipelineError, ScanFileError
from .io.units import METRES_PER_UNIT, UNIT_BOUNDARIES, detect_units, typical_span
from .model import CEILING, RoomModel

MAX_ROOM_M = 100.0  # the largest robust span of a room scan
MIN_ROOM_M = 1.0
MAX_STOREY_M = 4.0  # a room taller than this and than it is long stands on its side
UNIT_MARGIN = 1.25  # a guessed unit within this factor of a boundary of detect_units is doubtful
MIN_CEILING_COVER = 0.3  # share of the footprint's cells the ceiling was seen in
COVER_CELL_M = 0.25


def warning(code: str, message: str) -> dict:
    return {"code": code, "message": message}


def check_scan(scan) -> list[dict]:
    """Refuse a scan no room can fill in its units; warn when its unit was guessed near a boundary."""
    spans = _spans(scan.points)
    if not MIN_ROOM_M <= spans.max() <= MAX_ROOM_M:
        limit = f"larger than {MAX_ROOM_M:g} m" if spans.max() > MAX_ROOM_M else f"smaller than {MIN_ROOM_M:g} m"
        likely = detect_units(scan.points / METRES_PER_UNIT[scan.unit])
        hint = f" (its magnitudes look like {likely})" if likely != scan.unit else ""
        raise ScanFileError(scan.path, f"read in {scan.unit}, the scan spans {_size(spans)} m, {limit} for a room: "
                                       f"wrong --units{hint}?")
    if not scan.unit_guessed:
        return []
    span = typical_span(scan.points / METRES_PER_UNIT[scan.unit])
    for boundary, below in UNIT_BOUNDARIES:
        if boundary / UNIT_MARGIN <= span < boundary * UNIT_MARGIN:
            rival = _neighbour(below) if scan.unit == below else below
            other = _size(spans * METRES_PER_UNIT[rival] / METRES_PER_UNIT[scan.unit])
            return [warning("units_guessed", f"{scan.path}: units guessed as {scan.unit} ({_size(spans)} m) from a "
                            f"typical span of {span:.4g}, near {boundary:g} where the guess changes; in {rival} "
                            f"it would be {other} m: give --units")]
    return []


def _neighbour(unit: str) -> str:
    """The next smaller unit: what detect_units guesses just above the boundary `unit` ends at."""
    units = list(METRES_PER_UNIT)
    return units[units.index(unit) + 1]


def _spans(points) -> np.ndarray:
    """Each axis's 1st-99th percentile range: stray points through windows do not count."""
    low, high = np.percentile(points, [1, 99], axis=0)
    return high - low


def _size(spans) -> str:
    return " x ".join(f"{s:.3g}" for s in spans)


def check_model(model: RoomModel, points, labels) -> list[dict]:
    """Refuse a model whose up axis cannot be the room's; warn when the ceiling was not or hardly seen."""
    length, _ = model.length_width
    if model.height > length and model.height > MAX_STOREY_M:
        raise PipelineError(f"the room is {model.height:.2f} m tall and only {length:.2f} m long: the scan's "
                            "up axis is not z (a wall taken for the floor?); give --axes")
    if not model.ceiling_seen:
        return [warning("no_ceiling", f"no ceiling was seen above the scanner: the room's height is unknown "
                        f"(null in the report); its walls are drawn to the highest wall point seen, "
                        f"{model.height:.2f} m above the floor")]
    cover = ceiling_cover(model, np.asarray(points)[np.asarray(labels) == CEILING])
    if cover < MIN_CEILING_COVER:
        return [warning("ceiling_barely_seen", f"the ceiling was seen over {100 * cover:.0f} % of the room; "
                        f"its height ({model.height:.2f} m) rests on few points")]
    return []


def ceiling_cover(model: RoomModel, ceiling_points) -> float:
    """Share of the footprint's COVER_CELL_M cells holding a ceiling point."""
    lo = model.footprint.min(axis=0)
    cells = np.ceil((model.footprint.max(axis=0) - lo) / COVER_CELL_M).astype(int)
    gx, gy = np.meshgrid(*(lo[k] + (np.arange(cells[k]) + 0.5) * COVER_CELL_M for k in range(2)), indexing="ij")
    inside = g2.point_in_polygon(np.column_stack([gx.ravel(), gy.ravel()]), model.footprint).reshape(cells)
    seen = np.zeros(cells, bool)
    index = np.floor((np.asarray(ceiling_points)[:, :2] - lo) / COVER_CELL_M).astype(int)
    index = index[((index >= 0) & (index < cells)).all(axis=1)]
    seen[index[:, 0], index[:, 1]] = True
    return float(np.count_nonzero(seen & inside) / max(np.count_nonzero(inside), 1))



STATION_REACH_M = 1.5  # in plan, from a station to what another station of its room saw; see check_stations
STATION_CHECK_POINTS = 1_000_000  # at most this many returns (every k-th) are measured from each station


def check_stations(points, station_of_point, stations, names) -> None:
    """Refuse registered stations that are not of one room (issue 13).

    Stations of one room see each other's surroundings: the floor around a tripod and the ceiling
    over it are in another station's view, within centimetres of the station in plan (a half scan
    sees one hemisphere, so of two stations at least one sees the other's place). Two stations are
    linked when either saw a return within STATION_REACH_M of the other; all must be linked, through
    one another, to the first (a station without returns takes no part). Stations of two rooms, or a
    pose off by metres, are not.
    `names[s]`: the file station `s` came from.
    """
    step = max(1, len(points) // STATION_CHECK_POINTS)
    plan, seen_from = np.asarray(points, float)[::step, :2], np.asarray(station_of_point)[::step]
    at = np.asarray(stations, float)
    # Stations without returns have nothing to place them by: they take no part.
    present = np.flatnonzero(np.bincount(seen_from, minlength=len(at))).tolist()
    if len(present) < 2:
        return
    seen = {t: plan[seen_from == t] for t in present}
    # reach[s][t]: how near station s in plan station t saw anything
    reach = {s: {t: float(np.sqrt(np.min(np.sum((seen[t] - at[s, :2]) ** 2, axis=1)))) for t in present if t != s}
             for s in present}

    def apart(s, t):
        return min(reach[s][t], reach[t][s])

    room, grown = {present[0]}, True
    while grown:
        grown = False
        for s in present:
            if s not in room and any(apart(s, t) <= STATION_REACH_M for t in room):
                room.add(s)
                grown = True
    if len(room) < len(present):
        s = min(set(present) - room)
        gap = min(apart(s, t) for t in room)
        others = f"station{'s' * (len(room) > 1)} {', '.join(map(str, sorted(room)))}"
        raise ScanFileError(names[s], f"station {s} at ({', '.join(f'{v:.2f}' for v in at[s])}) m and {others} "
                            f"saw nothing of each other's surroundings (the nearest return {gap:.1f} m away in "
                            "plan): registered stations must stand in one room, in one frame")
