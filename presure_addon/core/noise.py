"""Noise removal (thesis 5.2.1) and the better default.

`histogram`: the thesis method. XY then XZ plane histograms; points in cells
holding fewer than the mean count of occupied cells are removed. It is known to
leave noise in complex rooms and to eat sparse far walls (thesis 4.2.2, 6.4).

`neighbourhood` (default): a point is noise when the beams beside it (its
nearest neighbours in direction from the scanner, on a KD-tree) do not agree
with its range. Isolated returns (multipath, spikes, mixed pixels floating
between two depths) stand out; sparse far walls do not, since agreement is
judged in angle and not in metres. Points beyond the room's envelope (seen through
windows and doors) are found later against the room model (labels.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from .errors import ParameterError
from .normals import angular_neighbours

METHODS = ("neighbourhood", "histogram")


@dataclass
class NoiseResult:
    keep: np.ndarray  # (N,) True for clean points
    method: str
    tilt_deg: list[float] | None = None  # per scan, when the pipeline levelled them too

    @property
    def noise_percent(self) -> float:
        return percent_removed(self.keep)

    @property
    def figures(self) -> dict:
        figures = {"method": self.method, "raw": len(self.keep), "clean": int(np.count_nonzero(self.keep)),
                   "noise_percent": round(self.noise_percent, 3)}
        if self.tilt_deg is not None:
            figures["tilt_deg"] = [round(t, 3) for t in self.tilt_deg]
        return figures


def percent_removed(keep) -> float:
    """Eq. 5.3-5.4: (raw - clean) / raw * 100."""
    return 100.0 * (1.0 - np.count_nonzero(keep) / max(len(keep), 1))


def remove_noise(points, origin=(0.0, 0.0, 0.0), method="neighbourhood", k=8, tolerance=(0.03, 0.02),
                 min_consistent=2, cell=0.25) -> NoiseResult:
    """Clean one scan seen from `origin`; `tolerance` (a, b) allows a + b * range metres of disagreement."""
    pts = np.asarray(points, float)
    if method == "neighbourhood":
        if k < 2 or not 1 <= min_consistent <= k or min(tolerance) < 0:
            raise ParameterError(f"neighbourhood noise removal needs k >= 2, 1 <= min_consistent <= k and "
                                 f"tolerances >= 0 (got k={k}, min_consistent={min_consistent}, tolerance={tolerance})")
        keep = _neighbourhood(pts, np.asarray(origin, float), k, tolerance, min_consistent)
    elif method == "histogram":
        if cell <= 0:
            raise ParameterError(f"histogram cell must be positive (got {cell})")
        keep = _histogram(pts, cell)
    else:
        raise ParameterError(f"unknown noise method {method!r}; choose one of {', '.join(METHODS)}")
    return NoiseResult(keep, method)


def _neighbourhood(pts, origin, k, tolerance, min_consistent):
    """Keep a point when enough of its k angular neighbours lie at about its range.

    Neighbours are found among beam directions seen from the scanner, so a
    point is compared with the beams beside it: on a surface they agree in range
    within the noise; a mixed pixel, spike or multipath return agrees with none.
    """
    ranges = np.linalg.norm(pts - origin, axis=1)
    idx = angular_neighbours(pts, origin, k)
    tol = tolerance[0] + tolerance[1] * ranges
    consistent = (np.abs(ranges[idx[:, 1:]] - ranges[:, None]) < tol[:, None]).sum(axis=1)
    return consistent >= min_consistent


def _histogram(pts, cell):
    """XY pass, then an XZ pass over what the first kept."""
    keep = np.ones(len(pts), bool)
    for axes in ((0, 1), (0, 2)):
        idx = np.flatnonzero(keep)
        cells = np.floor(pts[idx][:, axes] / cell).astype(np.int64)
        _, inverse, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
        keep[idx[counts[inverse.ravel()] < counts.mean()]] = False
    return keep
