"""A room scanned from several stations, each a full turn of the rig, posed in the room's world frame.

A terrestrial scanner set up at several places of one room, its scans registered into one frame:
what a multi-station E57 holds. Each station turns the rig once about one place (two halves, the
second turned by 180 degrees plus the room's hand-turn error, with no shift between them), at its
own height and heading. Every half keeps its pose (rotation, origin), so its points in the world
frame are points @ rotation.T + origin, and its true labels.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .raycast import build_scene
from .rooms import SimRoom
from .scanner import HalfScan, RigParams, scan_half

# Room 5 (the trapezium): by the window wall, and in the two far corners by the door, tripods of
# three heights; each sees the whole room, which is convex. (station x, y, z in metres, heading degrees)
ROOM5_STATIONS = (((4.2, 1.25, 0.45), -5.0), ((1.6, 4.8, 0.55), 60.0), ((6.6, 4.6, 0.40), 200.0))
# The L office of room_classes.py: its own station where the legs meet, which sees the whole L, and
# one in the far leg, which does not see the first leg's far end.
L_OFFICE_STATIONS = (((3.1, 2.9, 0.45), 33.0), ((2.0, 6.0, 0.50), 120.0))


def scan_from_stations(room: SimRoom, stations, seed: int = 100, rig: RigParams = RigParams()) -> list[HalfScan]:
    """The halves of a full turn at each of `stations` ((x, y, z), heading_deg), in order."""
    scene = build_scene(room)
    halves = []
    for k, (station, heading) in enumerate(stations):
        here = dataclasses.replace(room, station=np.array(station, float), heading_deg=heading,
                                   turn_offset=(0.0, 0.0))
        halves += [scan_half(here, half, seed + 2 * k + half, rig, scene) for half in (0, 1)]
    return halves
