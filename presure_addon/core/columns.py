"""Free-standing columns: vertical surfaces inside the room that reach the ceiling.

The thesis could not model its Room 5 pillar (6.4). Here, vertical points in
the upper band that are away from the walls are grouped on a plan grid; a
group that runs from low down up to the ceiling is a column (tall furniture
stops short of the ceiling). Its plan is the minimum-area rectangle of its
points: from one station two faces of a pillar are seen, which fixes both sides.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from . import geometry2d as g2
from .model import Column


def detect_columns(xy, z, vertical, footprint, floor_z, band_top, ceiling_at, normals2d, cell=0.05,
                   wall_clearance=0.15, min_points=25, reach=0.3, scanner_clearance=0.5, max_side=1.5) -> list[Column]:
    """`vertical`: points with horizontal normals; `band_top`: z below the lowest ceiling;
    `ceiling_at(xy)` -> ceiling height above the floor."""
    clearance = g2.distance_to_boundary(xy, footprint)
    inside = g2.point_in_polygon(xy, footprint) & (clearance > wall_clearance)
    # Beams near the zenith converge above the scanner and give no reliable normals there.
    clear = np.linalg.norm(xy, axis=1) > scanner_clearance
    cand = np.flatnonzero(inside & clear & vertical & (z > floor_z + 1.2) & (z < band_top))
    if len(cand) < min_points:
        return []
    lo = xy[cand].min(axis=0) - cell
    ij = np.floor((xy[cand] - lo) / cell).astype(int)
    grid = np.zeros(ij.max(axis=0) + 2, bool)
    grid[ij[:, 0], ij[:, 1]] = True
    labelled, count = ndimage.label(ndimage.binary_dilation(grid, iterations=2), structure=np.ones((3, 3)))
    group = labelled[ij[:, 0], ij[:, 1]]
    columns = []
    for g in range(1, count + 1):
        members, angle = _on_square_faces(cand[group == g], normals2d)
        if len(members) < min_points:
            continue
        centre, sides = _trimmed_rectangle(xy[members], angle)
        if min(sides) < 0.3 * max(sides):  # one face seen: assume a square pillar behind it
            centre = centre + _away_from_scanner(centre, angle) * (max(sides) - min(sides)) / 2
            sides = (max(sides), max(sides))
        poly = g2.ensure_ccw(g2.rectangle_polygon(centre, sides, angle))
        fits = g2.point_in_polygon(poly, footprint).all() and g2.distance_to_boundary(poly, footprint).min() > 0.05
        if max(sides) > max_side or not fits:
            continue
        near = vertical & inside & (g2.distance_to_boundary(xy, poly) < 0.04)
        top = floor_z + ceiling_at(centre[None])[0]
        if _runs_floor_to_ceiling(z[near], floor_z + 1.0, top - reach):
            columns.append(Column(poly, int(near.sum())))
    return columns


def _trimmed_rectangle(xy, angle, trim=1.0):
    """Rectangle at `angle` over the trimmed extents of the points (stray points ignored).

    The outermost beams on a face land up to one beam gap inside its edges, so
    each side grows by half the typical gap between neighbouring points.
    """
    axes = np.array([[np.cos(angle), np.sin(angle)], [-np.sin(angle), np.cos(angle)]])
    local = xy @ axes.T
    lo, hi = np.percentile(local, trim, axis=0), np.percentile(local, 100 - trim, axis=0)
    gap = np.median(cKDTree(xy).query(xy, k=2)[0][:, 1]) if len(xy) > 2 else 0.0
    lo, hi = lo - gap / 2, hi + gap / 2
    return ((lo + hi) / 2) @ axes, tuple(hi - lo)


def _on_square_faces(members, normals2d, tol_deg=15.0):
    """(members whose normals follow the group's dominant square directions, that direction in radians)."""
    angle = np.degrees(np.arctan2(normals2d[members, 1], normals2d[members, 0])) % 90.0
    hist = np.histogram(angle, bins=90, range=(0, 90))[0]
    smooth = np.convolve(np.concatenate([hist[-7:], hist, hist[:7]]), np.ones(15), "valid")
    main = float(np.argmax(smooth)) + 0.5
    off = np.abs((angle - main + 45) % 90 - 45)
    return members[off < tol_deg], np.radians(main)


def _runs_floor_to_ceiling(z, low, high, step=0.2, share=0.8) -> bool:
    """Points on the faces fill most height steps from above the furniture up to near the ceiling."""
    if len(z) == 0 or z.max() < high:
        return False
    edges = np.arange(low, high + step, step)
    filled = np.histogram(z, bins=edges)[0] > 0
    return bool(filled.mean() >= share)


def _away_from_scanner(centre, angle):
    axes = np.array([[np.cos(angle), np.sin(angle)], [-np.sin(angle), np.cos(angle)]])
    k = int(np.argmax(np.abs(axes @ centre)))
    return axes[k] * np.sign(axes[k] @ centre)
