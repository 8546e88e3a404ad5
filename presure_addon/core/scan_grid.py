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
cannot prove it (holes in the grid, the poles where every fan meets), those beams alone go to the
KD-tree. A cloud whose grid cannot be recovered (shuffled, merged, resampled) goes to the KD-tree
whole.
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
        idx[unproved] = angular_neighbours(rel, np.zeros(3), k, unproved)
    return idx


def grid_from_order(dirs) -> ScanGrid | None:
    """The grid of beams listed fan by fan (as a panning scanner records them), or None.

    Consecutive beams of a fan step by a constant angle in elevation (several steps where returns are
    missing); a new fan starts where the elevation steps back, or where the azimuth jumps."""
    if len(dirs) < 16:
        return None
    elevation = np.arcsin(np.clip(dirs[:, 2], -1.0, 1.0))
    steps = np.abs(np.diff(elevation))
    steps = steps[steps > 1e-9]
    if not len(steps):
        return None
    step = float(np.median(steps))  # most consecutive beams are one beam step apart
    # The lattice's phase, from all beams at once (a circular mean of elevation in steps).
    phase = np.angle(np.exp(2j * np.pi * elevation / step).mean()) / (2 * np.pi)
    beam = np.rint(elevation / step - phase).astype(np.int64)
    rise = np.diff(beam)
    beam = beam if np.median(rise[rise != 0]) > 0 else -beam  # fans may be swept downward
    breaks = np.diff(beam) <= 0
    if not breaks.any():
        return None
    azimuth = np.arctan2(dirs[:, 1], dirs[:, 0])
    turn = np.abs(np.angle(np.exp(1j * np.diff(azimuth))))
    steady = np.minimum(np.hypot(dirs[:-1, 0], dirs[:-1, 1]), np.hypot(dirs[1:, 0], dirs[1:, 1])) > 0.1
    # A new fan also starts where the azimuth jumps by more than half a pan step (away from the poles,
    # where azimuth is ill-defined): a fan whose upper beams are all missing, followed by one whose
    # lower beams are.
    pan_step = np.median(turn[breaks & steady]) if (breaks & steady).any() else np.inf
    fan = np.concatenate([[0], np.cumsum(breaks | (steady & (turn > 0.5 * pan_step)))])
    return grid_from_indices(dirs, fan, beam)


def grid_from_indices(dirs, fan, beam) -> ScanGrid | None:
    """The grid of integer indices (fan, beam) per beam, e.g. an E57's column and row, if the directions
    sit on it: each index pair used once, the beams of one line at one elevation, the fans in order of
    azimuth each at one azimuth; the two indices may come either way round. None if not."""
    fan, beam = np.asarray(fan, np.int64), np.asarray(beam, np.int64)
    fan, beam = fan - fan.min(), beam - beam.min()  # an E57's indices need not start at 0
    for first, second in ((fan, beam), (beam, fan)):
        grid = _checked(dirs, first, second)
        if grid is not None:
            return grid
    return None


def _checked(dirs, fan, beam):
    fans, beams = int(fan.max()) + 1, int(beam.max()) + 1
    if fans < 2 or beams < 2 or fans * beams > 64 * len(dirs):
        return None
    if len(np.unique(fan * beams + beam)) != len(fan):
        return None
    elevation = np.arcsin(np.clip(dirs[:, 2], -1.0, 1.0))
    horizontal = np.hypot(dirs[:, 0], dirs[:, 1])
    line_elevation = _line_means(beam, elevation, beams)
    # Each fan's azimuth: the mean of its beams' horizontal directions (weighted by their length, so that
    # beams near the poles, whose azimuth means nothing, count for little).
    east = np.bincount(fan, dirs[:, 0], fans)
    north = np.bincount(fan, dirs[:, 1], fans)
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
    d_az = np.angle(np.exp(1j * (np.arctan2(dirs[:, 1], dirs[:, 0]) - fan_azimuth[fan])))
    off_azimuth = np.abs(d_az[horizontal > 0.1]) / pan_step
    if np.quantile(off_elevation, 0.99) > ON_LATTICE or (len(off_azimuth) and np.quantile(off_azimuth, 0.99) > ON_LATTICE):
        return None
    span = fan_azimuth[-1] - fan_azimuth[0]
    if span >= 2 * np.pi:
        return None
    cyclic = bool(2 * np.pi - span <= 1.5 * pan_step)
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
    """(N, k + 1) neighbours from the grid, and the beams whose window could not prove them.

    The directions are laid out as a dense (fan, beam) grid, empty cells NaN (sorted last), and each
    window offset's distances are computed for a whole block of the grid at once by shifting it: no
    per-beam gathers but the k chosen. In float64, as the KD-tree computes them: on a regular lattice many
    beams tie in distance, and the same arithmetic breaks the ties alike."""
    n, fans, beams = len(dirs), len(grid.azimuth), len(grid.elevation)
    shape = (fans + 2 * WIDEST, beams + 2 * WIDEST)
    cell = np.full(shape, -1, np.int64)
    cell[grid.fan + WIDEST, grid.beam + WIDEST] = np.arange(n)
    if grid.cyclic:  # the fans beyond the last are the first ones again
        cell[:WIDEST], cell[-WIDEST:] = cell[fans:fans + WIDEST], cell[WIDEST:2 * WIDEST]
    held = cell >= 0
    laid = np.full((3, *shape), np.nan)
    laid[:, held] = dirs[cell[held]].T
    fan_half, beam_half = _windows(grid, k)
    # The nearest any beam outside a window can be (chord lengths): per beam line, beyond the window's beams;
    # per beam, beyond its fans, from the fans' azimuths (padded as the cells are).
    elevation = np.concatenate([np.full(WIDEST + 1, -np.inf), grid.elevation, np.full(WIDEST + 1, np.inf)])
    lines = np.arange(beams) + WIDEST + 1
    beyond_beams = 2 * np.sin(np.minimum(elevation[lines + beam_half + 1] - grid.elevation,
                                         grid.elevation - elevation[lines - beam_half - 1]).clip(0, np.pi / 2) / 2)
    azimuth = (np.concatenate([grid.azimuth[-WIDEST - 1:] - 2 * np.pi, grid.azimuth, grid.azimuth[:WIDEST + 1] + 2 * np.pi])
               if grid.cyclic else np.concatenate([np.full(WIDEST + 1, -np.inf), grid.azimuth, np.full(WIDEST + 1, np.inf)]))
    idx = np.empty((n, k + 1), np.int64)
    proved = np.zeros(n, bool)
    # Bands of consecutive beam lines with the same window, each in blocks of fans.
    window = fan_half * (2 * WIDEST + 1) + beam_half
    edges = np.concatenate([[0], np.flatnonzero(np.diff(window)) + 1, [beams]])
    for b0, b1 in zip(edges[:-1], edges[1:]):
        fh, bh = int(fan_half[b0]), int(beam_half[b0])
        da, db = (g.ravel() for g in np.meshgrid(np.arange(-fh, fh + 1), np.arange(-bh, bh + 1), indexing="ij"))
        da, db = da[(da != 0) | (db != 0)], db[(da != 0) | (db != 0)]
        step = max(1, _CHUNK // (b1 - b0))
        for f0 in range(0, fans, step):
            f1 = min(f0 + step, fans)
            centre = (slice(None), slice(WIDEST + f0, WIDEST + f1), slice(WIDEST + b0, WIDEST + b1))
            own = held[centre[1:]].ravel()
            if not own.any():
                continue
            rows = cell[centre[1:]].ravel()[own]
            d2 = np.empty((len(da), len(rows)))
            for c, (a, b) in enumerate(zip(da, db)):
                shifted = laid[:, WIDEST + f0 + a:WIDEST + f1 + a, WIDEST + b0 + b:WIDEST + b1 + b]
                d2[c] = ((shifted - laid[centre]) ** 2).sum(axis=0).ravel()[own]
            d2 = d2.T
            nearest = np.argpartition(d2, k - 1, axis=1)[:, :k]
            near_d2 = np.take_along_axis(d2, nearest, axis=1)
            ranked = np.argsort(near_d2, axis=1)
            chosen = np.take_along_axis(nearest, ranked, axis=1)
            fan, beam = grid.fan[rows], grid.beam[rows]
            idx[rows, 0] = rows
            idx[rows, 1:] = cell[fan[:, None] + WIDEST + da[chosen], beam[:, None] + WIDEST + db[chosen]]
            kth = np.sqrt(np.take_along_axis(near_d2, ranked[:, -1:], axis=1)[:, 0])
            at = fan + WIDEST + 1  # in the padded azimuths
            fan_gap = np.minimum(azimuth[at + fh + 1] - grid.azimuth[fan], grid.azimuth[fan] - azimuth[at - fh - 1])
            beyond_fans = np.hypot(dirs[rows, 0], dirs[rows, 1]) * np.sin(np.minimum(fan_gap, np.pi / 2))
            proved[rows] = np.isfinite(kth) & (kth <= np.minimum(beyond_beams[beam], beyond_fans))
    return idx, np.flatnonzero(~proved)
