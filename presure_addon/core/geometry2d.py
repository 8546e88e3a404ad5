"""Plan-view geometry on (k, 2) polygons: area, containment, clipping, rectangles."""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull


def polygon_area(poly) -> float:
    """Signed area (positive for counter-clockwise)."""
    p = np.asarray(poly, float)
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def ensure_ccw(poly) -> np.ndarray:
    p = np.asarray(poly, float)
    return p if polygon_area(p) >= 0 else p[::-1].copy()


def point_in_polygon(points, poly) -> np.ndarray:
    """Even-odd rule, vectorised over points (m, 2); cost m * len(poly)."""
    pts = np.asarray(points, float)
    p = np.asarray(poly, float)
    x, y = pts[:, 0].copy(), pts[:, 1].copy()  # contiguous, read once per edge
    inside = np.zeros(len(pts), bool)
    for (x1, y1), (x2, y2) in zip(p, np.roll(p, -1, axis=0)):
        if y1 == y2:  # a horizontal edge: no point's rightward ray crosses it
            continue
        crosses = (y1 > y) != (y2 > y)
        inside ^= crosses & (x < x1 + (y - y1) * ((x2 - x1) / (y2 - y1)))
    return inside


def distance_to_boundary(points, poly) -> np.ndarray:
    """Distance from each point to the nearest edge of the closed polygon."""
    pts = np.asarray(points, float)
    x, y = pts[:, 0].copy(), pts[:, 1].copy()  # contiguous, read once per edge
    p = np.asarray(poly, float)
    best = np.full(len(pts), np.inf)
    for a, b in zip(p, np.roll(p, -1, axis=0)):
        np.minimum(best, _squared_distance_to_segment(x, y, a, b), out=best)
    return np.sqrt(best, out=best)  # one root for all edges


def distance_to_segment(points, a, b) -> np.ndarray:
    pts = np.asarray(points, float)
    return np.sqrt(_squared_distance_to_segment(pts[:, 0], pts[:, 1], a, b))


def _squared_distance_to_segment(x, y, a, b) -> np.ndarray:
    ax, ay = float(a[0]), float(a[1])
    dx, dy = float(b[0]) - ax, float(b[1]) - ay
    px, py = x - ax, y - ay
    t = np.clip((px * dx + py * dy) / max(dx * dx + dy * dy, 1e-12), 0.0, 1.0)
    px -= t * dx
    py -= t * dy
    return px * px + py * py


def clip_half_plane(poly, normal, offset) -> np.ndarray:
    """Part of `poly` where normal . p <= offset (Sutherland-Hodgman, one edge)."""
    p = np.asarray(poly, float)
    n = np.asarray(normal, float)
    s = p @ n - offset
    out = []
    for k in range(len(p)):
        a, b, sa, sb = p[k], p[(k + 1) % len(p)], s[k], s[(k + 1) % len(p)]
        if sa <= 0:
            out.append(a)
        if (sa < 0 < sb) or (sb < 0 < sa):
            out.append(a + (b - a) * (sa / (sa - sb)))
    return np.array(out) if out else np.zeros((0, 2))


def line_intersection(p1, d1, p2, d2):
    """Intersection of lines p1 + s d1 and p2 + t d2, or None when parallel."""
    m = np.array([d1, -np.asarray(d2)]).T
    if abs(np.linalg.det(m)) < 1e-9:
        return None
    s, _ = np.linalg.solve(m, np.asarray(p2, float) - p1)
    return np.asarray(p1, float) + s * np.asarray(d1, float)


def min_area_rectangle(points):
    """Minimum-area enclosing rectangle: (centre, (side_a, side_b), angle of side_a)."""
    pts = np.asarray(points, float)
    hull = pts[ConvexHull(pts).vertices] if len(pts) >= 3 else pts
    edges = np.diff(np.vstack([hull, hull[:1]]), axis=0)
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    best = None
    for a in angles:
        c, s = np.cos(a), np.sin(a)
        r = hull @ np.array([[c, -s], [s, c]])
        lo, hi = r.min(axis=0), r.max(axis=0)
        area = np.prod(hi - lo)
        if best is None or area < best[0]:
            centre = ((lo + hi) / 2) @ np.array([[c, s], [-s, c]])
            best = (area, centre, tuple(hi - lo), a)
    return best[1], best[2], best[3]


def rectangle_polygon(centre, sides, angle) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    u, v = np.array([c, s]) * sides[0] / 2, np.array([-s, c]) * sides[1] / 2
    ctr = np.asarray(centre, float)
    return np.array([ctr - u - v, ctr + u - v, ctr + u + v, ctr - u + v])


def polygon_iou(poly_a, poly_b, cell=0.005) -> float:
    """Intersection over union by rasterising both polygons on a `cell`-metre grid."""
    both = np.vstack([poly_a, poly_b])
    lo, hi = both.min(axis=0), both.max(axis=0)
    xs = np.arange(lo[0], hi[0] + cell, cell) + cell / 2
    ys = np.arange(lo[1], hi[1] + cell, cell) + cell / 2
    gx, gy = np.meshgrid(xs, ys)
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    a = point_in_polygon(grid, poly_a)
    b = point_in_polygon(grid, poly_b)
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else 0.0


def triangulate(poly) -> np.ndarray:
    """Ear-clipping triangulation of a simple CCW polygon: (k-2, 3) vertex indices."""
    p = ensure_ccw(poly)
    idx = list(range(len(p)))
    tris = []
    while len(idx) > 3:
        for k in range(len(idx)):
            a, b, c = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            if cross(p[a], p[b], p[c]) <= 1e-12:
                continue  # reflex or degenerate corner is no ear
            others = [i for i in idx if i not in (a, b, c)]
            if others and point_in_polygon(p[others], p[[a, b, c]]).any():
                continue
            tris.append((a, b, c))
            idx.pop(k)
            break
        else:
            raise ValueError("polygon is not simple")
    tris.append(tuple(idx))
    return np.array(tris)


def cross(a, b, c) -> float:
    """z of (b - a) x (c - a): positive when a -> b -> c turns left (numpy 2 drops np.cross for 2D)."""
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def is_simple(poly) -> bool:
    """No two non-adjacent edges of the closed polygon cross."""
    p = np.asarray(poly, float)
    n = len(p)
    for i in range(n):
        a, b = p[i], p[(i + 1) % n]
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            c, d = p[j], p[(j + 1) % n]
            if cross(a, b, c) * cross(a, b, d) < 0 and cross(c, d, a) * cross(c, d, b) < 0:
                return False
    return True
