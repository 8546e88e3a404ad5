"""The PreSuRe pipeline, stage by stage: Pre (noise, levelling, registration), Su (clutter), Re (model), assurance.

`Pipeline` keeps the state between stages so each can be run, inspected and
compared on its own (the Blender panel runs them one by one); each method
runs the stages before it when they have not run yet.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import noise as noise_stage
from .assessment import AssessmentResult, assess
from .errors import ParameterError, PipelineError
from .labels import label_points
from .levelling import level
from .model import CLUTTER, NOISE, RoomModel
from .modelling import ModellingResult, model_room
from .normals import estimate_normals
from .registration import RegistrationResult, register_halves
from .surfacing import SurfacingResult, remove_clutter


@dataclass
class PipelineParams:
    noise_method: str = "neighbourhood"
    clutter_method: str = "structure"
    radius: float | None = None  # ball radius rho; chosen from the scan when None
    asbuilt: tuple | None = None  # (length, width, height) in metres from a 2D as-built drawing


@dataclass
class _Half:
    """One scan after preprocessing: all its points and normals levelled (then registered)."""

    points: np.ndarray
    normals: np.ndarray  # zero where the noise stage removed the point
    floor_z: float
    keep: np.ndarray
    tilt_deg: float


@dataclass
class PipelineResult:
    model: RoomModel
    points: np.ndarray
    labels: np.ndarray
    source: np.ndarray
    report: dict
    stages: dict = field(default_factory=dict)


class Pipeline:
    def __init__(self, scans, params: PipelineParams | None = None, progress=None):
        if not 1 <= len(scans) <= 2:
            raise ParameterError(f"a room is one scan or two half scans (got {len(scans)})")
        self.scans = list(scans)
        self.params = params or PipelineParams()
        self.progress = progress or (lambda fraction, message: None)
        self.timings: dict[str, float] = {}
        self.source = np.concatenate([np.full(len(s.points), k, np.uint8) for k, s in enumerate(self.scans)])
        self._halves: list[_Half] | None = None
        self.noise: noise_stage.NoiseResult | None = None
        self.registration: RegistrationResult | None = None
        self._registered = False
        self._stack = None  # points and normals of all halves, once registered
        self.surfacing: SurfacingResult | None = None
        self.modelling: ModellingResult | None = None
        self.assessment: AssessmentResult | None = None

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
        halves = []
        for scan in self.scans:
            keep = noise_stage.remove_noise(scan.points, method=self.params.noise_method).keep
            clean = scan.points[keep]
            if len(clean) < 100:
                raise PipelineError(f"{scan.path}: only {len(clean)} points left after noise removal")
            normals = estimate_normals(clean)
            lev = level(clean, normals)
            all_normals = np.zeros_like(scan.points)
            all_normals[keep] = normals @ lev.rotation.T
            halves.append(_Half(scan.points @ lev.rotation.T, all_normals, lev.floor_z, keep, lev.tilt_deg))
        self._halves = halves
        return noise_stage.NoiseResult(np.concatenate([h.keep for h in halves]), self.params.noise_method,
                                       [h.tilt_deg for h in halves])

    def register(self) -> RegistrationResult | None:
        self.remove_noise()
        if len(self.scans) == 1 or self._registered:
            return self.registration
        a, b = self._halves
        self.registration = self._timed("registration", 0.3, "Registering halves", lambda: register_halves(
            a.points[a.keep], a.normals[a.keep], a.floor_z, b.points[b.keep], b.normals[b.keep], b.floor_z))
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
            keep = self.remove_noise().keep
            pts, nrm, src = self.points, self.normals, self.source
            result = self._timed("surfacing", 0.5, "Removing clutter", lambda: remove_clutter(
                pts[keep], nrm[keep], self.floor_z, src[keep], self.origins, self.params.clutter_method,
                self.params.radius))
            structure = np.zeros(len(keep), bool)
            structure[keep] = result.structure
            result.structure = structure
            self.surfacing = result
        return self.surfacing

    def model_room(self) -> ModellingResult:
        if self.modelling is None:
            structure = self.remove_clutter().structure
            pts, nrm = self.points, self.normals
            self.modelling = self._timed("modelling", 0.75, "Modelling the room", lambda: model_room(
                pts[structure], nrm[structure], self.floor_z, self.surfacing.envelope))
        return self.modelling

    def labels(self) -> np.ndarray:
        """Per-point labels from the stages run so far (see model.LABEL_NAMES)."""
        keep = self.remove_noise().keep
        model = self.modelling.model if self.modelling else (self.surfacing.envelope if self.surfacing else None)
        if model is None:
            return np.where(keep, CLUTTER, NOISE).astype(np.uint8)
        ranges = np.linalg.norm(self.points - np.array(self.origins)[self.source], axis=1)
        return label_points(self.points, ranges, keep, model)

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
        self.progress(1.0, "Done")
        self.timings["total"] = time.perf_counter() - start
        from .report import build_report
        report = build_report(self, labels)
        stages = {"noise": self.noise, "registration": self.registration, "surfacing": self.surfacing,
                  "modelling": self.modelling, "assessment": self.assessment}
        return PipelineResult(self.modelling.model, self.points, labels, self.source, report, stages)
