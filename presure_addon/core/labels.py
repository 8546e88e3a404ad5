"""Per-point labels against the room model: what each scanned point is.

A point within the range-dependent tolerance of a modelled surface takes
that surface's label (nearest first); a point inside the room near none is
clutter; a point beyond the room's envelope (seen through a window or a door,
or a multipath return behind a wall) is noise, as is one the noise stage
removed, unless it lies on a modelled surface: a
grazing floor or a sparse far wall can fail the neighbourhood test and still
be exactly where the model says a surface is (within a quarter of the tolerance).

Floor and ceiling are judged along the beam, where range noise is: a return is
on them when its range agrees with the range at which its beam meets them. Seen
at a grazing angle that is a far thinner band in height than the tolerance, so
the foot of a chair or a desk panel standing on the floor is clutter, not floor,
and a return hanging between two beams' footprints on a grazing floor is not
taken back as floor. A point's height above its station over its range is the sine
of its beam's angle to them (one scan's station stands at the frame's origin, model.py;
each of registered stations at its own height, `station_z`).
"""
from __future__ import annotations

import numpy as np

from . import geometry2d as g2
from .model import CEILING, CLUTTER, COLUMN, FLOOR, NOISE, WALL, RoomModel


HORIZONTAL_SLACK = 0.01  # m: how flat floors and ceilings are, and how well the model places them


def surface_tolerance(ranges, base=0.035, per_metre=0.006) -> np.ndarray:
    return base + per_metre * np.asarray(ranges)


def horizontal_band(points, ranges, tol, station_z=0.0) -> np.ndarray:
    """Height band around a floor or ceiling within which a point's range agrees with where its beam meets it."""
    grazing = np.abs(np.asarray(points)[:, 2] - station_z) / np.maximum(np.asarray(ranges), 1e-9)
    return np.minimum(tol, HORIZONTAL_SLACK + tol * grazing)


_CHUNK = 1 << 16  # points labelled together (each point's label is its own): temporaries that stay in cache


def label_points(points, ranges, keep, model: RoomModel, station_z=0.0) -> np.ndarray:
    """`station_z`: the height of each point's station in the model frame (scalar or (N,))."""
    pts, ranges, keep = np.asarray(points, float), np.asarray(ranges), np.asarray(keep, bool)
    station_z = np.broadcast_to(station_z, len(pts))
    labels = np.empty(len(pts), np.uint8)
    for start in range(0, len(pts), _CHUNK):
        rows = slice(start, start + _CHUNK)
        labels[rows] = _label_chunk(pts[rows], ranges[rows], keep[rows], model, station_z[rows])
    return labels


def _label_chunk(pts, ranges, keep, model: RoomModel, station_z) -> np.ndarray:
    xy, z = pts[:, :2], pts[:, 2]
    tol = surface_tolerance(ranges)
    inside = g2.point_in_polygon(xy, model.footprint)
    d_wall = g2.distance_to_boundary(xy, model.footprint)
    top = model.floor_z + model.ceiling_heights(xy)
    # Near a step between ceiling levels the higher level may still be seen.
    roof = np.where(_near_step(model, xy), model.floor_z + model.height, top)
    band = horizontal_band(pts, ranges, tol, station_z)
    distances = {
        FLOOR: _within(np.abs(z - model.floor_z), band),
        CEILING: np.minimum(_within(np.minimum(np.abs(z - top), np.abs(z - roof)), band),
                            _step_distance(model, xy, z, tol)),
        WALL: np.where(z < top + tol, d_wall, np.inf),
        COLUMN: _column_distance(model, xy, float(tol.max(initial=0.0))),
    }
    kinds = np.array(list(distances))
    stacked = np.vstack(list(distances.values()))
    nearest = stacked.argmin(axis=0)
    closest = np.take_along_axis(stacked, nearest[None], axis=0)[0]
    labels = np.where(closest <= tol, kinds[nearest], CLUTTER).astype(np.uint8)
    beyond = (~inside & (d_wall > tol)) | (z < model.floor_z - tol) | (z > roof + tol)
    removed = ~keep & (closest > tol / 4)
    labels[beyond | removed] = NOISE
    return labels


def _within(distance, band) -> np.ndarray:
    return np.where(distance <= band, distance, np.inf)


def _near_step(model, xy, reach=0.3) -> np.ndarray:
    near = np.zeros(len(xy), bool)
    for c in model.ceilings:
        if c.height < model.height - 1e-6:
            rows = _in_box(xy, c.polygon, reach)
            near[rows] |= g2.distance_to_boundary(xy[rows], c.polygon) < reach
    return near


def _in_box(xy, polygon, reach) -> np.ndarray:
    """Indices of the plan points within `reach` of the polygon's bounding box: no other point lies within
    `reach` of the polygon (most of a scan, for a column's or a soffit's)."""
    polygon = np.asarray(polygon, float)
    low, high = polygon.min(axis=0) - reach, polygon.max(axis=0) + reach
    return np.flatnonzero((xy[:, 0] >= low[0]) & (xy[:, 0] <= high[0]) & (xy[:, 1] >= low[1]) & (xy[:, 1] <= high[1]))


def _step_distance(model, xy, z, tol) -> np.ndarray:
    """Distance to the vertical faces where a lower ceiling steps up to a higher one."""
    d = np.full(len(xy), np.inf)
    main = model.floor_z + model.height
    for c in model.ceilings:
        low = model.floor_z + c.height
        if low >= main - 1e-6:
            continue
        between = (z > low - tol) & (z < main + tol)
        d[between] = np.minimum(d[between], g2.distance_to_boundary(xy[between], c.polygon))
    return d


def _column_distance(model, xy, reach) -> np.ndarray:
    """Distance to the nearest column (0 inside one); inf for points farther than `reach` from every column."""
    d = np.full(len(xy), np.inf)
    for col in model.columns:
        rows = _in_box(xy, col.polygon, reach)
        near = xy[rows]
        inside = g2.point_in_polygon(near, col.polygon)
        d[rows] = np.minimum(d[rows], np.where(inside, 0.0, g2.distance_to_boundary(near, col.polygon)))
    return d


def structure_mask(labels) -> np.ndarray:
    return np.isin(labels, (FLOOR, CEILING, WALL, COLUMN))
