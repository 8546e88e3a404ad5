"""Rigid transforms shared by the stages and the simulator."""
from __future__ import annotations

import numpy as np


def minimal_rotation(a, b) -> np.ndarray:
    """Rotation taking vector a onto vector b about their common normal (Rodrigues)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    v, c = np.cross(a, b), float(a @ b)
    if np.linalg.norm(v) < 1e-15:
        return np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def rotation_z(angle_rad) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_of(rotation) -> float:
    """Yaw (radians) of a rotation that keeps z fixed."""
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))
