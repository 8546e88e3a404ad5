"""2D as-built plan as SVG (thesis Fig. 7.1a, 7.3): the footprint to scale, dimensioned.

Drawn in millimetres of paper at a standard scale (1:`scale`), plan x to the
right and plan y up, so the drawing reads like the top view of SCAN_A's
levelled frame. Each wall carries its length, the title block the room's
length, width, height, floor area and volume. Walls are drawn solid with
their thickness outward of the scanned face (the footprint); columns are
hatched; lower ceiling levels are dashed with their height, drawn over the
floor; the station (scanner origin) is marked with an arrow along the scan's +x
direction (the frame has no north). Figures are the report's (report.json's
"room"), printed to the centimetre, so the plan and the report agree.

The footprint polygon has id "footprint" and data-scale; each wall label has
class "wall-length" and data-wall = its index, so tools can read the plan back.
"""
from __future__ import annotations

from xml.sax.saxutils import escape

import numpy as np

from ..core import geometry2d as g2
from ..core.model import RoomModel

STANDARD_SCALES = (20, 25, 50, 100, 200, 500)
DRAWING_MM = (250.0, 160.0)  # the area the footprint must fit (A4 landscape less margins)
MARGIN_MM = 25.0
TITLE_MM = 32.0  # height of the title block under the drawing


def choose_scale(model: RoomModel) -> int:
    """The largest standard scale (smallest 1:n) at which the footprint fits DRAWING_MM."""
    span = np.ptp(model.footprint, axis=0) * 1000.0
    return next((s for s in STANDARD_SCALES if span[0] / s <= DRAWING_MM[0] and span[1] / s <= DRAWING_MM[1]),
                STANDARD_SCALES[-1])


def plan_svg(model: RoomModel, name: str, scale: int | None = None, figures: dict | None = None) -> str:
    """The plan of `model` as an SVG document (text), labelled with `figures` (report.json's "room";
    by default the model's own, rounded as the report rounds them)."""
    return _Plan(model, name, scale or choose_scale(model), figures or model.to_dict()).svg()


def write_plan(model: RoomModel, path, name: str, scale: int | None = None) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(plan_svg(model, name, scale))


def opening_width(entry: dict) -> float:
    """Width of a report.json room.openings entry, from its (rounded) ends: what the plan and the report print."""
    return float(np.linalg.norm(np.subtract(entry["end"], entry["start"])))


def _fmt(v: float) -> str:
    return f"{v:.2f}"


class _Plan:
    def __init__(self, model, name, scale, figures):
        self.model, self.name, self.scale, self.figures = model, name, scale, figures
        self.mm_per_m = 1000.0 / scale
        self.low = model.footprint.min(axis=0)
        span = np.ptp(model.footprint, axis=0) * self.mm_per_m
        self.width = max(span[0], 120.0) + 2 * MARGIN_MM
        self.drawing_height = span[1] + 2 * MARGIN_MM
        self.top = model.footprint[:, 1].max()
        self.elements: list[str] = []

    def paper(self, xy) -> np.ndarray:
        """Plan metres -> paper millimetres (SVG y grows downwards)."""
        xy = np.atleast_2d(np.asarray(xy, float))
        return np.column_stack([MARGIN_MM + (xy[:, 0] - self.low[0]) * self.mm_per_m,
                                MARGIN_MM + (self.top - xy[:, 1]) * self.mm_per_m])

    def points_attr(self, polygon) -> str:
        return " ".join(f"{_fmt(x)},{_fmt(y)}" for x, y in self.paper(polygon))

    def text(self, xy, label, size=3.5, anchor="middle", angle=0.0, **attrs):
        x, y = xy
        extra = "".join(f' {k.replace("_", "-")}="{escape(str(v))}"' for k, v in attrs.items())
        rotate = f' transform="rotate({_fmt(angle)} {_fmt(x)} {_fmt(y)})"' if angle else ""
        self.elements.append(f'<text x="{_fmt(x)}" y="{_fmt(y)}" font-size="{size}" text-anchor="{anchor}"'
                             f'{rotate}{extra}>{escape(label)}</text>')

    def svg(self) -> str:
        # Painted in order: the floor, the walls on it, then what lies over the floor (columns, soffits).
        self.elements.append(f'<polygon id="footprint" data-scale="{self.scale}" points="'
                             f'{self.points_attr(self.model.footprint)}" fill="#f4f1ea" stroke="#000" '
                             f'stroke-width="0.35"/>')
        self.walls()
        self.columns()
        self.ceiling_levels()
        self.wall_lengths()
        self.station_arrow()
        self.scale_bar()
        self.title_block()
        height = self.drawing_height + TITLE_MM
        head = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{_fmt(self.width)}mm" height="{_fmt(height)}mm" '
                f'viewBox="0 0 {_fmt(self.width)} {_fmt(height)}" font-family="sans-serif">')
        defs = ('<defs><pattern id="hatch" width="2" height="2" patternUnits="userSpaceOnUse" '
                'patternTransform="rotate(45)"><line x1="0" y1="0" x2="0" y2="2" stroke="#000" '
                'stroke-width="0.3"/></pattern></defs>')
        return "\n".join([head, f"<title>{escape(self.name)} as-built plan 1:{self.scale}</title>", defs,
                          *self.elements, "</svg>"]) + "\n"

    def ceiling_levels(self):
        """Lower ceiling levels (soffits) as dashed outlines with their height."""
        top = self.model.height
        for c in self.model.ceilings:
            if c.height < top - 1e-6:
                self.elements.append(f'<polygon class="ceiling-level" points="{self.points_attr(c.polygon)}" '
                                     f'fill="none" stroke="#555" stroke-width="0.35" stroke-dasharray="2 1"/>')
                self.text(self.paper(np.asarray(c.polygon).mean(axis=0))[0], f"ceiling {c.height:.2f} m", 2.8,
                          fill="#555")

    def walls(self):
        """Each wall solid from its scanned face (the footprint edge) out to its thickness, broken at its
        openings, which get their drafting symbols: a door's leaf and swing, a window's frame and glass."""
        m, outer = self.model, self.model.outer_corners()
        for k, wall in enumerate(m.walls):
            i, j = wall.corners
            p, q = m.footprint[i], m.footprint[j]
            length = m.wall_length(k)
            along, out = (q - p) / length, -np.array(m.wall_plane(k)[:2])
            spans = sorted((float((o.start - p) @ along), float((o.end - p) @ along)) for o in m.openings
                           if o.wall == k)
            cuts = [0.0] + [t for span in spans for t in span] + [length]
            # the open side was never seen: an outline, dashed
            look = 'fill="#444"' if wall.observed else 'fill="none" stroke-dasharray="1 1"'
            for a, b in zip(cuts[::2], cuts[1::2]):
                inner_a, inner_b = p + a * along, p + b * along
                outer_a = outer[i] if a == 0.0 else inner_a + out * wall.thickness
                outer_b = outer[j] if b == length else inner_b + out * wall.thickness
                section = np.array([inner_a, inner_b, outer_b, outer_a])
                self.elements.append(f'<polygon class="wall" data-wall="{k}" points="{self.points_attr(section)}" '
                                     f'{look} stroke="#000" stroke-width="0.25"/>')
        for index, opening in enumerate(m.openings):
            (self.door if opening.kind == "door" else self.window)(index, opening)

    def door(self, index, opening):
        """The leaf open square to the wall, hinged at the opening's start, and its quarter-circle swing."""
        m = self.model
        start, end = np.asarray(opening.start, float), np.asarray(opening.end, float)
        inward = np.array(m.wall_plane(opening.wall)[:2])
        leaf_end = start + inward * opening.width
        (s, e, l), r = self.paper([start, end, leaf_end]), opening.width * self.mm_per_m
        # SVG's positive sweep turns clockwise as the page shows it, and the page shows the plan (+y up):
        # clockwise in plan from the leaf to the jamb about the hinge
        sweep = 1 if g2.cross(start, leaf_end, end) < 0 else 0
        self.elements.append(
            f'<path class="door" data-opening="{index}" d="M {_fmt(s[0])} {_fmt(s[1])} L {_fmt(l[0])} {_fmt(l[1])} '
            f'A {_fmt(r)} {_fmt(r)} 0 0 {sweep} {_fmt(e[0])} {_fmt(e[1])}" fill="none" stroke="#000" '
            f'stroke-width="0.3"/>')

    def window(self, index, opening):
        """Frame lines on both faces of the wall and the glass along its middle."""
        m = self.model
        start, end = np.asarray(opening.start, float), np.asarray(opening.end, float)
        thickness = m.walls[opening.wall].thickness
        out = -np.array(m.wall_plane(opening.wall)[:2])
        lines = []
        for depth in (0.0, thickness / 2, thickness):
            a, b = self.paper([start + out * depth, end + out * depth])
            lines.append(f"M {_fmt(a[0])} {_fmt(a[1])} L {_fmt(b[0])} {_fmt(b[1])}")
        for end_point in (start, end):  # the jambs
            a, b = self.paper([end_point, end_point + out * thickness])
            lines.append(f"M {_fmt(a[0])} {_fmt(a[1])} L {_fmt(b[0])} {_fmt(b[1])}")
        self.elements.append(f'<path class="window" data-opening="{index}" d="{" ".join(lines)}" fill="none" '
                             f'stroke="#000" stroke-width="0.25"/>')

    def columns(self):
        for k, col in enumerate(self.model.columns):
            self.elements.append(f'<polygon class="column" data-column="{k}" points="{self.points_attr(col.polygon)}" '
                                 f'fill="url(#hatch)" stroke="#000" stroke-width="0.5"/>')

    def wall_lengths(self):
        """Each wall's scanned length outside the room, beyond the wall's outer face, along it, upright."""
        outer = self.model.outer_corners()
        for k, wall in enumerate(self.model.walls):
            i, j = wall.corners
            p, q = self.paper(outer[[i, j]])
            d = (q - p) / np.linalg.norm(q - p)
            outward = np.array([-d[1], d[0]])  # a CCW plan edge runs clockwise on paper (y flipped): outside is left
            angle = np.degrees(np.arctan2(d[1], d[0]))
            if angle > 90 or angle <= -90:  # keep text upright
                angle -= 180 if angle > 0 else -180
            size = 3.5
            # 1.5 mm clear of the wall; the text's body lies above its baseline, so a text whose up points
            # into the room has its baseline a body height further out
            up = np.array([np.sin(np.radians(angle)), -np.cos(np.radians(angle))])  # text's up on paper
            spot = (p + q) / 2 + outward * (1.5 + (0.75 * size if up @ outward < 0 else 0.0))
            kind = "" if wall.observed else " (open side)"
            self.text(spot, f"{self.figures['walls'][k]['length']:.2f} m{kind}", size, angle=angle,
                      **{"class": "wall-length", "data_wall": k})
            # each opening's width on a second row, further out, at its middle
            row = outward * (1.5 + 1.25 * size + (0.75 * size if up @ outward < 0 else 0.0))
            for index, opening in enumerate(self.model.openings):
                if opening.wall == k:
                    middle = self.paper((np.asarray(opening.start) + np.asarray(opening.end)) / 2)[0]
                    across = outward * (self.model.walls[k].thickness * self.mm_per_m)
                    width = opening_width(self.figures["openings"][index])
                    self.text(middle + across + row, f"{width:.2f}", 2.8,
                              angle=angle, **{"class": "opening-width", "data_opening": index})

    def station_arrow(self):
        """The scanner station and the scan's +x direction, the plan's only fixed bearing."""
        (x, y), = self.paper([0.0, 0.0])
        self.elements.append(f'<circle class="station" cx="{_fmt(x)}" cy="{_fmt(y)}" r="1.2" fill="#c00"/>')
        self.elements.append(f'<path class="scan-direction" d="M {_fmt(x)} {_fmt(y)} h 12 m -3 -2 l 3 2 l -3 2" '
                             f'fill="none" stroke="#c00" stroke-width="0.5"/>')
        self.text((x + 14, y + 1.2), "scan +x", 2.8, anchor="start", fill="#c00")

    def scale_bar(self):
        """A bar of whole metres near 40 mm long, in alternating 1-unit segments."""
        metres = max(1, int(round(40.0 / self.mm_per_m)))
        step = 1 if metres <= 5 else (5 if metres <= 25 else 10)
        metres = max(step, metres // step * step)
        x0, y0 = MARGIN_MM, self.drawing_height + 6.0
        for k in range(metres // step):
            fill = "#000" if k % 2 == 0 else "#fff"
            self.elements.append(f'<rect class="scale-bar" x="{_fmt(x0 + k * step * self.mm_per_m)}" y="{_fmt(y0)}" '
                                 f'width="{_fmt(step * self.mm_per_m)}" height="1.5" fill="{fill}" stroke="#000" '
                                 f'stroke-width="0.2"/>')
        self.text((x0, y0 + 5), "0", 2.8)
        self.text((x0 + metres * self.mm_per_m, y0 + 5), f"{metres} m", 2.8, **{"class": "scale-bar-length"})

    def title_block(self):
        f = self.figures
        x, y = MARGIN_MM, self.drawing_height + 17.0
        self.text((x, y), f"{self.name} — as-built plan, scale 1:{self.scale}", 4.2, anchor="start",
                  **{"class": "title"})
        height, volume = ((f"height {f['height']:.2f} m", f", volume {f['volume']:.2f} m³") if f["height"] is not None
                          else (f"height unknown (no ceiling seen; walls drawn to {f['wall_top_seen']:.2f} m)", ""))
        self.text((x, y + 6), f"length {f['length']:.2f} m, width {f['width']:.2f} m, {height}, "
                  f"floor area {f['floor_area']:.2f} m²{volume}", 3.2, anchor="start", **{"class": "dimensions"})
        if self.model.partial:
            self.text((x, y + 11), "partial scan: the open side is closed along the scan's extent", 2.8,
                      anchor="start")
