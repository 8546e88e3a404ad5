"""Assurance (thesis 5.5, Tables 6.1-6.4): noise %, clutter %, accuracy against as-built, times."""
from __future__ import annotations

from dataclasses import dataclass, field

from .errors import ParameterError
from .model import RoomModel


@dataclass
class AssessmentResult:
    figures: dict = field(default_factory=dict)

    @property
    def accuracy_percent(self):
        return self.figures.get("accuracy_percent")


def dimension_accuracy(model_value: float, asbuilt_value: float) -> float:
    """100 * (1 - |model - as-built| / as-built), the thesis's measure per dimension."""
    return 100.0 * (1.0 - abs(model_value - asbuilt_value) / asbuilt_value)


def check_asbuilt(asbuilt) -> tuple[float, float, float]:
    try:
        length, width, height = (float(v) for v in asbuilt)
    except (TypeError, ValueError):
        raise ParameterError(f"as-built dimensions must be three numbers L W H in metres (got {asbuilt!r})") from None
    for name, v in (("length", length), ("width", width), ("height", height)):
        if not 0.1 <= v <= 1000:
            raise ParameterError(f"as-built {name} must be between 0.1 and 1000 m (got {v})")
    return length, width, height


def assess(model: RoomModel, noise_percent: float, clutter_percent: float, asbuilt=None) -> AssessmentResult:
    figures = {"noise_percent": round(noise_percent, 3), "clutter_percent": round(clutter_percent, 3)}
    length, width = model.length_width
    # With no ceiling seen the height is unknown: it is neither reported nor scored.
    measured = {"length": length, "width": width, "height": model.height if model.ceiling_seen else None}
    figures["model"] = {k: None if v is None else round(v, 4) for k, v in measured.items()}
    if asbuilt is not None:
        ref = dict(zip(("length", "width", "height"), check_asbuilt(asbuilt)))
        per = {k: round(dimension_accuracy(measured[k], ref[k]), 3) for k in ref if measured[k] is not None}
        figures["asbuilt"] = ref
        figures["accuracy_per_dimension"] = per
        figures["accuracy_percent"] = round(sum(per.values()) / len(per), 3)
    return AssessmentResult(figures)
