"""NAME.report.html: the assessment of one conversion as a short page a person reads.

Built from the report dict that is NAME.report.json (noise %, clutter %,
accuracy per dimension, registration, stage times, the room's dimensions), its
figures shown as the report rounded them, in words a reader outside the
project follows, with the as-built plan SVG (labelled with the same figures)
embedded inline, so the page stands alone. The renders
(NAME.cutaway.png, NAME.interior.png, with their own colour legend) are linked
by name and show only when they were exported beside it; a missing one leaves
no placeholder.
"""
from __future__ import annotations

from html import escape

from ..core.model import RoomModel
from .plan import opening_width, plan_svg

STYLE = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;color:#222}"
         "table{border-collapse:collapse;margin:.5em 0 1.5em}td,th{border:1px solid #bbb;padding:.25em .6em;"
         "text-align:left}td.n{text-align:right}figure{display:inline-block;margin:0 1em 1em 0}"
         "svg{max-width:100%;height:auto}")


def report_html(report: dict, name: str) -> str:
    room = report["room"]
    sections = [f"<h1>{escape(name)}: PreSuRe assessment</h1>", _warnings(report), _scans(report), _room(room),
                _walls(room), _openings(room),
                _quality(report), _registration(report), _timings(report),
                "<h2>As-built plan</h2>", plan_svg(RoomModel.from_dict(room), name, figures=room), _renders(name)]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"/>"
            f"<title>{escape(name)} PreSuRe report</title><style>{STYLE}</style></head><body>\n"
            + "\n".join(s for s in sections if s) + "\n</body></html>\n")


def write_report_html(report: dict, path, name: str) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(report_html(report, name))


def _table(rows, head=None) -> str:
    def cell(v):
        numeric = isinstance(v, (int, float)) and not isinstance(v, bool)
        return f'<td class="n">{v}</td>' if numeric else f"<td>{escape(str(v))}</td>"  # as report.json has it
    header = "<tr>" + "".join(f"<th>{escape(h)}</th>" for h in head) + "</tr>" if head else ""
    body = "".join("<tr>" + "".join(cell(v) for v in row) + "</tr>" for row in rows)
    return f"<table>{header}{body}</table>"


def _scans(report) -> str:
    points = report.get("points", {})
    rows = [(scan, n) for scan, n in zip(report.get("scans", []), points.get("per_scan", []))]
    return "<h2>Scans</h2>" + _table(rows + [("raw points", points.get("raw", 0)),
                                             ("clean points", points.get("clean", 0))], ("scan", "points"))


def _room(room: dict) -> str:
    unknown = "unknown: no ceiling seen"
    rows = [("length (longer side of the smallest rectangle around the floor)", room["length"], "m"),
            ("width (its shorter side)", room["width"], "m"),
            ("height (floor to the highest ceiling)", unknown if room["height"] is None else room["height"], "m"),
            ("floor area, less the columns", room["floor_area"], "m²"),
            ("volume", unknown if room["volume"] is None else room["volume"], "m³"),
            ("ceiling levels", len(room["ceilings"]), ""), ("columns", len(room["columns"]), "")]
    if room["height"] is None:
        rows.append(("walls drawn to (the highest wall point seen)", room["wall_top_seen"], "m"))
    rows += [(f"wall {k} length" + ("" if w["observed"] else " (open side, not scanned)"), w["length"], "m")
             for k, w in enumerate(room["walls"])]
    if "confidence" in room:
        rows.append(("confidence: how far the scan supports the room (0 to 1)", room["confidence"], ""))
    note = ("<p>Partial scan: the room is closed along the edge of what the scanner saw.</p>"
            if room.get("partial") else "")
    return "<h2>Room</h2>" + note + _table(rows, ("dimension", "value", "unit"))


def _warnings(report) -> str:
    """What may be wrong, first: each warning as the command line printed it."""
    warnings = report.get("warnings", [])
    if not warnings:
        return ""
    items = "".join(f"<li>{escape(w['message'])}</li>" for w in warnings)
    return f"<h2>Warnings</h2><p>What the scan leaves in doubt:</p><ul>{items}</ul>"


def _walls(room: dict) -> str:
    walls = room["walls"]
    if not walls or "confidence" not in walls[0]:
        return ""
    rows = [(f"wall {k}", w["length"], w["seen"], w["confidence"]) for k, w in enumerate(walls)]
    return ("<h2>Walls</h2><p>Seen: the share of a wall's length the scan showed. Confidence: that share, "
            "times how closely its points fit it and how many there are (0 to 1).</p>"
            + _table(rows, ("wall", "length (m)", "seen", "confidence")))


def _openings(room: dict) -> str:
    openings = room.get("openings", [])
    if not openings:
        return "<h2>Doors and windows</h2><p>None found in the walls the scan saw.</p>"
    rows = [(o["kind"], f"wall {o['wall']}", round(opening_width(o), 4), o["sill"], o["head"]) for o in openings]
    return ("<h2>Doors and windows</h2><p>Found where the scanner's beams went through a wall or came back from "
            "nothing (glass); sill and head are heights above the floor.</p>"
            + _table(rows, ("kind", "in", "width (m)", "sill (m)", "head (m)")))


def _quality(report) -> str:
    rows = [("noise: points removed as measurement errors or seen beyond the room", report.get("noise_percent"), "%"),
            ("clutter: surface taken by furniture and objects (mesh, eq. 5.5)", report.get("clutter_percent"), "%"),
            ("clutter: share of the clean points on furniture and objects", report.get("clutter_percent_points"), "%")]
    assessment = report.get("assessment")
    text = "<h2>Assessment</h2>" + _table([r for r in rows if r[1] is not None], ("figure", "value", "unit"))
    if not assessment:
        return text + "<p>No as-built dimensions given (convert --asbuilt L W H), so no accuracy.</p>"
    per = assessment.get("accuracy_per_dimension", {})
    rows = [(dim, assessment["model"].get(dim), assessment["asbuilt"].get(dim), acc) for dim, acc in per.items()]
    rows.append(("mean", "", "", assessment.get("accuracy_percent")))
    return (text + "<p>Accuracy of a dimension: 100 × (1 − |model − as-built| / as-built).</p>"
            + _table(rows, ("dimension", "model (m)", "as-built (m)", "accuracy (%)")))


# report.json's registration figures, in words
REGISTRATION_WORDS = {
    "rotation_deg": ("turn of the second half scan beyond the 180° it was turned by hand", "°"),
    "translation_m": ("shift of the second half scan (x, y, z)", "m"),
    "residual_m": ("remaining misfit of the walls both halves see (RMS)", "m"),
    "inlier_points": ("points on the walls both halves see that the fit kept", "points"),
    "matched_walls": ("wall lines both halves see", "walls"),
    "fixed_directions": ("directions of the shift those walls fix (of 2)", ""),
    "free_bearing_deg": ("bearing along which they fix the shift worst, when worse than 5 mm", "°"),
    "shift_sd_m": ("uncertainty of the shift, weakest direction first (None: nothing fixes it)", "m"),
    "reference_walls": ("pairs of side walls the first estimate used", "walls"),
}

STAGE_WORDS = {"noise": "noise removal and levelling", "registration": "registration of the two halves",
               "surfacing": "surfacing (clutter removal)", "modelling": "reconstruction of the room",
               "assessment": "assessment", "total": "total"}


def _registration(report) -> str:
    reg = report.get("registration")
    if not reg:
        return "<h2>Registration</h2><p>One scan: nothing to register.</p>"
    rows = []
    for key, value in reg.items():
        words, unit = REGISTRATION_WORDS.get(key, (key, ""))
        rows.append((words, ", ".join(map(str, value)) if isinstance(value, list) else value, unit))
    return "<h2>Registration</h2>" + _table(rows, ("figure", "value", "unit"))


def _timings(report) -> str:
    rows = [(STAGE_WORDS.get(stage, stage), seconds) for stage, seconds in report.get("timings_s", {}).items()]
    return "<h2>Stage times</h2>" + _table(rows, ("stage", "seconds"))


def _renders(name) -> str:
    """The renders linked by name; a render not exported beside the page removes its figure when the browser
    finds no file, so the page shows what there is and no placeholder."""
    figures = []
    for view, caption in (("cutaway", "Cutaway, ceiling hidden"), ("interior", "Interior view from the station")):
        src = escape(f"{name}.{view}.png")
        figures.append(f'<figure><img src="{src}" alt="{caption}" width="480" onerror="this.parentNode.remove()"/>'
                       f"<figcaption>{caption}</figcaption></figure>")
    return ("<h2>Renders</h2><p>Shown when exported beside this page (convert --formats png for the cutaway, "
            "interior for the interior view).</p>" + "".join(figures))
