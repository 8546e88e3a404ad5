"""Local surface normals by PCA over the beams beside each point, O(n log n).

Neighbours are taken in direction as seen from the scanner, not in metres: a
scan's samples are spaced in angle, so a far, sparse wall still gets a patch
of neighbours spread in two directions (in metres its nearest neighbours lie
along one column of beams and give no normal).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def angular_neighbours(points, origin, k, rows=None) -> np.ndarray:
    """Indices (N, k+1) of the k nearest beams in direction from `origin` (first column: the point),
    for every point or only for `rows`."""
    rel = np.asarray(points, float) - origin
    dirs = unit_directions(rel)
    _, idx = cKDTree(dirs).query(dirs if rows is None else dirs[rows], k=min(k + 1, len(rel)), workers=-1)
    return idx


def unit_directions(rel) -> np.ndarray:
    """(N, 3) unit vectors along `rel` (a point at the origin stays zero)."""
    return rel / np.maximum(np.linalg.norm(rel, axis=1), 1e-9)[:, None]


def estimate_normals(points, origin=(0.0, 0.0, 0.0), k=8) -> np.ndarray:
    """Unit normals (N, 3) facing the scanner at `origin`."""
    pts = np.asarray(points, float)
    return _pca_normals(pts, angular_neighbours(pts, origin, k), np.asarray(origin, float))


def estimate_normals_beside(points, beside, chosen, origin=(0.0, 0.0, 0.0), k=8) -> np.ndarray:
    """estimate_normals(points[chosen]), from the beams known to be `beside` each point already ((K, N), the
    K > k nearest in direction among all points, nearest first): the first k chosen among them are the
    k nearest chosen beams. Only points with fewer than k chosen beside them need a search of their own."""
    pts = np.asarray(points, float)[chosen]
    origin = np.asarray(origin, float)
    rows = np.flatnonzero(chosen)
    k = min(k, len(rows) - 1)
    position = np.full(len(chosen), -1)
    position[rows] = np.arange(len(rows))
    candidates = position[beside[:, rows]].T  # (M, K) as indices into the chosen points, -1 for the others
    taken = (candidates >= 0) & (np.cumsum(candidates >= 0, axis=1) <= k)
    enough = taken.sum(axis=1) == k
    idx = np.empty((len(rows), k + 1), int)
    idx[:, 0] = np.arange(len(rows))
    idx[enough, 1:] = candidates[enough][taken[enough]].reshape(-1, k)
    short = np.flatnonzero(~enough)
    if len(short):
        idx[short] = angular_neighbours(pts, origin, k, short)
    return _pca_normals(pts, idx, origin)


def _pca_normals(pts, idx, origin) -> np.ndarray:
    patch = pts[idx]
    nb = patch - patch.mean(axis=1, keepdims=True)
    normals = _smallest_eigenvectors(nb.transpose(0, 2, 1) @ nb)
    flip = np.einsum("ij,ij->i", normals, origin - pts) < 0
    normals[flip] *= -1
    return normals


def _smallest_eigenvectors(cov, apart=1e-3) -> np.ndarray:
    """Unit eigenvectors (N, 3) of the smallest eigenvalues of symmetric 3x3 matrices (N, 3, 3), in closed
    form (half of LAPACK's time): the eigenvalues by the trigonometric solution of the characteristic cubic,
    the vector as the longest cross product of two rows of cov - lambda I. Where the two smallest
    eigenvalues are not clearly `apart` (the vector is then ill-conditioned), LAPACK's eigh decides."""
    a00, a11, a22 = cov[:, 0, 0], cov[:, 1, 1], cov[:, 2, 2]
    a01, a02, a12 = cov[:, 0, 1], cov[:, 0, 2], cov[:, 1, 2]
    mean = (a00 + a11 + a22) / 3
    spread = np.sqrt(((a00 - mean) ** 2 + (a11 - mean) ** 2 + (a22 - mean) ** 2
                      + 2 * (a01 ** 2 + a02 ** 2 + a12 ** 2)) / 6)
    scale = np.where(spread > 0, spread, 1.0)
    b00, b11, b22 = (a00 - mean) / scale, (a11 - mean) / scale, (a22 - mean) / scale
    b01, b02, b12 = a01 / scale, a02 / scale, a12 / scale
    half_det = (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02)) / 2
    angle = np.arccos(np.clip(half_det, -1.0, 1.0)) / 3
    largest = mean + 2 * spread * np.cos(angle)
    smallest = mean + 2 * spread * np.cos(angle + 2 * np.pi / 3)
    middle = 3 * mean - largest - smallest
    r0 = np.stack([a00 - smallest, a01, a02], axis=1)
    r1 = np.stack([a01, a11 - smallest, a12], axis=1)
    r2 = np.stack([a02, a12, a22 - smallest], axis=1)
    crossed = np.stack([np.cross(r0, r1), np.cross(r0, r2), np.cross(r1, r2)])
    length = np.sqrt((crossed ** 2).sum(axis=2))
    best = length.argmax(axis=0)
    every = np.arange(len(cov))
    vectors = crossed[best, every] / np.maximum(length[best, every], 1e-300)[:, None]
    unclear = (middle - smallest) <= apart * np.maximum(largest, 1e-300)
    if unclear.any():
        vectors[unclear] = np.linalg.eigh(cov[unclear])[1][:, :, 0]
    return vectors


def plan_normals(normals) -> np.ndarray:
    """Unit horizontal directions (N, 2) of the normals: a vertical surface's facing in plan."""
    n2 = np.asarray(normals)[:, :2]
    return n2 / np.maximum(np.linalg.norm(n2, axis=1), 1e-9)[:, None]
