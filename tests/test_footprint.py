"""The global footprint (core/footprint.py) on hand-built rooms: lines, beams and faces placed by hand,
so the truth is the room they were drawn from."""
import numpy as np
import pytest

from presure_addon.core import footprint as fp
from presure_addon.core.walls import Line, fit_line

ROOM = np.array([[-2.0, -1.5], [4.0, -1.5], [4.0, 2.5], [-2.0, 2.5]])  # CCW, the station at the origin inside
CEILING, STATION_Z = 2.7, 1.2


def _turn(xy, degrees):
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return np.asarray(xy) @ np.array([[c, -s], [s, c]]).T


def _line(a, b, count=200):
    """The wall line through a and b, fitted to `count` points along it (its support)."""
    t = np.linspace(0.0, 1.0, count)[:, None]
    points = np.asarray(a) + t * (np.asarray(b) - np.asarray(a))
    normal, offset, rms = fit_line(points)
    return Line(normal, offset, points, rms)


def _walls(room):
    return [_line(room[k], room[(k + 1) % len(room)]) for k in range(len(room))]


def _ceiling_beams(room, spacing=0.1, station=(0.0, 0.0)):
    """(stations, ends) in plan of beams from the station to ceiling returns all over the room."""
    lo, hi = room.min(axis=0), room.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], spacing), np.arange(lo[1], hi[1], spacing))
    ends = np.column_stack([gx.ravel(), gy.ravel()])
    ends = ends[_inside(ends, room)]
    return np.tile(station, (len(ends), 1)), ends


def _inside(xy, poly):
    from presure_addon.core.geometry2d import point_in_polygon
    return point_in_polygon(xy, poly)


def _same_polygon(found, truth, tol):
    """Every true corner has a found corner within `tol`, and they are as many."""
    assert len(found) == len(truth), found
    assert max(np.linalg.norm(found - c, axis=1).min() for c in truth) < tol, found


@pytest.mark.parametrize("heading", [0.0, 37.0, -113.0])
def test_a_room_is_its_walls_whatever_its_heading_and_a_desk_inside_it_is_not(heading):
    room = _turn(ROOM, heading)
    desk = _line(*_turn([[0.5, 1.0], [1.7, 1.0]], heading), count=40)  # a desk's face: a line across the room
    stations, ends = _ceiling_beams(room)
    corners, edges = fp.global_footprint(_walls(room) + [desk], stations, ends)
    _same_polygon(corners, room, 1e-6)
    assert sorted(edges) == [0, 1, 2, 3]


def test_a_corner_no_beam_reached_is_closed_where_its_walls_meet():
    # Something beside the rig hides the whole north-east corner: no return there, and the two walls
    # seen only up to a metre from it.
    stations, ends = _ceiling_beams(ROOM)
    hidden = (ends[:, 0] > 2.5) & (ends[:, 1] > 1.0)
    walls = _walls(ROOM)
    walls[1] = _line([4.0, -1.5], [4.0, 1.5])
    walls[2] = _line([3.0, 2.5], [-2.0, 2.5])
    corners, _ = fp.global_footprint(walls, stations[~hidden], ends[~hidden])
    _same_polygon(corners, ROOM, 1e-6)


def _east_wall_with_window(count=60):
    """Returns facing west on the wall x = 4: all over it but a window from y = 0 to 1.5, sill 0.9,
    head 2.2 (heights above the floor at z = 0)."""
    y, z = np.meshgrid(np.linspace(-1.5, 2.5, count), np.linspace(0.0, CEILING - 0.16, count))
    window = (y > 0.0) & (y < 1.5) & (z > 0.9) & (z < 2.2)
    xyz = np.column_stack([np.full((~window).sum(), 4.0), y[~window], z[~window]])
    return xyz, np.tile([1.0, 0.0], (len(xyz), 1))


def test_beams_out_through_a_window_end_at_the_wall():
    walls = _walls(ROOM)
    # The ceiling of the room beyond, seen through the window: returns up to 3 m past the east wall.
    outside = np.column_stack([np.linspace(4.6, 7.0, 30).repeat(10), np.tile(np.linspace(0.2, 1.3, 10), 30)])
    stations, inside = _ceiling_beams(ROOM)
    ends = np.vstack([inside, outside])
    ends_xyz = np.column_stack([ends, np.full(len(ends), CEILING)])
    stations_xyz = np.column_stack([np.zeros((len(ends), 2)), np.full(len(ends), STATION_Z)])
    faces, facing = _east_wall_with_window()
    extents = fp.wall_extents(walls, faces, facing, [CEILING], 1.8)
    stopped = fp.free_space_ends(walls, extents, stations_xyz, ends_xyz)
    assert np.all(stopped[len(inside):, 0] < 4.0 + 1e-9)  # every beam through the window stops at the wall
    reach = np.linalg.norm(inside, axis=1)
    short = np.maximum(reach - 0.05, 0.0) / np.maximum(reach, 1e-9)
    np.testing.assert_allclose(stopped[:len(inside)], inside * short[:, None], atol=1e-9)  # the room's own: 5 cm short
    beyond = _line([7.0, -1.5], [7.0, 2.5])  # the next room's far wall
    corners, _ = fp.global_footprint(walls + [beyond], stations_xyz[:, :2], stopped)
    _same_polygon(corners, ROOM, 1e-6)


def test_a_beam_under_the_ceiling_is_no_wall():
    # A downstand beam across the room, its faces from 2.4 m to the ceiling: beams to the ceiling
    # beyond it pass under it.
    beam = _line([1.0, -1.5], [1.0, 2.5])
    x = np.full(400, 1.0)
    y, z = np.meshgrid(np.linspace(-1.5, 2.5, 40), np.linspace(2.4, CEILING - 0.16, 10))
    faces = np.column_stack([x, y.ravel(), z.ravel()])
    [extent] = fp.wall_extents([beam], faces, np.tile([1.0, 0.0], (400, 1)), [CEILING], 1.8)
    end = np.array([[3.0, 0.5, CEILING]])
    stopped = fp.free_space_ends([beam], [extent], np.array([[0.0, 0.0, STATION_Z]]), end)
    assert stopped[0, 0] > 2.9  # under the beam: on to the ceiling return


def test_a_notch_smaller_than_a_corner_is_worth_is_dropped_and_a_larger_one_kept():
    walls = _walls(ROOM)
    # A 0.5 x 0.4 m pillar in the south-east corner (0.2 m^2), then a 1.5 x 1.0 m one (1.5 m^2).
    for width, depth, kept in ((0.5, 0.4, False), (1.5, 1.0, True)):
        west, north = _line([4.0 - width, -1.5], [4.0 - width, -1.5 + depth]), _line([4.0, -1.5 + depth],
                                                                                  [4.0 - width, -1.5 + depth])
        lines = walls + [west, north]
        notched = np.array([[-2.0, -1.5], [4.0 - width, -1.5], [4.0 - width, -1.5 + depth], [4.0, -1.5 + depth],
                            [4.0, 2.5], [-2.0, 2.5]])
        corners, edges = fp._fewer_corners(notched, [0, 4, 5, 1, 2, 3], lines, [fp._Support(ln) for ln in lines])
        _same_polygon(corners, notched if kept else ROOM, 1e-9)
        assert len(edges) == len(corners)


def test_a_half_scan_ends_on_the_line_through_its_station():
    # A half turn looking north (y > 0): the room beyond it, south of the station, was not seen.
    # A few returns behind it all the same (mixed pixels at the field's edge) see nothing of that room.
    stations, ends = _ceiling_beams(ROOM)
    ahead = (ends[:, 1] > 0.0) | (np.arange(len(ends)) % 5 == 0)
    corners, edges = fp.global_footprint(_walls(ROOM), stations[ahead], ends[ahead], keep_out=(np.array([0.0, 1.0]), 0.0))
    _same_polygon(corners, np.array([[-2.0, 0.0], [4.0, 0.0], [4.0, 2.5], [-2.0, 2.5]]), 1e-6)
    assert edges.count(-1) == 1  # the closing edge is no wall


def test_a_short_dense_face_before_a_wall_does_not_move_the_wall():
    # A 0.4 m radiator 15 cm before the east wall, with more returns on it than the wall has in all.
    walls = _walls(ROOM)
    radiator = _line([3.85, 0.0], [3.85, 0.4], count=800)
    stations, ends = _ceiling_beams(ROOM)
    corners, _ = fp.global_footprint(walls + [radiator], stations, ends)
    _same_polygon(corners, ROOM, 1e-6)


def test_a_step_in_a_wall_is_kept():
    # The east wall steps out by 0.3 m for its last 2 m (a chimney breast's return): 0.6 m^2, yet a wall.
    stepped = np.array([[-2.0, -1.5], [4.0, -1.5], [4.0, 0.5], [4.3, 0.5], [4.3, 2.5], [-2.0, 2.5]])
    stations, ends = _ceiling_beams(stepped)
    corners, _ = fp.global_footprint(_walls(stepped), stations, ends)
    _same_polygon(corners, stepped, 1e-6)


def test_the_area_a_corner_sweeps_does_not_cancel_where_the_chain_folds():
    # A chain that crosses the line to its new corner: its polygon's signed area is 0 (two triangles of
    # 0.5 m^2, opposite ways round), the area swept is 1 m^2.
    apex, chain = np.zeros(2), [np.array(p, float) for p in ((1, 1), (1, 0), (-1, 0), (-1, -1))]
    from presure_addon.core.geometry2d import polygon_area
    assert polygon_area(np.array(chain + [apex])) == 0.0
    assert fp._swept(apex, chain) == 1.0
