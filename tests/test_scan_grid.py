"""The scan-grid neighbour path (core/scan_grid.py) against hand-built grids and against the KD-tree path."""
import numpy as np
import pytest

from conftest import simulated
from presure_addon.core.io import Scan
from presure_addon.core.noise import remove_noise
from presure_addon.core.normals import angular_neighbours
from presure_addon.core.pipeline import Pipeline
from presure_addon.core.scan_geometry import beam_directions
from presure_addon.core.scan_grid import _near_lines_tree, beam_neighbours, grid_from_indices, grid_from_order
from presure_addon.core.simulate.room_classes import ROOM_CLASSES
from presure_addon.core.simulate.samples import simulate
from presure_addon.core.simulate.scanner import RigParams

AGREEMENT = 0.995  # the bar: labels from the grid agree with the KD-tree's on this share of points


def _lattice(pans, beams, missing=()):
    """Beam directions of a panning scanner, fan by fan (as the rig records them), and the (fan, beam) of each;
    `missing`: (fan, beam) pairs that returned nothing."""
    fan, beam = (g.ravel() for g in np.meshgrid(np.arange(len(pans)), np.arange(len(beams)), indexing="ij"))
    kept = np.array([(f, b) not in set(missing) for f, b in zip(fan, beam)])
    fan, beam = fan[kept], beam[kept]
    return beam_directions(np.asarray(beams)[beam], np.asarray(pans)[fan]), fan, beam


def _cells(idx, fan, beam):
    """Neighbour indices as (fan, beam) pairs."""
    return [(int(fan[j]), int(beam[j])) for j in idx]


def test_a_hand_built_grid_gives_the_neighbours_one_writes_down():
    # Fans 2.5 degrees apart, beams 1 degree apart about the horizon (beam 90 = elevation 0): from the centre
    # beam the nearest are the beams above and below (1 deg), then two steps along the fan (2 deg), then the
    # fans either side (2.5 deg), then the four diagonal beams (sqrt(2.5^2 + 1) = 2.69 deg); three steps along
    # the fan (3 deg) are farther.
    pans, beams = np.arange(-5.0, 5.1, 2.5), np.arange(87.0, 94.0, 1.0)
    dirs, fan, beam = _lattice(pans, beams)
    centre = int(np.flatnonzero((fan == 2) & (beam == 3))[0])
    idx = beam_neighbours(dirs, 10)[centre]
    assert _cells(idx[:1], fan, beam) == [(2, 3)]
    got = _cells(idx[1:], fan, beam)
    assert set(got[0:2]) == {(2, 2), (2, 4)}
    assert set(got[2:4]) == {(2, 1), (2, 5)}
    assert set(got[4:6]) == {(1, 3), (3, 3)}
    assert set(got[6:10]) == {(1, 2), (1, 4), (3, 2), (3, 4)}


def test_a_missing_return_is_skipped_and_the_next_nearest_taken():
    pans, beams = np.arange(-5.0, 5.1, 2.5), np.arange(87.0, 94.0, 1.0)
    dirs, fan, beam = _lattice(pans, beams, missing=[(2, 4), (3, 3)])
    centre = int(np.flatnonzero((fan == 2) & (beam == 3))[0])
    got = _cells(beam_neighbours(dirs, 8)[centre, 1:], fan, beam)
    # Without (2, 4) and (3, 3): (2, 2) at 1 deg; (2, 1), (2, 5) at 2; (1, 3) at 2.5; the four diagonals at 2.69.
    assert got[0] == (2, 2)
    assert set(got[1:3]) == {(2, 1), (2, 5)}
    assert got[3] == (1, 3)
    assert set(got[4:]) == {(1, 2), (1, 4), (3, 2), (3, 4)}


def test_the_grid_is_recovered_from_the_order_of_the_beams():
    pans, beams = np.arange(-30.0, 30.1, 1.5), np.arange(0.0, 180.1, 1.0)
    missing = [(0, 0), (3, 90), (3, 91), (3, 92), (7, 180), (8, 0), (8, 1)]  # dropped beams, fans begun late
    dirs, fan, beam = _lattice(pans, beams, missing)
    grid = grid_from_order(dirs)
    assert grid is not None and not grid.cyclic
    assert np.array_equal(grid.fan, fan) and np.array_equal(grid.beam, beam)
    assert np.allclose(np.degrees(grid.azimuth), pans) and np.allclose(np.degrees(grid.elevation), beams - 90.0)
    # Swept the other way (fans from right to left, beams ceiling to floor): the same grid, its indices reversed.
    reverse = grid_from_order(dirs[::-1])
    assert np.array_equal(reverse.fan, fan[::-1]) and np.array_equal(reverse.beam, beam[::-1])


def test_an_e57_grid_is_read_either_way_round_and_from_any_first_index():
    pans, beams = np.arange(-180.0, 180.0, 2.0), np.arange(30.0, 150.1, 1.0)
    dirs, fan, beam = _lattice(pans, beams)
    order = np.random.default_rng(0).permutation(len(dirs))  # a file need not list them fan by fan
    for first, second in ((fan, beam), (beam + 60_000, fan + 7)):
        grid = grid_from_indices(dirs[order], first[order], second[order])
        assert grid.cyclic  # 360 degrees of fans: the first follows the last
        assert np.array_equal(grid.fan, fan[order]) and np.array_equal(grid.beam, beam[order])
    # The lattice is exact, so beams tie in distance: the k nearest are those at the KD-tree's distances.
    dirs = dirs[order]
    by_grid = _distances(dirs, beam_neighbours(dirs, 10, (fan[order], beam[order])))
    by_tree = _distances(dirs, angular_neighbours(dirs, np.zeros(3), 10))
    assert np.allclose(by_grid, by_tree, atol=1e-9)


def _distances(dirs, idx, among=None):
    """Each beam's distances to the neighbours `idx` lists (indices into `among`, by default `dirs`), nearest
    first."""
    among = dirs if among is None else among
    return np.sort(np.linalg.norm(among[idx] - dirs[:, None], axis=2), axis=1)


def test_indices_that_are_no_grid_of_the_beams_are_refused():
    dirs, fan, beam = _lattice(np.arange(-10.0, 10.1, 2.0), np.arange(80.0, 100.1, 1.0))
    shuffled = np.random.default_rng(1).permutation(len(dirs))
    assert grid_from_indices(dirs, fan[shuffled], beam) is None
    assert grid_from_indices(dirs, fan, np.zeros_like(beam)) is None  # one cell for many beams


def test_shuffled_points_fall_back_to_the_kd_tree():
    pts = simulated("room4").halves[0].points
    order = np.random.default_rng(3).permutation(len(pts))
    rel = pts[order]
    assert grid_from_order(rel / np.linalg.norm(rel, axis=1)[:, None]) is None
    assert np.array_equal(beam_neighbours(rel, 10), angular_neighbours(rel, np.zeros(3), 10))


def _agreement(points):
    """Share of points labelled alike by the grid path (points in scan order) and the KD-tree path (the same
    points shuffled, so that no grid can be recovered)."""
    dirs = points / np.linalg.norm(points, axis=1)[:, None]
    order = np.random.default_rng(5).permutation(len(points))
    assert grid_from_order(dirs) is not None and grid_from_order(dirs[order]) is None
    by_grid = remove_noise(points).keep
    by_tree = np.empty(len(points), bool)
    by_tree[order] = remove_noise(points[order]).keep
    return np.mean(by_grid == by_tree)


RIGS = {"thesis": RigParams(), "fine": RigParams(pan_steps=301, beam_step_deg=0.5),
        "coarse pan": RigParams(pan_steps=61, beam_step_deg=0.75), "coarse beams": RigParams(pan_steps=241, beam_step_deg=2.0)}


@pytest.mark.parametrize("rig", RIGS)
def test_grid_and_kd_tree_agree_on_rigs(rig):
    sim = simulate("room4", seed=2, rig=RIGS[rig])
    for half in sim.halves:
        assert _agreement(half.points) >= AGREEMENT


@pytest.mark.parametrize("name", list(ROOM_CLASSES)[:4])
def test_grid_and_kd_tree_agree_on_room_classes(name):
    room_class = ROOM_CLASSES[name]
    sim = simulate(room_class.build(), seed=room_class.seeds[0], rig=room_class.rig)
    assert _agreement(sim.halves[0].points) >= AGREEMENT


def test_the_grid_a_file_records_serves_points_in_any_order():
    # An E57 gives each point's row and column, in whatever order it lists them: the pipeline then finds the
    # same beams beside each point as for the same points listed fan by fan, whose grid it recovers; so the
    # same labels and, from those beams, the same normals. The KD-tree breaks ties between beams by the order
    # of the points (15 % of these normals change); the grid only for the few beams it leaves to the tree.
    pts = simulated("room5").halves[0].points
    grid = grid_from_order(pts / np.linalg.norm(pts, axis=1)[:, None])
    order = np.random.default_rng(7).permutation(len(pts))
    in_order = Pipeline([Scan(pts, "a", "m", ["x", "y", "z"], {})])
    extra = {"column": grid.fan[order].astype(np.int32), "row": grid.beam[order].astype(np.int32)}
    listed = Pipeline([Scan(pts[order], "a.e57", "m", ["x", "y", "z"], extra)])
    assert np.array_equal(listed.remove_noise().keep, in_order.remove_noise().keep[order])
    changed = np.abs(listed.normals - in_order.normals[order]).max(axis=1) > 1e-9
    assert np.mean(changed) < 0.001


def test_beams_the_grid_cannot_prove_are_found_by_a_tree_of_the_lines_near_them():
    # The beams of the lowest lines (near the pole, where every fan meets) found by a KD-tree of the lines
    # within the widest window of theirs: the KD-tree's nearest over every beam.
    dirs, fan, beam = _lattice(np.arange(-90.0, 90.1, 1.0), np.arange(0.0, 60.1, 1.0))
    rows = np.flatnonzero(beam <= 3)
    idx = np.full((len(dirs), 11), -1)
    _near_lines_tree(dirs, grid_from_order(dirs), 10, rows, idx)
    assert (idx[beam > 3] == -1).all()
    assert np.allclose(_distances(dirs[rows], idx[rows], dirs), 
                       _distances(dirs[rows], angular_neighbours(dirs, np.zeros(3), 10, rows), dirs), atol=1e-12)


def test_fans_across_the_gap_of_an_almost_full_turn_are_found():
    # Fans every 2 degrees but for a 6-degree gap: not a full turn, yet the last fan's nearest beams include
    # the first fan's, across the gap. Its window cannot prove otherwise, and they are found.
    dirs, fan, beam = _lattice(np.arange(-180.0, 174.1, 2.0), np.arange(60.0, 120.1, 10.0))
    assert not grid_from_order(dirs).cyclic
    assert np.allclose(_distances(dirs, beam_neighbours(dirs, 10)),
                       _distances(dirs, angular_neighbours(dirs, np.zeros(3), 10)), atol=1e-12)
