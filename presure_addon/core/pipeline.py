"""The PreSuRe pipeline, stage by stage: Pre (noise, levelling, registration), Su (clutter), Re (model), assurance.

`Pipeline` keeps the state between stages so each can be run, inspected and
compared on its own (the Blender panel runs them one by one); each method
runs the stages before it when they have not run yet.

Noise removal and the final labels see every point. The fitting in between
(normals, levelling, registration, surface detection, the model) sees a
random sample of at most `model_points` clean points: a room's planes are
fixed long before millions of points, and this keeps large scans near O(n).

A room is one scan, two half scans registered here, or registered clouds of several stations
(a multi-station E57, or files given as `registered`): those share one frame already, so they are
levelled once about their central station and not registered again, and every point is measured
from its own station
(`station_of_point`, `origins`) in the noise stage, the labels, the clutter stage, the doors and
windows and the confidence.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from . import noise as noise_stage, sanity
from .confidence import ConfidenceResult, assess_confidence
from .noise import RANGE_NOISE
from .openings import OpeningsResult, detect_openings
from .assessment import AssessmentResult, assess
from .errors import ParameterError, PipelineError
from .labels import label_points, structure_mask
from .levelling import level
from .model import CLUTTER, NOISE, RoomModel
from .modelling import ModellingResult, model_room
from .normals import estimate_normals, estimate_normals_beside
from .registration import RegistrationResult, register_halves
from .surfacing import SurfacingResult, remove_clutter


@dataclass
class PipelineParams:
    noise_method: str = "neighbourhood"
    clutter_method: str = "structure"
    radius: float | None = None  # ball radius rho; chosen from the scan when None
    asbuilt: tuple | None = None  # (length, width, height) in metres from a 2D as-built drawing
    model_points: int = 150_000  # the most clean points the fitting stages use
    seed: int = 0  # of that sample
    range_noise: tuple = RANGE_NOISE  # the scanner's range sigma, a + b * range metres
    # Per scan, where its scanner stood in the scan's own frame (metres): for registered clouds
    # whose origin is not the scanner. None (for all, or for one scan): the station its file records
    # (E57), else the origin. The model's frame is centred on the first scan's station (registered
    # clouds: on their central station, see _central_station).
    stations: tuple | None = None
    # The scans are registered clouds in one frame, the stations of one room: one levelling for
    # all of them and no registration. A file recording several stations (E57) is always one.
    registered: bool = False


@dataclass
class _Half:
    """One scan after preprocessing: all its points and normals levelled (then registered)."""

    points: np.ndarray
    normals: np.ndarray  # zero outside the sample
    floor_z: float
    keep: np.ndarray  # clean points
    sample: np.ndarray  # the clean points the fitting stages use
    tilt_deg: float


@dataclass
class PipelineResult:
    model: RoomModel
    points: np.ndarray
    labels: np.ndarray
    source: np.ndarray
    report: dict
    stages: dict = field(default_factory=dict)


def _stations_of(scan, given):
    """(S, 3) the stations of one scan file (metres, its frame) and (N,) which of them saw each point:
    `given` (--station), else those the file records (E57), else the origin."""
    if given is not None:
        if scan.stations is not None and len(scan.stations) > 1:
            raise ParameterError(f"{scan.path}: the file records its {len(scan.stations)} stations; "
                                 "--station is for files that record none")
        stations = np.array([given], float)
    else:
        stations = np.zeros((1, 3)) if scan.stations is None else np.asarray(scan.stations, float)
    unusable = ~np.isfinite(stations).all(axis=1)
    if unusable.any():
        raise ParameterError(f"{scan.path}: station ({', '.join(f'{v:g}' for v in stations[unusable][0])}) "
                             "is not a finite position")
    which = scan.station_index if scan.stations is not None and given is None else None
    return stations, (np.zeros(len(scan.points), np.uint16) if which is None else np.asarray(which, np.uint16))


CENTRE_CELL_M = 0.25  # plan cells of the returns, for the middle of what the stations saw
CENTRE_POINTS = 1_000_000  # at most this many returns (every k-th) place those cells


def _scan_grid(scan):
    """(column, row) of each point in its scan's grid where the file records them (an E57's), else None."""
    return (scan.extra["column"], scan.extra["row"]) if {"column", "row"} <= scan.extra.keys() else None


def _central_station(points, stations, station_of_point) -> int:
    """The station nearest the middle of the plan the stations saw: the centroid of the plan cells
    their returns fall in, however densely each was scanned. The model's frame is centred on it and
    the footprint is what it sees as outermost (modelling.py), so of a room that not every station
    sees whole (an L), it is the middle one, not whichever the file lists first. Of stations at one
    place (the halves of a turn) the first listed; a station that saw nothing is never chosen."""
    cells = np.floor(points[::max(1, len(points) // CENTRE_POINTS), :2] / CENTRE_CELL_M).astype(np.int64)
    low = cells.min(axis=0)
    cells -= low
    rows = int(cells[:, 1].max()) + 1
    occupied = np.divmod(np.unique(cells[:, 0] * rows + cells[:, 1]), rows)  # one key a cell: fast to unique
    middle = (np.column_stack(occupied).mean(axis=0) + low + 0.5) * CENTRE_CELL_M
    distance = np.round(np.linalg.norm(np.asarray(stations)[:, :2] - middle, axis=1), 3)  # mm: one place
    distance[np.bincount(station_of_point, minlength=len(stations)) == 0] = np.inf
    return int(np.argmin(distance))


class Pipeline:
    def __init__(self, scans, params: PipelineParams | None = None, progress=None):
        self.scans = list(scans)
        self.params = params or PipelineParams()
        several = [s for s in self.scans if s.stations is not None and len(s.stations) > 1]
        self.registered = self.params.registered or bool(several)
        if not self.scans or (not self.registered and len(self.scans) > 2):
            raise ParameterError(f"a room is one scan or two half scans, or registered clouds in one frame "
                                 f"(got {len(self.scans)} scans)")
        if several and len(self.scans) > 1 and not self.params.registered:
            raise ParameterError(f"{several[0].path}: {len(several[0].stations)} stations registered in the "
                                 "file's frame; with other files, give --registered (all in one frame)")
        given = self.params.stations or (None,) * len(self.scans)
        if len(given) != len(self.scans):
            raise ParameterError(f"one station per scan: {len(given)} given for {len(self.scans)} scans")
        per_scan = [_stations_of(scan, g) for scan, g in zip(self.scans, given)]
        # Every station of every file, in order, and which file it came from.
        self.stations = np.vstack([stations for stations, _ in per_scan])
        self.station_scan = np.concatenate([np.full(len(st), k) for k, (st, _) in enumerate(per_scan)])
        first = np.cumsum([0] + [len(st) for st, _ in per_scan])
        # Which station saw each point: what every range, beam direction and free-space test is measured from.
        self.station_of_point = np.concatenate([which + first[k] for k, (_, which) in enumerate(per_scan)])
        if not self.registered:  # one station per half; a half's frame is centred on it
            self.params = dataclasses.replace(self.params, stations=tuple(tuple(st[0]) for st, _ in per_scan))
        self.progress = progress or (lambda fraction, message: None)
        self.timings: dict[str, float] = {}
        self.source = np.concatenate([np.full(len(s.points), k, np.uint8) for k, s in enumerate(self.scans)])
        self._origins = None  # registered: each station in the model frame, once levelled
        self._point_ranges = None
        self.centre_station = 0  # the model frame's origin: registered clouds choose it, see _central_station
        self._halves: list[_Half] | None = None
        self.noise: noise_stage.NoiseResult | None = None
        self.registration: RegistrationResult | None = None
        self._registered = False
        self._stack = None  # points and normals of all halves, once registered
        self._labels = None  # (the model they were found against, labels)
        self.surfacing: SurfacingResult | None = None
        self.modelling: ModellingResult | None = None
        self.openings: OpeningsResult | None = None  # found with the model
        self.assessment: AssessmentResult | None = None
        self.warnings: list[dict] = []  # sanity.warning dicts, for the report
        self.confidence: ConfidenceResult | None = None

    def _timed(self, name, fraction, message, fn):
        self.progress(fraction, message)
        start = time.perf_counter()
        out = fn()
        self.timings[name] = self.timings.get(name, 0.0) + time.perf_counter() - start
        return out

    # -- Preprocessing -------------------------------------------------------------
    def remove_noise(self) -> noise_stage.NoiseResult:
        if self.noise is None:
            self.noise = self._timed("noise", 0.05, "Removing noise", self._remove_noise)
        return self.noise

    def _remove_noise(self):
        self.warnings = [w for scan in self.scans for w in sanity.check_scan(scan)]
        rng = np.random.default_rng(self.params.seed)
        share = self.params.model_points / max(len(self.source), 1)
        if self.registered:
            return self._remove_noise_registered(rng, share)
        halves = []
        for scan, station in zip(self.scans, self.params.stations):
            # Every range-dependent tolerance, beam direction and the free space a beam crosses
            # is measured from the scanner: move it to the origin.
            points = scan.points - np.asarray(station, float)
            keep, sample, normals = self._clean_station(points, rng.random(len(points)) < share, scan.path,
                                                        _scan_grid(scan))
            lev = level(points[sample], normals[sample])
            halves.append(_Half(points @ lev.rotation.T, normals @ lev.rotation.T, lev.floor_z, keep, sample,
                                lev.tilt_deg))
        self._halves = halves
        return noise_stage.NoiseResult(np.concatenate([h.keep for h in halves]), self.params.noise_method,
                                       [h.tilt_deg for h in halves])

    def _remove_noise_registered(self, rng, share):
        """Registered clouds: each station's points cleaned from that station, then one levelling of
        the whole cloud about the central station (the stations share one frame, so one floor)."""
        points = np.vstack([scan.points for scan in self.scans])
        grids = [_scan_grid(scan) for scan in self.scans]
        grid = None if any(g is None for g in grids) else tuple(np.concatenate(axis) for axis in zip(*grids))
        names = [str(self.scans[k].path) for k in self.station_scan]
        sanity.check_stations(points, self.station_of_point, self.stations, names)
        keep, sample = np.zeros(len(points), bool), np.zeros(len(points), bool)
        normals = np.zeros_like(points)
        drawn = rng.random(len(points)) < share
        for s, station in enumerate(self.stations):
            mine = np.flatnonzero(self.station_of_point == s)
            if not len(mine):  # a scan whose every point the file flags invalid
                continue
            keep[mine], sample[mine], normals[mine] = self._clean_station(
                points[mine] - station, drawn[mine], f"{names[s]}: station {s}",
                None if grid is None else (grid[0][mine], grid[1][mine]))
        self.centre_station = _central_station(points, self.stations, self.station_of_point)
        centre = self.stations[self.centre_station]
        centred = np.subtract(points, centre, out=points)  # the stacked copy is ours: no second one
        lev = level(centred[sample], normals[sample])
        self._origins = list((self.stations - centre) @ lev.rotation.T)
        self._halves = [_Half(centred @ lev.rotation.T, normals @ lev.rotation.T, lev.floor_z, keep, sample,
                              lev.tilt_deg)]
        self._registered = True  # in the file's frame already
        return noise_stage.NoiseResult(keep, self.params.noise_method, [lev.tilt_deg])

    def _clean_station(self, points, drawn, where, grid=None):
        """(keep, sample, normals zero outside the sample) of the points one station saw, moved so that
        it stands at the origin: every range-dependent tolerance, beam direction and normal's facing
        is measured from it. `drawn`: the points the fitting sample may take; `grid`: the (column, row)
        of each point in the station's scan grid, where the file records it."""
        noise = noise_stage.remove_noise(points, method=self.params.noise_method,
                                         range_noise=self.params.range_noise, grid=grid)
        keep = noise.keep
        if np.count_nonzero(keep) < 100:
            raise PipelineError(f"{where}: only {np.count_nonzero(keep)} points left after noise removal")
        sample = keep & drawn
        normals = np.zeros_like(points)
        # The noise stage has found the beams beside every point: the same normals, without a second search.
        normals[sample] = (estimate_normals(points[sample]) if noise.beside is None
                           else estimate_normals_beside(points, noise.beside, sample))
        return keep, sample, normals

    def register(self) -> RegistrationResult | None:
        """Register the second half to the first; None for one scan or registered clouds."""
        self.remove_noise()
        if len(self._halves) == 1 or self._registered:
            return self.registration
        a, b = self._halves
        self.registration = self._timed("registration", 0.3, "Registering halves", lambda: register_halves(
            a.points[a.sample], a.normals[a.sample], a.floor_z, b.points[b.sample], b.normals[b.sample], b.floor_z,
            range_noise=self.params.range_noise))
        self.warnings += self.registration.warnings
        b.points, b.normals = self.registration.apply(b.points), self.registration.apply_normals(b.normals)
        self._registered = True
        return self.registration

    @property
    def points(self) -> np.ndarray:
        """All input points (SCAN_A then SCAN_B) in SCAN_A's levelled frame."""
        return self._stacked()[0]

    @property
    def normals(self) -> np.ndarray:
        return self._stacked()[1]

    def _stacked(self):
        self.register()
        if self._stack is None:
            self._stack = (np.vstack([h.points for h in self._halves]), np.vstack([h.normals for h in self._halves]))
        return self._stack

    @property
    def sample(self) -> np.ndarray:
        """(N,) the clean points the fitting stages use."""
        self.remove_noise()
        return np.concatenate([h.sample for h in self._halves])

    @property
    def origins(self) -> list[np.ndarray]:
        """Each station in the model frame, indexed by `station_of_point`."""
        self.register()
        if self._origins is not None:
            return self._origins
        origins = [np.zeros(3)]
        if self.registration is not None:
            origins.append(self.registration.translation.copy())
        return origins

    @property
    def floor_z(self) -> float:
        self.remove_noise()
        return self._halves[0].floor_z

    # -- Surfacing and reconstruction ----------------------------------------------------
    def remove_clutter(self) -> SurfacingResult:
        if self.surfacing is None:
            self.register()  # timed as its own stages
            self.surfacing = self._timed("surfacing", 0.5, "Removing clutter", self._remove_clutter)
        return self.surfacing

    def _remove_clutter(self):
        keep, sample = self.remove_noise().keep, self.sample
        pts, nrm, seen_from = self.points, self.normals, self.station_of_point
        result = remove_clutter(pts[sample], nrm[sample], self.floor_z, seen_from[sample], self.origins,
                                self.params.clutter_method, self.params.radius)
        structure = np.zeros(len(keep), bool)
        structure[sample] = result.structure
        rest = keep & ~sample
        if rest.any() and result.envelope is not None:
            structure[rest] = structure_mask(label_points(pts[rest], self._ranges(rest), np.ones(rest.sum(), bool),
                                                          result.envelope, self._station_z(rest)))
        elif rest.any():  # ball fretting: a point is structure when its nearest sampled point is
            _, nearest = cKDTree(pts[sample]).query(pts[rest], workers=-1)
            structure[rest] = result.structure[nearest]
        result.structure = structure
        return result

    def _ranges(self, mask=slice(None)) -> np.ndarray:
        """Each point's range from its own station (once the points are registered they stay put)."""
        if self._point_ranges is None:
            origins = np.array(self.origins)[self.station_of_point]
            self._point_ranges = np.linalg.norm(self.points - origins, axis=1)
        return self._point_ranges[mask]

    def _station_z(self, mask=slice(None)) -> np.ndarray:
        """The height of each point's station in the model frame."""
        return np.array(self.origins)[self.station_of_point[mask], 2]

    def model_room(self) -> ModellingResult:
        if self.modelling is None:
            fit = self.remove_clutter().structure & self.sample
            pts, nrm = self.points, self.normals
            self.modelling = self._timed("modelling", 0.75, "Modelling the room", lambda: model_room(
                pts[fit], nrm[fit], self.floor_z, self.surfacing.envelope))
            found = self._timed("openings", 0.85, "Finding doors and windows", lambda: (
                detect_openings(self.modelling.model, pts, self.station_of_point, self.origins,
                                self.params.range_noise)))
            self.modelling.model.openings = found.openings
            self.openings = found
        return self.modelling

    def labels(self) -> np.ndarray:
        """Per-point labels from the stages run so far (see model.LABEL_NAMES)."""
        keep = self.remove_noise().keep
        model = self.modelling.model if self.modelling else (self.surfacing.envelope if self.surfacing else None)
        if model is None:
            return np.where(keep, CLUTTER, NOISE).astype(np.uint8)
        if self._labels is None or self._labels[0] is not model:
            self._labels = (model, label_points(self.points, self._ranges(), keep, model, self._station_z()))
        return self._labels[1]

    # -- Assurance -----------------------------------------------------------------------
    def assess(self, asbuilt=None) -> AssessmentResult:
        model = self.model_room().model
        asbuilt = asbuilt if asbuilt is not None else self.params.asbuilt
        labels = self.labels()
        noise_percent = 100.0 * np.count_nonzero(labels == NOISE) / len(labels)
        clutter = self.remove_clutter().clutter_percent_mesh
        self.assessment = self._timed("assessment", 0.95, "Assessing", lambda: assess(
            model, noise_percent, clutter, asbuilt))
        return self.assessment

    def review(self) -> list[dict]:
        """Every warning of the run, the stages run first: the scans' and the registration's, then the
        model's, its doors and windows' and the evidence's (confidence, weighed once)."""
        if self.confidence is None:
            if self.assessment is None:
                self.assess()
            labels = self.labels()
            self.warnings += sanity.check_model(self.modelling.model, self.points, labels) + self.openings.warnings()
            stations = np.array(self.origins)[self.station_of_point]
            self.confidence = self._timed("confidence", 0.97, "Weighing the evidence", lambda: assess_confidence(
                self.modelling.model, self.points, labels, stations, self._ranges(), self.params.range_noise))
            self.warnings += self.confidence.warnings
        return self.warnings

    def run_all(self) -> PipelineResult:
        start = time.perf_counter()
        self.review()
        labels = self.labels()
        self.progress(1.0, "Done")
        self.timings["total"] = time.perf_counter() - start
        from .report import build_report
        report = build_report(self, labels)
        stages = {"noise": self.noise, "registration": self.registration, "surfacing": self.surfacing,
                  "modelling": self.modelling, "assessment": self.assessment}
        return PipelineResult(self.modelling.model, self.points, labels, self.source, report, stages)
