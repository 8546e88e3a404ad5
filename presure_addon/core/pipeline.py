"""The PreSuRe pipeline, stage by stage: Pre (noise, levelling, registration), Su (clutter), Re (model), assurance.

`Pipeline` keeps the state between stages so each can be run, inspected and
compared on its own (the Blender panel runs them one by one); each method
runs the stages before it when they have not run yet.

Noise removal and the final labels see every point. The fitting in between
(normals, levelling, registration, surface detection, the model) sees a
random sample of at most `model_points` clean points: a room's planes are
fixed long before millions of points, and this keeps large scans near O(n).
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
    # whose origin is not the scanner. None: at the origin. The model's frame is centred there.
    stations: tuple | None = None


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


def _station_of(scan):
    """The scanner's position a scan file records (E57), else the origin."""
    if scan.stations is None:
        return (0.0, 0.0, 0.0)
    if len(scan.stations) > 1:
        raise ParameterError(f"{scan.path}: {len(scan.stations)} stations in one file; a room from several "
                             "stations at once is not supported yet: export one scan per station")
    return tuple(float(v) for v in scan.stations[0])


class Pipeline:
    def __init__(self, scans, params: PipelineParams | None = None, progress=None):
        if not 1 <= len(scans) <= 2:
            raise ParameterError(f"a room is one scan or two half scans (got {len(scans)})")
        self.scans = list(scans)
        self.params = params or PipelineParams()
        if self.params.stations is not None and len(self.params.stations) != len(self.scans):
            raise ParameterError(f"one station per scan: {len(self.params.stations)} given for "
                                 f"{len(self.scans)} scans")
        if self.params.stations is None and any(s.stations is not None for s in self.scans):
            self.params = dataclasses.replace(self.params, stations=tuple(_station_of(s) for s in self.scans))
        self.progress = progress or (lambda fraction, message: None)
        self.timings: dict[str, float] = {}
        self.source = np.concatenate([np.full(len(s.points), k, np.uint8) for k, s in enumerate(self.scans)])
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
        halves = []
        rng = np.random.default_rng(self.params.seed)
        share = self.params.model_points / max(len(self.source), 1)
        stations = self.params.stations or [np.zeros(3)] * len(self.scans)
        for scan, station in zip(self.scans, stations):
            # Every range-dependent tolerance, beam direction and the free space a beam crosses
            # is measured from the scanner: move it to the origin.
            points = scan.points - np.asarray(station, float)
            grid = (scan.extra["column"], scan.extra["row"]) if {"column", "row"} <= scan.extra.keys() else None
            noise = noise_stage.remove_noise(points, method=self.params.noise_method,
                                             range_noise=self.params.range_noise, grid=grid)
            keep = noise.keep
            if np.count_nonzero(keep) < 100:
                raise PipelineError(f"{scan.path}: only {np.count_nonzero(keep)} points left after noise removal")
            sample = keep & (rng.random(len(keep)) < share) if share < 1 else keep
            picked = points[sample]
            # The noise stage has found the beams beside every point: the same normals, without a second search.
            normals = (estimate_normals(picked) if noise.beside is None
                       else estimate_normals_beside(points, noise.beside, sample))
            lev = level(picked, normals)
            all_normals = np.zeros_like(points)
            all_normals[sample] = normals @ lev.rotation.T
            halves.append(_Half(points @ lev.rotation.T, all_normals, lev.floor_z, keep, sample,
                                lev.tilt_deg))
        self._halves = halves
        return noise_stage.NoiseResult(np.concatenate([h.keep for h in halves]), self.params.noise_method,
                                       [h.tilt_deg for h in halves])

    def register(self) -> RegistrationResult | None:
        self.remove_noise()
        if len(self.scans) == 1 or self._registered:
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
        self.register()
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
        pts, nrm, src = self.points, self.normals, self.source
        result = remove_clutter(pts[sample], nrm[sample], self.floor_z, src[sample], self.origins,
                                self.params.clutter_method, self.params.radius)
        structure = np.zeros(len(keep), bool)
        structure[sample] = result.structure
        rest = keep & ~sample
        if rest.any() and result.envelope is not None:
            structure[rest] = structure_mask(label_points(pts[rest], self._ranges(rest), np.ones(rest.sum(), bool),
                                                          result.envelope))
        elif rest.any():  # ball fretting: a point is structure when its nearest sampled point is
            _, nearest = cKDTree(pts[sample]).query(pts[rest], workers=-1)
            structure[rest] = result.structure[nearest]
        result.structure = structure
        return result

    def _ranges(self, mask=None) -> np.ndarray:
        mask = np.ones(len(self.source), bool) if mask is None else mask
        origins = np.array(self.origins)[self.source[mask]]
        return np.linalg.norm(self.points[mask] - origins, axis=1)

    def model_room(self) -> ModellingResult:
        if self.modelling is None:
            fit = self.remove_clutter().structure & self.sample
            pts, nrm = self.points, self.normals
            self.modelling = self._timed("modelling", 0.75, "Modelling the room", lambda: model_room(
                pts[fit], nrm[fit], self.floor_z, self.surfacing.envelope))
            found = self._timed("openings", 0.85, "Finding doors and windows", lambda: (
                detect_openings(self.modelling.model, pts, self.source, self.origins, self.params.range_noise)))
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
            self._labels = (model, label_points(self.points, self._ranges(), keep, model))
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

    def run_all(self) -> PipelineResult:
        start = time.perf_counter()
        self.assess()
        labels = self.labels()
        self.warnings += sanity.check_model(self.modelling.model, self.points, labels) + self.openings.warnings()
        stations = np.array(self.origins)[self.source]
        self.confidence = self._timed("confidence", 0.97, "Weighing the evidence", lambda: assess_confidence(
            self.modelling.model, self.points, labels, stations, self._ranges(), self.params.range_noise))
        self.warnings += self.confidence.warnings
        self.progress(1.0, "Done")
        self.timings["total"] = time.perf_counter() - start
        from .report import build_report
        report = build_report(self, labels)
        stages = {"noise": self.noise, "registration": self.registration, "surfacing": self.surfacing,
                  "modelling": self.modelling, "assessment": self.assessment}
        return PipelineResult(self.modelling.model, self.points, labels, self.source, report, stages)
