"""Doors, windows and glazed openings in the modelled walls, from the beams themselves.

A scanner inside a room sees an opening in two ways: its beams pass through the
wall's plane and return from beyond it (a door into a corridor, broken blinds),
or they return nothing at all (glass, and blinds whose escaping beams find
nothing). Each wall's rectangle (along the wall, floor to the ceiling over it)
is sampled on a fine grid, and each sample is judged by the beams pointing at
it from the station, within RADIUS beam spacings in direction space, against
the number of beams the scan's regular grid of directions puts there (where the
disc reaches past the edge of a scan's field, as where two half scans meet, the
part inside it): its *open share* is the share of those beams that came back
from beyond the wall or not at all, its *hidden share* the share stopped in
front of it (furniture, a column: nothing is claimed behind them). Where a
station's beams meet the wall more than MIN_SIZE apart (far along a wall seen
at a grazing angle) no opening can be told from the wall beside it: those
stretches count as hidden and are reported, not guessed.

Openings are the connected regions of open samples (hidden samples between
two open ones are bridged: a chair's back before a window does not split it)
of at least MIN_SIZE a side and mostly open where seen. Their edges are where
the open share falls to half the opening's own (a door lets every beam
through, broken blinds about two thirds), so blurring by the beam spacing
moves neither; each edge is the median over the rows or columns where it ends
against wall that was seen. An edge that ends only against something hidden
(a desk below a sill) was not seen: it is reported `unseen`, placed at the
farthest the opening was seen to reach. Each edge also carries the spacing of
the beams on the wall there, which is what the scan can place it to. A door is
an opening whose foot is at the floor, or a tall one of a door's width whose
foot is hidden with no wall seen below it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from .model import Opening, RoomModel
from .noise import RANGE_NOISE

GRID = 0.025  # m, sampling of a wall's rectangle
COARSE = 0.1  # m, the first look's sampling
RADIUS = 1.5  # beam spacings: the directions that judge a sample
MIN_SIZE = 0.3  # m, the smallest door or window side
MIN_FILL = 0.6  # share of the seen samples of an opening's rectangle that are open
OPEN = 0.35  # open share that makes a sample open before the edges are refined
HIDDEN = 0.5  # hidden share that makes a sample hidden
BRIDGE = 0.6  # m, the longest hidden gap bridged inside an opening
DOOR_SILL = 0.15  # m, an opening's foot this close to the floor is a door's (a threshold, a skirting)
DOOR_HEAD = 1.9  # m, the lowest door head: a tall opening with its foot hidden is a door ...
DOOR_WIDTH = 1.2  # m, ... if no wider than a single door
FIELD_GAP = np.radians(10.0)  # a gap in the bearings this wide is the edge of the scan's field
EDGE_SEEN = 2  # samples of seen wall beyond an edge that show it was seen ...
EDGE_LINES = 0.25  # ... on this share of the lines across it at least
STEP_NEIGHBOURS = 16  # neighbours searched for a grid's two steps (fans up to 8 times finer than their spacing)
NEIGHBOURS = 16  # at most this many beams within RADIUS spacings, up to 60 degrees from the horizon
ON_WALL = 3.0  # range sigmas: a return this close to the wall's plane is the wall (skirting, blinds)
BEYOND = 0.15  # m, and at least ON_WALL sigmas and a beam spacing of range: a return this far past the plane
#                came through the wall


@dataclass
class OpeningsResult:
    openings: list[Opening]
    # (wall index, from, to) metres along the wall: stretches its stations see with beams more than MIN_SIZE
    # apart, where no opening was looked for
    unresolved: list[tuple[int, float, float]]

    def warnings(self) -> list[dict]:
        return [{"code": "openings_unresolved",
                 "message": f"wall {wall} from {a:.2f} m to {b:.2f} m along it: beams meet it more than "
                            f"{MIN_SIZE * 100:.0f} cm apart there, too coarse to find doors and windows"}
                for wall, a, b in self.unresolved]


def detect_openings(model: RoomModel, points, source, origins, range_noise=RANGE_NOISE) -> OpeningsResult:
    """Openings of every observed wall of `model`, wall by wall, along each wall, and the stretches of the
    walls too coarsely sampled to tell.

    points (N, 3): every return of every scan (noise included: what lies beyond an
    opening is noise) in SCAN_A's levelled frame; source (N,): the scan of each;
    origins: each scan's station in that frame; range_noise: the scanner's range
    sigma, a + b * range metres.
    """
    points, source = np.asarray(points, float), np.asarray(source)
    stations = [_Station(points[source == k], np.asarray(origins[k], float), range_noise)
                for k in range(len(origins)) if np.any(source == k)]
    openings, unresolved = [], []
    for k, wall in enumerate(model.walls):
        if wall.observed:
            found, coarse = _wall_openings(model, k, stations)
            openings += found
            unresolved += [(k, a, b) for a, b in coarse]
    return OpeningsResult(openings, unresolved)


class _Station:
    """The beams of one scan as directions from its station, and how densely its grid of beams lies."""

    def __init__(self, points, origin, range_noise):
        self.origin = origin
        offsets = points - origin
        ranges = np.linalg.norm(offsets, axis=1)
        keep = ranges > 1e-6
        if not keep.all():  # most scans have no return at the station: no copies
            points, offsets, ranges = points[keep], offsets[keep], ranges[keep]
        self.ranges = ranges
        self.xy = np.ascontiguousarray(points[:, :2])  # all that placing a return against a wall plane needs
        self.sigma = range_noise[0] + range_noise[1] * self.ranges
        self.directions = np.divide(offsets, self.ranges[:, None], out=offsets)  # the offsets are not needed again
        # Built unbalanced and without shrinking its nodes: twice as fast to build, and the searches below are
        # few (a sample of the beams, the wall samples) and return the same neighbours.
        self.tree = tree = cKDTree(self.directions, balanced_tree=False, compact_nodes=False)
        # The beam spacing: a rectangular grid of beams has its 4th neighbour one coarse step away.
        sample = self.directions[:: max(1, len(self.directions) // 5000)]
        distances, _ = tree.query(sample, k=5)
        self.step = float(np.median(distances[:, 4]))
        self.radius = RADIUS * self.step
        # Beams per unit solid angle at the horizon (a panned vertical fan thins as cos(elevation) towards it):
        # the median over beams near the horizon, whose neighbourhoods mostly returned.
        level = sample[np.abs(sample[:, 2]) < 0.35]
        counts = tree.query_ball_point(level, self.radius, return_length=True)
        self.density = float(np.median(counts * np.sqrt(1 - level[:, 2] ** 2))) / (np.pi * self.radius ** 2)
        # The grid's two steps near the horizon: between the fans in bearing (a servo or turret step) and between
        # the beams of a fan in elevation: per beam the nearest neighbour that runs that way, the median of those.
        # STEP_NEIGHBOURS reach the next fan even where a fan's beams lie several times closer than the fans.
        _, nearest = tree.query(level, k=STEP_NEIGHBOURS + 1)
        around = self.directions[np.minimum(nearest, len(self.directions) - 1)]  # (beams, neighbours + 1, 3)
        bearing, elevation = np.arctan2(around[..., 1], around[..., 0]), np.arcsin(around[..., 2])
        turn = np.abs((bearing[:, 1:] - bearing[:, :1] + np.pi) % (2 * np.pi) - np.pi)
        rise = np.abs(elevation[:, 1:] - elevation[:, :1])
        sideways = turn * np.cos(elevation[:, :1]) > rise
        self.pan_step = _median_nearest(np.where(sideways, turn, np.inf), self.step)
        self.beam_step = _median_nearest(np.where(sideways, np.inf, rise), self.step)
        # The scan's field in azimuth: an arc (a panned fan sweeps a half turn; a modern scanner the whole turn),
        # found as the complement of the widest gap between the bearings of its beams within 45 degrees of
        # the horizon (near the poles the platform's tilt smears the bearings).
        low = self.directions[np.abs(self.directions[:, 2]) < np.sqrt(0.5)]
        azimuth = np.sort(np.arctan2(low[:, 1], low[:, 0]))
        gaps = np.diff(np.append(azimuth, azimuth[0] + 2 * np.pi))
        widest = int(np.argmax(gaps))
        self.arc_start = float(azimuth[(widest + 1) % len(azimuth)])
        self.arc_width = 2 * np.pi - float(gaps[widest]) if gaps[widest] > FIELD_GAP else None

    def field_share(self, directions) -> np.ndarray:
        """The share of each direction's judging disc (RADIUS spacings) that lies inside the scan's field: where
        the two halves' fields meet, each sees part of the disc, and its expected count is that part's."""
        if self.arc_width is None:
            return np.ones(len(directions))
        offset = (np.arctan2(directions[:, 1], directions[:, 0]) - self.arc_start) % (2 * np.pi)
        inside = np.minimum(offset, self.arc_width - offset)  # to the nearer end of the arc, inside it
        outside = np.minimum(offset - self.arc_width, 2 * np.pi - offset)  # to the nearer end, outside it
        signed = np.where(offset <= self.arc_width, inside, -outside) * np.sqrt(np.maximum(1 - directions[:, 2] ** 2, 0))
        x = np.clip(signed / self.radius, -1.0, 1.0)
        return 1 - (np.arccos(x) - x * np.sqrt(1 - x ** 2)) / np.pi  # a disc cut by a chord x radii from its centre

    def kinds(self, indices, plane) -> np.ndarray:
        """The place of the returns `indices` against the wall plane (inward, offset), inward . xy = offset:
        0 beyond it, 1 before it, 2 on it, -1 for an index the tree returned for no neighbour (the number of
        returns). Only the neighbours looked at are placed, so a wall costs its samples, not the scan."""
        inward, offset = plane
        found = indices < len(self.xy)
        picked = indices[found]
        depth = self.xy[picked] @ inward - offset  # positive in front of the wall
        on_wall = ON_WALL * self.sigma[picked]
        # A mixed pixel (a beam straddling two surfaces) lies between them: on a wall seen at a grazing angle,
        # up to one beam spacing of range beyond it. Through an opening a beam returns from well beyond.
        beyond = np.maximum(np.maximum(BEYOND, on_wall), self.ranges[picked] * self.step)
        kind = np.full(indices.shape, -1, np.int8)
        kind[found] = np.where(depth < -beyond, 0, np.where(depth > on_wall, 1, 2))
        return kind

    def shares(self, targets, plane):
        """(open, hidden, covered) of each target on the wall plane (inward, offset)."""
        d = targets - self.origin
        directions = d / np.linalg.norm(d, axis=1)[:, None]
        _, near = self.tree.query(directions, k=NEIGHBOURS, distance_upper_bound=self.radius)
        kinds = self.kinds(near, plane)
        through, before, on = ((kinds == c).sum(axis=1).astype(float) for c in range(3))
        share = self.field_share(directions)
        expected = share * self.density * np.pi * self.radius ** 2 / np.sqrt(np.maximum(1 - directions[:, 2] ** 2, 0.05))
        expected = np.maximum(expected, through + before + on)
        missing = expected - through - before - on
        with np.errstate(invalid="ignore", divide="ignore"):
            return (through + missing) / expected, before / expected, share >= 0.5


def _median_nearest(offsets, fallback) -> float:
    """The median over beams of each one's smallest offset (rows of `offsets`, inf where not that way)."""
    nearest = offsets.min(axis=1)
    nearest = nearest[np.isfinite(nearest) & (nearest > 0)]
    return float(np.median(nearest)) if len(nearest) else fallback


def _wall_openings(model: RoomModel, k: int, stations) -> tuple[list[Opening], list[tuple[float, float]]]:
    i, j = model.walls[k].corners
    p, q = model.footprint[i], model.footprint[j]
    length = float(np.linalg.norm(q - p))
    along = (q - p) / length
    inward = np.array([-along[1], along[0]])
    height = model.wall_height(k)
    plane = (inward, float(inward @ p))

    def judged(u, z):
        uu, zz = np.meshgrid(u, z, indexing="ij")
        targets = np.column_stack([p + uu.ravel()[:, None] * along, model.floor_z + zz.ravel()])
        open_share, hidden = _shares(targets, stations, plane)
        hidden |= _beam_spacing(stations, targets, along) > MIN_SIZE  # too coarse to tell an opening there
        return open_share.reshape(uu.shape), hidden.reshape(uu.shape)

    def too_coarse(u):
        """Which of the places `u` along the wall some station sees with beams over MIN_SIZE apart along it."""
        targets = np.column_stack([p + np.asarray(u, float)[:, None] * along, np.full(len(u), model.floor_z + height / 2)])
        spacing = _beam_spacing(stations, targets, along)
        return np.isfinite(spacing) & (spacing > MIN_SIZE)

    # Most of a wall is plain wall or hidden: judge it on a coarse grid first, and finely only near openings.
    u, z = np.arange(GRID / 2, length, GRID), np.arange(GRID / 2, height, GRID)
    coarse = round(COARSE / GRID)
    open_coarse, hidden_coarse = judged(u[coarse // 2::coarse], z[coarse // 2::coarse])
    coarse_u = np.minimum(np.arange(len(u)) // coarse, open_coarse.shape[0] - 1)  # the coarse sample of each fine one
    coarse_z = np.minimum(np.arange(len(z)) // coarse, open_coarse.shape[1] - 1)
    open_share, hidden = open_coarse[coarse_u][:, coarse_z], hidden_coarse[coarse_u][:, coarse_z]
    unclear = ndimage.binary_dilation(open_coarse > OPEN, iterations=2)[coarse_u][:, coarse_z]
    for cells in ndimage.find_objects(ndimage.label(unclear)[0]):
        open_share[cells], hidden[cells] = judged(u[cells[0]], z[cells[1]])
    opening = (open_share > OPEN) & ~hidden
    bridged = opening | _between(opening, hidden, 0) | _between(opening, hidden, 1)
    regions, _ = ndimage.label(bridged)
    openings = []
    for index, cells in enumerate(ndimage.find_objects(regions), start=1):
        region = (regions[cells] == index) & opening[cells]
        if region.any(axis=1).sum() * GRID < MIN_SIZE or region.any(axis=0).sum() * GRID < MIN_SIZE:
            continue
        # refine the edges at half the opening's own open share, near the region
        level = 0.5 * float(np.median(open_share[cells][region]))
        around = _grown(cells, open_share.shape, round(BRIDGE / GRID))
        refined = np.zeros_like(opening)
        refined[around] = ndimage.binary_dilation(regions[around] == index, iterations=round(0.1 / GRID))
        refined &= (open_share > level) & ~hidden
        refined |= (regions == index) & ~opening & bridged  # the bridged gaps stay inside
        mask, seen = refined[around], ~hidden[around]
        if not mask.any():
            continue
        start, end, start_seen, end_seen = _median_extent(mask, seen, around[0].start)
        sill, head, sill_seen, head_seen = _median_extent(mask.T, seen.T, around[1].start)
        if end - start < MIN_SIZE or head - sill < MIN_SIZE or too_coarse([start - COARSE, end + COARSE]).any():
            continue  # too small, or running into a stretch too coarse to see where it ends
        span_u = slice(int(round(start / GRID)), int(round(end / GRID)))
        span_z = slice(int(round(sill / GRID)), int(round(head / GRID)))
        seen = ~hidden[span_u, span_z]
        if not seen.any() or (open_share[span_u, span_z] > level)[seen].mean() < MIN_FILL:
            continue  # scattered dropped beams and strays, not an opening
        below = ~hidden[span_u, : span_z.start] & (open_share[span_u, : span_z.start] <= level)  # wall seen
        # A door reaches the floor. One whose foot is hidden (a chest before it) shows no wall below it, and is a
        # single door's width: a wider opening over hidden wall is a window over a desk.
        foot_hidden = not below.any(axis=1).mean() > 0.5
        door = sill < DOOR_SILL or (foot_hidden and head >= DOOR_HEAD and end - start <= DOOR_WIDTH)
        unseen = {edge for edge, was_seen in (("start", start_seen), ("end", end_seen), ("sill", sill_seen or door),
                                              ("head", head_seen)) if not was_seen}
        openings.append(_Span(start, end, 0.0 if door else sill, min(head, height), door, frozenset(unseen)))
    found = []
    for span in _merged(openings):
        middle = model.floor_z + (span.sill + span.head) / 2
        mid = span.start + (span.end - span.start) / 2
        edges = {"start": (span.start, middle, along), "end": (span.end, middle, along),
                 "sill": (mid, model.floor_z + span.sill, None), "head": (mid, model.floor_z + span.head, None)}
        spacing = {edge: float(_beam_spacing(stations, np.array([[*(p + u * along), z]]), direction)[0])
                   for edge, (u, z, direction) in edges.items() if not (edge == "sill" and span.door)}
        spacing = {edge: m for edge, m in spacing.items() if np.isfinite(m)}  # an edge no station's field holds
        found.append(Opening("door" if span.door else "window", k, p + span.start * along, p + span.end * along,
                             span.sill, span.head, spacing, tuple(e for e in edges if e in span.unseen)))
    coarse_u = u[coarse // 2::coarse]
    runs, _ = ndimage.label(too_coarse(coarse_u))
    stretches = [(max(0.0, coarse_u[c].min() - COARSE / 2), min(length, coarse_u[c].max() + COARSE / 2))
                 for c in ndimage.find_objects(runs)]
    return found, [(a, b) for a, b in stretches if b - a >= 2 * MIN_SIZE]  # room for an opening with wall beside it


class _Span(NamedTuple):
    """An opening along one wall before it becomes an Opening: metres along the wall and above the floor."""
    start: float
    end: float
    sill: float
    head: float
    door: bool
    unseen: frozenset  # the edges ("start", "end", "sill", "head") hidden, not seen


def _beam_spacing(stations, targets, along) -> np.ndarray:
    """The distance between neighbouring beams on a vertical wall at each of `targets` (M, 3), along its
    horizontal direction `along`, or upwards when `along` is None: the finest of the stations that see it
    (inf where none does). A scanner turns vertical fans: at horizontal range r from a station standing h off
    the wall's plane, one step in bearing moves a beam's foot r^2 / h along the wall, one step in elevation
    (r^2 + dz^2) / r up it."""
    best = np.full(len(targets), np.inf)
    for station in stations:
        d = targets - station.origin
        level = np.maximum(np.linalg.norm(d[:, :2], axis=1), 1e-6)
        if along is None:
            spacing = station.beam_step * (level ** 2 + d[:, 2] ** 2) / level
        else:
            off = np.maximum(np.abs(d[:, 0] * along[1] - d[:, 1] * along[0]), 1e-6)
            spacing = station.pan_step * level ** 2 / off
        best = np.minimum(best, np.where(station.field_share(d / np.linalg.norm(d, axis=1)[:, None]) >= 0.5,
                                         spacing, np.inf))
    return best


def _merged(spans: list[_Span]) -> list[_Span]:
    """Spans along one wall, those sharing most of the narrower one's width joined: the parts of one opening
    that furniture before it split. Each edge comes from the span reaching farthest, and is unseen if unseen there."""
    merged = []
    for span in sorted(spans):
        if merged:
            last = merged[-1]
            overlap = min(last.end, span.end) - max(last.start, span.start)
            if overlap > 0.5 * min(last.end - last.start, span.end - span.start):
                door = last.door or span.door
                start, end = min(last, span, key=lambda s: s.start), max(last, span, key=lambda s: s.end)
                sill, head = min(last, span, key=lambda s: s.sill), max(last, span, key=lambda s: s.head)
                unseen = {edge for edge, source in (("start", start), ("end", end), ("sill", sill), ("head", head))
                          if edge in source.unseen and not (edge == "sill" and door)}
                merged[-1] = _Span(start.start, end.end, 0.0 if door else sill.sill, head.head, door, frozenset(unseen))
                continue
        merged.append(span)
    return merged


def _shares(targets, stations, plane):
    """(open share, hidden) per target over all stations: the stations' beams pooled."""
    open_share, hidden_share, covered = np.zeros(len(targets)), np.zeros(len(targets)), np.zeros(len(targets))
    for station in stations:
        o, h, c = station.shares(targets, plane)
        open_share += np.where(c, o, 0.0)
        hidden_share += np.where(c, h, 0.0)
        covered += c
    seen = covered > 0
    open_share[seen] /= covered[seen]
    hidden_share[seen] /= covered[seen]
    return open_share, ~seen | (hidden_share >= HIDDEN)


def _grown(cells, shape, margin):
    return tuple(slice(max(0, c.start - margin), min(n, c.stop + margin)) for c, n in zip(cells, shape))


def _between(opening, hidden, axis, longest=round(BRIDGE / GRID)):
    """Hidden samples with open ones on both sides along `axis`, in runs of at most `longest`."""
    hidden_lines, open_lines = np.moveaxis(hidden, axis, -1), np.moveaxis(opening, axis, -1)
    n = hidden_lines.shape[-1]
    index = np.arange(n)
    before = np.maximum.accumulate(np.where(hidden_lines, -1, index), axis=-1)  # last sample not hidden, or -1
    after = np.minimum.accumulate(np.where(hidden_lines, n, index)[..., ::-1], axis=-1)[..., ::-1]  # next, or n
    bounded = (before >= 0) & (after < n) & (after - before - 1 <= longest)
    open_before = np.take_along_axis(open_lines, np.clip(before, 0, n - 1), axis=-1)
    open_after = np.take_along_axis(open_lines, np.clip(after, 0, n - 1), axis=-1)
    return np.moveaxis(hidden_lines & bounded & open_before & open_after, -1, axis)


def _median_extent(mask, seen, first) -> tuple[float, float, bool, bool]:
    """(start, end, start seen, end seen) in metres along axis 0 of the samples a region takes, edges between
    samples, over the lines (axis 1) it fills at least half as far as its median line (a stray line filled far
    along does not set the measure). Each end is the median over the lines where the region ends against
    seen wall, if there are EDGE_LINES of them. Where it ends mostly against something hidden before the
    wall (a desk below a sill), that end was not seen: the opening reaches at least as far as its open
    samples, the farthest but a tenth of the lines (a stray beam)."""
    filled = mask.sum(axis=0)
    lines = np.flatnonzero(filled >= 0.5 * np.median(filled[filled > 0]))
    starts = np.array([np.flatnonzero(mask[:, r])[0] for r in lines])
    ends = np.array([np.flatnonzero(mask[:, r])[-1] + 1 for r in lines])
    n = len(mask)
    seen_before = np.array([s >= EDGE_SEEN and seen[s - EDGE_SEEN:s, r].all() for s, r in zip(starts, lines)])
    seen_after = np.array([e + EDGE_SEEN <= n and seen[e:e + EDGE_SEEN, r].all() for e, r in zip(ends, lines)])
    enough = max(3, EDGE_LINES * len(lines))
    start_seen, end_seen = seen_before.sum() >= enough, seen_after.sum() >= enough
    start = np.median(starts[seen_before]) if start_seen else np.percentile(starts, 10)
    end = np.median(ends[seen_after]) if end_seen else np.percentile(ends, 90)
    return (first + float(start)) * GRID, (first + float(end)) * GRID, bool(start_seen), bool(end_seen)
