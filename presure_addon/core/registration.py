"""Registration of two half scans from one station (thesis 5.2.2, eq. 5.1-5.2), made robust.

The second half is inverted (the platform was turned by about 180 degrees),
then rotated by the angle between the reference side wall as each half sees
it (eq. 5.1; fitted over all its points, not two), and shifted so that the
side walls coincide. A point-to-plane refinement on all structure the halves
share then solves the small rotation and translation together; it is damped,
so a direction the shared walls cannot fix (along the side walls of a box
room) stays put instead of drifting. "Shared structure" here is every wall
line both halves see: each half sees a different part of it, so the lever arm
is the wall's whole length, not the few points where the halves overlap.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import PipelineError
from .frames import rotation_z
from .normals import plan_normals
from .walls import Line, detect_lines

BAND = (1.0, 2.2)  # metres above the floor: walls, above most furniture


@dataclass
class RegistrationResult:
    rotation_deg: float  # correction after the 180-degree inversion
    translation: np.ndarray  # (3,) of the inverted, rotated second half
    residual_m: float
    overlap_points: int
    reference_offsets: tuple
    figures: dict = field(default_factory=dict)

    @property
    def matrix(self) -> np.ndarray:
        """(3, 3) rotation taking the second half's levelled frame into the first's."""
        return rotation_z(np.radians(self.rotation_deg)) @ rotation_z(np.pi)

    def apply(self, points) -> np.ndarray:
        return np.asarray(points) @ self.matrix.T + self.translation

    def apply_normals(self, normals) -> np.ndarray:
        return np.asarray(normals) @ self.matrix.T


def register_halves(a_pts, a_nrm, a_floor, b_pts, b_nrm, b_floor, max_turn_error_deg=8.0,
                    max_offset_m=0.15, iterations=30) -> RegistrationResult:
    """Both halves levelled and cleaned, each in its own frame with the scanner at the origin."""
    flip = rotation_z(np.pi)
    b_pts, b_nrm = b_pts @ flip.T, b_nrm @ flip.T
    a_xy, a_n = _band(a_pts, a_nrm, a_floor)
    b_xy, b_n = _band(b_pts, b_nrm, b_floor)
    a_lines, b_lines = detect_lines(a_xy, a_n), detect_lines(b_xy, b_n)
    a_walls, b_walls = _side_walls(a_lines), _side_walls(b_lines)
    pairs = [(a_walls[s], b_walls[s]) for s in (1, -1) if a_walls.get(s) and b_walls.get(s)]
    if not pairs:
        raise PipelineError("cannot register the halves: no straight side wall seen by both")
    angles = [_angle_between(la, lb) for la, lb in pairs]
    weights = [min(la.support, lb.support) for la, lb in pairs]
    theta = float(np.average(angles, weights=weights))
    if abs(np.degrees(theta)) > max_turn_error_deg:
        raise PipelineError(f"the second scan does not fit the first: its side walls differ by "
                            f"{np.degrees(theta):.1f} degrees after the half turn (more than {max_turn_error_deg})")
    rot = rotation_z(theta)[:2, :2]
    shift = np.zeros(2)
    for la, lb in pairs:
        lb_normal = rot @ lb.normal
        shift += la.normal * (la.offset - lb.offset) / len(pairs) * np.sign(la.normal @ lb_normal)
    for la, lb in pairs:
        gap = abs((la.offset - lb.offset) - (shift @ la.normal))
        if gap > max_offset_m or abs(la.offset - lb.offset) > max_offset_m * 2:
            raise PipelineError(f"the second scan does not fit the first: a shared side wall is "
                                f"{abs(la.offset - lb.offset):.2f} m apart in the two halves")
    theta, shift, residual, overlap = _refine(a_lines, b_lines, theta, shift, iterations)
    if residual > 0.05:
        raise PipelineError(f"the second scan does not fit the first: {residual * 100:.1f} cm residual "
                            f"on the structure they share")
    translation = np.array([shift[0], shift[1], a_floor - b_floor])
    result = RegistrationResult(float(np.degrees(theta)), translation, residual, overlap,
                                tuple(float(la.offset) for la, _ in pairs))
    result.figures = {"rotation_deg": round(result.rotation_deg, 4),
                      "translation_m": [round(float(v), 4) for v in translation],
                      "residual_m": round(residual, 4), "overlap_points": overlap,
                      "reference_walls": len(pairs)}
    return result


def _band(pts, nrm, floor_z):
    z = pts[:, 2] - floor_z
    keep = (np.abs(nrm[:, 2]) < 0.3) & (z > BAND[0]) & (z < BAND[1])
    return pts[keep, :2], plan_normals(nrm[keep])


def _side_walls(lines, max_angle_deg=20.0) -> dict:
    """The strongest wall on each side of the scanner (+1 left, -1 right), running roughly along x."""
    best = {}
    for line in lines:
        side = int(np.sign(line.normal[1]))
        if abs(line.normal[1]) < np.cos(np.radians(max_angle_deg)):
            continue
        t = line.points @ line.direction
        # The reference wall runs past the scanner: both halves see part of it.
        if t.min() > 0.5 or t.max() < -0.5:
            continue
        if side not in best or line.support > best[side].support:
            best[side] = line
    return best


def _angle_between(la: Line, lb: Line) -> float:
    """Angle (radians) turning lb's direction onto la's, both taken modulo a half turn (eq. 5.1)."""
    d = np.arctan2(la.direction[1], la.direction[0]) - np.arctan2(lb.direction[1], lb.direction[0])
    return float((d + np.pi / 2) % np.pi - np.pi / 2)


def _refine(a_lines, b_lines, theta, shift, iterations, prior=1e-3, match_deg=3.0, match_m=0.1):
    """Gauss-Newton with a weak prior at the start: B's wall points onto the A walls they continue.

    The prior holds what the shared walls leave free where the reference-wall
    estimate put it. Returns (theta, shift, rms, points matched).
    """
    start = np.array([theta, *shift])
    rms, count = 0.0, 0
    for _ in range(iterations):
        rot = rotation_z(theta)[:2, :2]
        residuals, jacobians = [], []
        for lb in b_lines:
            p = lb.points @ rot.T + shift
            normal_b = rot @ lb.normal
            best = None
            for la in a_lines:
                if abs(la.normal @ normal_b) < np.cos(np.radians(match_deg)):
                    continue
                d = la.distance(p)
                if np.median(np.abs(d)) < match_m and (best is None or np.median(np.abs(d)) < best[0]):
                    best = (np.median(np.abs(d)), la, d)
            if best is None:
                continue
            _, la, d = best
            n = la.normal
            q = p - shift
            residuals.append(d)
            jacobians.append(np.column_stack([-n[0] * q[:, 1] + n[1] * q[:, 0],
                                              np.full(len(p), n[0]), np.full(len(p), n[1])]))
        if not residuals:
            break
        r, jac = np.concatenate(residuals), np.vstack(jacobians)
        count = len(r)
        w = 1.0 / np.maximum(1.0, np.abs(r) / 0.03)  # Huber: stray points count less
        h = jac.T @ (w[:, None] * jac)
        lam = prior * np.trace(h)
        pull = np.array([theta, *shift]) - start
        step = np.linalg.solve(h + lam * np.eye(3), -(jac.T @ (w * r) + lam * pull))
        theta += step[0]
        shift = shift + step[1:]
        rms = float(np.sqrt(np.average(r ** 2, weights=w)))
        if np.abs(step).max() < 1e-7:
            break
    return theta, shift, rms, count
