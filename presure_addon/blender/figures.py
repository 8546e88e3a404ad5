"""Stage figures as plain values, their headlines for the panel and status bar (no bpy).

Stage names are the core's: noise, registration, surfacing, modelling, assessment.
"""
import numpy as np

STAGES = ("noise", "registration", "surfacing", "modelling", "assessment")

# Per stage: title and the figures it headlines, (key, format).
HEADLINES = {
    "noise": ("Noise", (("noise_percent", "{:.1f} % of points removed"),)),
    "registration": ("Registration", (("rotation_deg", "rotation {:.2f}°"), ("residual_m", "residual {:.3f} m"))),
    "surfacing": ("Clutter", (("clutter_percent_points", "{:.1f} % of points"),
                              ("clutter_percent_mesh", "{:.1f} % of the mesh"))),
    "modelling": ("Model", (("height", "height {:.2f} m"), ("floor_area", "floor {:.2f} m²"))),
    "assessment": ("Assessment", (("accuracy_percent", "accuracy {:.1f} %"),)),
}


def stage_figures(stage, result):
    """The figures of one core stage result (None: no registration, one scan or registered stations) as plain values."""
    if result is None:
        return {}
    values = dict(result.figures)
    if stage == "modelling":  # the model's own measures, as the panel shows them
        summary = result.model.to_dict()
        values.update({k: summary[k] for k in ("length", "width", "height", "floor_area", "volume")})
    return plain(values)


def headline(stage, figures):
    return [fmt.format(figures[key]) for key, fmt in HEADLINES[stage][1]
            if isinstance(figures.get(key), (int, float))]


def summary(stage, figures):
    """One status-bar line."""
    if stage == "registration" and not figures:
        return "Registration: one scan, or stations registered in the file: nothing to register"
    return f"{HEADLINES[stage][0]}: {', '.join(headline(stage, figures)) or 'done'}"


def plain(value):
    """Plain Python values (custom properties and reports take no numpy types); None when unsupported."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items() if plain(v) is not None}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return value if isinstance(value, str) else None
