"""Levelling: the floor defines the vertical (the platform is rarely level)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import PipelineError
from .frames import minimal_rotation
from .histogram import peaks


@dataclass
class LevelResult:
    rotation: np.ndarray  # scanner frame -> levelled frame, about the scanner
    floor_z: float  # floor height in the levelled frame
    tilt_deg: float
    floor_points: int

    @property
    def figures(self) -> dict:
        return {"tilt_deg": round(self.tilt_deg, 3), "floor_z": round(self.floor_z, 4), "floor_points": self.floor_points}


def level(points, normals, max_tilt_deg=10.0, iterations=3) -> LevelResult:
    """Find the lowest dominant horizontal plane and rotate it flat.

    Each pass takes near-horizontal points below the scanner, picks the lowest
    strong peak of their heights, and refits the plane through its inliers; a
    tilted floor smears that peak, so the passes tighten as the tilt is removed.
    """
    rotation = np.eye(3)
    pts, nrm = np.asarray(points, float), np.asarray(normals, float)
    window = 0.15
    for _ in range(iterations):
        p, n = pts @ rotation.T, nrm @ rotation.T
        flat = (np.abs(n[:, 2]) > np.cos(np.radians(max_tilt_deg))) & (p[:, 2] < -0.1)
        if flat.sum() < 50:
            raise PipelineError("no floor found: too few horizontal points below the scanner")
        z = p[flat, 2]
        found = peaks(z, bin_width=0.01, smooth=2.0, min_share=0.2)
        if not found:
            raise PipelineError("no floor found: no dominant horizontal plane below the scanner")
        floor = min(found)
        inliers = p[flat][np.abs(z - floor) < window]
        normal = _plane_normal(inliers)
        rotation = minimal_rotation(normal, [0.0, 0.0, 1.0]) @ rotation
        window = max(window / 2, 0.04)
    p = pts @ rotation.T
    flat = np.abs((nrm @ rotation.T)[:, 2]) > np.cos(np.radians(5))
    near = flat & (np.abs(p[:, 2] - floor) < 0.05)
    floor_z = float(np.median(p[near, 2]))
    tilt = float(np.degrees(np.arccos(np.clip(rotation[2, 2], -1, 1))))
    return LevelResult(rotation, floor_z, tilt, int(near.sum()))


def _plane_normal(points) -> np.ndarray:
    centred = points - points.mean(axis=0)
    normal = np.linalg.svd(centred, full_matrices=False)[2][-1]
    return normal if normal[2] > 0 else -normal
