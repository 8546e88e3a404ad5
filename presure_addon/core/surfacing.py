"""Surfacing: separating clutter from structure (thesis 5.3).

`ball_fretting`: the thesis method. A ball of radius rho rests on three
points when their circumradius is at most rho (Bernardini et al.'s ball
pivoting). Each half scan is triangulated in beam-direction space (its points
are a range image seen from its station, so this is O(n log n)); triangles
the ball can rest on are kept, and the large connected surfaces they form are
the structure: the room's shell. Clutter stands apart from the shell behind
depth edges wider than the ball, unless it touches the floor or a wall.

`structure` (default): points within the range-dependent tolerance of the
room's structural surfaces, found by the reconstruction stage's detection
(floor, ceiling levels, the wall footprint, columns), are structure;
everything else inside the room is clutter.

Both report clutter % by eq. 5.5-5.6 (triangles of the clean data against
triangles of the structure, counted on the same ball-pivoting mesh) and as a
share of the clean points.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import Delaunay, cKDTree

from .errors import ParameterError
from .labels import label_points, structure_mask
from .model import RoomModel
from .modelling import model_room

METHODS = ("structure", "ball_fretting")


@dataclass
class SurfacingResult:
    structure: np.ndarray  # (N,) over the points given: True for structure
    method: str
    radius: float
    triangles_before: int
    triangles_after: int
    envelope: RoomModel | None = None
    figures: dict = field(default_factory=dict)

    @property
    def clutter_percent_mesh(self) -> float:
        """Eq. 5.5-5.6 on polygon counts."""
        return 100.0 * (self.triangles_before - self.triangles_after) / max(self.triangles_before, 1)

    @property
    def clutter_percent_points(self) -> float:
        return 100.0 * (1.0 - self.structure.mean()) if len(self.structure) else 0.0


def choose_radius(points, scan_index, origins) -> float:
    """Ball radius from the scan's own spacing: twice the typical gap between beams.

    The thesis used 0.1 m in small rooms and 0.3 m in a large one (5.3); the
    gap between beams grows with the distances in the room, and so does this.
    """
    spacing = []
    for s, origin in enumerate(origins):
        pts = points[scan_index == s]
        if len(pts) < 10:
            continue
        rel = pts - origin
        r = np.linalg.norm(rel, axis=1)
        dirs = rel / r[:, None]
        d, _ = cKDTree(dirs).query(dirs, k=2, workers=-1)
        spacing.append(np.median(d[:, 1]) * np.median(r))
    return float(np.clip(2.0 * np.median(spacing), 0.05, 0.5))


def ball_mesh(points, origin, radius) -> np.ndarray:
    """Triangles (T, 3) of one scan a ball of `radius` rests on, triangulated in beam-direction space."""
    rel = points - origin
    r = np.linalg.norm(rel, axis=1)
    dirs = rel / np.maximum(r, 1e-9)[:, None]
    # A plane chart of directions: stereographic from the direction opposite the scan's mean.
    mean = dirs.mean(axis=0)
    mean = mean / np.linalg.norm(mean) if np.linalg.norm(mean) > 1e-6 else np.array([1.0, 0.0, 0.0])
    u = np.cross(mean, [0.0, 0.0, 1.0] if abs(mean[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(mean, u)
    denom = 1.0 + dirs @ mean
    chart = np.column_stack([dirs @ u, dirs @ v]) / np.maximum(denom, 1e-6)[:, None]
    # A beam grid is full of co-circular points, which makes Qhull slow; a jitter of a hundredth of
    # a beam gap removes that without changing which neighbours are joined.
    gap = np.ptp(chart, axis=0).max() / np.sqrt(len(chart))
    chart = chart + np.random.default_rng(0).uniform(-0.01, 0.01, chart.shape) * gap
    tris = Delaunay(chart, qhull_options="Qbb Qc Qz Q12 Qt").simplices
    a, b, c = points[tris[:, 0]], points[tris[:, 1]], points[tris[:, 2]]
    la, lb, lc = np.linalg.norm(b - c, axis=1), np.linalg.norm(a - c, axis=1), np.linalg.norm(a - b, axis=1)
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        circumradius = la * lb * lc / (4.0 * area)
    return tris[np.isfinite(circumradius) & (circumradius <= radius)]


def remove_clutter(points, normals, floor_z, scan_index=None, origins=((0.0, 0.0, 0.0),), method="structure",
                   radius=None, shell_share=0.02, mesh_points=20_000) -> SurfacingResult:
    """Structure mask over `points`. The `structure` method counts eq. 5.5's triangles on a random
    sample of at most `mesh_points` (a ratio, estimated); `ball_fretting` meshes every point."""
    pts = np.asarray(points, float)
    scan_index = np.zeros(len(pts), int) if scan_index is None else np.asarray(scan_index)
    origins = [np.asarray(o, float) for o in origins]
    if method not in METHODS:
        raise ParameterError(f"unknown clutter method {method!r}; choose one of {', '.join(METHODS)}")
    if radius is not None and not 0.01 <= radius <= 5.0:
        raise ParameterError(f"ball radius must be between 0.01 and 5 m (got {radius})")
    meshed = np.ones(len(pts), bool)
    if method == "structure" and len(pts) > mesh_points:
        meshed = np.random.default_rng(0).random(len(pts)) < mesh_points / len(pts)
    radius = radius or choose_radius(pts[meshed], scan_index[meshed], origins)
    meshes = []
    for s, origin in enumerate(origins):
        idx = np.flatnonzero((scan_index == s) & meshed)
        if len(idx) >= 3:
            meshes.append(idx[ball_mesh(pts[idx], origin, radius)])
    tris = np.vstack(meshes) if meshes else np.zeros((0, 3), int)
    envelope, detection = None, {}
    if method == "ball_fretting":
        structure = _shell(tris, len(pts), shell_share)
    else:
        stations = np.array(origins)[scan_index]
        found = model_room(pts, normals, floor_z, stations=stations)
        envelope, detection = found.model, {"wall_lines_found": found.figures["wall_lines_found"]}
        ranges = np.linalg.norm(pts - stations, axis=1)
        structure = structure_mask(label_points(pts, ranges, np.ones(len(pts), bool), envelope, stations[:, 2]))
    after = int(np.count_nonzero(structure[tris].all(axis=1))) if len(tris) else 0
    result = SurfacingResult(structure, method, radius, len(tris), after, envelope)
    result.figures = {"method": method, "radius_m": round(radius, 4), "triangles_before": len(tris),
                      "triangles_after": after, "clutter_percent_mesh": round(result.clutter_percent_mesh, 3),
                      "clutter_percent_points": round(result.clutter_percent_points, 3), **detection}
    return result


def _shell(tris, n, share) -> np.ndarray:
    """Vertices of the connected surfaces holding at least `share` of the points."""
    if not len(tris):
        return np.zeros(n, bool)
    rows = np.concatenate([tris[:, 0], tris[:, 1], tris[:, 2]])
    cols = np.concatenate([tris[:, 1], tris[:, 2], tris[:, 0]])
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    meshed = np.zeros(n, bool)
    meshed[tris.ravel()] = True
    sizes = np.bincount(comp[meshed], minlength=comp.max() + 1)
    big = sizes >= share * n
    return meshed & big[comp]
