"""Wall lines (thesis 5.4 with relationship modelling).

Wall candidates are vertical lines in plan found by histograms: of normal
directions, then of offsets along each direction. Which of them bound the room
is one global labelling of their arrangement (footprint.py). The walls of a
footprint are refitted to the points along them, and walls square to each other
within three degrees share one orientation, each on its own face, so every
corner stays the intersection of two walls (relationship modelling).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geometry2d as g2
from .histogram import peaks


@dataclass
class Line:
    normal: np.ndarray  # (2,) unit, pointing away from the scanner
    offset: float  # normal . p for points p on the line (> 0: the scanner is inside)
    points: np.ndarray  # (k, 2) the plan points it was fitted to
    rms: float = 0.0

    @property
    def support(self) -> int:
        return len(self.points)

    @property
    def direction(self) -> np.ndarray:
        return np.array([-self.normal[1], self.normal[0]])

    @property
    def anchor(self) -> np.ndarray:
        return self.normal * self.offset

    def distance(self, xy) -> np.ndarray:
        return np.asarray(xy) @ self.normal - self.offset


def fit_line(xy, weights=None) -> tuple[np.ndarray, float, float]:
    """Total least squares: (normal, offset, rms) with the normal pointing away from the origin."""
    w = np.ones(len(xy)) if weights is None else weights
    centre = (w[:, None] * xy).sum(axis=0) / w.sum()
    d = xy - centre
    cov = (w[:, None, None] * d[:, :, None] * d[:, None, :]).sum(axis=0)
    normal = np.linalg.eigh(cov)[1][:, 0]
    offset = float(normal @ centre)
    if offset < 0:
        normal, offset = -normal, -offset
    rms = float(np.sqrt((w * (xy @ normal - offset) ** 2).sum() / w.sum()))
    return normal, offset, rms


def inlier_tolerance(xy, base=0.03, per_metre=0.006) -> np.ndarray:
    """How far from a wall a point may lie: range noise grows with range."""
    return base + per_metre * np.linalg.norm(xy, axis=1)


def detect_lines(xy, normals2d, min_points=12, min_extent=0.3) -> list[Line]:
    """Vertical surfaces in plan: histogram of normal directions, then of offsets."""
    tol = inlier_tolerance(xy)
    if len(xy) < min_points:
        return []
    angle = np.mod(np.degrees(np.arctan2(normals2d[:, 1], normals2d[:, 0])), 180.0)
    # Wrap the angle histogram so walls near 0/180 degrees form one peak.
    wrapped = np.concatenate([angle - 180, angle, angle + 180])
    dirs = [d for d in peaks(wrapped, bin_width=0.5, smooth=2.0, min_share=0.01) if 0 <= d < 180]
    lines = []
    for d in dirs:
        diff = np.abs((angle - d + 90) % 180 - 90)
        members = np.flatnonzero(diff < 8.0)
        # The peak's own mean direction, not its bin's: the offsets are histogrammed across it, and
        # a direction half a bin off smears a wall by centimetres over its length, whichever way
        # the scan was turned.
        near = members[diff[members] < 2.0]
        d = float(np.degrees(np.angle(np.exp(2j * np.radians(angle[near])).sum())) / 2) if len(near) else d
        n = np.array([np.cos(np.radians(d)), np.sin(np.radians(d))])
        offsets = xy[members] @ n
        for peak in peaks(offsets, bin_width=0.01, smooth=1.5, min_share=0.0, min_count=min_points / 2):
            near = members[np.abs(offsets - peak) < tol[members]]
            if len(near) < min_points:
                continue
            normal, offset, _ = fit_line(xy[near])
            inl = np.flatnonzero(np.abs(xy @ normal - offset) < tol)
            inl = inl[np.abs(((angle[inl] - np.degrees(np.arctan2(normal[1], normal[0]))) + 90) % 180 - 90) < 10]
            if len(inl) < min_points:
                continue
            t = xy[inl] @ np.array([-normal[1], normal[0]])
            if np.ptp(t) < min_extent:
                continue
            normal, offset, rms = fit_line(xy[inl])
            lines.append(Line(normal, offset, xy[inl], rms))
    return _distinct(lines)


def _distinct(lines, angle_deg=15.0, share=0.5) -> list[Line]:
    """The lines less a line that is a stronger one seen again: within `angle_deg` of it, with at
    least `share` of its points on it (a line fitted across a wall at a slant, through a wall and
    what stands before it)."""
    kept: list[Line] = []
    for line in sorted(lines, key=lambda ln: -ln.support):
        tol = inlier_tolerance(line.points)
        if not any(abs(line.normal @ k.normal) > np.cos(np.radians(angle_deg))
                   and np.mean(np.abs(k.distance(line.points)) < tol) >= share for k in kept):
            kept.append(line)
    return kept


@dataclass
class Coverage:
    full: bool
    start: float  # bearing (radians) where a partial scan's coverage starts, counter-clockwise
    end: float


def angular_coverage(xy, gap_deg=20.0) -> Coverage:
    """Full when no bearing gap wider than `gap_deg` remains around the scanner."""
    bearing = np.sort(np.arctan2(xy[:, 1], xy[:, 0]))
    gaps = np.diff(np.concatenate([bearing, bearing[:1] + 2 * np.pi]))
    k = int(np.argmax(gaps))
    if gaps[k] < np.radians(gap_deg):
        return Coverage(True, -np.pi, np.pi)
    return Coverage(False, float(bearing[(k + 1) % len(bearing)]), float(bearing[k]))


def refine_walls(corners, edge_lines, lines, xy, iterations=2):
    """Refit each observed wall to the vertical points along its edge, then re-intersect."""
    lines = list(lines)
    tol = inlier_tolerance(xy)
    n = len(corners)
    for _ in range(iterations):
        for k, li in enumerate(edge_lines):
            if li < 0:
                continue
            a, b = corners[k], corners[(k + 1) % n]
            length = np.linalg.norm(b - a)
            if length < 0.1:  # a corner step too short to refit a wall to
                continue
            t = (xy - a) @ ((b - a) / length)
            near = np.abs(lines[li].distance(xy)) < tol
            along = (t > 0.05) & (t < length - 0.05)
            idx = np.flatnonzero(near & along)
            if len(idx) >= 10:
                normal, offset, rms = fit_line(xy[idx])
                lines[li] = Line(normal, offset, xy[idx], rms)
        corners = reintersect(corners, edge_lines, lines)
    lines = square_walls(lines, sorted({li for li in edge_lines if li >= 0}))
    return reintersect(corners, edge_lines, lines), lines


def square_walls(lines, used, angle_deg=3.0, lean_deg=1.0, min_share=0.4) -> list[Line]:
    """Walls within `angle_deg` of parallel or perpendicular to each other share one orientation,
    each placed on its densest face; a wall whose face leans away from it keeps its own line.

    A wall with a niche or a pilaster fits a line tilted by a degree or two; two scans of one
    room then disagree on its length by centimetres. Rooms are built square more often than
    not, and where one is not (a trapezium, an old building's splay) the walls lie beyond
    `angle_deg`, or the face of a wall leans by more than `lean_deg` from the shared orientation.
    """
    lines = list(lines)
    angle = {i: _orientation(lines[i]) for i in used}
    free = sorted(used, key=lambda i: -lines[i].support)
    while free:
        lead = free[0]
        group = [lead] + [i for i in free[1:] if abs(_quarter_turn(angle[i] - angle[lead])) < np.radians(angle_deg)]
        free = [i for i in free if i not in group]
        while len(group) >= 2:
            faces = {i: lines[i] for i in group}
            for _ in range(3):  # faces settle the shared orientation, so a niche no longer tilts it
                shared = _mean_orientation(faces.values())
                faces = {i: _face(lines[i], shared, min_share) for i in group}
                if not all(faces.values()):
                    break
            refused = [i for i in group if faces[i] is None
                       or abs(_quarter_turn(_orientation(faces[i]) - shared)) > np.radians(lean_deg)]
            if not refused:
                for i in group:
                    lines[i] = _turned(faces[i], shared)
                break
            group = [i for i in group if i not in refused]
    return lines


def _orientation(line: Line) -> float:
    return float(np.arctan2(line.normal[1], line.normal[0]))


def _quarter_turn(angle):
    """An angle difference folded to (-45, 45] degrees: walls at right angles count as aligned."""
    return (angle + np.pi / 4) % (np.pi / 2) - np.pi / 4


def _mean_orientation(lines) -> float:
    """Support-weighted mean orientation modulo 90 degrees (averaged on a circle at four times the angle)."""
    lines = list(lines)
    turns = np.exp(4j * np.array([_orientation(ln) for ln in lines]))
    return float(np.angle((np.array([ln.support for ln in lines]) * turns).sum()) / 4)


def _turned_normal(line: Line, angle) -> np.ndarray:
    """`angle` plus the multiple of 90 degrees nearest to the line's own normal."""
    own = _orientation(line)
    turned = angle + np.round((own - angle) / (np.pi / 2)) * (np.pi / 2)
    return np.array([np.cos(turned), np.sin(turned)])


def _face(line: Line, angle, min_share) -> Line | None:
    """The line's own fit to its densest face seen at `angle`, or None when that face holds too few points.

    The face is the densest band of points within `spread` of one offset, where `spread` is
    2.5 times the wall's own range noise: narrow enough to tell a face from its niche on a
    near wall, wide enough to keep a far, noisy wall whole."""
    across = line.points @ _turned_normal(line, angle)
    along = line.points @ np.array([-line.normal[1], line.normal[0]])
    spread = min(2.5 * _noise(across, along), float(np.median(inlier_tolerance(line.points))))
    order = np.sort(across)
    reach = np.searchsorted(order, order + 2 * spread)
    start = int(np.argmax(reach - np.arange(len(order))))
    face = np.abs(across - order[start:reach[start]].mean()) < spread
    if face.sum() < max(min_share * len(across), 3):
        return None
    normal, offset, rms = fit_line(line.points[face])
    return Line(normal, offset, line.points[face], rms)


def _noise(across, along, piece=0.5) -> float:
    """Point scatter across a wall (robust): the median over half-metre pieces of the wall
    of each piece's MAD, so a niche or a pilaster, a step between pieces, does not count."""
    pieces = np.floor((along - along.min()) / piece).astype(int)
    spreads = [np.median(np.abs(a - np.median(a))) for a in (across[pieces == k] for k in np.unique(pieces))
               if len(a) >= 5]
    return max(1.4826 * float(np.median(spreads)), 1e-3) if spreads else float(np.std(across))


def _turned(face: Line, angle) -> Line:
    normal = _turned_normal(face, angle)
    across = face.points @ normal
    offset = float(across.mean())
    return Line(normal, offset, face.points, float(np.sqrt(((across - offset) ** 2).mean())))


def reintersect(corners, edge_lines, lines):
    """Each corner where its two walls' lines meet; a corner on one fitted line (a partial scan's
    end, a hidden step) slid onto it."""
    n = len(corners)
    out = corners.copy()
    for k in range(n):
        prev, cur = edge_lines[k - 1], edge_lines[k]
        if prev >= 0 and cur >= 0 and prev != cur:
            p = g2.line_intersection(lines[prev].anchor, lines[prev].direction, lines[cur].anchor, lines[cur].direction)
            if p is not None and abs(lines[prev].normal @ lines[cur].normal) < np.cos(np.radians(20)):
                out[k] = p
                continue
        # A corner on one fitted line (partial-scan ends, steps): slide it onto the refit line.
        li = cur if cur >= 0 else prev
        if li >= 0:
            out[k] = corners[k] - lines[li].distance(corners[k][None])[0] * lines[li].normal
    return out
