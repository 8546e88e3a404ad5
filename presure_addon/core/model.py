"""The room model every stage builds towards and every exporter reads.

All coordinates are metres in SCAN_A's levelled frame: origin at the scanner's
optical centre, z up (the floor is horizontal), x forward of the first scan.
Polygons are (k, 2) float arrays, counter-clockwise, not closed (the last
vertex is not a copy of the first).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import geometry2d as g2

WALL_THICKNESS = 0.1  # m, a room's default wall thickness: a scan from inside cannot see it


@dataclass
class Ceiling:
    """One ceiling level: `height` above the floor over the plan region `polygon`."""

    height: float
    polygon: np.ndarray
    point_count: int = 0


@dataclass
class Wall:
    """Footprint edge from corner `corners[0]` to `corners[1]` (indices into the footprint).

    `observed` is False where the wall was closed along the scan's extent
    (a partial scan's open side) rather than fitted to points. A scan from
    inside sees only the wall's inner face, so `thickness` (outward of that
    face) is assumed, the room's WALL_THICKNESS unless edited.
    """

    corners: tuple[int, int]
    point_count: int = 0
    observed: bool = True
    thickness: float = WALL_THICKNESS


@dataclass
class Opening:
    """A door or window in wall `wall` (index into RoomModel.walls): from plan point `start` to `end` on the
    wall's line (in the wall's direction), `sill` to `head` metres above the floor. A door's sill is at the floor.

    A detected opening also carries, per edge, the distance between neighbouring beams where they meet the wall
    there (`spacing`: the scan places an edge to about that), and the edges it did not see (`unseen`: hidden
    behind something before the wall, so the opening reaches at least that far)."""

    kind: str  # "door" or "window"
    wall: int
    start: np.ndarray
    end: np.ndarray
    sill: float
    head: float
    spacing: dict[str, float] | None = None  # edge ("start", "end", "sill", "head") -> metres
    unseen: tuple[str, ...] = ()

    @property
    def width(self) -> float:
        return float(np.linalg.norm(np.asarray(self.end) - np.asarray(self.start)))

    @property
    def height(self) -> float:
        return self.head - self.sill

    def to_dict(self) -> dict:
        """report.json's room.openings entry."""
        entry = {"kind": self.kind, "wall": int(self.wall), "start": np.round(self.start, 4).tolist(),
                 "end": np.round(self.end, 4).tolist(), "sill": round(float(self.sill), 4),
                 "head": round(float(self.head), 4)}
        if self.spacing is not None:
            entry["spacing"] = {edge: round(float(m), 4) for edge, m in self.spacing.items()}
        if self.unseen:
            entry["unseen"] = list(self.unseen)
        return entry


@dataclass
class Column:
    polygon: np.ndarray
    point_count: int = 0


@dataclass
class RoomModel:
    footprint: np.ndarray
    floor_z: float
    ceilings: list[Ceiling]
    walls: list[Wall] = field(default_factory=list)
    columns: list[Column] = field(default_factory=list)
    partial: bool = False
    openings: list[Opening] = field(default_factory=list)
    # False when no ceiling was seen: `ceilings` is then one region at the highest wall point seen,
    # where the walls are drawn to, and the report gives no height and no volume.
    ceiling_seen: bool = True

    @property
    def height(self) -> float:
        """Highest ceiling above the floor (with no ceiling seen: the walls' drawn top)."""
        return max(c.height for c in self.ceilings)

    @property
    def corners(self) -> np.ndarray:
        return self.footprint

    def wall_plane(self, index: int) -> tuple[float, float, float, float]:
        """Plane (a, b, c, d) of wall `index`, a*x + b*y + c*z + d = 0, normal pointing into the room."""
        i, j = self.walls[index].corners
        p, q = self.footprint[i], self.footprint[j]
        t = (q - p) / np.linalg.norm(q - p)
        n = np.array([-t[1], t[0]])  # left of a CCW edge is inside
        return float(n[0]), float(n[1]), 0.0, float(-n @ p)

    def wall_length(self, index: int) -> float:
        i, j = self.walls[index].corners
        return float(np.linalg.norm(self.footprint[j] - self.footprint[i]))

    def wall_height(self, index: int) -> float:
        """Height of the ceiling over the wall's midpoint (walls under a soffit are lower)."""
        i, j = self.walls[index].corners
        mid = (self.footprint[i] + self.footprint[j]) / 2
        inward = np.array(self.wall_plane(index)[:2]) * 1e-3
        return self.ceiling_height_at(mid + inward)

    def outer_corners(self) -> np.ndarray:
        """The footprint offset outward, each edge by its wall's thickness: the walls' outer faces,
        corner by corner (mitred joints; indices stay the footprint's)."""
        fp = np.asarray(self.footprint, float)  # CCW by contract
        thickness = np.full(len(fp), WALL_THICKNESS)
        for wall in self.walls:  # edge k runs from corner k to corner k+1
            thickness[wall.corners[0]] = wall.thickness
        out = np.empty_like(fp)
        for k in range(len(fp)):
            prev, here, nxt = fp[k - 1], fp[k], fp[(k + 1) % len(fp)]
            lines = []
            for a, b, t in ((prev, here, thickness[k - 1]), (here, nxt, thickness[k])):
                d = (b - a) / np.linalg.norm(b - a)
                lines.append((a + np.array([d[1], -d[0]]) * t, d))  # right of a CCW edge = outside
            hit = g2.line_intersection(lines[0][0], lines[0][1], lines[1][0], lines[1][1])
            out[k] = lines[1][0] if hit is None else hit  # collinear neighbours: no mitre needed
        return out

    def ceiling_heights(self, xy) -> np.ndarray:
        """Ceiling height above the floor over each plan point (m, 2): the lowest region holding it."""
        xy = np.asarray(xy, float)
        heights = np.full(len(xy), self.height)
        claimed = np.zeros(len(xy), bool)
        for c in sorted(self.ceilings, key=lambda c: c.height):
            inside = ~claimed & g2.point_in_polygon(xy, c.polygon)
            heights[inside] = c.height
            claimed |= inside
        return heights

    def ceiling_height_at(self, xy) -> float:
        return float(self.ceiling_heights(np.asarray(xy, float)[None])[0])

    @property
    def length_width(self) -> tuple[float, float]:
        """Sides of the minimum-area rectangle around the footprint, length >= width."""
        _, (a, b), _ = g2.min_area_rectangle(self.footprint)
        return (max(a, b), min(a, b))

    @property
    def floor_area(self) -> float:
        """Net floor area: footprint minus column cross-sections."""
        return g2.polygon_area(self.footprint) - sum(g2.polygon_area(c.polygon) for c in self.columns)

    @property
    def volume(self) -> float:
        vol = sum(g2.polygon_area(c.polygon) * c.height for c in self.ceilings)
        for col in self.columns:
            centre = col.polygon.mean(axis=0)
            vol -= g2.polygon_area(col.polygon) * self.ceiling_height_at(centre)
        return vol

    def to_dict(self) -> dict:
        length, width = self.length_width
        seen = self.ceiling_seen
        room = {
            "footprint": np.round(self.footprint, 4).tolist(),
            "floor_z": round(float(self.floor_z), 4),
            "height": round(self.height, 4) if seen else None,
            "ceilings": [
                {"height": round(c.height, 4), "polygon": np.round(c.polygon, 4).tolist(), "points": c.point_count}
                for c in self.ceilings
            ] if seen else [],
            "columns": [np.round(c.polygon, 4).tolist() for c in self.columns],
            "walls": [
                {
                    "corners": list(w.corners),
                    "length": round(self.wall_length(k), 4),
                    "height": round(self.wall_height(k), 4),
                    "plane": [round(v, 6) for v in self.wall_plane(k)],
                    "points": w.point_count,
                    "observed": w.observed,
                    "thickness": round(float(w.thickness), 4),
                }
                for k, w in enumerate(self.walls)
            ],
            "openings": [o.to_dict() for o in self.openings],
            "length": round(length, 4),
            "width": round(width, 4),
            "floor_area": round(self.floor_area, 4),
            "volume": round(self.volume, 4) if seen else None,
            "partial": bool(self.partial),
        }
        if not seen:
            room["wall_top_seen"] = round(self.height, 4)
        return room

    @classmethod
    def from_dict(cls, d: dict) -> "RoomModel":
        fp = np.asarray(d["footprint"], float)
        seen = d.get("height") is not None
        ceilings = ([Ceiling(float(c["height"]), np.asarray(c["polygon"], float), c.get("points", 0))
                     for c in d["ceilings"]] if seen else [Ceiling(float(d["wall_top_seen"]), fp)])
        walls = [Wall(tuple(w["corners"]), w.get("points", 0), w.get("observed", True),
                      float(w.get("thickness", WALL_THICKNESS))) for w in d.get("walls", [])]
        if not walls:
            n = len(fp)
            walls = [Wall((k, (k + 1) % n)) for k in range(n)]
        return cls(
            footprint=fp,
            floor_z=float(d["floor_z"]),
            ceilings=ceilings,
            walls=walls,
            columns=[Column(np.asarray(c, float)) for c in d.get("columns", [])],
            partial=bool(d.get("partial", False)),
            openings=[Opening(o["kind"], int(o["wall"]), np.asarray(o["start"], float), np.asarray(o["end"], float),
                              float(o["sill"]), float(o["head"]), o.get("spacing"), tuple(o.get("unseen", ())))
                      for o in d.get("openings", [])],
            ceiling_seen=seen,
        )


# Per-point labels written to NAME.labels.txt and used by the simulator's truth.
NOISE, CLUTTER, FLOOR, CEILING, WALL, COLUMN = range(6)
LABEL_NAMES = ("noise", "clutter", "floor", "ceiling", "wall", "column")
UNLABELLED = len(LABEL_NAMES)  # label of points no stage has classified yet
