"""Registration of two half scans against the simulator's true turn and shift (issue 10, item 2).

With the platform turned by about 180 degrees the halves overlap only along the line that
divides them, so they share the walls that line crosses. From near a corner it crosses two walls
at right angles, which fix the shift in both directions; across a rectangular room it crosses
two parallel walls, which fix it across them only, and the result must say so.
"""
import functools

import numpy as np
import pytest

from conftest import levelled_half, scans_of
from presure_addon.core.frames import rotation_z
from presure_addon.core.pipeline import Pipeline, PipelineParams
from presure_addon.core.registration import register_halves
from presure_addon.core.simulate.room_classes import HEAVY_TAILS, ROOM_CLASSES
from presure_addon.core.simulate.rooms import Opening, SimRoom, _chair, _desk
from presure_addon.core.simulate.samples import simulate
from presure_addon.core.simulate.scanner import RigParams

THESIS_RIG = RigParams()
FINE_RIG = RigParams(pan_steps=241, beam_step_deg=0.6)  # a finer fan and pan step than the thesis's


def _office_from_a_corner(station, heading_deg, turn_error_deg, turn_offset) -> SimRoom:
    """A 6 x 4.5 m office with the scanner near a corner, turned so the line dividing the halves
    cuts that corner: the halves share the two walls meeting there."""
    footprint = np.array([[0, 0], [6.0, 0], [6.0, 4.5], [0, 4.5]], float)
    return SimRoom("corner_office", "office scanned from near a corner", footprint, 2.7,
                   np.array([*station, 0.45]), heading_deg, full=True,
                   furniture=_desk(4.5, 0.5) + _chair(4.5, 1.2, 90.0),
                   openings=[Opening(0, 1.0, 2.8, 0.9, 2.1, "blinds"), Opening(1, 2.5, 3.4, 0.0, 2.05, "door")],
                   turn_error_deg=turn_error_deg, turn_offset=turn_offset)


def _corridor() -> SimRoom:
    """A 12 x 2 m corridor scanned from its middle looking along it: each half sees one end wall,
    both see the long walls, so nothing the halves share fixes the shift along the corridor."""
    footprint = np.array([[0, 0], [12.0, 0], [12.0, 2.0], [0, 2.0]], float)
    return SimRoom("corridor", "corridor scanned along its length", footprint, 2.6, np.array([6.0, 1.0, 0.45]),
                   0.0, full=True, turn_error_deg=2.5, turn_offset=(0.05, 0.02))


CORNERS = {  # station near the top-left or the bottom-left corner, two rigs each
    "top-left, thesis rig": (((1.2, 3.3), -45.0, 2.8, (0.04, -0.03)), THESIS_RIG, 2),
    "top-left, fine rig": (((1.2, 3.3), -45.0, 2.8, (0.04, -0.03)), FINE_RIG, 3),
    "bottom-left, thesis rig": (((1.0, 1.1), 45.0, -2.2, (0.03, 0.05)), THESIS_RIG, 6),
    "bottom-left, heavy tails": (((1.0, 1.1), 45.0, -2.2, (0.03, 0.05)), HEAVY_TAILS, 7),
}


@functools.lru_cache(maxsize=None)
def _corner_halves(case):
    room, rig, seed = CORNERS[case]
    sim = simulate(_office_from_a_corner(*room), seed=seed, rig=rig)
    return sim, levelled_half(sim.halves[0]), levelled_half(sim.halves[1]), rig


def _shift_error(result, sim) -> np.ndarray:
    return result.translation[:2] - np.array(sim.registration["translation"])


@pytest.mark.parametrize("case", list(CORNERS))
def test_halves_sharing_two_square_walls_register_to_millimetres(case):
    sim, a, b, rig = _corner_halves(case)
    result = register_halves(*a, *b, range_noise=rig.range_sigma)
    assert abs(result.rotation_deg - sim.registration["rotation_deg"]) <= 0.1
    assert np.linalg.norm(_shift_error(result, sim)) <= 0.005
    assert result.fixed_directions == 2 and result.free_bearing_deg is None and result.warnings == []
    # The residual is the scatter of the kept wall points about their wall: the rig's range noise
    # at the walls' ranges (1-5 m here), a little less for the trimmed tails.
    a, b = rig.range_sigma
    assert 0.5 * (a + b) < result.residual_m < a + 5 * b
    assert result.inlier_points > 300


def _simulated_with_rig(name, seed):
    """A room class on its own rig, or a thesis room (by name) on the thesis rig."""
    if name in ROOM_CLASSES:
        return simulate(ROOM_CLASSES[name].build(), seed=seed, rig=ROOM_CLASSES[name].rig), ROOM_CLASSES[name].rig
    return simulate(name, seed=seed), THESIS_RIG


@pytest.mark.parametrize("name, seed", [("l_office", 101), ("long_office", 151), ("wide_opening", 161),
                                        ("room4", 4)])
def test_halves_sharing_parallel_walls_fix_the_shift_across_them_and_say_the_rest_is_free(name, seed):
    sim, rig = _simulated_with_rig(name, seed)
    pipeline = Pipeline(scans_of(sim), PipelineParams(range_noise=rig.range_sigma))
    result = pipeline.register()
    assert abs(result.rotation_deg - sim.registration["rotation_deg"]) <= 0.1
    assert result.fixed_directions == 1
    free = np.radians(result.free_bearing_deg)
    across = np.array([-np.sin(free), np.cos(free)])
    assert abs(_shift_error(result, sim) @ across) <= 0.005
    # The free direction runs along the shared walls: the true shift along it is what stays unknown.
    assert [w["code"] for w in pipeline.warnings if w["code"].startswith("registration")] == [
        "registration_unconstrained"]


def test_a_corridor_seen_along_its_length_is_free_along_it():
    sim = simulate(_corridor(), seed=5)
    pipeline = Pipeline(scans_of(sim))
    result = pipeline.register()
    # The corridor runs along x in the first half's levelled frame (heading 0, tilt about a degree).
    assert min(result.free_bearing_deg, 180.0 - result.free_bearing_deg) < 2.0
    assert abs(_shift_error(result, sim)[1]) <= 0.005
    warning = next(w for w in pipeline.warnings if w["code"] == "registration_unconstrained")
    assert "kept at no shift" in warning["message"]
    assert result.figures["fixed_directions"] == 1 and result.figures["shift_sd_m"][0] is None


@pytest.mark.parametrize("turn_deg", [37.0, -113.0])
def test_turning_both_halves_alike_turns_the_shift_and_keeps_the_turn(turn_deg):
    # Both levelled halves turned by one angle about the vertical: B -> A is R b + t before, so
    # R (Q b) + Q t after (turns about z commute): the same turn, the shift turned by Q.
    sim, (a_pts, a_nrm, a_floor), (b_pts, b_nrm, b_floor), rig = _corner_halves("top-left, thesis rig")
    before = register_halves(a_pts, a_nrm, a_floor, b_pts, b_nrm, b_floor, range_noise=rig.range_sigma)
    q = rotation_z(np.radians(turn_deg))
    after = register_halves(a_pts @ q.T, a_nrm @ q.T, a_floor, b_pts @ q.T, b_nrm @ q.T, b_floor,
                            range_noise=rig.range_sigma)
    assert abs(after.rotation_deg - before.rotation_deg) < 0.01
    assert np.linalg.norm(after.translation - q @ before.translation) < 0.001


@pytest.mark.parametrize("extra_turn_deg, extra_shift", [(4.0, (0.08, -0.03)), (-5.0, (-0.05, 0.07))])
def test_a_second_half_turned_and_moved_further_registers_to_the_moved_truth(extra_turn_deg, extra_shift):
    # The second half turned by 175-185 degrees and moved by up to 10 cm: its levelled points
    # become Q b + s, so the true map onto the first half is R Q^T (b' - s) + t.
    sim, a, (b_pts, b_nrm, b_floor), rig = _corner_halves("bottom-left, thesis rig")
    q = rotation_z(np.radians(extra_turn_deg))
    s = np.array([*extra_shift, 0.0])
    result = register_halves(*a, b_pts @ q.T + s, b_nrm @ q.T, b_floor, range_noise=rig.range_sigma)
    true_turn = sim.registration["rotation_deg"] - extra_turn_deg
    true_map = rotation_z(np.radians(true_turn)) @ rotation_z(np.pi)
    true_shift = np.array(sim.registration["translation"]) - (true_map @ s)[:2]
    assert abs(result.rotation_deg - true_turn) <= 0.1
    assert np.linalg.norm(result.translation[:2] - true_shift) <= 0.005
