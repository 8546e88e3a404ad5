"""Reconstruction (thesis 5.4): floor, ceilings, walls, shared corners, columns."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import geometry2d as g2
from .ceilings import ceiling_regions, detect_levels
from .columns import detect_columns
from .errors import PipelineError
from .model import Ceiling, RoomModel, Wall
from .normals import plan_normals
from .walls import (angular_coverage, detect_lines, footprint_from_lines, inlier_tolerance, lines_from_polygon,
                    refine_walls)

VERTICAL_NZ = 0.3  # |n_z| below this: a vertical surface
HORIZONTAL_NZ = 0.9


@dataclass
class ModellingResult:
    model: RoomModel
    figures: dict = field(default_factory=dict)


@dataclass(frozen=True)
class WallBand:
    """Heights where wall lines are looked for: from `bottom` above the floor to
    `below_ceiling` under the lowest ceiling level (or the highest one)."""
    name: str
    bottom: float
    below_ceiling: float
    under_highest: bool = False

    def mask(self, z, floor_z, levels) -> np.ndarray:
        top = floor_z + (max(levels) if self.under_highest else min(levels)) - self.below_ceiling
        bottom = floor_z + self.bottom
        if top - bottom < 0.3:
            bottom = floor_z + 0.3
        return (z > bottom) & (z < top)


# Above most furniture and under any soffit; and between the door heads and the main
# ceiling, where lintels close wide openings whose rooms beyond show their walls lower
# down. Each band that closes a footprint offers it; the ceiling seen over it decides.
WALL_BANDS = (WallBand("above furniture", 1.25, 0.10), WallBand("above doors", 2.0, 0.08, under_highest=True))
CLEARLY_WORSE = 0.2  # the first band's footprint gives way when its ceiling evidence is a fifth below the best
# Walls are refitted over their whole height above furniture: radiators, cabinets and
# skirting boards in front of a wall would pull its line into the room.
WALL_REFIT = WallBand("refit", 1.25, 0.05, under_highest=True)


class _Candidate(NamedTuple):
    """A footprint one wall band closed, and the ceiling evidence over it."""
    evidence: int
    band: str
    lines: list
    corners: np.ndarray
    edge_lines: list


def model_room(points, normals, floor_z, envelope: RoomModel | None = None,
               wall_bands=WALL_BANDS) -> ModellingResult:
    """Room model from levelled points (scanner at the origin) and their normals.

    Walls are found in each of `wall_bands`; the first band's closed footprint is the room
    unless another band's is clearly better covered by the ceiling seen over it.
    With an `envelope` (the surfacing stage's detection), its walls are refitted
    to these points instead of being found again.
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
    # A first guess of the levels sets the wall bands; they are found again inside the footprint.
    if envelope is not None:
        lines, edge_lines = lines_from_polygon(envelope.footprint, [w.observed for w in envelope.walls])
        corners = envelope.footprint.copy()
        partial = envelope.partial  # clutter removal leaves gaps in bearing; the scan's coverage is the envelope's
        band_used = "the surfacing envelope"
    else:
        far = np.linalg.norm(xy, axis=1) > 0.5
        coverage = angular_coverage(xy[far])
        partial = not coverage.full
        found = []
        for wall_band in wall_bands:
            band = vertical & wall_band.mask(z, floor_z, levels)
            lines = detect_lines(xy[band], facing[band])
            corners, edge_lines = _footprint(lines, xy, coverage)
            if corners is not None:
                found.append(_Candidate(_ceiling_evidence(corners, xy[overhead]), wall_band.name, lines, corners,
                                        edge_lines))
        if not found:
            raise PipelineError(f"no closed footprint: found {len(lines)} wall lines, too few around the scanner")
        # The first band holds unless another's footprint is clearly better covered by ceiling.
        best = max(c.evidence for c in found)
        chosen = next(c for c in found if c.evidence >= best - CLEARLY_WORSE * abs(best))
        band_used, lines, corners, edge_lines = chosen.band, chosen.lines, chosen.corners, chosen.edge_lines
    fit = vertical & WALL_REFIT.mask(z, floor_z, levels)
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
        "wall_lines_found": len(lines),
        "corners": len(corners),
        "ceiling_levels": [round(h, 4) for h in levels] if ceiling_seen else [],
        "columns": len(model.columns),
        "coverage": "partial" if partial else "full",
        "walls_found_in": band_used,
    }
    return ModellingResult(model, figures)


def _footprint(lines, xy, coverage, attempts=6):
    """Footprint from the lines; a stray line that breaks it (a corner far outside the scan, edges
    that cross) is dropped, weakest first, and the footprint is found again."""
    lines = list(lines)
    for _ in range(attempts):
        corners, edge_lines = footprint_from_lines(lines, coverage)
        if corners is not None and _plausible(corners, edge_lines, lines, xy) and g2.is_simple(corners):
            return corners, edge_lines
        used = sorted({e for e in (edge_lines or []) if e >= 0}, key=lambda i: lines[i].support)
        if not used:
            break
        lines.pop(used[0])
    return None, None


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


def _ceiling_evidence(corners, overhead, cell=0.25) -> int:
    """Cells of the footprint where the ceiling was seen, less those where it was not.

    A room's ceiling is seen all over it, up to its walls. A footprint that takes in
    the room next door through an opening takes in the strip behind the lintel too,
    which the scanner cannot see; one that stops short of a wall leaves seen ceiling out.
    """
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0] + cell / 2, hi[0], cell), np.arange(lo[1] + cell / 2, hi[1], cell))
    centres = np.column_stack([gx.ravel(), gy.ravel()])
    inside = g2.point_in_polygon(centres, corners)
    seen = np.zeros(len(centres), bool)
    ij = np.floor((overhead - lo) / cell).astype(int)
    ok = (ij >= 0).all(axis=1) & (ij[:, 0] < gx.shape[1]) & (ij[:, 1] < gx.shape[0])
    seen[ij[ok, 1] * gx.shape[1] + ij[ok, 0]] = True
    return int(np.count_nonzero(inside & seen)) - int(np.count_nonzero(inside & ~seen))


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


def _plausible(corners, edge_lines, lines, xy, margin=1.0) -> bool:
    """Corners within the scanned extent, or hidden from the scanner: parallel walls intersected
    far away are no room, but a corner that something near the station hides from floor to
    ceiling (a desk's side panel beside the rig) lies beyond every return, where its walls meet."""
    lo, hi = xy.min(axis=0) - margin, xy.max(axis=0) + margin
    for k, corner in enumerate(corners):
        if np.all((corner >= lo) & (corner <= hi)):
            continue
        walls = {edge_lines[k - 1], edge_lines[k]} - {-1}
        if not walls or not all(hidden_from_station(lines[i], corner, xy) for i in walls):
            return False
    return True


def hidden_from_station(line, corner, xy, most_through=0.05) -> bool:
    """Whether the scanner could not have seen `line` from its seen points on to `corner`: beams
    were cast at those bearings and (all but `most_through` of them) stopped short of the line.
    Beams returned from beyond it went through where the extrapolated wall would stand."""
    seen = line.points @ line.direction
    along = float(corner @ line.direction)
    if seen.min() <= along <= seen.max():
        return True
    last_seen = line.anchor + (seen.max() if along > seen.max() else seen.min()) * line.direction
    start, stop = np.arctan2(last_seen[1], last_seen[0]), np.arctan2(corner[1], corner[0])
    width = np.angle(np.exp(1j * (stop - start)))
    turn = np.angle(np.exp(1j * (np.arctan2(xy[:, 1], xy[:, 0]) - start)))
    reach = np.linalg.norm(xy, axis=1)
    # Returns straight above or below the scanner have no bearing.
    between = (turn * np.sign(width) >= 0) & (np.abs(turn) <= abs(width)) & (reach > 0)
    facing = (xy[between] / reach[between, None]) @ line.normal
    if not between.any() or np.any(facing <= 0):
        return False
    beyond = reach[between] > line.offset / facing + inlier_tolerance(xy[between])
    return bool(np.mean(beyond) <= most_through)


def _walls(corners, edge_lines, xy, tol=0.04) -> list[Wall]:
    n = len(corners)
    walls = []
    for k in range(n):
        a, b = corners[k], corners[(k + 1) % n]
        d = g2.distance_to_segment(xy, a, b)
        walls.append(Wall((k, (k + 1) % n), int(np.count_nonzero(d < tol)), observed=edge_lines[k] >= 0))
    return walls
