"""Wall lines sharing one orientation (walls.square_walls) and walls hidden from the station, on plan points with known truth."""
import numpy as np

from presure_addon.core.walls import Line, fit_line, square_walls


def wall_points(a, b, rng, noise=0.01, spacing=0.02, recess=None):
    """Noisy points along segment a-b; `recess` (t0, t1, depth) pushes part of it back, like a niche."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = np.arange(0.0, 1.0, spacing / np.linalg.norm(b - a))
    pts = a + t[:, None] * (b - a)
    normal = np.array([(b - a)[1], -(b - a)[0]]) / np.linalg.norm(b - a)
    offset = rng.normal(0, noise, len(t))
    if recess is not None:
        offset += np.where((t > recess[0]) & (t < recess[1]), recess[2], 0.0)
    return pts + offset[:, None] * normal


def line_through(points):
    normal, offset, rms = fit_line(points)
    return Line(normal, offset, points, rms)


def angle_between(a: Line, b: Line) -> float:
    """Degrees between two lines' orientations, modulo 90."""
    d = np.degrees(np.arctan2(a.normal[1], a.normal[0]) - np.arctan2(b.normal[1], b.normal[0])) % 90
    return min(d, 90 - d)


def rectangle_walls(rng, recess):
    corners = [(-2.0, -1.5), (4.0, -1.5), (4.0, 2.5), (-2.0, 2.5)]
    walls = [wall_points(corners[k], corners[(k + 1) % 4], rng) for k in range(4)]
    walls[3] = wall_points(corners[3], corners[0], rng, recess=recess)  # the left wall, x = -2
    return [line_through(w) for w in walls]


def test_a_niche_no_longer_tilts_its_wall():
    rng = np.random.default_rng(1)
    lines = rectangle_walls(rng, recess=(0.0, 0.45, 0.07))  # 7 cm deep over the lower part
    assert angle_between(lines[3], lines[1]) > 0.5  # the fit alone leans into the niche
    squared = square_walls(lines, [0, 1, 2, 3])
    assert max(angle_between(squared[i], squared[0]) for i in range(4)) < 1e-6
    # Each wall lies on its face: the left one at x = -2 beside its niche, not leaning into it.
    for k, (axis, place) in enumerate([(1, -1.5), (0, 4.0), (1, 2.5), (0, -2.0)]):
        assert abs(squared[k].anchor[axis] - place) < 0.005, k


def test_a_splayed_wall_keeps_its_angle():
    rng = np.random.default_rng(2)
    lines = rectangle_walls(rng, recess=None)
    splayed = line_through(wall_points((4.0, -1.5), (4.0 + 4 * np.tan(np.radians(4)), 2.5), rng))
    squared = square_walls([*lines[:1], splayed, *lines[2:]], [0, 1, 2, 3])
    assert abs(angle_between(squared[1], squared[0]) - 4.0) < 0.2


def test_a_wall_whose_face_leans_keeps_its_angle():
    # 1.4 degrees off square, within reach of the others, but its face leans: it keeps its own line.
    rng = np.random.default_rng(3)
    lines = rectangle_walls(rng, recess=None)
    leaning = line_through(wall_points((4.0, -1.5), (4.0 + 4 * np.tan(np.radians(1.4)), 2.5), rng, noise=0.002))
    squared = square_walls([*lines[:1], leaning, *lines[2:]], [0, 1, 2, 3])
    assert abs(angle_between(squared[1], squared[0]) - 1.4) < 0.1
    assert max(angle_between(squared[i], squared[0]) for i in (2, 3)) < 1e-6  # the others are squared
