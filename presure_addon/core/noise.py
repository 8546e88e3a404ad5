"""Noise removal (thesis 5.2.1) and the better default.

`histogram`: the thesis method. XY then XZ plane histograms; points in cells
holding fewer than the mean count of occupied cells are removed. It is known to
leave noise in complex rooms and to eat sparse far walls (thesis 4.2.2, 6.4).

`neighbourhood` (default): a return is kept when it lies on a surface traced by
the beams beside it, judged along its beam, where range noise is. It rests on
three physical facts, none tied to one scanner:

* Range noise grows with range, sigma = a + b * range (`range_noise`, the
  scanner's specification; the SICK PLS's by default). Every test is in units
  of it.
* On a plane, the inverse range 1/r of a beam is a linear function of its
  direction u (1/r = c . u) at any incidence, so the beams of one surface trace
  straight runs and flat patches in 1/r: a grazing floor, whose beams one degree
  apart meet it metres apart, is as straight as a wall seen square.
* A mixed pixel, a beam straddling a depth edge, returns a range between the
  two surfaces it straddles and lies on neither; multipath returns and spikes
  lie on no surface either.

The beams beside a point are its k nearest in direction from the scanner (read
from the scan grid where there is one, else from a KD-tree: scan_grid.py), sorted
into eight sectors of (azimuth, elevation), the lattice a panning scanner
samples: per sector the nearest beam and the one beyond it on that line, so that
four lines of up to five beams cross at the point. A point is kept when

1. its range agrees, within the noise, with five of its k neighbours: a surface
   seen near square, most of a scan, settled without more;
2. or a straight run of three or four of its neighbours along one of the lines
   meets it, or two neighbours agree with it, and it is not between a clearly
   nearer and a clearly farther return across a line its beams do not run
   straight along, where a beam straddling a depth edge lands (a thin object,
   straight along one line only, stands in front of its background on both sides);
3. or it lies on a plane of its own: straight runs on two lines or more, all their
   beams coplanar with it, and the plane fitted without it predicts it;
4. or the planes of two of its neighbours, fitted without it, predict its range,
   one of them a nearest neighbour's (the point is continuous with that surface):
   the edge of a surface, whose own neighbourhood is half another one.

Runs and planes are fitted only where the cheaper tests leave a point undecided.
The tests run twice: the second pass leaves out what the first rejected, so that
a surface's runs and planes are not fitted through the mixed pixels along its
edges, and redoes only what that changes. Points beyond the room's envelope
(seen through windows and doors) are found later against the room model
(labels.py). Cost: O(n) on a scan grid (O(n log n) for the KD-tree of an
unordered cloud), and O(n) after it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError
from .scan_grid import beam_neighbours

METHODS = ("neighbourhood", "histogram")
# Range sigma a + b * range (m) of the thesis rig's SICK PLS 101 (+-50 mm at its working ranges,
# Table 4.4); a scanner with another specification sets its own.
RANGE_NOISE = (0.010, 0.003)

# Thresholds, in range-noise sigmas unless said otherwise.
MEETS = 3.0  # a run of beams, or a point's own plane, meets the point within this
STRAIGHT = 1.25  # root mean square misfit of a straight run or a flat patch
NEIGHBOUR_PLANE = 2.0  # a neighbour's plane predicts the point within this
NEIGHBOUR_PLANES = 2  # how many neighbours' planes must predict it
AGREES = 3.0  # two returns are at the same range
CLEARLY = 3.0  # a return is clearly nearer or farther
AGREEING = 2  # neighbours at the same range that keep a point not between two surfaces
MANY_AGREEING = 5  # neighbours at the same range that keep any point
PLANE_POINTS = 5  # beams a plane is fitted to at least
SECTORS = 8  # of (azimuth, elevation) around a beam: four lines through it
_CHUNK = 1 << 15  # points processed together where temporaries are large, so that they stay in cache


@dataclass
class NoiseResult:
    keep: np.ndarray  # (N,) True for clean points
    method: str
    tilt_deg: list[float] | None = None  # per scan, when the pipeline levelled them too
    beside: np.ndarray | None = None  # (k, N) the k nearest beams in direction (neighbourhood method)

    @property
    def noise_percent(self) -> float:
        return percent_removed(self.keep)

    @property
    def figures(self) -> dict:
        figures = {"method": self.method, "raw": len(self.keep), "clean": int(np.count_nonzero(self.keep)),
                   "noise_percent": round(self.noise_percent, 3)}
        if self.tilt_deg is not None:
            figures["tilt_deg"] = [round(t, 3) for t in self.tilt_deg]
        return figures


def check_range_noise(range_noise) -> None:
    """sigma = a + b * range: a in (0, 1] metres, b in [0, 0.1] metres per metre."""
    values = tuple(range_noise)
    if len(values) != 2 or not 0 < values[0] <= 1.0 or not 0 <= values[1] <= 0.1:
        raise ParameterError(f"range noise is sigma = a + b * range with 0 < a <= 1 m and 0 <= b <= 0.1 "
                             f"(got {' '.join(str(v) for v in values)})")


def percent_removed(keep) -> float:
    """Eq. 5.3-5.4: (raw - clean) / raw * 100."""
    return 100.0 * (1.0 - np.count_nonzero(keep) / max(len(keep), 1))


def remove_noise(points, origin=(0.0, 0.0, 0.0), method="neighbourhood", k=10, range_noise=RANGE_NOISE,
                 cell=0.25, grid=None) -> NoiseResult:
    """Clean one scan seen from `origin`; `range_noise` (a, b): the scanner's sigma = a + b * range metres.
    `grid`: (fan, beam) index arrays where the file records the scan grid (an E57's column and row); else
    the grid is recovered from the order of the points, and where it cannot be, the beams beside each point
    are found on a KD-tree (scan_grid.py)."""
    pts = np.asarray(points, float)
    if method == "neighbourhood":
        if k < SECTORS:
            raise ParameterError(f"neighbourhood noise removal needs k >= {SECTORS} neighbours (got k={k})")
        check_range_noise(range_noise)
        keep, beside = _neighbourhood(pts - np.asarray(origin, float), k, range_noise, grid)
        return NoiseResult(keep, method, beside=beside)
    if method == "histogram":
        if cell <= 0:
            raise ParameterError(f"histogram cell must be positive (got {cell})")
        return NoiseResult(_histogram(pts, cell), method)
    raise ParameterError(f"unknown noise method {method!r}; choose one of {', '.join(METHODS)}")


def _neighbourhood(rel, k, range_noise, grid):
    n = len(rel)
    beams = _Beams(rel, np.linalg.norm(rel, axis=1), k, range_noise, grid)
    test = _SurfaceTest(beams)
    first = test.decide(np.arange(n))
    # Second pass without what the first rejected. Only points whose best runs used a rejected beam
    # need new runs and planes; only points that lost a beam beside them, or an agreeing one, or
    # that needed a neighbour's plane that changed need a new decision, and not even they while
    # enough beams still agree with them: elsewhere the second pass would repeat the first.
    hard = np.flatnonzero(test.hard)
    beside_lost, refitted = test.leave_out(~first)
    fed = np.zeros(n, bool)
    for ring in (beams.near[:, beams.slot[hard]], beams.far[:, beams.slot[hard]]):
        fed[hard] |= ((ring >= 0) & refitted[np.maximum(ring, 0)]).any(axis=0)
    agreeing = test.agreement(np.arange(n))
    lost = agreeing < test.agreeing
    again = np.flatnonzero((beside_lost | fed | lost) & (agreeing < MANY_AGREEING))
    keep = first.copy()
    keep[again] = test.decide(again)
    return keep, beams.around


def _sparse(name):
    """A property reading the array `name` of the object's `_Sparse` store (it is replaced as the store grows)."""
    return property(lambda self: self.sparse.arrays[name])


class _Sparse:
    """Per-point arrays held only for the points given a slot, the slot on the last axis: the lattice and the
    fits are needed for a few percent of a scan (points near those the cheap tests leave undecided), and
    arrays over every point written at such scattered points would have nearly every page touched (at a
    million points a quarter of a gigabyte, and the time to fault it in). A point's entries are written before
    they are read, except where a caller reads at a point without a slot (slot -1, the last column) and masks
    what it read; the arrays are allocated as zeros, so that pages past the slots in use are not touched."""

    def __init__(self, n):
        self.slot = np.full(n, -1, np.int32)
        self.used = 0
        self.arrays = {}

    def add(self, name, lead, dtype):
        """An array of shape (*lead, slots) of `dtype`."""
        self.arrays[name] = np.zeros((*lead, max(self.used, 1)), dtype)

    def place(self, rows):
        """Slots for `rows` (unique), given to those without one; the arrays grow by doubling."""
        new = rows[self.slot[rows] < 0]
        used = self.used + len(new)
        for name, array in self.arrays.items():
            if array.shape[-1] < used:
                grown = np.zeros((*array.shape[:-1], max(used, 2 * array.shape[-1])), array.dtype)
                grown[..., :self.used] = array[..., :self.used]
                self.arrays[name] = grown
        self.slot[new] = np.arange(self.used, used, dtype=np.int32)
        self.used = used
        return self.slot[rows]


class _Beams:
    """A scan's beams, their k nearest neighbours in direction, and on demand the lattice: per sector of
    (azimuth, elevation) around a beam the nearest of them and the one beyond it on that line.

    Neighbour arrays are neighbour-major (one row per sector, line position or neighbour rank), so that
    sums over neighbours add whole rows. The lattice, and the runs and planes fitted on it, are held only for
    the points that need them (`_Sparse`), and only read where filled."""

    def __init__(self, rel, ranges, k, range_noise, grid):
        n = len(rel)
        azimuth = np.arctan2(rel[:, 1], rel[:, 0]) + np.pi
        elevation = np.arcsin(np.clip(rel[:, 2] / np.maximum(ranges, 1e-12), -1.0, 1.0))
        # The k nearest beams in direction (first column of the query: the point itself).
        # (k, N); indices in int32 (a scan has fewer than 2^31 points), as all below: half the memory traffic.
        self.around = beam_neighbours(rel, k, grid)[:, 1:].T.astype(np.int32)
        self.azimuth, self.elevation = azimuth.astype(np.float32), elevation.astype(np.float32)
        self.cos_el = np.cos(self.elevation)
        sigma = range_noise[0] + range_noise[1] * ranges
        self.q = 1.0 / np.maximum(ranges, 1e-9)  # inverse range
        self.noise = sigma * self.q ** 2  # range noise expressed in inverse range
        self.weight = 1.0 / self.noise ** 2
        self.sparse = _Sparse(n)
        self.slot = self.sparse.slot  # of each point in the sparse arrays, -1 for none
        self.sparse.add("near", (SECTORS,), np.int32)  # nearest beam in each sector, -1 for none
        self.sparse.add("far", (SECTORS,), np.int32)  # the beam beyond it on the same line
        self.sparse.add("near_at", (2, SECTORS), np.float32)  # their tangent offsets (east, north; radians)
        self.sparse.add("far_at", (2, SECTORS), np.float32)
        # Their positions along the line through the point: angular distances, negative in sectors 4-7.
        self.sparse.add("step", (SECTORS,), np.float32)
        self.sparse.add("reach", (SECTORS,), np.float32)
        self.has_near = np.zeros(n, bool)
        self.has_far = np.zeros(n, bool)

    def ensure(self, rows):
        """Fill in the lattice for `rows` (and the nearest beams of their nearest beams, which `far` needs)."""
        rows = rows[~self.has_far[rows]]
        if not len(rows):
            return
        self._nearest(rows)
        at = self.slot[rows]
        ring = self.near[:, at]
        self._nearest(np.unique(ring[ring >= 0]))
        near = self.near[:, at]
        far = np.where(near >= 0, self.near[np.arange(SECTORS)[:, None], self.slot[np.maximum(near, 0)]], -1)
        near_at, far_at = self._offsets(np.maximum(near, 0), rows), self._offsets(np.maximum(far, 0), rows)
        step, reach = np.hypot(*near_at), np.hypot(*far_at)
        # The beam beyond must continue the line: farther out, in about the same direction.
        along = (near_at * far_at).sum(axis=0)
        self.far[:, at] = np.where((near >= 0) & (far >= 0) & (reach > 1.5 * step)
                                   & (along > 0.95 * step * reach), far, -1)
        self.near_at[:, :, at], self.far_at[:, :, at] = near_at, far_at
        side = np.where(np.arange(SECTORS) < 4, 1, -1)[:, None]
        self.step[:, at], self.reach[:, at] = step * side, reach * side
        self.has_far[rows] = True

    def _nearest(self, rows):
        rows = rows[~self.has_near[rows]]
        around = self.around[:, rows]
        d_az, d_el = self._offsets(around, rows, tangent=False)
        sector = np.rint(np.arctan2(d_el, d_az) * (SECTORS / (2 * np.pi))).astype(np.int64) % SECTORS
        # Beams in the same direction (the pole of a panning scanner) agree in range but span no line:
        # they go to a ninth, discarded sector.
        sector[(d_az == 0) & (d_el == 0)] = SECTORS
        near = np.full((SECTORS + 1, len(rows)), -1, np.int32)
        columns = np.arange(len(rows))
        for rank in range(len(around) - 1, -1, -1):  # farthest first, so the nearest of each sector is written last
            near[sector[rank], columns] = around[rank]
        at = self.sparse.place(rows)
        self.near[:, at] = near[:SECTORS]
        self.has_near[rows] = True

    def _offsets(self, j, rows, tangent=True):
        """(east, north) of beams `j` from `rows`, to first order in the step, which is all the runs use; in
        (azimuth, elevation) when not `tangent`."""
        d_az = self.azimuth[j] - self.azimuth[rows]
        d_az = np.where(d_az > np.pi, d_az - 2 * np.pi, np.where(d_az < -np.pi, d_az + 2 * np.pi, d_az))
        return np.stack([d_az * self.cos_el[rows] if tangent else d_az, self.elevation[j] - self.elevation[rows]])

    near, far = _sparse("near"), _sparse("far")
    near_at, far_at = _sparse("near_at"), _sparse("far_at")
    step, reach = _sparse("step"), _sparse("reach")

    @staticmethod
    def on_lines(near, far):
        """Beams along each line (sectors s and s + 4) at positions -2, -1, +1, +2: (4 positions, 4 lines, ...)."""
        return np.stack([far[4:], near[4:], near[:4], far[:4]])


class _SurfaceTest:
    """The tests of the module docstring, kept between passes: each point's best straight run per line, and
    its plane, fitted on demand (most points agree with enough beams to need neither)."""

    def __init__(self, b: _Beams):
        n = len(b.q)
        self.b = b
        self.usable = np.ones(n, bool)
        self.same = np.empty(b.around.shape, bool)  # whether each of the k nearest beams is at the point's range
        for start in range(0, n, _CHUNK):
            rows = slice(start, start + _CHUNK)
            j = b.around[:, rows]
            self.same[:, rows] = (b.q[j] - b.q[rows]) ** 2 < AGREES ** 2 * (b.noise[rows] ** 2 + b.noise[j] ** 2)
        # Held for the points with a lattice (b.slot): those with runs are among them.
        self.sparse = b.sparse
        self.sparse.add("line_z", (4,), float)  # how well each line's best run meets the point
        self.sparse.add("run", (4, 4), np.int32)  # beams of each line's best run, -1 for those left out
        self.sparse.add("run_sums", (6, 4), float)  # its least-squares sums (see _runs)
        self.sparse.add("inverse", (6,), float)  # of the point's plane fit normal matrix
        self.sparse.add("plane", (3,), float)  # 1/r relative to the point's = a + g . tangent offset
        self.has_runs = np.zeros(n, bool)
        self.has_plane = np.zeros(n, bool)
        self.own = np.zeros(n, bool)
        self.agreeing = np.zeros(n, int)  # beams among the k nearest at the point's range, when last decided
        self.hard = np.zeros(n, bool)  # whether that decision needed planes

    line_z, run, run_sums = _sparse("line_z"), _sparse("run"), _sparse("run_sums")
    inverse, plane = _sparse("inverse"), _sparse("plane")

    def leave_out(self, rejected):
        """Stop using `rejected` beams as neighbours. Returns which points lost a beam beside them, and
        which lost one of their runs' beams, whose runs and planes are then to be fitted again (leaving a beam
        out only removes runs, so one not using it stays the best)."""
        b = self.b
        self.usable = ~rejected
        beside_lost, refitted = np.zeros(len(rejected), bool), np.zeros(len(rejected), bool)
        rows = np.flatnonzero(b.has_far)
        for ring in (b.near[:, b.slot[rows]], b.far[:, b.slot[rows]]):
            beside_lost[rows] |= ((ring >= 0) & rejected[np.maximum(ring, 0)]).any(axis=0)
        rows = np.flatnonzero(self.has_runs)
        run = self.run[:, :, b.slot[rows]]
        refitted[rows] = ((run >= 0) & rejected[np.maximum(run, 0)]).any(axis=(0, 1))
        self.has_runs[refitted] = self.has_plane[refitted] = False
        return beside_lost, refitted

    def agreement(self, rows):
        """For `rows`, how many of their k nearest usable beams are at the same range."""
        if self.usable.all():  # the first pass: no beam left out, nothing to look up
            return self.same[:, rows].sum(axis=0)
        return (self.same[:, rows] & self.usable[self.b.around[:, rows]]).sum(axis=0)

    def decide(self, rows):
        """Keep (True) or noise for `rows`: tests in order of cost, each on what the cheaper ones left."""
        agreeing = self.agreeing[rows] = self.agreement(rows)
        keep = agreeing >= MANY_AGREEING
        rest = ~keep
        self._fit_runs(rows[rest])
        on_line = self.line_z[:, self.b.slot[rows[rest]]] < MEETS
        keep[rest] = ((on_line.any(axis=0) | (agreeing[rest] >= AGREEING))
                      & ~self._between(rows[rest], on_line))
        # The rest need planes: their own, then those of their nearest neighbours, then, where one of
        # those predicts the point (it is continuous with a surface), those of the beams beyond.
        rest = ~keep
        hard = rows[rest]
        self.hard[rows] = rest
        near, far = self._rings(hard)
        self._fit_planes(hard)
        predicted = np.zeros(len(hard), int)
        undecided = ~self.own[hard]
        for ring, beyond in ((near, False), (far, True)):
            ring = ring[:, undecided]
            self._fit_planes(ring[ring >= 0])
            predicted[undecided] += self._neighbour_planes(hard[undecided], ring, beyond)
            undecided &= (predicted > 0) & (predicted < NEIGHBOUR_PLANES)
        keep[rest] = self.own[hard] | (predicted >= NEIGHBOUR_PLANES)
        return keep

    def _fit_planes(self, rows):
        rows = np.unique(rows)
        rows = rows[~self.has_plane[rows]]
        self._fit_runs(rows)
        self._planes(rows)
        self.has_plane[rows] = True

    def _rings(self, rows):
        """The usable nearest beams of `rows` per sector, and the usable beams beyond them (-1 for none)."""
        b = self.b
        b.ensure(rows)
        near, far = b.near[:, b.slot[rows]], b.far[:, b.slot[rows]]
        near = np.where((near >= 0) & self.usable[np.maximum(near, 0)], near, -1)
        far = np.where((near >= 0) & (far >= 0) & self.usable[np.maximum(far, 0)], far, -1)
        return near, far

    def _fit_runs(self, rows):
        """Runs for those of `rows` without them, a cache-sized chunk at a time."""
        rows = rows[~self.has_runs[rows]]
        for start in range(0, len(rows), _CHUNK):
            self._runs(rows[start:start + _CHUNK])
        self.has_runs[rows] = True

    def _runs(self, rows):
        """Per line through each point: how well the best straight run of its neighbours meets it (sigmas,
        inf for none), its beams and its sums. A run is all four beams of the line, or three, leaving out
        the outer one on either side."""
        b = self.b
        beams = b.on_lines(*self._rings(rows))
        at = b.slot[rows]
        x = b.on_lines(b.step[:, at], b.reach[:, at])
        present = beams >= 0
        j = np.maximum(beams, 0)
        w = b.weight[j] * present
        dq = b.q[j] - b.q[rows]  # relative to the point: small numbers, no cancellation
        wx, wdq = w * x, w * dq
        terms = (w, wx, wx * x, wdq, wdq * x, wdq * dq)  # sums of a weighted straight-line fit of 1/r on x
        whole = [t.sum(axis=0) for t in terms]
        noise = np.broadcast_to(b.noise[rows], whole[0].shape)
        inner = present[1] & present[2]
        line_z = np.where(inner & present[0] & present[3], _run_meets(whole, 4, noise), np.inf)
        run = np.where(np.isfinite(line_z), 0, -1)
        # Three beams only where all four do not meet the point (most lines on a surface do).
        short = np.flatnonzero(~(line_z < MEETS))
        for kind, left_out in ((1, 3), (2, 0)):
            complete = inner.flat[short] & present[3 - left_out].flat[short]
            sums = [s.flat[short] - t[left_out].flat[short] for s, t in zip(whole, terms)]
            z = np.where(complete, _run_meets(sums, 3, noise.flat[short]), np.inf)
            better = z < line_z.flat[short]
            line_z.flat[short[better]], run.flat[short[better]] = z[better], kind
        self.line_z[:, at] = line_z
        found = run >= 0
        self.run[:, :, at] = np.where([found & (run != 2), found, found, found & (run != 1)], beams, -1)
        for i, t in enumerate(terms):
            left_out = np.where(run == 1, t[3], np.where(run == 2, t[0], 0.0))
            self.run_sums[i][:, at] = np.where(found, whole[i] - left_out, 0.0)

    def _planes(self, rows):
        """For `rows` with straight runs on two lines or more, the plane through the point and the beams of
        those runs, from the runs' sums (a beam at position x along a line with heading h is at tangent offset
        x h); the point is on its own plane when the plane fits and, fitted without it, predicts it."""
        b = self.b
        at = b.slot[rows]
        on_line = self.line_z[:, at] < MEETS
        sw, swx, swxx, swq, swxq, swqq = np.where(on_line, self.run_sums[:, :, at], 0.0)
        he, hn = _headings(b, rows)
        a = np.stack([b.weight[rows] + sw.sum(axis=0), (swx * he).sum(axis=0), (swx * hn).sum(axis=0),
                      (swxx * he * he).sum(axis=0), (swxx * he * hn).sum(axis=0), (swxx * hn * hn).sum(axis=0)])
        rhs = np.stack([swq.sum(axis=0), (swxq * he).sum(axis=0), (swxq * hn).sum(axis=0)])
        inverse, det = _inverse3(a)
        plane = _times3(inverse, rhs)
        count = 1 + ((self.run[:, :, at] >= 0) & on_line).sum(axis=(0, 1))
        misfit = np.maximum(swqq.sum(axis=0) - (plane * rhs).sum(axis=0), 0.0)
        fitted = ((on_line.sum(axis=0) >= 2) & (count >= PLANE_POINTS) & (det > 0)
                  & (misfit < STRAIGHT ** 2 * np.maximum(count - 3, 1)))
        self.inverse[:, at], self.plane[:, at] = inverse, plane
        self.own[rows] = fitted & (self._left_out_z(rows, rows, np.zeros((2, len(rows))), True) < MEETS)

    def _left_out_z(self, point, source, offset, member):
        """How far each `point`, at tangent `offset` from its `source`, is from the source's plane fitted
        without it (sigmas)."""
        b = self.b
        design = np.stack([np.ones(offset.shape[1:]), offset[0], offset[1]])
        at = b.slot[source]
        v = (design * _times3(self.inverse[:, at], design)).sum(axis=0)
        kept_out = np.maximum(1.0 - np.where(member, v * b.weight[point], 0.0), 1e-9)
        error = (b.q[point] - b.q[source] - (design * self.plane[:, at]).sum(axis=0)) / kept_out
        return np.abs(error) / np.sqrt(b.noise[point] ** 2 + np.maximum(v, 0.0) / kept_out)

    def _neighbour_planes(self, rows, neighbours, beyond):
        """For `rows`, how many of their `neighbours` (one ring, by sector: the nearest beams, or those
        `beyond` them) have a plane of their own that predicts them."""
        b = self.b
        source = np.maximum(neighbours, 0)
        # The point lies back along the offset of its neighbour, in (nearly) the neighbour's tangent plane.
        offset = -(b.far_at if beyond else b.near_at)[:, :, b.slot[rows]]
        # Only a run on the line through both can hold the point.
        lines = np.arange(SECTORS) % 4
        member = (self.run[:, lines[:, None], b.slot[source]] == rows).any(axis=0)
        predicts = self._left_out_z(np.broadcast_to(rows, source.shape), source, offset, member) < NEIGHBOUR_PLANE
        return ((neighbours >= 0) & self.own[source] & predicts).sum(axis=0)

    def _between(self, rows, on_line):
        """For `rows`: between a clearly nearer and a clearly farther usable return, on opposite sides of a line
        its beams do not run straight along; where a beam straddling a depth edge lands."""
        b = self.b
        side = np.zeros((SECTORS, len(rows)), np.int8)
        for ring in (b.far[:, b.slot[rows]], b.near[:, b.slot[rows]]):  # the nearest beam decides when it is clear
            j = np.maximum(ring, 0)
            dq = b.q[j] - b.q[rows]
            limit = CLEARLY * np.sqrt(b.noise[rows] ** 2 + b.noise[j] ** 2)
            clear = (ring >= 0) & self.usable[j] & (np.abs(dq) > limit)
            side = np.where(clear, np.sign(dq).astype(np.int8), side)
        return ((side[:4] * side[4:] < 0) & ~on_line).any(axis=0)


def _headings(b: _Beams, rows):
    """Each line's unit heading in the tangent plane (east, north; 2, 4 lines, rows): from the beam on its own
    side, else the opposite one."""
    at = b.slot[rows]
    offsets = b.near_at[:, :, at]
    heading = np.where(b.near[:4, at] >= 0, offsets[:, :4], -offsets[:, 4:])
    return heading / np.maximum(np.hypot(*heading), 1e-18)


def _run_meets(sums, count, noise):
    """How far the point (at position 0) is from the straight line fitted to a run (sigmas); inf when the
    run itself is not straight."""
    sw, swx, swxx, swq, swxq, swqq = sums
    det = np.maximum(sw * swxx - swx * swx, 1e-300)
    at_point = (swq * swxx - swx * swxq) / det
    slope = (sw * swxq - swx * swq) / det
    misfit = np.maximum(swqq - at_point * swq - slope * swxq, 0.0) / (count - 2)
    z = np.abs(at_point) / np.sqrt(noise ** 2 + swxx / det)
    return np.where(misfit < STRAIGHT ** 2, z, np.inf)


def _inverse3(a):
    """Inverses of symmetric 3x3 matrices given as (6, N) upper triangles (xx, xy, xz, yy, yz, zz); and
    their determinants."""
    a00, a01, a02, a11, a12, a22 = a
    c00, c01, c02 = a11 * a22 - a12 * a12, a02 * a12 - a01 * a22, a01 * a12 - a02 * a11
    c11, c12, c22 = a00 * a22 - a02 * a02, a01 * a02 - a00 * a12, a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    return np.stack([c00, c01, c02, c11, c12, c22]) / np.where(det > 0, det, 1.0), det


def _times3(inv, v):
    """Symmetric 3x3 matrices (6, ...) times vectors (3, ...)."""
    i00, i01, i02, i11, i12, i22 = inv
    x, y, z = v
    return np.stack([i00 * x + i01 * y + i02 * z, i01 * x + i11 * y + i12 * z, i02 * x + i12 * y + i22 * z])


def _histogram(pts, cell):
    """XY pass, then an XZ pass over what the first kept."""
    keep = np.ones(len(pts), bool)
    for axes in ((0, 1), (0, 2)):
        idx = np.flatnonzero(keep)
        cells = np.floor(pts[idx][:, axes] / cell).astype(np.int64)
        _, inverse, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
        keep[idx[counts[inverse.ravel()] < counts.mean()]] = False
    return keep
