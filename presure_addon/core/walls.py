"""Walls and the footprint (thesis 5.4 with relationship modelling).

Wall candidates are vertical lines in plan found by histograms: of normal
directions, then of offsets along each direction. The footprint is what the
station sees as outermost: around the scanner, each bearing takes the
farthest well-supported line, since clutter stands in front of walls. A line
broken by a door, a window, a column or furniture is the same line on both
sides of the break, so such breaks are closed; neighbouring walls are then
intersected, so every corner is shared by two walls (relationship modelling),
also where clutter hid the corner itself. Walls that are square to each other within
a degree and a half are refitted with one shared orientation, each on its own face.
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
    return _merge_duplicates(lines)


def _merge_duplicates(lines, angle_tol_deg=6.0, offset_tol=0.05) -> list[Line]:
    lines = sorted(lines, key=lambda line: -line.support)
    kept: list[Line] = []
    for line in lines:
        if not any(abs(line.normal @ k.normal) > np.cos(np.radians(angle_tol_deg))
                   and abs(line.offset - k.offset * np.sign(line.normal @ k.normal)) < offset_tol for k in kept):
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


def footprint_from_lines(lines, coverage: Coverage, bin_deg=0.5, min_support=2, min_share=0.35):
    """(corners (n, 2) CCW, line index per edge (-1: closed along the scan's extent)).

    A bearing takes the farthest line among those with at least `min_share` of
    the best-supported line's points on it: a wall glimpsed through a doorway
    or a window above a real wall has far fewer.
    """
    nbins = int(round(360 / bin_deg))
    centres = -np.pi + (np.arange(nbins) + 0.5) * np.radians(bin_deg)
    rays = np.column_stack([np.cos(centres), np.sin(centres)])
    supports = np.array([np.bincount(_bins(line.points, nbins), minlength=nbins) for line in lines])
    with np.errstate(divide="ignore"):
        facing = np.array([rays @ line.normal for line in lines])
        dist = np.where(facing > 0.05, np.array([line.offset for line in lines])[:, None] / facing, np.inf)
    enough = (supports >= min_support) & (supports >= min_share * supports.max(axis=0)) & np.isfinite(dist)
    ranked = np.where(enough, dist, -1.0)
    best_line = np.where(enough.any(axis=0), ranked.argmax(axis=0), -1)
    order = np.arange(nbins)
    if not coverage.full:
        first = _bins(np.array([[np.cos(coverage.start), np.sin(coverage.start)]]), nbins)[0]
        order = np.roll(order, -first)
        span = int(np.ceil(np.mod(coverage.end - coverage.start, 2 * np.pi) / np.radians(bin_deg))) + 1
        order = order[:min(span, nbins)]
    chosen = best_line[order]
    known = chosen >= 0
    sequence = _unify_collinear([int(v) for v in chosen[known]], lines)
    runs, edges = _clean_runs(sequence, centres[order][known], lines, cyclic=coverage.full)
    if len(runs) < (3 if coverage.full else 2):
        return None, None
    # Each corner with the line of the edge that starts at it (-1: not a fitted wall).
    corners, edge_lines = [], []
    if not coverage.full:
        corners.append(_scan_extent_point(lines[runs[0]], coverage, True))
        edge_lines.append(runs[0])
    pairs = zip(runs, runs[1:] + runs[:1], edges) if coverage.full else zip(runs[:-1], runs[1:], edges)
    for a, b, bearing in pairs:
        la, lb = lines[a], lines[b]
        p = g2.line_intersection(la.anchor, la.direction, lb.anchor, lb.direction)
        if p is None or abs(la.normal @ lb.normal) > np.cos(np.radians(20)):
            # Parallel neighbours: a step hidden along the bearing where they meet.
            corners += [_on_ray(la, bearing), _on_ray(lb, bearing)]
            edge_lines += [-1, b]
        else:
            corners.append(p)
            edge_lines.append(b)
    if not coverage.full:
        corners.append(_scan_extent_point(lines[runs[-1]], coverage, False))
        edge_lines.append(-1)
    poly = np.array(corners)
    if g2.polygon_area(poly) <= 0:
        return None, None
    return poly, edge_lines


def _bins(xy, nbins):
    bearing = np.arctan2(xy[:, 1], xy[:, 0])
    return np.minimum(((bearing + np.pi) / (2 * np.pi) * nbins).astype(int), nbins - 1)


def _unify_collinear(sequence, lines, angle_deg=8.0, gap=0.08) -> list[int]:
    """One id for lines that are the same wall seen twice (parallel, a few cm apart)."""
    alias = list(range(len(lines)))
    ids = sorted(set(sequence), key=lambda i: -lines[i].support)
    for k, i in enumerate(ids):
        for j in ids[:k]:
            same_way = lines[i].normal @ lines[j].normal > np.cos(np.radians(angle_deg))
            if same_way and alias[j] == j and np.median(np.abs(lines[j].distance(lines[i].points))) < gap:
                alias[i] = j
                break
    return [alias[v] for v in sequence]


def _clean_runs(sequence, bearings, lines, cyclic) -> list[int]:
    """Line ids of the footprint's walls in order, from the per-bearing choices.

    Two rules close what hid a wall: a run between two runs of the same line
    is that line (a door, a window, a column or furniture in front of it);
    and of two neighbouring runs on parallel lines a few centimetres or more
    apart, the shorter is what stood before the wall (furniture, a column) or
    was seen through an opening in it (a corridor wall), never the wall. A
    short run standing before the corner its neighbours would make is the
    face of something in that corner (the Room 5 pillar).
    """
    runs = []
    for v, b in zip(sequence, bearings):
        if runs and runs[-1][0] == v:
            runs[-1][2] = b
        else:
            runs.append([v, b, b])
    changed = True
    while changed and len(runs) > 2:
        changed = False
        runs = _merge_repeats(runs, cyclic)
        n = len(runs)
        if _bridge_one_gap(runs, cyclic):
            changed = True
            continue
        for k in range(n) if cyclic else range(n - 1):
            here, after = runs[k], runs[(k + 1) % n]
            if _parallel_apart(lines[here[0]], lines[after[0]]):
                runs.pop(k if _run_length(here, lines) < _run_length(after, lines) else (k + 1) % n)
                changed = True
                break
            if (k > 0 or cyclic) and _cuts_corner(here, runs[k - 1], after, lines):
                runs.pop(k)
                changed = True
                break
    runs = _merge_repeats(runs, cyclic)
    # Bearing between each run and the next: where a hidden step between parallel walls lies.
    edges = [_mid_bearing(r[2], runs[(k + 1) % len(runs)][1]) for k, r in enumerate(runs)]
    return [r[0] for r in runs], edges


def _bridge_one_gap(runs, cyclic, widest=np.radians(75)) -> bool:
    """Runs between two runs of one line become that line: a wall seen from inside a room is one
    stretch of bearings, so whatever broke it stood before it or was seen through it. Only gaps up
    to `widest` are bridged (a near door, window or pillar): a line met again much later is another
    surface that happens to lie on it. Changes `runs` in place; True when it bridged something."""
    n = len(runs)
    for i in range(n):
        for gap in range(2, n if cyclic else n - i):
            j = (i + gap) % n
            if runs[j][0] != runs[i][0]:
                continue
            if np.mod(runs[j][1] - runs[i][2], 2 * np.pi) <= widest:
                for k in range(1, gap):
                    runs[(i + k) % n][0] = runs[i][0]
                return True
            break
    return False


def _merge_repeats(runs, cyclic):
    out = []
    for r in runs:
        if out and out[-1][0] == r[0]:
            out[-1][2] = r[2]
        else:
            out.append(list(r))
    if cyclic and len(out) > 1 and out[0][0] == out[-1][0]:
        out[0][1] = out[-1][1]
        out.pop()
    return out


def _cuts_corner(run, before, after, lines, short=0.8) -> bool:
    if _run_length(run, lines) >= short or before[0] == after[0]:
        return False
    la, lb, x = lines[before[0]], lines[after[0]], lines[run[0]]
    corner = g2.line_intersection(la.anchor, la.direction, lb.anchor, lb.direction)
    if corner is None:
        return True
    mid = (run[1] + run[2]) / 2
    return float(np.linalg.norm(corner)) > float(np.linalg.norm(_on_ray(x, mid)))


def _parallel_apart(a: Line, b: Line, angle_deg=12.0) -> bool:
    return abs(a.normal @ b.normal) > np.cos(np.radians(angle_deg))


def _run_length(run, lines) -> float:
    """Length of its line seen within a run's bearings (a line seen at a grazing angle is short)."""
    line = lines[run[0]]
    bearing = np.arctan2(line.points[:, 1], line.points[:, 0])
    inside = np.mod(bearing - run[1], 2 * np.pi) <= np.mod(run[2] - run[1], 2 * np.pi) + 1e-9
    return float(np.ptp(line.points[inside] @ line.direction)) if inside.sum() > 1 else 0.0


def _scan_extent_point(line: Line, coverage: Coverage, at_start: bool) -> np.ndarray:
    """Where a partial scan's first or last wall meets the scan's extent.

    A half-turn sweep (the thesis rig) ends on the line through the scanner
    square to its mean bearing; narrower coverage ends on its extreme rays.
    """
    span = np.mod(coverage.end - coverage.start, 2 * np.pi)
    if span < np.radians(170):
        return _on_ray(line, coverage.start if at_start else coverage.end)
    mid = coverage.start + span / 2
    across = np.array([-np.sin(mid), np.cos(mid)])  # along the closing line, towards the start side
    p = g2.line_intersection(np.zeros(2), across, line.anchor, line.direction)
    return p if p is not None else _on_ray(line, coverage.start if at_start else coverage.end)


def _on_ray(line: Line, bearing: float) -> np.ndarray:
    ray = np.array([np.cos(bearing), np.sin(bearing)])
    return ray * line.offset / max(ray @ line.normal, 1e-6)


def _mid_bearing(b0, b1) -> float:
    return float(b0 + np.mod(b1 - b0, 2 * np.pi) / 2)


def lines_from_polygon(corners, observed) -> tuple[list[Line], list[int]]:
    """Wall lines along a footprint's edges (for refitting a known footprint to new points)."""
    lines, edge_lines = [], []
    n = len(corners)
    for k in range(n):
        a, b = corners[k], corners[(k + 1) % n]
        t = (b - a) / np.linalg.norm(b - a)
        normal = np.array([t[1], -t[0]])  # outward of a CCW polygon
        offset = float(normal @ a)
        if offset < 0:
            normal, offset = -normal, -offset
        lines.append(Line(normal, offset, np.array([a, b])))  # its ends, until refitted
        edge_lines.append(k if observed[k] else -1)
    return lines, edge_lines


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
        corners = _reintersect(corners, edge_lines, lines)
    lines = square_walls(lines, sorted({li for li in edge_lines if li >= 0}))
    return _reintersect(corners, edge_lines, lines), lines


def square_walls(lines, used, angle_deg=1.5, lean_deg=1.0, min_share=0.4) -> list[Line]:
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


def _reintersect(corners, edge_lines, lines):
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
