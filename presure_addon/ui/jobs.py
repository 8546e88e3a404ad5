"""The work behind the operators, without bpy: reading scans and running stages.

Operators gather their inputs from Blender on the main thread, hand a
`work(progress)` callable to a Job (run on a worker thread when invoked from
the UI, inline for scripts), and turn its plain result back into Blender data
on the main thread. Tests call these functions directly.
"""
import hashlib
import threading
from dataclasses import dataclass

import numpy as np

from ..blender.figures import STAGES, stage_figures
from ..core.io import read_scan
from ..core.model import NOISE, UNLABELLED
from ..core.pipeline import Pipeline, PipelineParams


class Cancelled(Exception):
    """Raised inside the work when the user pressed Esc."""


class Job:
    """Runs work(progress) once; progress(fraction, message) is safe to call from any thread."""

    def __init__(self, work):
        self.work = work
        self.fraction, self.message = 0.0, ""
        self.result = self.error = None
        self.cancelled = False
        self.finished = threading.Event()

    def progress(self, fraction, message=""):
        if self.cancelled:
            raise Cancelled()
        self.fraction, self.message = float(fraction), message

    def run(self):
        try:
            self.result = self.work(self.progress)
        except Exception as err:  # handed to the main thread, reported there
            self.error = err
        finally:
            self.finished.set()

    def start(self):
        threading.Thread(target=self.run, name="PreSuRe job", daemon=True).start()
        return self


def read_scans(paths, units="auto", axes=None):
    """work(progress) reading each path with the core's reader -> list of Scan."""
    def work(progress):
        scans = []
        for k, path in enumerate(paths):
            progress(k / len(paths), f"Reading {path}")
            scans.append(read_scan(path, units=units, axes=axes or None))
        progress(1.0, "Read")
        return scans
    return work


@dataclass
class StageOutput:
    """What one stage hands back to Blender."""

    stage: str
    figures: dict
    points: np.ndarray = None  # (M, 3) shown points, SCAN_A's levelled frame; None: figures only
    source: np.ndarray = None  # (M,) 0 = scan A, 1 = scan B
    labels: np.ndarray = None  # (M,) core labels, or UNLABELLED
    model: object = None  # RoomModel (modelling stage)
    warnings: tuple = ()  # the run's warning messages, with the assessment (Pipeline.review)


def run_stages(scans, params, stages, room_name=""):
    """work(progress) running `stages` (in STAGES order) -> list of StageOutput.

    Each stage's prerequisites run too, so a stage can be run alone. The Pipeline is kept per room
    while Blender runs and reused while the scans' points and the parameters are the same, so
    clicking through the stages one by one computes each stage once, as Run All does.
    """
    def work(progress):
        pipe, lock = _pipeline_for(room_name, scans, params)
        with lock:
            pipe.progress = progress
            outputs = [_run(pipe, stage) for stage in STAGES if stage in stages]
        progress(1.0, "Done")
        return outputs
    return work


_pipelines = {}  # room name -> (what it was made from, Pipeline, lock)


def forget_pipelines():
    """Drop every kept Pipeline (a file was opened: its rooms are other rooms)."""
    _pipelines.clear()


def _pipeline_for(room_name, scans, params):
    made_from = (tuple(_fingerprint(scan) for scan in scans), repr(sorted(params.items())))
    kept = _pipelines.get(room_name)
    if kept is None or kept[0] != made_from:
        kept = (made_from, Pipeline(list(scans), PipelineParams(**params)), threading.Lock())
        _pipelines[room_name] = kept
    return kept[1], kept[2]


def _fingerprint(scan):
    points = np.ascontiguousarray(scan.points)
    return str(scan.path), points.shape, hashlib.blake2b(points.tobytes(), digest_size=16).hexdigest()


def _run(pipe, stage):
    if stage == "assessment":
        figures = stage_figures(stage, pipe.assess())
        return StageOutput(stage, figures, warnings=tuple(w["message"] for w in pipe.review()))
    method = {"noise": pipe.remove_noise, "registration": pipe.register, "surfacing": pipe.remove_clutter,
              "modelling": pipe.model_room}[stage]
    result = method()
    if result is None:  # registration of a single scan: nothing to show
        return StageOutput(stage, {})
    labels = pipe.labels()
    if stage in ("noise", "registration"):  # only noise is known yet
        labels = np.where(labels == NOISE, NOISE, UNLABELLED)
    shown = np.ones(len(labels), bool) if stage == "noise" else labels != NOISE
    return StageOutput(stage, stage_figures(stage, result), pipe.points[shown], pipe.source[shown],
                       labels[shown].astype(np.uint8), getattr(result, "model", None))
