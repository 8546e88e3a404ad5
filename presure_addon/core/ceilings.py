"""Ceiling levels and their regions (layered ceilings and soffits).

Levels are peaks in the heights of downward-seen horizontal points above the
scanner. A lower level is taken as a soffit along one wall: the part of the
footprint within some depth of that wall. The wall and depth are those that
best separate the lower level's points from the main level's.
"""
from __future__ import annotations

import numpy as np

from . import geometry2d as g2
from .histogram import peaks
from .model import Ceiling


def detect_levels(z, floor_z, min_height=1.8, min_points=40, min_share=0.04) -> list[float]:
    """Ceiling heights above the floor, highest first, refined to the median of their points."""
    above = z[z > floor_z + min_height] - floor_z
    if len(above) < min_points:
        return []
    levels = []
    for peak in peaks(above, bin_width=0.01, smooth=1.5, min_share=min_share, min_count=min_points):
        near = above[np.abs(above - peak) < 0.03]
        if len(near) >= min_points:
            levels.append(float(np.median(near)))
    levels = sorted(set(np.round(levels, 4)), reverse=True)
    merged = []
    for h in levels:
        if not merged or merged[-1] - h > 0.05:
            merged.append(h)
    return merged


def ceiling_regions(footprint, levels, xy, heights, tol=0.03) -> list[Ceiling]:
    """Split the footprint between the levels: the highest is the main ceiling."""
    main = footprint
    regions = []
    for h in levels[1:]:
        own = xy[np.abs(heights - h) < tol]
        rest = xy[np.abs(heights - levels[0]) < tol]
        best = _best_soffit(main, own, rest)
        if best is None:
            continue
        normal, offset = best
        regions.append(Ceiling(h, g2.ensure_ccw(g2.clip_half_plane(main, normal, offset)), len(own)))
        main = g2.ensure_ccw(g2.clip_half_plane(main, -normal, -offset))
    count = int(np.count_nonzero(np.abs(heights - levels[0]) < tol))
    return [Ceiling(levels[0], main, count)] + regions


def _best_soffit(region, own, rest, min_points=30):
    """(normal, offset) of the half-plane normal . p <= offset holding the soffit, or None."""
    if len(own) < min_points:
        return None
    best, best_score = None, 0.0
    for k in range(len(region)):
        a, b = region[k], region[(k + 1) % len(region)]
        t = (b - a) / np.linalg.norm(b - a)
        inward = np.array([-t[1], t[0]])
        depth_own = (own - a) @ inward
        depth_rest = (rest - a) @ inward
        depth = float(np.percentile(depth_own, 99))
        if depth <= 0.05:
            continue
        score = np.mean(depth_own <= depth + 0.05) - np.mean(depth_rest <= depth) * len(rest) / max(len(own), 1)
        if score > best_score:
            best_score, best = score, (inward, float(inward @ a) + _edge_depth(depth_own, depth_rest, depth))
    return best if best_score > 0.5 else None


def _edge_depth(depth_own, depth_rest, guess):
    """Depth of the soffit's edge: midway between the last soffit and first main-ceiling points."""
    inner = depth_own[depth_own <= guess + 0.05].max()
    beyond = depth_rest[depth_rest > inner]
    return float((inner + beyond.min()) / 2) if len(beyond) else float(inner)
