"""Registration of two half scans from one station (thesis 5.2.2, eq. 5.1-5.2), made robust.

The second half is inverted (the platform was turned by about 180 degrees). Eq. 5.1 takes the
rotation from the angle between one reference side wall as each half sees it; here every wall
line the halves share votes: the angle between each pair of lines within the turn error of
parallel, weighted by their points, and the densest angle wins. Each of the second half's lines
then matches the first half's line parallel to it and within the shift's reach whose extent
continues its own (the same wall, each half seeing its own part), and the shift is the least
squares fit to their offsets (eq. 5.2 over every shared wall, not one). So neither a heading
nor a straight wall along the scanner's side is needed: an L-shaped room whose halves share
two short walls at right angles registers.

The shift is then refined with the turn and every shared wall's line at once (both halves' points
on one line per wall, robust weights in units of the range noise), so no half's short stretch of
a wall is extrapolated to the other's. With a 180-degree turn the halves overlap only along the
line that divides them: the walls it crosses are what they share, and when those walls are
parallel (a rectangular room, unless the scanner stood near a corner) they fix the shift across
them only. The shift's information matrix says so: a direction it fixes worse than
`max_shift_sd_m` is named in a warning (one nothing fixes stays at the seed, no shift); the result
also carries the residual (rms point-to-line distance of the inliers, metres) and the inlier count.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import PipelineError
from .frames import rotation_z
from .noise import RANGE_NOISE
from .normals import plan_normals
from .sanity import warning
from .walls import Line, detect_lines, fit_line

BAND = (1.0, 2.2)  # metres above the floor: walls, above most furniture
# A shift direction known worse than this (standard deviation, metres) has no shared surface
# across it: only the refinement's weak hold at the seed keeps it anywhere.
UNFIXED_SD_M = 1.0


@dataclass
class RegistrationResult:
    rotation_deg: float  # correction after the 180-degree inversion
    translation: np.ndarray  # (3,) of the inverted, rotated second half
    residual_m: float  # rms distance of the inlier points to their shared wall's line
    inlier_points: int  # points of both halves on the shared walls that the fit kept
    matched_walls: int  # wall lines of the second half matched to one of the first's
    fixed_directions: int  # of the shift's two, those the shared walls fix to max_shift_sd_m
    # Bearing (degrees, 0-180, in SCAN_A's levelled frame) of the direction the shared walls fix
    # worst, when they fix it worse than max_shift_sd_m; None when they fix both.
    free_bearing_deg: float | None = None
    warnings: list = field(default_factory=list)  # sanity.warning-style {code, message} dicts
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
                    max_offset_m=0.15, range_noise=RANGE_NOISE, turn_sigma_deg=0.03,
                    max_shift_sd_m=0.005) -> RegistrationResult:
    """Both halves levelled and cleaned, each in its own frame with the scanner at the origin.

    `range_noise` (a, b: sigma = a + b * range metres) scales the robust weights. `turn_sigma_deg`
    is how far the refinement may take the turn from the wall directions' vote: about that
    vote's own precision in a rectangular room (many pairs of long parallel lines), where the
    shared walls, often short in one half, fix it worse. `max_shift_sd_m`: a direction of the
    shift known worse than this is reported as not fixed."""
    flip = rotation_z(np.pi)
    b_pts, b_nrm = b_pts @ flip.T, b_nrm @ flip.T
    a_lines = detect_lines(*_band(a_pts, a_nrm, a_floor))
    b_lines = detect_lines(*_band(b_pts, b_nrm, b_floor))
    if not a_lines or not b_lines:
        which = "first" if not a_lines else "second"
        raise PipelineError(f"cannot register the halves: no wall line found in the {which} half "
                            f"between {BAND[0]} and {BAND[1]} m above its floor")
    theta = _turn_from_wall_directions(a_lines, b_lines, max_turn_error_deg, range_noise)
    if theta is None:
        raise PipelineError(f"the second scan does not fit the first: none of its {len(b_lines)} wall lines is "
                            f"within {max_turn_error_deg} degrees of parallel to one of the first's "
                            f"{len(a_lines)} after the half turn")
    shift, pairs = _shift_from_wall_offsets(a_lines, b_lines, theta, max_offset_m)
    if not pairs:
        raise PipelineError(f"the second scan does not fit the first: no wall line of it continues one of the "
                            f"first's within {max_offset_m * 100:.0f} cm after the half turn")
    theta, shift, information, residual, inliers, scale = _refine_on_shared_walls(
        [(c[3], c[4]) for c in pairs], theta, shift, np.radians(turn_sigma_deg), range_noise)
    if residual > 0.05:
        raise PipelineError(f"the second scan does not fit the first: {residual * 100:.1f} cm residual "
                            f"on the structure they share")
    # The shift's standard deviation along each principal direction of what the shared walls fix,
    # weakest first: one beyond `max_shift_sd_m` is not fixed, one beyond UNFIXED_SD_M has no
    # shared wall across it and stays at the seed (no shift). The floor on the strength keeps a
    # direction with none at all finite (far beyond UNFIXED_SD_M).
    strength, axes = np.linalg.eigh(information)
    shift_sd = scale / np.sqrt(np.maximum(strength, 1e-12))
    fixed = int(np.count_nonzero(shift_sd <= max_shift_sd_m))
    warnings, bearing = [], None
    if fixed < 2:
        free = axes[:, 0]
        bearing = float(np.degrees(np.arctan2(free[1], free[0])) % 180.0)
        held = ("no wall both halves see runs across it, so it is kept at no shift and may be out by as much "
                "as the scanner moved between the halves" if shift_sd[0] > UNFIXED_SD_M else
                f"the walls both halves see fix it only to +-{shift_sd[0] * 100:.1f} cm")
        warnings.append(warning("registration_unconstrained", (
            f"the second half's shift along the bearing {bearing:.0f} degrees (in the first scan's levelled "
            f"frame) is uncertain: {held} ({len(pairs)} shared wall line(s))")))
    translation = np.array([shift[0], shift[1], a_floor - b_floor])
    result = RegistrationResult(float(np.degrees(theta)), translation, residual, inliers, len(pairs), fixed,
                                bearing, warnings)
    result.figures = {"rotation_deg": round(result.rotation_deg, 4),
                      "translation_m": [round(float(v), 4) for v in translation],
                      "residual_m": round(residual, 4), "inlier_points": inliers,
                      "matched_walls": len(pairs), "fixed_directions": fixed,
                      "free_bearing_deg": None if bearing is None else round(bearing, 1),
                      "shift_sd_m": [round(float(v), 4) if v <= UNFIXED_SD_M else None for v in shift_sd]}
    return result


def _band(pts, nrm, floor_z):
    z = pts[:, 2] - floor_z
    keep = (np.abs(nrm[:, 2]) < 0.3) & (z > BAND[0]) & (z < BAND[1])
    return pts[keep, :2], plan_normals(nrm[keep])


def _angle_between(direction_a, direction_b) -> float:
    """Angle (radians) turning direction_b onto direction_a, both taken modulo a half turn (eq. 5.1)."""
    d = np.arctan2(direction_a[1], direction_a[0]) - np.arctan2(direction_b[1], direction_b[0])
    return float((d + np.pi / 2) % np.pi - np.pi / 2)


def _turn_from_wall_directions(a_lines, b_lines, max_deg, range_noise, spread_deg=0.5,
                               step_deg=0.05) -> float | None:
    """The turn most wall points agree on: a kernel density of the angles between every pair of
    lines within `max_deg` of parallel, each weighted by the smaller line's points, picks the
    peak; the turn is then the mean of the angles near it, each pair weighted by how well its
    two lines' directions are known (robust refits: a short or scattered line counts little)."""
    angles, weights, near_pairs = [], [], []
    for la in a_lines:
        for lb in b_lines:
            d = _angle_between(la.direction, lb.direction)
            if abs(d) <= np.radians(max_deg):
                angles.append(d)
                weights.append(min(la.support, lb.support))
                near_pairs.append((la, lb))
    if not angles:
        return None
    angles, weights = np.array(angles), np.array(weights, float)
    grid = np.radians(np.arange(-max_deg, max_deg + step_deg / 2, step_deg))
    density = (weights[None] * np.exp(-0.5 * ((grid[:, None] - angles[None]) / np.radians(spread_deg)) ** 2)).sum(1)
    peak = grid[int(np.argmax(density))]
    near = np.flatnonzero(np.abs(angles - peak) < np.radians(2 * spread_deg))
    fits = {}
    for k in near:
        for line in near_pairs[k]:
            if id(line) not in fits:
                fits[id(line)] = _robust_direction(line.points, range_noise)
    turns, precisions = [], []
    for k in near:
        (dir_a, info_a), (dir_b, info_b) = (fits[id(line)] for line in near_pairs[k])
        turns.append(_angle_between(dir_a, dir_b))
        precisions.append(1.0 / (1.0 / info_a + 1.0 / info_b))
    return float(np.average(turns, weights=precisions))


def _robust_direction(xy, range_noise, rounds=6):
    """(unit direction, 1 / its angle's variance in rad^-2) of a wall line refitted with Tukey
    weights in units of the range noise: heavy-tailed noise and a few clutter points tilt a
    plain fit of a short line by tenths of a degree."""
    sigma = _range_sigma(xy, range_noise)
    weights = 1.0 / sigma ** 2
    scale = 1.0
    for _ in range(rounds):
        normal, offset, _ = fit_line(xy, weights)
        z = (xy @ normal - offset) / sigma
        scale = _robust_scale(z)
        weights = _tukey(z / scale) / sigma ** 2
    normal, offset, _ = fit_line(xy, weights)
    direction = np.array([-normal[1], normal[0]])
    along = xy @ direction
    centre = (weights * along).sum() / weights.sum()
    return direction, float((weights * (along - centre) ** 2).sum() / scale ** 2)


def _robust_scale(z, least=0.3) -> float:
    """The spread of residuals `z` (in units of the range noise) from their median absolute value.
    At least `least`: a rig quieter than the range noise says, or ranges rounded to a centimetre
    (many residuals alike), must not make the weights reject points a few millimetres off."""
    return max(1.4826 * float(np.median(np.abs(z))), least)


def _tukey(z, c=4.685) -> np.ndarray:
    """Tukey's biweight of residuals `z` in units of their scale: 1 at zero, 0 beyond `c`."""
    u = z / c
    return np.where(np.abs(u) < 1, (1 - u ** 2) ** 2, 0.0)


def _continues(la: Line, pts_b, max_gap=2.5) -> bool:
    """Whether points along line `la` meet or overlap its own points (within `max_gap`)."""
    ta, tb = la.points @ la.direction, pts_b @ la.direction
    return max(ta.min(), tb.min()) - min(ta.max(), tb.max()) <= max_gap


def _shift_from_wall_offsets(a_lines, b_lines, theta, max_offset, parallel_deg=2.0, max_gap=2.5, rounds=4,
                             min_spread=0.1, agree_m=0.03):
    """(shift, matched pairs): the shift that puts each of the second half's
    lines (turned by `theta`) onto the first half's line it continues.

    A pair is the same wall when the lines are parallel, face the same way, lie within
    `max_offset` of each other and their extents meet, overlap or leave a gap (a door, a window)
    of at most `max_gap`: each half sees its own part of a wall. The shift is fitted by least squares to the pairs' offsets,
    each B line taking the A line its current shift fits best, with stray pairs (a cabinet's
    face a few centimetres before a wall) down-weighted; a direction no matched walls fix
    (`min_spread`: their normals' spread across it, as a share of all) stays at no shift."""
    rot = rotation_z(theta)[:2, :2]
    candidates = []  # per B line: [(A normal, offset gap, weight, A line, B line), ...]
    for lb in b_lines:
        normal_b = rot @ lb.normal
        pts_b = lb.points @ rot.T
        options = []
        for la in a_lines:
            if la.normal @ normal_b < np.cos(np.radians(parallel_deg)):
                continue
            gap = la.offset - lb.offset
            if abs(gap) > max_offset:
                continue
            if not _continues(la, pts_b, max_gap):
                continue
            options.append((la.normal, gap, float(min(la.support, lb.support)), la, lb))
        if options:
            candidates.append(options)
    shift = np.zeros(2)
    if not candidates:
        return shift, []
    for _ in range(rounds):
        chosen = [min(opts, key=lambda o: abs(o[0] @ shift - o[1])) for opts in candidates]
        normals = np.array([c[0] for c in chosen])
        gaps = np.array([c[1] for c in chosen])
        w = np.array([c[2] for c in chosen]) / np.maximum(1.0, np.abs(normals @ shift - gaps) / 0.02)
        h = (w[:, None, None] * normals[:, :, None] * normals[:, None, :]).sum(0)
        # Only directions the walls fix well are solved: two walls a few degrees from parallel
        # would otherwise turn a centimetre between their offsets into decimetres along them.
        strength, axes = np.linalg.eigh(h)
        fixed_axes = axes[:, strength > min_spread * strength.sum()]
        rhs = (w[:, None] * normals * gaps[:, None]).sum(0)
        shift = fixed_axes @ ((fixed_axes.T @ rhs) / strength[strength > min_spread * strength.sum()])
    # The pairs the shift fits are the shared walls; one it leaves centimetres off is a cabinet's
    # face or another wall that happened to lie near, and would pull the refinement after it.
    agreeing = [c for c in chosen if abs(c[0] @ shift - c[1]) < agree_m]
    return shift, agreeing or chosen


def _refine_on_shared_walls(pairs, theta, shift, theta_sigma, range_noise, iterations=30, hold=1e-3):
    """Gauss-Newton on the turn, the shift and every shared wall's own line at once: each matched
    pair is one wall, and both halves' points lie on it (A's as they are, B's turned and shifted).

    Fitting B's points to the line A fitted to its own part extrapolates that line along the wall:
    A often sees only a short stretch beside the split between the halves, whose direction is
    a few tenths of a degree off, and over the two or three metres to B's stretch that is a
    centimetre. The wall fitted to both stretches at once has their whole length as its
    baseline. Residuals are in units of the range noise at each point's range, with Tukey
    weights (clutter before a wall, mixed pixels). The turn is held near the wall directions'
    vote (`theta_sigma`): the few shared walls fix it worse than every line's direction does.
    The shift is held weakly at its seed, so a direction the shared walls leave free stays there.
    Returns (turn, shift, information matrix of the shift from the walls alone, rms of the inliers
    in metres, inlier points, robust scale of the normalised residuals)."""
    x = np.concatenate([[theta], shift] + [[np.arctan2(la.normal[1], la.normal[0]), la.offset] for la, _ in pairs])
    seed = x.copy()
    sigmas = [(_range_sigma(la.points, range_noise), _range_sigma(lb.points, range_noise)) for la, lb in pairs]
    turn_prior = np.zeros(len(x))
    turn_prior[0] = 1.0 / theta_sigma ** 2
    for _ in range(iterations):
        rot = rotation_z(x[0])[:2, :2]
        jacobians, residuals, weights, scales = [], [], [], []
        for k, (la, lb) in enumerate(pairs):
            phi, col = x[3 + 2 * k], 3 + 2 * k
            normal, along = np.array([np.cos(phi), np.sin(phi)]), np.array([-np.sin(phi), np.cos(phi)])
            b_turned = lb.points @ rot.T
            b_moved = b_turned + x[1:3]
            r_a, r_b = la.points @ normal - x[col + 1], b_moved @ normal - x[col + 1]
            j_a = np.zeros((len(r_a), len(x)))
            j_a[:, col], j_a[:, col + 1] = la.points @ along, -1.0
            j_b = np.zeros((len(r_b), len(x)))
            j_b[:, 0] = b_turned @ np.array([normal[1], -normal[0]])  # d(normal . R b)/d turn
            j_b[:, 1:3] = normal
            j_b[:, col], j_b[:, col + 1] = b_moved @ along, -1.0
            sigma = np.concatenate(sigmas[k])
            z = np.concatenate([r_a, r_b]) / sigma
            scale = _robust_scale(z)
            weights.append(_tukey(z / scale) / sigma ** 2)
            jacobians += [j_a, j_b]
            residuals += [r_a, r_b]
            scales.append(scale)
        jac, r, w = np.vstack(jacobians), np.concatenate(residuals), np.concatenate(weights)
        h = jac.T @ (w[:, None] * jac) + np.diag(turn_prior)
        shift_hold = np.zeros(len(x))
        shift_hold[1:3] = hold * np.trace(h[1:3, 1:3])
        step = np.linalg.solve(h + np.diag(shift_hold), -(jac.T @ (w * r) + (turn_prior + shift_hold) * (x - seed)))
        x = x + step
        if np.abs(step).max() < 1e-8:
            break
    # What the walls (and the turn's prior) tell of the shift once the turn and every wall's line
    # are free too: the Schur complement of the shift's block.
    rest = [0] + list(range(3, len(x)))
    information = h[1:3, 1:3] - h[1:3][:, rest] @ np.linalg.solve(h[np.ix_(rest, rest)], h[rest][:, 1:3])
    inliers = w > 0
    rms = float(np.sqrt(np.mean(r[inliers] ** 2)))
    return float(x[0]), x[1:3], information, rms, int(inliers.sum()), float(np.median(scales))


def _range_sigma(xy, range_noise):
    return range_noise[0] + range_noise[1] * np.linalg.norm(xy, axis=1)
