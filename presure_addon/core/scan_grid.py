"""The scan grid: the beams beside each beam from the order a scanner sampled them, in O(n).

A panning scanner samples directions on a lattice of (azimuth, elevation): one fan of beams per
pan step, about the vertical axis, the beams of a fan a constant angle apart in elevation (the
SICK PLS on its servo, scan_geometry.py; a terrestrial scanner's columns, an E57's row and column
indices). On that lattice a beam's k nearest beams in direction lie in a small window of fans and
beams around its own, so they are found by reading the window instead of querying a KD-tree.

The result is the KD-tree's (normals.angular_neighbours) wherever it can be proved from the grid:
a beam's k-th nearest in its window must be no farther than any beam outside the window can be.
Nothing outside lies nearer than its elevation difference, or, in a fan `d_az` away in azimuth,
nearer than cos(elevation) * sin(d_az) (the distance to that fan's half-plane). Where a window
cannot prove it (holes in the grid), the beam gets the widest window; where that cannot either (near
the poles, where every fan meets), a KD-tree of the beam lines around it. A cloud whose grid cannot be
recovered (shuffled, merged, resampled) goes to the KD-tree whole.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .normals import angular_neighbours, unit_directions

WIDEST = 12  # the widest window half-width, in fans or beams; beyond it a beam goes to the KD-tree
ON_LATTICE = 0.25  # a beam's elevation, and away from the poles its azimuth, within this many steps of its grid line's
SPARE = 2  # beams a window holds beyond the k nearest on a full lattice, so that a missing return rarely
# leaves it unable to prove them
_CHUNK = 1 << 15  # beams whose windows are read together, so that temporaries stay small


@dataclass
class ScanGrid:
    """Each beam's fan (pan step) and its beam within the fan, and where those grid lines point."""

    fan: np.ndarray  # (N,) fan of each beam, 0 .. F - 1 in order of azimuth
    beam: np.ndarray  # (N,) beam within its fan, 0 .. B - 1 in order of elevation
    azimuth: np.ndarray  # (F,) radians, unwrapped, increasing: each fan's
    elevation: np.ndarray  # (B,) radians, increasing: each beam line's
    cyclic: bool  # the fans go all the way round (the first follows the last)


def beam_neighbours(rel, k, indices=None) -> np.ndarray:
    """Indices (N, k + 1) of the k nearest beams in direction from the origin, the first column the beam
    itself: from the scan grid where it proves them, else a KD-tree. The grid is that of `indices`, two
    integers per beam where the file records it (an E57's column and row), else recovered from the order
    of the beams."""
    rel = np.asarray(rel, float)
    dirs = unit_directions(rel)
    grid = grid_from_indices(dirs, *indices) if indices is not None else None
    grid = grid if grid is not None else grid_from_order(dirs)
    if grid is None or len(rel) <= k:
        return angular_neighbours(rel, np.zeros(3), k)
    idx, unproved = _grid_neighbours(dirs, grid, k)
    if len(unproved):
        _near_lines_tree(rel, grid, k, unproved, idx)
    return idx


def _angles(dirs):
    """Elevation, azimuth and length of the horizontal part of unit directions."""
    return (np.arcsin(np.clip(dirs[:, 2], -1.0, 1.0)), np.arctan2(dirs[:, 1], dirs[:, 0]),
            np.hypot(dirs[:, 0], dirs[:, 1]))


def _turn(a, b):
    """|a - b| for angles, wrapped to [0, pi]."""
    d = np.abs(a - b) % (2 * np.pi)
    return np.minimum(d, 2 * np.pi - d)


def grid_from_order(dirs) -> ScanGrid | None:
    """The grid of beams listed fan by fan (as a panning scanner records them), or None.

    Consecutive beams of a fan step by a constant angle in elevation (several steps where returns are
    missing); a new fan starts where the elevation steps back, or where the azimuth jumps."""
    if len(dirs) < 16:
        return None
    angles = elevation, azimuth, horizontal = _angles(dirs)
    steps = np.abs(np.diff(elevation))
    steps = steps[steps > 1e-9]
    if not len(steps):
        return None
    step = float(np.median(steps))  # most consecutive beams are one beam step apart
    # The lattice's phase: the median offset of every beam from the first one's lattice.
    offset = elevation / step
    phase = offset[0] + np.median((offset - offset[0] + 0.5) % 1.0 - 0.5)
    beam = np.rint(offset - phase).astype(np.int64)
    rise = np.diff(beam)
    if not (rise != 0).any():
        return None
    beam = beam if np.median(rise[rise != 0]) > 0 else -beam  # fans may be swept downward
    breaks = np.diff(beam) <= 0
    if not breaks.any():
        return None
    turn = _turn(azimuth[1:], azimuth[:-1])
    steady = np.minimum(horizontal[:-1], horizontal[1:]) > 0.1
    # A new fan also starts where the azimuth jumps by more than half a pan step (away from the poles,
    # where azimuth is ill-defined): a fan whose upper beams are all missing, followed by one whose
    # lower beams are.
    pan_step = np.median(turn[breaks & steady]) if (breaks & steady).any() else np.inf
    fan = np.concatenate([[0], np.cumsum(breaks | (steady & (turn > 0.5 * pan_step)))])
    return _checked(angles, fan, beam - beam.min())


def grid_from_indices(dirs, fan, beam) -> ScanGrid | None:
    """The grid of integer indices (fan, beam) per beam, e.g. an E57's column and row, if the directions
    sit on it: each index pair used once, the beams of one line at one elevation, the fans in order of
    azimuth each at one azimuth; the two indices may come either way round. None if not."""
    fan, beam = np.asarray(fan, np.int64), np.asarray(beam, np.int64)
    fan, beam = fan - fan.min(), beam - beam.min()  # an E57's indices need not start at 0
    angles = _angles(dirs)
    for first, second in ((fan, beam), (beam, fan)):
        grid = _checked(angles, first, second)
        if grid is not None:
            return grid
    return None


def _checked(angles, fan, beam):
    elevation, azimuth, horizontal = angles
    fans, beams = int(fan.max()) + 1, int(beam.max()) + 1
    if fans < 2 or beams < 2 or fans * beams > 4 * len(fan):
        return None
    if np.bincount(fan * beams + beam, minlength=fans * beams).max() > 1:
        return None
    line_elevation = _line_means(beam, elevation, beams)
    # Each fan's azimuth: the mean of its beams' horizontal directions (weighted by their length, so that
    # beams near the poles, whose azimuth means nothing, count for little).
    east = np.bincount(fan, horizontal * np.cos(azimuth), fans)
    north = np.bincount(fan, horizontal * np.sin(azimuth), fans)
    seen = np.bincount(fan, horizontal, fans) > 0
    fan_azimuth = np.interp(np.arange(fans), np.flatnonzero(seen), np.unwrap(np.arctan2(north, east)[seen]))
    for lines in (line_elevation, fan_azimuth):
        rises = np.diff(lines)
        if not ((rises > 0).all() or (rises < 0).all()):
            return None
    if fan_azimuth[-1] < fan_azimuth[0]:
        fan, fan_azimuth = fans - 1 - fan, fan_azimuth[::-1].copy()
    if line_elevation[-1] < line_elevation[0]:
        beam, line_elevation = beams - 1 - beam, line_elevation[::-1].copy()
    beam_step, pan_step = np.median(np.diff(line_elevation)), np.median(np.diff(fan_azimuth))
    off_elevation = np.abs(elevation - line_elevation[beam]) / beam_step
    steady = horizontal > 0.1
    off_azimuth = _turn(azimuth[steady], fan_azimuth[fan[steady]]) / pan_step
    if np.quantile(off_elevation, 0.99) > ON_LATTICE or (len(off_azimuth) and np.quantile(off_azimuth, 0.99) > ON_LATTICE):
        return None
    span = fan_azimuth[-1] - fan_azimuth[0]
    if span >= 2 * np.pi:
        return None
    # Fans all the way round, and enough of them that no window wraps onto itself.
    cyclic = bool(2 * np.pi - span <= 1.5 * pan_step and fans > 2 * WIDEST + 1)
    return ScanGrid(fan, beam, fan_azimuth, line_elevation, cyclic)


def _line_means(index, values, count):
    """Mean of `values` per index 0 .. count - 1, lines without any filled in linearly."""
    seen = np.bincount(index, minlength=count) > 0
    means = np.bincount(index, values, count)[seen] / np.bincount(index, minlength=count)[seen]
    return np.interp(np.arange(count), np.flatnonzero(seen), means)


def _windows(grid: ScanGrid, k):
    """Per beam line, the window's half-widths (fans, beams): on a perfect lattice with that line's pan step
    (shrinking as cos(elevation)) and beam step, those that hold every beam within the k-th nearest's
    distance."""
    pan_step = np.median(np.diff(grid.azimuth)) if len(grid.azimuth) > 1 else np.inf
    beam_step = np.gradient(grid.elevation)
    across = np.maximum(pan_step * np.cos(grid.elevation), 1e-12)
    offsets = np.arange(-WIDEST, WIDEST + 1)
    d2 = ((offsets[None, :, None] * across[:, None, None]) ** 2
          + (offsets[None, None, :] * beam_step[:, None, None]) ** 2).reshape(len(across), -1)
    reach = np.sqrt(np.partition(d2, k + SPARE, axis=1)[:, k + SPARE]) * (1 + 1e-6)  # k + 1 with the beam itself
    return (np.minimum(np.floor(reach / across), WIDEST).astype(np.int64),
            np.minimum(np.floor(reach / beam_step), WIDEST).astype(np.int64))


def _grid_neighbours(dirs, grid: ScanGrid, k):
    """(N, k + 1) neighbours from the grid, and the beams whose windows could not prove them.

    The directions are laid out as a dense (fan, beam) grid, empty cells NaN (sorted last), and each
    window offset's distances are computed for a whole block of the grid at once by shifting it: no
    per-beam gathers but the k chosen. In float64, as the KD-tree computes them: on a regular lattice many
    beams tie in distance, and the same arithmetic breaks the ties alike. Beams the window of their line
    cannot prove get the widest window, read beam by beam, when they are few (holes in the grid)."""
    lattice = _Lattice(dirs, grid)
    n, fans, beams = len(dirs), len(grid.azimuth), len(grid.elevation)
    idx = np.empty((n, k + 1), np.int32)  # a scan has fewer than 2^31 beams: half the memory
    idx[:, 0] = np.arange(n)
    proved = np.zeros(n, bool)
    fan_half, beam_half = _windows(grid, k)
    # Bands of consecutive beam lines with the same window, each in blocks of fans.
    window = fan_half * (2 * WIDEST + 1) + beam_half
    edges = np.concatenate([[0], np.flatnonzero(np.diff(window)) + 1, [beams]])
    for b0, b1 in zip(edges[:-1], edges[1:]):
        fh, bh = int(fan_half[b0]), int(beam_half[b0])
        da, db = _offsets(fh, bh)
        step = max(1, _CHUNK // (b1 - b0))
        for f0 in range(0, fans, step):
            block = (slice(WIDEST + f0, WIDEST + min(f0 + step, fans)), slice(WIDEST + b0, WIDEST + b1))
            held = lattice.held[block]
            if not held.any():
                continue
            rows = lattice.cell[block][held]
            d2 = np.empty((len(da), len(rows)))
            column = {(int(x), int(y)): c for c, (x, y) in enumerate(zip(da, db))}
            for (x, y), c in column.items():
                if x < 0 or (x == 0 and y < 0):
                    continue  # its distances are those of the opposite offset, seen from the other beam
                forward, backward = lattice.both_ways(block, x, y)
                d2[c], d2[column[-x, -y]] = forward[held], backward[held]
            d2 = d2.T
            proved[rows] = lattice.nearest(rows, da, db, d2, k, idx, fh, bh)
    rows = np.flatnonzero(~proved)
    if 0 < len(rows) <= n // 20:  # the widest window costs (2 WIDEST + 1)^2 distances a beam
        da, db = _offsets(WIDEST, WIDEST)
        for start in range(0, len(rows), _CHUNK // 16):
            some = rows[start:start + _CHUNK // 16]
            fan, beam = grid.fan[some, None] + WIDEST + da, grid.beam[some, None] + WIDEST + db
            d2 = ((lattice.laid[:, fan, beam] - dirs[some].T[:, :, None]) ** 2).sum(axis=0)
            proved[some] = lattice.nearest(some, da, db, d2, k, idx, WIDEST, WIDEST)
    return idx, np.flatnonzero(~proved)


def _offsets(fan_half, beam_half):
    """(fan, beam) offsets of a window but its centre."""
    da, db = (g.ravel() for g in np.meshgrid(np.arange(-fan_half, fan_half + 1), np.arange(-beam_half, beam_half + 1),
                                             indexing="ij"))
    centre = (da == 0) & (db == 0)
    return da[~centre], db[~centre]


class _Lattice:
    """A grid's beams laid out densely, padded by the widest window (wrapped round when the fans are), and
    the nearest that any beam outside a window can be."""

    def __init__(self, dirs, grid: ScanGrid):
        self.dirs, self.grid = dirs, grid
        fans, beams = len(grid.azimuth), len(grid.elevation)
        self.cell = np.full((fans + 2 * WIDEST, beams + 2 * WIDEST), -1, np.int64)
        self.cell[grid.fan + WIDEST, grid.beam + WIDEST] = np.arange(len(dirs))
        if grid.cyclic:  # the fans beyond the last are the first ones again
            self.cell[:WIDEST], self.cell[-WIDEST:] = self.cell[fans:fans + WIDEST], self.cell[WIDEST:2 * WIDEST]
        self.held = self.cell >= 0
        self.laid = np.full((3, *self.cell.shape), np.nan)
        self.laid[:, self.held] = dirs[self.cell[self.held]].T
        # Beam lines' elevations and fans' azimuths, padded by one more than the widest window. Past the last
        # fan come the first ones a turn on: in the window where the cells wrap round, else all outside it,
        # the nearest of them first.
        pad = np.full(WIDEST + 1, np.inf)
        self.elevation = np.concatenate([-pad, grid.elevation, pad])
        around = np.arange(-WIDEST - 1, fans + WIDEST + 1)
        if not grid.cyclic:
            around = np.clip(around, -1, fans)
        self.azimuth = grid.azimuth[around % fans] + 2 * np.pi * (around // fans)

    def both_ways(self, block, x, y):
        """Squared distances over a `block` of cells to the cells (x, y) away and to those (-x, -y) away, from one
        pass over the block and the cells (-x, -y) beyond it: d(p, p - o) = d(p - o, p)."""
        fans, beams = block
        low_f, high_f = fans.start - max(x, 0), fans.stop - min(x, 0)
        low_b, high_b = beams.start - max(y, 0), beams.stop - min(y, 0)
        d2 = np.zeros((high_f - low_f, high_b - low_b))
        for axis in self.laid:
            step = axis[low_f + x:high_f + x, low_b + y:high_b + y] - axis[low_f:high_f, low_b:high_b]
            d2 += step * step
        forward = d2[fans.start - low_f:fans.stop - low_f, beams.start - low_b:beams.stop - low_b]
        backward = d2[fans.start - x - low_f:fans.stop - x - low_f, beams.start - y - low_b:beams.stop - y - low_b]
        return forward, backward

    def outside(self, rows, fan_half, beam_half):
        """The nearest (chord) any beam outside the window of half-widths (`fan_half`, `beam_half`) around each
        of `rows` can be: no nearer than its elevation difference, nor, in a fan d_az away, than
        cos(elevation) sin(d_az)."""
        g = self.grid
        fan, beam = g.fan[rows], g.beam[rows]
        at_fan, at_beam = fan + WIDEST + 1, beam + WIDEST + 1
        d_el = np.minimum(self.elevation[at_beam + beam_half + 1] - g.elevation[beam],
                          g.elevation[beam] - self.elevation[at_beam - beam_half - 1])
        d_az = np.minimum(self.azimuth[at_fan + fan_half + 1] - g.azimuth[fan],
                          g.azimuth[fan] - self.azimuth[at_fan - fan_half - 1])
        horizontal = np.hypot(self.dirs[rows, 0], self.dirs[rows, 1])
        return np.minimum(2 * np.sin(np.clip(d_el, 0, np.pi) / 2), horizontal * np.sin(np.clip(d_az, 0, np.pi / 2)))

    def nearest(self, rows, da, db, d2, k, idx, fan_half, beam_half):
        """Write into `idx` the k nearest of `rows` among their window's offsets (`da`, `db`), whose squared
        distances are `d2` (rows, offsets); returns where the window proves them."""
        d2 = np.ascontiguousarray(d2)
        chosen = np.argsort(d2, axis=1)[:, :k]  # a window holds a few more than k: a whole sort is cheapest
        width = self.cell.shape[1]
        at = (self.grid.fan[rows] + WIDEST) * width + self.grid.beam[rows] + WIDEST
        idx[rows, 1:] = self.cell.ravel()[at[:, None] + (da * width + db)[chosen]]
        kth = np.sqrt(np.take_along_axis(d2, chosen[:, -1:], axis=1)[:, 0])
        return np.isfinite(kth) & (kth <= self.outside(rows, fan_half, beam_half))


def _near_lines_tree(rel, grid: ScanGrid, k, rows, idx):
    """The k nearest of `rows` from a KD-tree of the beams on lines within the widest window of theirs (most
    are near a pole, where every fan meets), where no beam beyond those lines can be nearer; else from a
    tree of every beam. Written into `idx`."""
    beams = len(grid.elevation)
    ends = np.zeros(beams + 1, np.int64)
    np.add.at(ends, np.maximum(grid.beam[rows] - WIDEST, 0), 1)
    np.add.at(ends, np.minimum(grid.beam[rows] + WIDEST + 1, beams), -1)
    near_line = np.cumsum(ends[:-1]) > 0
    subset = np.flatnonzero(near_line[grid.beam])
    if len(subset) > k + 1 and len(subset) < len(rel):
        found = subset[angular_neighbours(rel[subset], np.zeros(3), k, np.searchsorted(subset, rows))]
        dirs = unit_directions(rel[rows])
        kth = np.linalg.norm(unit_directions(rel[found[:, -1]]) - dirs, axis=1)
        # No beam off those lines is nearer than the elevation difference to the nearest line off them.
        elevation = np.arcsin(np.clip(dirs[:, 2], -1.0, 1.0))
        off = grid.elevation[~near_line]
        at = np.searchsorted(off, elevation)
        gap = np.minimum(np.append(off, np.inf)[at] - elevation, elevation - np.insert(off, 0, -np.inf)[at])
        sure = kth <= 2 * np.sin(np.clip(gap, 0, np.pi) / 2)
        idx[rows[sure]] = found[sure]
        rows = rows[~sure]
    if len(rows):
        idx[rows] = angular_neighbours(rel, np.zeros(3), k, rows)
