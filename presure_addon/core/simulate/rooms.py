"""Room models for the simulator, in a world frame with the floor at z = 0.

Each room is a 2.5-D interior: a footprint polygon, a main ceiling and optional
soffits (strips of lower ceiling along a wall), free-standing columns, and the
things a real room adds: furniture, radiators, skirting boards, windows (broken
blinds or glass), doors into a corridor and the world beyond the windows.
The five thesis rooms (Table 5.3) are rebuilt as closely as its text allows.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import geometry2d as g2
from ..errors import ParameterError
from ..model import CLUTTER, Ceiling, Column, RoomModel, Wall


@dataclass
class Box:
    """Box of plan size (sx, sy) centred at (cx, cy), rotated by yaw, from z0 to z1."""

    centre: tuple[float, float]
    size: tuple[float, float]
    z0: float
    z1: float
    yaw_deg: float = 0.0
    label: int = CLUTTER

    def plan_polygon(self) -> np.ndarray:
        return g2.rectangle_polygon(self.centre, self.size, np.radians(self.yaw_deg))


@dataclass
class Cylinder:
    centre: tuple[float, float]
    radius: float
    z0: float
    z1: float
    label: int = CLUTTER


@dataclass
class Opening:
    """A window or door in wall `wall` (edge index), from t0 to t1 metres along it, z0..z1."""

    wall: int
    t0: float
    t1: float
    z0: float
    z1: float
    kind: str  # "blinds" (broken blinds: some beams escape), "glass" (no return), "door"


@dataclass
class Soffit:
    """A lower ceiling over the part of the footprint within `depth` of wall `wall`."""

    wall: int
    depth: float
    height: float


@dataclass
class SimRoom:
    name: str
    description: str
    footprint: np.ndarray
    height: float
    station: np.ndarray
    heading_deg: float
    full: bool
    soffits: list[Soffit] = field(default_factory=list)
    columns: list[Box] = field(default_factory=list)
    furniture: list = field(default_factory=list)
    openings: list[Opening] = field(default_factory=list)
    radiators: bool = True
    skirting: bool = True
    turn_error_deg: float = 0.0  # hand-turn error of the second half
    turn_offset: tuple[float, float] = (0.0, 0.0)  # station shift of the second half
    tilts_deg: tuple = ((1.2, -0.7), (-0.9, 1.5))  # (pitch, roll) per half
    usage: str = ""

    def wall_frame(self, k):
        """Start point, unit direction and inward normal of footprint edge k."""
        p, q = self.footprint[k], self.footprint[(k + 1) % len(self.footprint)]
        t = (q - p) / np.linalg.norm(q - p)
        return p, t, np.array([-t[1], t[0]])

    def soffit_region(self, s: Soffit) -> tuple[np.ndarray, np.ndarray, float]:
        """(polygon, normal, offset): the soffit is where normal . p <= offset."""
        p, _, inward = self.wall_frame(s.wall)
        normal, offset = inward, float(inward @ p) + s.depth
        return g2.clip_half_plane(self.footprint, normal, offset), normal, offset

    def truth_model(self) -> RoomModel:
        """The as-built room in world coordinates."""
        ceilings, main = [], self.footprint
        for s in self.soffits:
            poly, normal, offset = self.soffit_region(s)
            ceilings.append(Ceiling(s.height, poly))
            main = g2.clip_half_plane(main, -normal, -offset)
        ceilings.insert(0, Ceiling(self.height, main))
        n = len(self.footprint)
        return RoomModel(
            footprint=self.footprint.copy(),
            floor_z=0.0,
            ceilings=ceilings,
            walls=[Wall((k, (k + 1) % n)) for k in range(n)],
            columns=[Column(c.plan_polygon()) for c in self.columns],
        )


def _desk(cx, cy, yaw=0.0, w=1.4, d=0.7):
    """A desk: top slab and two side panels (beams pass underneath, as in real rooms)."""
    yaw_r = np.radians(yaw)
    u = np.array([np.cos(yaw_r), np.sin(yaw_r)])
    parts = [Box((cx, cy), (w, d), 0.70, 0.74, yaw)]
    for side in (-1, 1):
        c = np.array([cx, cy]) + side * (w / 2 - 0.02) * u
        parts.append(Box(tuple(c), (0.03, d), 0.0, 0.70, yaw))
    return parts


def _chair(cx, cy, yaw=0.0):
    yaw_r = np.radians(yaw)
    back = np.array([cx, cy]) - 0.22 * np.array([np.cos(yaw_r), np.sin(yaw_r)])
    return [Box((cx, cy), (0.45, 0.45), 0.42, 0.48, yaw), Box(tuple(back), (0.04, 0.45), 0.48, 0.95, yaw),
            Cylinder((cx, cy), 0.03, 0.05, 0.42)]


def _room1():
    fp = np.array([[0, 0], [4.16, 0], [4.16, 3.5], [0, 3.5]], float)
    return SimRoom(
        "room1", "Thesis Room 1: empty one-person office, partial scan from against a wall",
        fp, 2.70, np.array([0.12, 1.75, 0.45]), 0.0, full=False,
        openings=[Opening(1, 0.8, 2.6, 0.9, 2.2, "glass"), Opening(2, 2.9, 3.8, 0.0, 2.05, "door")],
        radiators=False, usage="Research (Office)",
    )


def _room2():
    room = _room1()
    room.name = "room2"
    room.description = "Thesis Room 2: the same office, sparse: a cylindrical bin and a paper recycling box"
    room.furniture = [Cylinder((2.9, 0.55), 0.16, 0.0, 0.38), Box((3.5, 2.6), (0.32, 0.42), 0.0, 0.45, 15.0)]
    room.openings = [Opening(1, 0.8, 2.6, 0.9, 2.2, "blinds"), Opening(2, 2.9, 3.8, 0.0, 2.05, "door")]
    room.radiators = True
    return room


def _room3():
    length, width = 18.1, 5.4
    fp = np.array([[0, 0], [length, 0], [length, width], [0, width]], float)
    furniture = []
    for k in range(5):
        x = 2.5 + 3.2 * k
        furniture += _desk(x, 0.75, 0.0) + _chair(x, 1.45, 90.0)
        furniture += _desk(x, width - 0.75, 180.0) + _chair(x, width - 1.45, -90.0)
    furniture += [Box((9.0, width - 0.2), (1.8, 0.4), 0.0, 1.95, 0.0), Box((14.5, 0.22), (0.9, 0.42), 0.0, 1.1, 0.0),
                  Box((17.7, 2.7), (0.45, 1.2), 0.0, 1.3, 0.0)]
    return SimRoom(
        "room3", "Thesis Room 3: long complex lab of 18.1 m, partial scan from against the short wall",
        fp, 2.90, np.array([0.15, 2.6, 0.45]), 0.0, full=False, furniture=furniture,
        openings=[Opening(0, 1.5 + 3.5 * k, 3.0 + 3.5 * k, 0.95, 2.3, "blinds") for k in range(5)]
        + [Opening(2, 15.5, 16.4, 0.0, 2.1, "door")],
        soffits=[Soffit(2, 0.6, 2.55)], usage="Laboratory",
    )


def _room4():
    # L-shaped office; the station sees every wall (it stands where both legs meet).
    fp = np.array([[0, 0], [7.6, 0], [7.6, 3.6], [4.1, 3.6], [4.1, 6.3], [0, 6.3]], float)
    furniture = _desk(1.0, 0.45, 0.0) + _chair(1.0, 1.1, 90.0) + _desk(6.4, 0.45, 0.0) + _chair(6.4, 1.1, 90.0)
    furniture += _desk(0.45, 4.9, 90.0) + _chair(1.1, 4.9, 180.0)
    furniture += [Box((3.4, 6.08), (1.2, 0.42), 0.0, 1.85, 0.0), Box((7.38, 2.6), (0.42, 0.9), 0.0, 1.2, 0.0),
                  Cylinder((2.9, 0.3), 0.15, 0.0, 0.35), Box((3.7, 5.6), (0.35, 0.45), 0.0, 0.5, 0.0)]
    return SimRoom(
        "room4", "Thesis Room 4: complex full office, L-shaped, soffit over the window wall, broken blinds",
        fp, 2.75, np.array([2.4, 2.2, 0.45]), 10.0, full=True, furniture=furniture,
        openings=[Opening(0, 0.6, 2.4, 0.9, 2.1, "blinds"), Opening(0, 4.4, 6.6, 0.9, 2.1, "blinds"),
                  Opening(5, 1.0, 1.9, 0.0, 2.05, "door")],
        soffits=[Soffit(0, 0.55, 2.45)], turn_error_deg=3.2, turn_offset=(0.012, -0.008),
        usage="Research (Office)",
    )


def _room5():
    # Trapezium meeting room with a pillar near one corner (thesis Fig. 4.19 a, b).
    fp = np.array([[0, 0], [8.2, 0], [7.4, 6.1], [0.6, 6.1]], float)
    furniture = [Box((4.1, 3.0), (3.6, 1.3), 0.70, 0.75, 0.0), Box((2.6, 3.0), (0.1, 1.0), 0.0, 0.70, 0.0),
                 Box((5.6, 3.0), (0.1, 1.0), 0.0, 0.70, 0.0)]
    for k in range(4):
        furniture += _chair(2.7 + 0.95 * k, 1.9, 90.0) + _chair(2.7 + 0.95 * k, 4.1, -90.0)
    furniture += [Box((4.1, 5.85), (1.6, 0.45), 0.0, 0.9, 0.0), Box((0.75, 2.0), (0.4, 1.0), 0.0, 1.0, 82.5)]
    return SimRoom(
        "room5", "Thesis Room 5: trapezium meeting room with a pillar near a corner",
        fp, 2.85, np.array([4.2, 1.25, 0.45]), -5.0, full=True, furniture=furniture,
        columns=[Box((7.1, 0.95), (0.5, 0.5), 0.0, 2.85, 0.0, label=5)],
        openings=[Opening(0, 1.0, 3.2, 0.9, 2.2, "blinds"), Opening(0, 4.6, 6.8, 0.9, 2.2, "glass"),
                  Opening(2, 2.0, 2.9, 0.0, 2.1, "door")],
        turn_error_deg=-4.1, turn_offset=(-0.01, 0.015), usage="Meeting room",
    )


ROOMS = {"room1": _room1, "room2": _room2, "room3": _room3, "room4": _room4, "room5": _room5}


def get_room(name: str) -> SimRoom:
    try:
        return ROOMS[name]()
    except KeyError:
        raise ParameterError(f"unknown room {name!r}; known rooms: {', '.join(ROOMS)}") from None
