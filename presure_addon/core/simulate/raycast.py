"""Ray casting against a simulated room, built as a labelled triangle soup."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import geometry2d as g2
from ..model import CEILING, CLUTTER, FLOOR, NOISE, WALL
from .rooms import Box, Cylinder, SimRoom

SOLID, BLINDS, GLASS = 0, 1, 2  # what a triangle is, beyond its label


@dataclass
class Scene:
    triangles: np.ndarray  # (T, 3, 3)
    labels: np.ndarray  # (T,) per-point label a hit on it gets
    kinds: np.ndarray  # (T,) SOLID, BLINDS or GLASS


class _Builder:
    def __init__(self):
        self.tris, self.labels, self.kinds = [], [], []

    def add(self, tris, label, kind=SOLID):
        tris = np.asarray(tris, float).reshape(-1, 3, 3)
        self.tris.append(tris)
        self.labels += [label] * len(tris)
        self.kinds += [kind] * len(tris)

    def quad(self, a, b, c, d, label, kind=SOLID):
        self.add([[a, b, c], [a, c, d]], label, kind)

    def vertical_rect(self, p, t, t0, t1, z0, z1, label, kind=SOLID):
        a, b = p + t0 * t, p + t1 * t
        self.quad([*a, z0], [*b, z0], [*b, z1], [*a, z1], label, kind)

    def horizontal_polygon(self, poly, z, label):
        poly = g2.ensure_ccw(poly)
        tri = g2.triangulate(poly)
        pts = np.column_stack([poly, np.full(len(poly), z)])
        self.add(pts[tri], label)

    def prism(self, poly, z0, z1, label, sides=True):
        self.horizontal_polygon(poly, z0, label)
        self.horizontal_polygon(poly, z1, label)
        if sides:
            for a, b in zip(poly, np.roll(poly, -1, axis=0)):
                self.quad([*a, z0], [*b, z0], [*b, z1], [*a, z1], label)

    def scene(self) -> Scene:
        return Scene(np.concatenate(self.tris), np.array(self.labels, np.int8), np.array(self.kinds, np.int8))


def _circle(centre, radius, n=20):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])


def _wall_pieces(length, height, openings):
    """Solid (t0, t1, z0, z1) rectangles of a wall with rectangular holes."""
    cuts = sorted({0.0, length, *[o.t0 for o in openings], *[o.t1 for o in openings]})
    pieces = []
    for t0, t1 in zip(cuts[:-1], cuts[1:]):
        tm = (t0 + t1) / 2
        holes = sorted((o.z0, o.z1) for o in openings if o.t0 <= tm <= o.t1)
        z = 0.0
        for z0, z1 in holes:
            if z0 > z:
                pieces.append((t0, t1, z, z0))
            z = max(z, z1)
        if z < height:
            pieces.append((t0, t1, z, height))
    return pieces


def build_scene(room: SimRoom) -> Scene:
    b = _Builder()
    fp, height = room.footprint, room.height
    b.horizontal_polygon(fp, 0.0, FLOOR)
    b.horizontal_polygon(fp, height, CEILING)
    for k in range(len(fp)):
        p, t, inward = room.wall_frame(k)
        length = float(np.linalg.norm(fp[(k + 1) % len(fp)] - p))
        openings = [o for o in room.openings if o.wall == k]
        for t0, t1, z0, z1 in _wall_pieces(length, height, openings):
            b.vertical_rect(p, t, t0, t1, z0, z1, WALL)
        for o in openings:
            _add_opening(b, room, o, p, t, inward)
        if room.skirting:
            doors = sorted((o.t0, o.t1) for o in openings if o.kind == "door")
            start = 0.0
            for d0, d1 in doors + [(length, length)]:
                if d0 - start > 0.05:
                    _add_skirting(b, p, t, inward, start, d0)
                start = d1
    for s in room.soffits:
        poly, _, _ = room.soffit_region(s)
        b.prism(poly, s.height, height, CEILING)
    for c in room.columns:
        b.prism(c.plan_polygon(), c.z0, c.z1, c.label)
    for f in room.furniture:
        poly = f.plan_polygon() if isinstance(f, Box) else _circle(f.centre, f.radius)
        b.prism(poly, f.z0, f.z1, f.label)
    return b.scene()


def _add_skirting(b, p, t, inward, t0, t1, depth=0.015, height=0.10):
    a0, a1 = p + t0 * t + depth * inward, p + t1 * t + depth * inward
    b.quad([*a0, 0.0], [*a1, 0.0], [*a1, height], [*a0, height], WALL)
    b.quad([*a0, height], [*a1, height], [*(a1 - depth * inward), height], [*(a0 - depth * inward), height], WALL)


def _add_opening(b, room, o, p, t, inward):
    """Window pseudo-surface, radiator under it, and the world outside the opening."""
    if o.kind in ("blinds", "glass"):
        b.vertical_rect(p, t, o.t0, o.t1, o.z0, o.z1, WALL, BLINDS if o.kind == "blinds" else GLASS)
        if room.radiators:
            centre = p + (o.t0 + o.t1) / 2 * t + 0.10 * inward
            width = min(o.t1 - o.t0 - 0.2, 1.6)
            yaw = np.degrees(np.arctan2(t[1], t[0]))
            b.prism(Box(tuple(centre), (width, 0.10), 0.15, 0.70, yaw).plan_polygon(), 0.15, 0.70, CLUTTER)
        # The building across the street: a facade 12 m beyond the window wall.
        a, c = p + (o.t0 - 15) * t - 12 * inward, p + (o.t1 + 15) * t - 12 * inward
        b.quad([*a, -6.0], [*c, -6.0], [*c, 12.0], [*a, 12.0], NOISE)
    else:
        # A corridor 1.8 m deep behind the door: seen through it, it is not this room.
        c0, c1 = p + (o.t0 - 3.0) * t, p + (o.t1 + 3.0) * t
        d0, d1 = c0 - 1.8 * inward, c1 - 1.8 * inward
        ring = np.array([c0, c1, d1, d0])
        for q0, q1 in [(c1, d1), (d1, d0), (d0, c0)]:
            b.quad([*q0, 0.0], [*q1, 0.0], [*q1, 2.6], [*q0, 2.6], NOISE)
        b.horizontal_polygon(ring, 0.0, NOISE)
        b.horizontal_polygon(ring, 2.6, NOISE)


def first_hits(scene: Scene, origins, directions, chunk=1024):
    """First hit of each ray: (ranges (N,) with inf for no hit, labels (N,), kinds (N,))."""
    origins = np.broadcast_to(np.asarray(origins, float), np.shape(directions))
    dirs = np.asarray(directions, float)
    v0 = scene.triangles[:, 0]
    e1 = scene.triangles[:, 1] - v0
    e2 = scene.triangles[:, 2] - v0
    n = len(dirs)
    ranges = np.full(n, np.inf)
    hit = np.full(n, -1)
    for s in range(0, n, chunk):
        o, d = origins[s:s + chunk, None, :], dirs[s:s + chunk, None, :]
        # Moller-Trumbore, every ray of the chunk against every triangle.
        pvec = np.cross(d, e2[None])
        det = np.einsum("rtk,tk->rt", pvec, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tvec = o - v0[None]
            u = np.einsum("rtk,rtk->rt", tvec, pvec) * inv
            qvec = np.cross(tvec, e1[None])
            v = np.einsum("rtk,rtk->rt", np.broadcast_to(d, qvec.shape), qvec) * inv
            dist = np.einsum("rtk,tk->rt", qvec, e2) * inv
            valid = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (dist > 1e-6)
            dist = np.where(valid, dist, np.inf)
        best = np.argmin(dist, axis=1)
        bd = dist[np.arange(len(best)), best]
        ranges[s:s + chunk] = bd
        hit[s:s + chunk] = np.where(np.isfinite(bd), best, -1)
    labels = np.where(hit >= 0, scene.labels[hit], NOISE).astype(np.int8)
    kinds = np.where(hit >= 0, scene.kinds[hit], SOLID).astype(np.int8)
    return ranges, labels, kinds


def trace(scene: Scene, origins, directions, rng, blind_return=0.35, glass_pass=0.2):
    """Ranges and labels as a scanner sees them through windows.

    Broken blinds return a beam at the window plane (part of the wall) or let it
    escape to the world outside (noise); glass returns nothing, or passes it on.
    """
    dirs = np.asarray(directions, float)
    origins = np.broadcast_to(np.asarray(origins, float), dirs.shape)
    ranges, labels, kinds = first_hits(scene, origins, dirs)
    draw = rng.random(len(dirs))
    escapes = ((kinds == BLINDS) & (draw >= blind_return)) | ((kinds == GLASS) & (draw < glass_pass))
    ranges[(kinds == GLASS) & ~escapes] = np.inf
    if escapes.any():
        start = origins[escapes] + (ranges[escapes] + 1e-3)[:, None] * dirs[escapes]
        beyond, _, _ = first_hits(scene, start, dirs[escapes])
        ranges[escapes] = ranges[escapes] + 1e-3 + beyond
        labels[escapes] = NOISE
    return ranges, labels


def cast_rays(room: SimRoom, origins, directions, rng=None):
    """Public entry (used by the device simulator): (ranges (N,) metres, inf = no return; labels (N,))."""
    return trace(build_scene(room), origins, directions, rng or np.random.default_rng(0))
