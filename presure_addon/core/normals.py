"""Local surface normals by PCA over the beams beside each point, O(n log n).

Neighbours are taken in direction as seen from the scanner, not in metres: a
scan's samples are spaced in angle, so a far, sparse wall still gets a patch
of neighbours spread in two directions (in metres its nearest neighbours lie
along one column of beams and give no normal).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def angular_neighbours(points, origin, k) -> np.ndarray:
    """Indices (N, k+1) of the k nearest beams in direction from `origin` (first column: the point)."""
    rel = np.asarray(points, float) - origin
    dirs = rel / np.maximum(np.linalg.norm(rel, axis=1), 1e-9)[:, None]
    _, idx = cKDTree(dirs).query(dirs, k=min(k + 1, len(rel)), workers=-1)
    return idx


def estimate_normals(points, origin=(0.0, 0.0, 0.0), k=8) -> np.ndarray:
    """Unit normals (N, 3) facing the scanner at `origin`."""
    pts = np.asarray(points, float)
    origin = np.asarray(origin, float)
    idx = angular_neighbours(pts, origin, k)
    nb = pts[idx] - pts[idx].mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", nb, nb)
    normals = np.linalg.eigh(cov)[1][:, :, 0]
    flip = np.einsum("ij,ij->i", normals, origin - pts) < 0
    normals[flip] *= -1
    return normals


def plan_normals(normals) -> np.ndarray:
    """Unit horizontal directions (N, 2) of the normals: a vertical surface's facing in plan."""
    n2 = np.asarray(normals)[:, :2]
    return n2 / np.maximum(np.linalg.norm(n2, axis=1), 1e-9)[:, None]
