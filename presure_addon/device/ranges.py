"""Ranges for the simulated PLS, ray-cast from a room of core.simulate.

The simulated scanner stands as the core's simulated rig does (core.simulate.scanner.half_pose:
the room's station and heading, the platform's tilt, and for the second half the hand-turn of
about 180 deg with its error), so a captured sweep and the core's own simulation of the same
half agree. Each fan is the vertical fan of core.scan_geometry at the servo's current angle.
"""
from __future__ import annotations

import numpy as np

from ..core.scan_geometry import beam_directions
from ..core.simulate.raycast import build_scene, trace
from ..core.simulate.scanner import RigParams, half_pose
from .measurement import beam_angles


class RoomRanges:
    """Ranges (m, inf = no return) of the fan at `pan_deg` in `half` 0 or 1 of a room, with range noise."""

    def __init__(self, room, cast=None, values: int = 180, mount_forward_m: float = 0.0,
                 range_sigma: tuple[float, float] = RigParams().range_sigma, seed: int = 0):
        """`cast(room, origins, dirs) -> (ranges, labels)`; by default the core's ray cast
        (core.simulate.raycast.cast_rays, with its scene built once instead of per fan)."""
        self.room = room
        self.beams_deg = beam_angles(values)
        self.mount_forward_m = mount_forward_m
        self.range_sigma = range_sigma  # sigma = a + b * range, the core's rig model
        self._rng = np.random.default_rng(seed)
        self.cast = cast or self._core_cast(build_scene(room))

    def _core_cast(self, scene):
        def cast(_room, origins, dirs):
            return trace(scene, origins, dirs, self._rng)
        return cast

    def ranges_m(self, pan_deg: float, half: int = 0) -> np.ndarray:
        rotation, station = half_pose(self.room, half)
        pans = np.full(self.beams_deg.shape, pan_deg)
        dirs = beam_directions(self.beams_deg, pans) @ rotation.T
        pan = np.radians(pan_deg)
        centre = rotation @ (self.mount_forward_m * np.array([np.cos(pan), np.sin(pan), 0.0]))
        origins = np.tile(np.asarray(station, float) + centre, (len(dirs), 1))
        ranges, _labels = self.cast(self.room, origins, dirs)
        ranges = np.asarray(ranges, float)
        a, b = self.range_sigma
        sigma = a + b * np.where(np.isfinite(ranges), ranges, 0.0)
        return ranges + self._rng.normal(0.0, 1.0, ranges.shape) * sigma
