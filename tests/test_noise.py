"""Noise removal against known truth: synthetic scans where each return's kind is known, and the simulated rooms."""
import numpy as np
import pytest

from conftest import f1, scans_of, simulated
from presure_addon.core.errors import ParameterError
from presure_addon.core.labels import label_points
from presure_addon.core.model import CLUTTER, FLOOR, NOISE, Ceiling, RoomModel, Wall
from presure_addon.core.noise import remove_noise
from presure_addon.core.normals import estimate_normals, estimate_normals_beside
from presure_addon.core.pipeline import Pipeline
from presure_addon.core.scan_geometry import beam_directions

SIGMA = (0.010, 0.003)  # the default range noise, sigma = a + b * range


def _scan(ranges_of, pans=np.arange(-40.0, 40.0, 1.25), beams=np.arange(60.0, 121.0, 1.0), seed=0):
    """Beams of a panning scanner (pan x beam lattice) with the true range of each from `ranges_of(dirs)`,
    range noise added, in shuffled order; returns directions, noisy ranges, true ranges."""
    pan, beam = np.meshgrid(pans, beams, indexing="ij")
    dirs = beam_directions(beam.ravel(), pan.ravel())
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(dirs))
    dirs = dirs[order]
    true = ranges_of(dirs)
    noisy = true + rng.normal(0, 1, len(true)) * (SIGMA[0] + SIGMA[1] * true)
    return dirs, noisy, true


def _mix(ranges, edge, seed=1):
    """Mixed pixels where `edge` (beams whose footprint straddles two surfaces at true ranges `edge`[:, 0/1]):
    a third of them return a range between the two. Returns the new ranges and which beams were mixed."""
    rng = np.random.default_rng(seed)
    mixed = np.isfinite(edge[:, 0]) & (rng.random(len(ranges)) < 1 / 3)
    share = rng.uniform(0.25, 0.75, mixed.sum())
    out = ranges.copy()
    out[mixed] = share * edge[mixed, 0] + (1 - share) * edge[mixed, 1]
    return out, mixed


def _box_before_wall(dirs):
    """A wall at x = 5 and, in front of it, a box face at x = 3.5 over |y| < 0.8, |z| < 0.6."""
    wall = 5.0 / dirs[:, 0]
    box = 3.5 / dirs[:, 0]
    p = box[:, None] * dirs
    on_box = (np.abs(p[:, 1]) < 0.8) & (np.abs(p[:, 2]) < 0.6)
    return np.where(on_box, box, wall), on_box, wall, box


def test_mixed_pixels_at_a_depth_edge_are_removed_and_both_surfaces_kept():
    dirs, ranges, _ = _scan(lambda d: _box_before_wall(d)[0])
    _, on_box, wall, box = _box_before_wall(dirs)
    # Beams within half a beam spacing of the box's outline straddle it and the wall behind.
    p = box[:, None] * dirs
    outline = np.minimum(np.abs(np.abs(p[:, 1]) - 0.8), np.abs(np.abs(p[:, 2]) - 0.6)) < 0.03
    outline &= (np.abs(p[:, 1]) < 0.83) & (np.abs(p[:, 2]) < 0.63)
    edge = np.where(outline[:, None], np.column_stack([box, wall]), np.nan)
    ranges, mixed = _mix(ranges, edge)
    keep = remove_noise(ranges[:, None] * dirs).keep
    assert mixed.sum() > 20
    assert np.count_nonzero(~keep & mixed) / mixed.sum() > 0.95
    assert np.count_nonzero(keep & ~mixed & on_box) / np.count_nonzero(~mixed & on_box) > 0.99
    assert np.count_nonzero(keep & ~mixed & ~on_box) / np.count_nonzero(~mixed & ~on_box) > 0.995


def test_a_grazing_floor_is_kept_and_returns_between_its_beams_are_not():
    # Beams one degree apart meet a floor 0.45 m below up to a metre apart: it is still one surface.
    floor = lambda d: 0.45 / -d[:, 2]  # noqa: E731
    dirs, ranges, true = _scan(floor, beams=np.arange(60.0, 87.0, 1.0))  # 30 to 3 degrees below the horizon
    # The next beam out meets the floor farther: a beam spread over both returns a range in between.
    farther = 0.45 / np.sin(-np.arcsin(dirs[:, 2]) - np.radians(1.0))
    edge = np.where((farther - true > 0.3)[:, None], np.column_stack([true, farther]), np.nan)
    ranges, mixed = _mix(ranges, edge)
    keep = remove_noise(ranges[:, None] * dirs).keep
    inside = dirs[:, 2] < -np.sin(np.radians(4.5))  # short of the scan's last rows, where lines end
    assert mixed.sum() > 100
    assert np.count_nonzero(~keep & mixed) / mixed.sum() > 0.95
    # Where a third of the beams are mixed, a few true returns have no clean neighbours to go by (the
    # labels take them back as floor: they are on it).
    assert np.count_nonzero(keep & ~mixed & inside) / np.count_nonzero(~mixed & inside) > 0.95


def _pole_before_wall(d, centre=3.0, radius=0.03):
    """A wall at x = 5 and a vertical pole of `radius` at (centre, 0), about one beam wide."""
    flat = d[:, 0] ** 2 + d[:, 1] ** 2
    reach = (centre * d[:, 0]) ** 2 - flat * (centre ** 2 - radius ** 2)
    hit = reach >= 0
    return np.where(hit, (centre * d[:, 0] - np.sqrt(np.maximum(reach, 0))) / flat, 5.0 / d[:, 0]), hit


def test_a_thin_pole_before_a_wall_is_kept():
    dirs, ranges, _ = _scan(lambda d: _pole_before_wall(d)[0], pans=np.arange(-10.0, 10.0, 1.25))
    pole = _pole_before_wall(dirs)[1]
    keep = remove_noise(ranges[:, None] * dirs).keep
    assert pole.sum() >= 30
    assert np.count_nonzero(keep & pole) / pole.sum() > 0.9


@pytest.mark.parametrize("room", ["room3", "room5"])
def test_labels_find_the_noise_and_keep_structure_and_clutter(room):
    sim = simulated(room)
    labels, true = Pipeline(scans_of(sim)).run_all().labels, sim.labels
    structure = np.isin(true, (2, 3, 4, 5))
    assert np.count_nonzero((labels == NOISE) & (true == NOISE)) / np.count_nonzero(true == NOISE) > 0.97
    assert np.count_nonzero((labels == NOISE) & structure) / structure.sum() < 0.005
    assert f1(np.isin(labels, (2, 3, 4, 5)), structure) > 0.98
    assert f1(labels == CLUTTER, true == CLUTTER) > 0.85


def test_noise_rejects_too_few_neighbours_and_bad_range_noise():
    pts = simulated("room1").halves[0].points
    with pytest.raises(ParameterError, match="k >= 8"):
        remove_noise(pts, k=7)
    with pytest.raises(ParameterError, match="range noise"):
        remove_noise(pts, range_noise=(0.0, 0.003))


def test_normals_from_the_noise_stage_neighbours_are_estimate_normals():
    pts = simulated("room5").halves[0].points
    result = remove_noise(pts)
    chosen = result.keep & (np.arange(len(pts)) % 3 > 0)  # some clean points with fewer than k chosen beside them
    angle = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", estimate_normals(pts[chosen]),
                                                   estimate_normals_beside(pts, result.beside, chosen)), -1, 1)))
    # Equal up to rounding; patches whose normal is ill-defined (all beams in one direction) may differ.
    assert np.mean(angle < 1e-3) > 0.995


def test_floor_is_judged_along_the_beam():
    footprint = np.array([[-1.0, -6.0], [12.0, -6.0], [12.0, 6.0], [-1.0, 6.0]])
    model = RoomModel(footprint, -0.45, [Ceiling(2.7, footprint)], [Wall((k, (k + 1) % 4)) for k in range(4)])
    # At 5 m the beam meets the floor at 5 degrees: 3 cm of height there is 34 cm of range, no range noise.
    x5, x8 = np.sqrt(5.0 ** 2 - 0.45 ** 2), np.sqrt(8.0 ** 2 - 0.45 ** 2)
    pts = np.array([[x5, 0.0, -0.447], [x5, 0.0, -0.42], [0.5, 0.0, -0.43], [x8, 0.5, -0.432]])
    ranges = np.linalg.norm(pts, axis=1)
    keep = np.array([True, True, True, False])
    labels = label_points(pts, ranges, keep, model)
    # On the floor; the foot of something standing on it; near the scanner, where height is range; a
    # removed return 18 mm up at 8 m, 32 cm along its beam from the floor, is not taken back as floor.
    assert labels.tolist() == [FLOOR, CLUTTER, FLOOR, NOISE]
