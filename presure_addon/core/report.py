"""NAME.report.json: the stable record of a conversion that other tools read."""
from __future__ import annotations

import numpy as np

from .model import CLUTTER, LABEL_NAMES, NOISE


def build_report(pipe, labels) -> dict:
    model = pipe.modelling.model
    raw = len(labels)
    clean = int(np.count_nonzero(labels != NOISE))
    surfacing = pipe.surfacing
    report = {
        "scans": [str(s.path) for s in pipe.scans],
        "points": {"raw": raw, "clean": clean, "per_scan": [len(s.points) for s in pipe.scans]},
        "noise_percent": round(100.0 * (raw - clean) / raw, 3),
        "clutter_percent": round(surfacing.clutter_percent_mesh, 3),
        "clutter_percent_points": round(100.0 * np.count_nonzero(labels == CLUTTER) / max(clean, 1), 3),
        "labels": {name: int(np.count_nonzero(labels == k)) for k, name in enumerate(LABEL_NAMES)},
        "stages": {
            "noise": pipe.noise.figures,
            "surfacing": surfacing.figures,
            "modelling": pipe.modelling.figures,
        },
        "room": model.to_dict(),
        "timings_s": {k: round(v, 4) for k, v in pipe.timings.items()},
        "warnings": list(pipe.warnings),
    }
    if pipe.confidence is not None:
        report["room"]["confidence"] = round(pipe.confidence.room, 3)
        for wall, evidence in zip(report["room"]["walls"], pipe.confidence.walls):
            wall["seen"] = round(evidence.seen, 3)
            wall["confidence"] = round(evidence.confidence, 3)
    if pipe.registered:  # the files' poses are the registration
        report["registration"] = {"from_file": True, "stations": len(pipe.stations),
                                  "centred_on": pipe.centre_station}
        seen = np.bincount(pipe.station_of_point, minlength=len(pipe.stations))
        report["stations"] = [{"scan": str(pipe.scans[k].path), "position_m": [round(float(v), 4) for v in at],
                               "model_frame_m": [round(float(v), 4) for v in origin], "points": int(n)}
                              for k, at, origin, n in zip(pipe.station_scan, pipe.stations, pipe.origins, seen)]
    elif pipe.registration is not None:
        report["registration"] = pipe.registration.figures
    if pipe.assessment is not None and pipe.assessment.accuracy_percent is not None:
        report["assessment"] = pipe.assessment.figures
    return report
