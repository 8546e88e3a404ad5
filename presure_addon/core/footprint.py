"""The footprint as one global labelling of the wall lines' arrangement (thesis 5.4, issue 10).

The candidate wall lines cut the plan into cells (their arrangement, on a fine grid: a cell is
the set of grid pixels on the same side of every line). Every cell is labelled inside or outside
the room at once, by a minimum cut over the cells' adjacency graph:

- evidence: a beam crosses free space from its station to its return. Above the door heads only
  the room's own space is crossed (but for what is seen through a window's upper part), so the
  plan pixels under such a beam, and those where the ceiling was seen, are evidence for inside;
  a pixel no such beam crossed counts, less, for outside: beams leave gaps that grow with range.
- boundary: the outline runs along the lines. Along a stretch of line with wall points on it
  (a wall, a lintel over a door) it costs little; elsewhere (through a room, across an opening
  with no lintel) it costs per metre, so the cut prefers walls with many points and few, long
  edges, and bridges what hid a wall.

The room is the largest region of inside cells; its corners are the intersections of
neighbouring walls, so every corner stays shared by two walls (relationship modelling). Nothing
depends on the scan's heading or on the room being star-shaped about one station, and every
station contributes its beams.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, maximum_flow

from . import geometry2d as g2
from .walls import Line, inlier_tolerance, reintersect

GRID = 0.05  # metres per pixel; coarser for rooms too large for MAX_PIXELS
MAX_PIXELS = 1_000_000
UNSUPPORTED_PER_M = 0.6  # boundary cost per metre of line without wall points, in m^2 of evidence
SUPPORTED_PER_M = 0.02
# An unseen pixel counts less against a cell than a seen one for it: beams leave gaps between
# them that grow with range, and furniture shadows the space behind it.
UNSEEN_WEIGHT = 0.3
CORNER_AREA = 0.6  # m^2: a corner is worth this much plan area of evidence (a pillar-sized notch is none)
CORNER_EDGE = 1.0  # m: ... but a seen wall's step with an edge this long is kept whatever its area
CORNER_DEG = 20.0  # lines nearer parallel than this meet in no corner (a step hides between them)
REACH = 1.0  # m: how far from what it replaces a corner may be put
MIN_RUN = 0.25  # metres: a shorter stretch of the outline on one line is a raster step, not a wall


def free_space_ends(lines, extents, stations_xyz, ends_xyz, end_gap=0.05, mount=0.3, clearance=0.05):
    """(B, 2) where in plan each beam's free space ends: `end_gap` short of its return (the
    surface's own noise), or where it first crossed a line where that line blocks it
    (`extents`, one `WallExtent` a line) beyond `mount` (the rig and its operator)."""
    span = ends_xyz - stations_xyz
    plan = span[:, :2]
    length = np.maximum(np.linalg.norm(plan, axis=1), 1e-9)
    stop = np.maximum(1.0 - end_gap / length, 0.0)
    start = np.minimum(mount / length, stop)
    reach = stop.copy()
    for line, extent in zip(lines, extents):
        across = plan @ line.normal
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (line.offset - stations_xyz[:, :2] @ line.normal) / across
        crossing = np.flatnonzero(np.isfinite(u) & (u > start) & (u < reach))
        if len(crossing):
            at = stations_xyz[crossing] + u[crossing, None] * span[crossing]
            blocked = crossing[extent.blocks(at[:, :2] @ line.direction, at[:, 2], clearance)]
            reach[blocked] = u[blocked]
    return stations_xyz[:, :2] + reach[:, None] * plan


def wall_extents(lines, faces_xyz, facing, ceilings_z, low, ceiling_gap=0.15, angle_deg=15.0,
                 min_wall=1.0) -> list[WallExtent]:
    """One `WallExtent` a line, from the vertical returns `faces_xyz` (their plan normals
    `facing`) within its inlier tolerance and facing its way. Returns within `ceiling_gap` of a
    ceiling are no wall's (right over a station the ceiling's normals are ill-posed and some pass
    for vertical), and a line with less than `min_wall` of wall above the furniture (the operator
    beside the rig, a lamp) blocks nothing."""
    xy, z = faces_xyz[:, :2], faces_xyz[:, 2]
    keep = np.abs(z[:, None] - np.asarray(ceilings_z)[None]).min(axis=1) > ceiling_gap
    xy, z, facing = xy[keep], z[keep], facing[keep]
    normals = np.array([ln.normal for ln in lines]).reshape(-1, 2)
    near = np.abs(xy @ normals.T - np.array([ln.offset for ln in lines])) < inlier_tolerance(xy)[:, None]
    near &= np.abs(facing @ normals.T) > np.cos(np.radians(angle_deg))
    return [WallExtent(line, np.column_stack([xy[on], z[on]]) if _Support(line).filled.sum() * GRID >= min_wall
                       else np.zeros((0, 3)), low) for line, on in zip(lines, near.T)]


class WallExtent:
    """What of a line is solid, along it (bins of GRID, spread over the beam spacing there): the
    lowest and highest of its own returns `own_xyz`. A line whose returns reach down to `low` (a
    wall, a partition; not a beam under the ceiling, a lamp or a shelf's top) blocks, where it has
    returns, every beam that crossed it below their top: a beam out through its window or its door,
    or under its lintel, went on into what is not this room. Any other line blocks only between
    its lowest and highest return."""

    def __init__(self, line: Line, own_xyz, low, min_low=0.5):
        t, z = own_xyz[:, :2] @ line.direction, own_xyz[:, 2]
        self.t0 = float(t.min()) if len(t) else 0.0
        count = int((t.max() - self.t0) / GRID) + 1 if len(t) else 1
        idx = ((t - self.t0) / GRID).astype(int)
        top, bottom = np.full(count, -np.inf), np.full(count, np.inf)
        np.maximum.at(top, idx, z)
        np.minimum.at(bottom, idx, z)
        size = 2 * _gap_bins(line) + 1
        self.top = ndimage.maximum_filter1d(top, size=size)
        self.bottom = ndimage.minimum_filter1d(bottom, size=size)
        if np.count_nonzero(bottom < low) * GRID >= min_low:
            self.bottom = np.where(np.isfinite(self.top), -np.inf, np.inf)

    def blocks(self, t, z, clearance) -> np.ndarray:
        idx = np.floor((t - self.t0) / GRID).astype(int)
        ok = (idx >= 0) & (idx < len(self.top))
        out = np.zeros(len(t), bool)
        out[ok] = (z[ok] < self.top[idx[ok]] + clearance) & (z[ok] > self.bottom[idx[ok]] - clearance)
        return out


def _gap_bins(line: Line) -> int:
    """Bins between two beams one servo step apart (about 2 degrees on the thesis rig) at the
    wall's range, 0.3 m at least: gaps up to this along a wall are the scan's, not the wall's."""
    return int(round(max(0.3, 0.035 * float(np.median(np.linalg.norm(line.points, axis=1)))) / GRID))


def global_footprint(lines: list[Line], stations_xy, ends_xy, keep_out=None, margin=0.5):
    """(corners (n, 2) CCW, line index per edge (-1: a hidden step, or the `keep_out` line)) or
    (None, None).

    `stations_xy`, `ends_xy`: (B, 2) per beam, its station and where its free space ends (see
    `free_space_ends`). `keep_out`: None, or (normal, offset): nothing where normal . p < offset
    is the room (a partial scan's far side, behind the line through its station).
    """
    if len(lines) < 2 or len(ends_xy) < 10:
        return None, None
    normals = np.array([ln.normal for ln in lines] + ([keep_out[0]] if keep_out is not None else []))
    offsets = np.array([ln.offset for ln in lines] + ([keep_out[1]] if keep_out is not None else []))
    lo, hi = _extent(np.vstack([stations_xy] + [ln.points for ln in lines]), normals, offsets, margin)
    grid = max(GRID, float(np.sqrt(np.prod(hi - lo) / MAX_PIXELS)))
    shape = tuple(np.ceil((hi - lo) / grid).astype(int))[::-1]  # rows (y), columns (x)
    ys, xs = np.mgrid[0:shape[0], 0:shape[1]]
    centres = lo + (np.column_stack([xs.ravel(), ys.ravel()]) + 0.5) * grid
    side = (centres @ normals.T > offsets).reshape(*shape, len(offsets))
    packed = np.ascontiguousarray(np.packbits(side, axis=2).reshape(-1, (len(offsets) + 7) // 8))
    _, cell = np.unique(packed.view(np.dtype((np.void, packed.shape[1]))).ravel(), return_inverse=True)
    cell = cell.reshape(shape)
    seen = _visible(lo, shape, grid, stations_xy, ends_xy)
    excluded = ~side[..., -1] if keep_out is not None else np.zeros(shape, bool)
    supports = [_Support(line) for line in lines]
    inside = _min_cut(cell, seen & ~excluded, excluded,
                      _crack_costs(lines, supports, side, lo, grid, keep_out is not None), grid)
    if not inside.any():
        return None, None
    corners, edge_lines = _outline(inside, side, normals, offsets, lines, supports, lo, grid)
    if corners is None:
        return None, None
    return _densest_faces(corners, edge_lines, lines, supports)


def _densest_faces(corners, edge_lines, lines, supports, angle_deg=3.0, apart=0.2, min_cover=0.5):
    """Each edge on whichever of the parallel faces within `apart` of it that run along at least
    `min_cover` of it (a radiator or a cabinet covers less) holds the most returns along it:
    which of two faces a few centimetres apart (a wall and a window's recess, a radiator or a
    cabinet before it) the cut followed is the grid's chance, while the densest is the face most
    of the wall was seen on, however the scan was turned or thinned."""
    corners, edge_lines = corners.copy(), list(edge_lines)
    n = len(corners)
    for k, own in enumerate(edge_lines):
        if 0 <= own < len(lines):
            a, b = corners[k], corners[(k + 1) % n]
            middle, along = (a + b) / 2, (b - a) / max(np.linalg.norm(b - a), 1e-9)
            half = np.linalg.norm(b - a) / 2

            def returns_along_edge(j):
                return int(np.count_nonzero(np.abs((lines[j].points - middle) @ along) <= half))

            faces = [j for j, line in enumerate(lines)
                     if line.normal @ lines[own].normal > np.cos(np.radians(angle_deg))
                     and abs(line.distance(middle[None])[0]) < apart and supports[j].covers(a, b, min_cover)]
            if faces:
                edge_lines[k] = max(faces, key=returns_along_edge)
    return reintersect(corners, edge_lines, lines), edge_lines


def _extent(xy, normals, offsets, margin, reach=3.0):
    """(lo, hi) of the plan grid: around what was seen, and around where lines meet within
    `reach` of it (a corner hidden behind something lies beyond every return); its edge is
    outside the room, so no corner may lie on it."""
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    i, j = np.triu_indices(len(normals), 1)
    det = normals[i, 0] * normals[j, 1] - normals[i, 1] * normals[j, 0]
    ok = np.abs(det) > np.sin(np.radians(CORNER_DEG))
    i, j, det = i[ok], j[ok], det[ok]
    corners = np.column_stack([offsets[i] * normals[j, 1] - offsets[j] * normals[i, 1],
                               normals[i, 0] * offsets[j] - normals[j, 0] * offsets[i]]) / det[:, None]
    near = np.all((corners > lo - reach) & (corners < hi + reach), axis=1)
    if near.any():
        lo, hi = np.minimum(lo, corners[near].min(axis=0)), np.maximum(hi, corners[near].max(axis=0))
    return lo - margin, hi + margin


def _visible(lo, shape, grid, stations_xy, ends_xy, bin_deg=0.5, closing_bins=5) -> np.ndarray:
    """Per pixel, whether a station saw the free space there: it lies no farther from that
    station than the beams' free space reached at its bearing. Bearings are binned finer than
    most scans step; a bin no beam fell in takes its neighbours' reach (a grey closing), and
    the reach at a bearing is the farthest of its beams: one stopped short by a chair leg does
    not hide what the others saw past it. Each station is judged only over the pixels its
    farthest beam could reach."""
    seen = np.zeros(shape, bool)
    nbins = int(round(360 / bin_deg))
    where, station = np.unique(np.round(stations_xy, 3), axis=0, return_inverse=True)
    order = np.argsort(station.ravel(), kind="stable")
    for origin, beams in zip(where, np.split(order, np.cumsum(np.bincount(station.ravel()))[:-1])):
        rel = ends_xy[beams] - origin
        distance = np.linalg.norm(rel, axis=1)
        reach = np.zeros(nbins)
        np.maximum.at(reach, _bearing_bins(rel, nbins), distance)
        reach = ndimage.grey_closing(reach, size=closing_bins, mode="wrap")
        (c0, r0), (c1, r1) = (np.clip(np.floor((origin + side * distance.max() - lo) / grid).astype(int) + pad,
                                      0, np.array(shape[::-1])) for side, pad in ((-1, 0), (1, 2)))
        ys, xs = np.mgrid[r0:r1, c0:c1]
        to = lo + (np.column_stack([xs.ravel(), ys.ravel()]) + 0.5) * grid - origin
        window = seen[r0:r1, c0:c1]
        window |= (np.linalg.norm(to, axis=1) <= reach[_bearing_bins(to, nbins)]).reshape(window.shape)
    return seen


def _bearing_bins(rel, nbins) -> np.ndarray:
    bearing = np.arctan2(rel[:, 1], rel[:, 0])
    return np.minimum(((bearing + np.pi) / (2 * np.pi) * nbins).astype(int), nbins - 1)


class _Support:
    """Where along a line (bins of GRID from `t0`) its wall points lie, gaps up to the beam
    spacing there closed."""

    def __init__(self, line: Line):
        t = line.points @ line.direction
        self.direction, self.t0 = line.direction, float(t.min())
        count = int((t.max() - self.t0) / GRID) + 1
        filled = np.zeros(count, bool)
        filled[((t - self.t0) / GRID).astype(int)] = True
        gap = _gap_bins(line)
        padded = ndimage.binary_closing(np.pad(filled, gap), structure=np.ones(gap + 1))
        self.filled = padded[gap:gap + count] | filled

    def at(self, t) -> np.ndarray:
        idx = np.floor((t - self.t0) / GRID).astype(int)
        ok = (idx >= 0) & (idx < len(self.filled))
        on = np.zeros(len(t), bool)
        on[ok] = self.filled[idx[ok]]
        return on

    def covers(self, a, b, share) -> bool:
        """Whether wall points lie along at least `share` of the stretch from a to b (plan points,
        taken along the line)."""
        t = np.arange(*sorted((a @ self.direction, b @ self.direction)), GRID)
        return len(t) > 0 and self.at(t).mean() >= share


def _crack_costs(lines, support, side, lo, grid, with_keep_out):
    """Boundary cost of each pair of neighbouring pixels in different cells (x neighbours, then y
    neighbours): per metre of the line they straddle, cheap where that line has wall points."""
    costs = []
    for axis in (1, 0):
        a = side[:, :-1] if axis == 1 else side[:-1]
        b = side[:, 1:] if axis == 1 else side[1:]
        differs = a != b
        ys, xs = np.nonzero(differs.any(axis=2))
        step = np.array([1.0, 0.5]) if axis == 1 else np.array([0.5, 1.0])
        mid = lo + (np.column_stack([xs, ys]) + step) * grid
        cost = np.full(len(ys), np.inf)
        for k, line in enumerate(lines):
            hit = differs[ys, xs, k]
            if not hit.any():
                continue
            per_m = np.where(support[k].at(mid[hit] @ line.direction), SUPPORTED_PER_M, UNSUPPORTED_PER_M)
            # A line crosses (|n_x| + |n_y|) / grid pixel pairs a metre: each pays its share of the metre.
            cost[hit] = np.minimum(cost[hit], per_m * grid / (abs(line.normal[0]) + abs(line.normal[1])))
        if with_keep_out:
            hit = differs[ys, xs, -1]
            cost[hit] = np.minimum(cost[hit], SUPPORTED_PER_M * grid)
        costs.append((axis, ys, xs, cost))
    return costs


def _min_cut(cell, seen, excluded, crack_costs, grid) -> np.ndarray:
    """Inside mask per pixel from the minimum cut: source = inside, sink = outside; cells of the
    grid's edge and `excluded` pixels are outside."""
    n = int(cell.max()) + 1
    area = grid * grid
    seen_count = np.bincount(cell.ravel(), weights=seen.ravel(), minlength=n)
    total = np.bincount(cell.ravel(), minlength=n).astype(float)
    to_inside = seen_count * area  # paid when the cell is outside
    to_outside = UNSEEN_WEIGHT * (total - seen_count) * area  # paid when the cell is inside
    border = np.unique(np.concatenate([cell[0], cell[-1], cell[:, 0], cell[:, -1], cell[excluded]]))
    to_outside[border] = (total.sum() * area + 1.0) * 10
    rows, cols, caps = [], [], []
    for axis, ys, xs, cost in crack_costs:
        a = cell[ys, xs]
        b = cell[ys, xs + 1] if axis == 1 else cell[ys + 1, xs]
        ok = (a != b) & np.isfinite(cost)
        rows += [a[ok], b[ok]]
        cols += [b[ok], a[ok]]
        caps += [cost[ok], cost[ok]]
    source, sink = n, n + 1
    cells = np.arange(n)
    rows += [np.full(n, source), cells]
    cols += [cells, np.full(n, sink)]
    caps += [to_inside, to_outside]
    r, c = np.concatenate(rows), np.concatenate(cols)
    # Integer capacities, as fine as int32 allows for this room's area: a coarse unit would round
    # a supported crack's cost by a share that depends on the wall's heading.
    scale = min(1e5, np.iinfo(np.int32).max / (8.0 * max(total.sum() * area, 1.0)))
    cap = np.minimum(np.round(np.concatenate(caps) * scale), np.iinfo(np.int32).max // 4).astype(np.int32)
    graph = coo_matrix((cap, (r, c)), shape=(n + 2, n + 2)).tocsr()
    graph.sum_duplicates()
    residual = graph - maximum_flow(graph, source, sink).flow
    residual.data[residual.data < 0] = 0
    residual.eliminate_zeros()
    inside_cell = np.zeros(n + 2, bool)
    inside_cell[breadth_first_order(residual, source, directed=True, return_predecessors=False)] = True
    return inside_cell[cell]


def _outline(inside, side, normals, offsets, lines, supports, lo, grid):
    """Corners and edge lines of the largest inside region, from its boundary traced pixel edge
    by pixel edge, each edge labelled with the line it lies on."""
    labelled, count = ndimage.label(inside)
    if count > 1:
        inside = labelled == 1 + int(np.argmax(np.bincount(labelled.ravel())[1:]))
    inside = ndimage.binary_fill_holes(inside)
    loop = _trace(inside)
    if len(loop) < 8:
        return None, None
    labels = _separating_lines(side, loop, lo, grid, normals, offsets)
    wall_count = len(lines)
    weights = np.array([ln.support for ln in lines] + [np.inf] * (len(normals) - wall_count), float)
    runs = _runs(labels, loop, normals, offsets, weights, lo, grid)
    if len(runs) < 3:
        return None, None
    corners, edge_lines = [], []
    for k, (line_id, start) in enumerate(runs):
        p = _meet(runs[k - 1][0], line_id, normals, offsets, lo + start * grid)
        corners.extend(p)
        edge_lines.extend([-1] * (len(p) - 1) + [line_id if line_id < wall_count else -1])
    corners, edge_lines = _fewer_corners(np.array(corners), edge_lines, lines, supports)
    if len(corners) < 3 or g2.polygon_area(corners) <= 0:
        return None, None
    return corners, edge_lines


def _fewer_corners(corners, edge_lines, lines, supports, longest_chain=4, min_cover=0.5):
    """Drop a chain of up to `longest_chain` edges whose neighbours' lines meet so near it that
    the corner they make adds or takes away less than CORNER_AREA, unless it is a wall's step:
    an edge of it CORNER_EDGE long or more and every edge of it along a seen wall (its line's
    returns along `min_cover` of it). What was cut off a corner or stood in it (a pipe, a
    pillar, a cabinet's end, a corner hidden behind something) is not a wall of the room; a
    chimney breast is. Smallest first; only where the outline stays simple."""
    corners, edge_lines = list(corners), list(edge_lines)
    while len(corners) > 3:
        n = len(corners)
        best = None
        for k in range(n):
            # Turned so the chain is edges 1..m: edge 0 and edge m + 1 are its neighbours.
            turned, chain_lines = corners[k - 1:] + corners[:k - 1], edge_lines[k - 1:] + edge_lines[:k - 1]
            for m in range(1, min(longest_chain, n - 3) + 1):
                a, b = chain_lines[0], chain_lines[m + 1]
                if a < 0 or b < 0:
                    continue
                if a == b:  # a notch in one wall: the wall runs straight on
                    area = _swept(turned[1], turned[2:m + 2])
                    trial, trial_lines = [turned[0]] + turned[m + 2:], [a] + chain_lines[m + 2:]
                elif abs(lines[a].normal @ lines[b].normal) < np.cos(np.radians(CORNER_DEG)):
                    c = g2.line_intersection(lines[a].anchor, lines[a].direction, lines[b].anchor, lines[b].direction)
                    if c is None or min(np.linalg.norm(c - turned[1]), np.linalg.norm(c - turned[m + 1])) > REACH:
                        continue
                    area = _swept(c, turned[1:m + 2])
                    trial, trial_lines = [turned[0], c] + turned[m + 2:], [a] + chain_lines[m + 1:]
                else:
                    continue
                if area >= CORNER_AREA or (best is not None and area >= best[0]) or len(trial) < 3:
                    continue
                chain = turned[1:m + 2]
                edges = list(zip(chain[:-1], chain[1:], chain_lines[1:m + 1]))
                wall = any(np.linalg.norm(q - p) >= CORNER_EDGE for p, q, _ in edges) and \
                    all(j >= 0 and supports[j].covers(p, q, min_cover) for p, q, j in edges)
                if not wall and g2.is_simple(np.array(trial)):
                    best = (area, trial, trial_lines)
        if best is None:
            break
        _, corners, edge_lines = best
    return np.array(corners), edge_lines


def _swept(apex, chain) -> float:
    """The area between a chain of corners and the corner `apex` that replaces it, as the sum of the
    fan's triangles: exact where the fan does not fold over, more where it does, never less (a
    crossed polygon's signed area cancels, and would let a chain along a whole wall pass for a
    notch)."""
    return float(sum(abs(g2.cross(apex, p, q)) for p, q in zip(chain[:-1], chain[1:])) / 2)


def _trace(mask) -> np.ndarray:
    """The outer boundary of a filled region: (S, 4) steps (x, y, dx, dy), from grid vertex (x, y)
    one pixel along (dx, dy), the region on the left (counter-clockwise)."""
    padded = np.pad(mask, 1)
    ys, xs = np.nonzero(padded[1:-1, 1:-1])
    steps = []
    # An inside pixel (x, y) with an outside neighbour below, right, above or left: that edge.
    for (oy, ox), (vx, vy), (dx, dy) in (((0, 1), (0, 0), (1, 0)), ((1, 2), (1, 0), (0, 1)),
                                         ((2, 1), (1, 1), (-1, 0)), ((1, 0), (0, 1), (0, -1))):
        out = ~padded[ys + oy, xs + ox]
        steps.append(np.column_stack([xs[out] + vx, ys[out] + vy, np.full(out.sum(), dx), np.full(out.sum(), dy)]))
    steps = np.vstack(steps)
    following = {}
    for k, (x, y, _, _) in enumerate(steps):
        following.setdefault((int(x), int(y)), []).append(k)
    start = int(np.lexsort((steps[:, 0], steps[:, 1]))[0])
    loop, k = [], start
    for _ in range(len(steps)):
        loop.append(k)
        x, y, dx, dy = steps[k]
        nexts = following.get((int(x + dx), int(y + dy)), [])
        if not nexts:
            break
        # Where two pixels of the region touch only at a vertex, keep turning left (the outer boundary).
        k = nexts[0] if len(nexts) == 1 else max(nexts, key=lambda j: _left_turn(dx, dy, *steps[j, 2:]))
        if k == start:
            break
    return steps[loop]


def _left_turn(dx, dy, ex, ey) -> int:
    return int(dx * ey - dy * ex)


def _separating_lines(side, loop, lo, grid, normals, offsets) -> np.ndarray:
    """Per boundary step, the line between its inside pixel (left) and outside pixel (right);
    where several lines pass between them (near a corner), the one nearest the step; -1 where
    none does."""
    x, y, dx, dy = loop.T
    # The pixel left of a step: above a step along +x, left of one along +y, and so on.
    in_x = np.where(dx == 1, x, np.where(dx == -1, x - 1, np.where(dy == 1, x - 1, x)))
    in_y = np.where(dx == 1, y, np.where(dx == -1, y - 1, np.where(dy == 1, y, y - 1)))
    out_x = np.where(dx != 0, in_x, np.where(dy == 1, x, x - 1))
    out_y = np.where(dx == 1, y - 1, np.where(dx == -1, y, in_y))
    h, w = side.shape[:2]
    ok = (out_x >= 0) & (out_x < w) & (out_y >= 0) & (out_y < h)
    differs = np.zeros((len(loop), side.shape[2]), bool)
    differs[ok] = side[in_y[ok], in_x[ok]] != side[out_y[ok], out_x[ok]]
    mid = lo + np.column_stack([x + dx / 2, y + dy / 2]) * grid
    dist = np.where(differs, np.abs(mid @ normals.T - offsets), np.inf)
    return np.where(differs.any(axis=1), np.argmin(dist, axis=1), -1)


def _runs(labels, loop, normals, offsets, weights, lo, grid, apart=0.12):
    """[(line id, grid vertex where the run starts)] of the loop's stretches on one line each.

    A stretch shorter than MIN_RUN is a raster step near a corner; one whose two ends both lie
    within `apart` of a neighbouring, longer stretch's line is that wall seen as another line (a
    niche, a radiator's face, a line fitted across the wall at a slant): each is given to its
    neighbour, shortest first, so the outline has few, long edges."""
    change = np.flatnonzero(labels != np.roll(labels, 1))
    if (labels < 0).all() or len(change) == 0:
        return []
    labels = np.roll(labels, -change[0])
    loop = np.roll(loop, -change[0], axis=0)
    # A pixel step along a line with normal n covers grid / (|n_x| + |n_y|) of it.
    metres = np.where(labels >= 0, grid / np.abs(normals[np.maximum(labels, 0)]).sum(axis=1), grid)
    starts = np.flatnonzero(labels != np.roll(labels, 1))
    runs = [[int(labels[i]), float(metres[i:j].sum()), int(i)]
            for i, j in zip(starts, list(starts[1:]) + [len(labels)])]  # [line id, length m, first step]
    vertex = lo + loop[:, :2] * grid
    while len(runs) > 3:
        n = len(runs)
        for k in sorted(range(n), key=lambda i: runs[i][1] if runs[i][0] >= 0 else -1.0):
            here, before, after = runs[k], runs[k - 1], runs[(k + 1) % n]
            ends = vertex[[here[2], after[2]]]
            merge = None
            if here[0] < 0 or here[1] < MIN_RUN:
                merge = before if before[1] >= after[1] else after
            else:
                near = [r for r in (before, after) if r[0] >= 0 and r[1] > here[1]
                        and np.abs(ends @ normals[r[0]] - offsets[r[0]]).max() < apart]
                if near:
                    merge = max(near, key=lambda r: weights[r[0]])
            if merge is not None:
                break
        else:
            break
        merge[1] += here[1]
        if merge is after:
            after[2] = here[2]
        runs.pop(k)
        runs = _merged(runs)
    return [(lab, loop[start, :2].astype(float)) for lab, _, start in runs]


def _merged(runs):
    """Neighbouring runs on one line as one run (the loop's last and first too)."""
    out = []
    for r in runs:
        if out and out[-1][0] == r[0]:
            out[-1][1] += r[1]
        else:
            out.append(r)
    if len(out) > 1 and out[0][0] == out[-1][0]:
        out[-1][1] += out[0][1]
        out[0] = out.pop()
    return out


def _meet(a, b, normals, offsets, where, reach=3.0) -> list:
    """Corner(s) where run a's line ends and run b's begins (b starting at `where`): their
    intersection, or, where that lies beyond `reach` of where the runs meet (near-parallel
    lines: a step hidden between them), the feet of the step."""
    na, nb = normals[a], normals[b]
    if abs(na @ nb) < np.cos(np.radians(CORNER_DEG)):
        corner = np.linalg.solve(np.array([na, nb]), np.array([offsets[a], offsets[b]]))
        if np.linalg.norm(corner - where) < reach:
            return [corner]
    return [where - (where @ na - offsets[a]) * na, where - (where @ nb - offsets[b]) * nb]
