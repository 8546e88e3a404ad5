"""Reconstruction (thesis 5.4): floor, ceilings, walls, shared corners, columns."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import geometry2d as g2
from .ceilings import ceiling_regions, detect_levels
from .columns import detect_columns
from .errors import PipelineError
from .model import Ceiling, RoomModel, Wall
from .normals import plan_normals
from .footprint import free_space_ends, global_footprint, wall_extents
from .walls import angular_coverage, detect_lines, inlier_tolerance, refine_walls

VERTICAL_NZ = 0.3  # |n_z| below this: a vertical surface
HORIZONTAL_NZ = 0.9


@dataclass
class ModellingResult:
    model: RoomModel
    figures: dict = field(default_factory=dict)


def _above_furniture(z, floor_z, levels, furniture=1.25, below_ceiling=0.05) -> np.ndarray:
    """Heights where walls are found: over their whole height above the furniture (radiators,
    cabinets and skirting boards in front of a wall would pull its line into the room), up to
    `below_ceiling` under the highest ceiling level; from 0.3 m where that leaves under 0.3 m."""
    top = floor_z + max(levels) - below_ceiling
    bottom = floor_z + furniture if top - (floor_z + furniture) >= 0.3 else floor_z + 0.3
    return (z > bottom) & (z < top)


# Beams that end above the door heads crossed only the room's own space (but for a window's upper part).
DOOR_HEAD = 2.1
HALF_TURN_DEG = 200.0  # a view no wider than this is a half scan, closed through its station
STEEPEST = 60.0  # degrees of elevation from the station
WALL_LOW = 1.8  # a line with returns this low (below the door heads) is a wall or a partition: no ceiling beam, soffit or lamp


def model_room(points, normals, floor_z, envelope: RoomModel | None = None, stations=None) -> ModellingResult:
    """Room model from levelled points and their normals; `stations`: None (every point seen from
    the origin) or (N, 3) the station that saw each point.

    The footprint is one global labelling of the wall lines' arrangement by the free space the
    beams crossed (footprint.py). With an `envelope` (the surfacing stage's detection), its walls
    are the model's, and only the ceilings, the columns and the walls' support come from these
    points (the structure).
    """
    pts, nrm = np.asarray(points, float), np.asarray(normals, float)
    xy, z = pts[:, :2], pts[:, 2]
    nz = np.abs(nrm[:, 2])
    vertical, horizontal = nz < VERTICAL_NZ, nz > HORIZONTAL_NZ
    overhead = horizontal & (z > floor_z + 1.8)  # ceilings, not table tops
    facing = plan_normals(nrm)
    levels = detect_levels(z[horizontal], floor_z)
    ceiling_seen = bool(levels)
    if not ceiling_seen:
        # No ceiling above the scanner: the walls are looked for up to the highest wall point seen.
        levels = [float(z[vertical].max() - floor_z)] if vertical.any() else []
    if not levels:
        raise PipelineError("no ceiling and no wall found: too few horizontal or vertical points above the scanner")
    # A first guess of the levels sets the wall band; they are found again inside the footprint.
    fit = vertical & _above_furniture(z, floor_z, levels)
    if envelope is not None:
        # The walls are the surfacing stage's detection: the model is not fitted twice.
        corners = envelope.footprint.copy()
        edge_lines = [k if wall.observed else -1 for k, wall in enumerate(envelope.walls)]
        partial = envelope.partial  # clutter removal leaves gaps in bearing; the scan's coverage is the envelope's
    else:
        station_xyz = np.zeros_like(pts) if stations is None else np.asarray(stations, float)
        lines = detect_lines(xy[fit], facing[fit])
        corners, edge_lines, partial = _global_footprint(lines, xy, z, vertical, facing, station_xyz, floor_z, levels,
                                                           overhead if ceiling_seen else np.zeros(len(z), bool))
        corners, lines = refine_walls(corners, edge_lines, lines, xy[fit])
        corners, edge_lines = _simplified(corners, edge_lines, lines)
    if ceiling_seen:
        horizontal_above = overhead & g2.point_in_polygon(xy, corners)
        levels = detect_levels(z[horizontal_above], floor_z) or levels
        ceilings = ceiling_regions(corners, levels, xy[horizontal_above], z[horizontal_above] - floor_z)
    else:
        levels = [_wall_top_seen(corners, xy, z, vertical, floor_z)]
        ceilings = [Ceiling(levels[0], corners, 0)]
    model = RoomModel(corners, floor_z, ceilings, partial=partial, ceiling_seen=ceiling_seen)
    model.columns = detect_columns(xy, z, vertical, corners, floor_z, floor_z + min(levels) - 0.05,
                                   model.ceiling_heights, facing)
    model.walls = _walls(corners, edge_lines, xy[fit])
    figures = {
        "corners": len(corners),
        "ceiling_levels": [round(h, 4) for h in levels] if ceiling_seen else [],
        "columns": len(model.columns),
        "coverage": "partial" if partial else "full",
    }
    if envelope is None:
        figures["wall_lines_found"] = len(lines)
    return ModellingResult(model, figures)


def _global_footprint(lines, xy, z, vertical, facing, station_xyz, floor_z, levels, overhead, far=0.5):
    """(corners, edge lines, partial) from the lines and the free space crossed by the beams that
    met the ceiling (with no ceiling seen, those that ended above the door heads); a scan that
    did not look all round its station (a half scan) ends on the line through the station square
    to the middle of its view."""
    station_xy = station_xyz[:, :2]
    away = np.linalg.norm(xy - station_xy, axis=1) > far
    coverage = angular_coverage(xy[away] - station_xy[away])
    span = np.mod(coverage.end - coverage.start, 2 * np.pi) if not coverage.full else 2 * np.pi
    # A view of half a turn or little more (a half scan) is closed on the line through its station;
    # a gap in a wider one is something that stood before the scanner, unseen like any other.
    half_turn = span <= np.radians(HALF_TURN_DEG)
    keep_out = None
    if half_turn:
        middle = coverage.start + span / 2
        ahead = np.array([np.cos(middle), np.sin(middle)])
        keep_out = (ahead, float(ahead @ station_xy[0]))
    # Beams out through a window's upper part end on what is outside, never on this room's ceiling.
    high = np.flatnonzero(overhead | (z > floor_z + min(DOOR_HEAD, min(levels) - 0.25)))
    # A face is told from beams that met it no steeper than STEEPEST: overhead, the ceiling's
    # normals are ill-posed and some pass for vertical.
    rel = np.column_stack([xy, z]) - station_xyz
    face = vertical & (np.abs(rel[:, 2]) < np.tan(np.radians(STEEPEST)) * np.linalg.norm(rel[:, :2], axis=1))
    extents = wall_extents(lines, np.column_stack([xy[face], z[face]]), facing[face], floor_z + np.asarray(levels),
                           floor_z + WALL_LOW)
    ends = free_space_ends(lines, extents, station_xyz[high], np.column_stack([xy[high], z[high]]))
    corners, edge_lines = global_footprint(lines, station_xy[high], ends, keep_out)
    if corners is None:
        raise PipelineError(f"no closed footprint: {len(lines)} wall lines and {len(high)} returns above the door "
                            "heads do not enclose the scanner")
    # Walls are numbered counter-clockwise from the first corner past due west of the frame's
    # station (the first half's, or the central one of registered clouds).
    first = int(np.argmin(np.arctan2(corners[:, 1], corners[:, 0])))
    return np.roll(corners, -first, axis=0), [int(e) for e in np.roll(edge_lines, -first)], half_turn


def _simplified(corners, edge_lines, lines, tol=0.02):
    """Drop a corner that repeats the one before it, or that lies on the straight line
    through its neighbours (one wall found as two lines); the longer-supported line stays."""
    corners, edge_lines = list(corners), list(edge_lines)
    k = 0
    while k < len(corners) and len(corners) > 3:
        n = len(corners)
        before, here, after = corners[k - 1], corners[k], corners[(k + 1) % n]
        if np.linalg.norm(after - here) < tol:
            del corners[(k + 1) % n]
            del edge_lines[k]
            continue
        if g2.distance_to_segment(here[None], before, after)[0] < tol:
            kept = max(edge_lines[k - 1], edge_lines[k], key=lambda e: lines[e].support if e >= 0 else -1)
            edge_lines[k - 1] = kept
            del corners[k]
            del edge_lines[k]
            continue
        k += 1
    return np.array(corners), edge_lines


def _wall_top_seen(corners, xy, z, vertical, floor_z, support=5, spread=0.05) -> float:
    """Height above the floor of the highest return on the footprint's walls with `support` more
    within `spread` below it: where a room whose ceiling was not seen has its walls drawn to (what
    the scan shows of them, at least). A lone spike above the walls is not their top."""
    on_walls = vertical & (g2.distance_to_boundary(xy, corners) < inlier_tolerance(xy))
    heights = np.sort(z[on_walls] if on_walls.any() else z[vertical]) - floor_z
    if len(heights) <= support:
        return float(heights[-1])
    supported = heights[support:] - heights[:-support] <= spread
    return float(heights[support:][supported][-1] if supported.any() else heights[-1])


def _walls(corners, edge_lines, xy, tol=0.04) -> list[Wall]:
    n = len(corners)
    walls = []
    for k in range(n):
        a, b = corners[k], corners[(k + 1) % n]
        d = g2.distance_to_segment(xy, a, b)
        walls.append(Wall((k, (k + 1) % n), int(np.count_nonzero(d < tol)), observed=edge_lines[k] >= 0))
    return walls
