"""Rooms the pipeline was not tuned on: other headings, other shapes, other rigs (issue 10)."""
import dataclasses
import functools

import numpy as np
import pytest

from presure_addon.core.errors import PipelineError
from presure_addon.core.io import Scan
from presure_addon.core.pipeline import Pipeline
from presure_addon.core.registration import register_halves
from presure_addon.core.simulate.room_classes import ROOM_CLASSES
from presure_addon.core.simulate.rooms import get_room
from presure_addon.core.simulate.samples import simulate
from presure_addon.core.simulate.scanner import _unit_noise


def _registered(sim):
    pipeline = Pipeline([Scan(h.points, f"half{k}", "m", ["x", "y", "z"], {}) for k, h in enumerate(sim.halves)])
    return pipeline.register()


@functools.lru_cache(maxsize=None)
def _room5_at(heading_deg):
    return simulate(dataclasses.replace(get_room("room5"), heading_deg=heading_deg), seed=5)


@pytest.mark.parametrize("heading_deg", [37.0, -113.0])
def test_registration_does_not_depend_on_the_scanner_heading(heading_deg):
    # The same room turned about the vertical: no wall runs along the scanner's sides any more.
    sim = _room5_at(heading_deg)
    result = _registered(sim)
    assert abs(result.rotation_deg - sim.registration["rotation_deg"]) < 0.2
    assert np.linalg.norm(result.translation[:2] - sim.registration["translation"]) < 0.03


@pytest.mark.parametrize("name, seed, shift_tol", [("l_office", 101, None), ("hexagon", 122, 0.03)])
def test_halves_sharing_few_walls_register(name, seed, shift_tol):
    room_class = ROOM_CLASSES[name]
    sim = simulate(room_class.build(), seed=seed, rig=room_class.rig)
    result = _registered(sim)
    assert abs(result.rotation_deg - sim.registration["rotation_deg"]) < 0.2
    if shift_tol is None:
        # The L's halves share one wall line: the shift along it is not fixed, and the result says so.
        assert result.fixed_directions == 1
    else:
        assert np.linalg.norm(result.translation[:2] - sim.registration["translation"]) < shift_tol


def test_a_half_without_walls_is_refused_saying_which():
    rng = np.random.default_rng(0)
    walls = np.column_stack([np.full(400, 3.0), rng.uniform(-2, 2, 400), rng.uniform(1.2, 2.0, 400)])
    floor = np.column_stack([rng.uniform(-2, 2, (400, 2)), np.zeros(400)])
    wall_normals, floor_normals = np.tile([-1.0, 0, 0], (400, 1)), np.tile([0, 0, 1.0], (400, 1))
    with pytest.raises(PipelineError, match="no wall line found in the second half"):
        register_halves(walls, wall_normals, 0.0, floor, floor_normals, 0.0)


def test_heavy_tailed_rig_noise_has_unit_variance_and_heavier_tails():
    rng = np.random.default_rng(3)
    gaussian, student = _unit_noise(rng, 400_000, None), _unit_noise(rng, 400_000, 3.0)
    assert abs(student.std() - 1.0) < 0.05 and abs(gaussian.std() - 1.0) < 0.01
    # Beyond four sigma: 6e-5 of Gaussian draws, about 0.5 % of Student-t (3 dof, unit variance).
    assert np.mean(np.abs(gaussian) > 4) < 2e-4 < 2e-3 < np.mean(np.abs(student) > 4)


def test_a_corner_hidden_from_floor_to_ceiling_is_where_its_walls_meet():
    # A 10 x 7 m room whose station stands 0.22 m beside a desk's side panel (as the hall class's
    # does): the panel hides the corner 7.2 m away, and 3.5 m of wall before it, at every height,
    # in both halves; the walls either side are seen, and no beam went beyond them there.
    from presure_addon.core.simulate.rooms import SimRoom, _desk
    from conftest import scans_of

    station = np.array([6.3, 3.64])
    room = SimRoom("desk_by_rig", "Room with a desk beside the rig", np.array([[0, 0], [10, 0], [10, 7], [0, 7.0]]),
                   2.7, np.array([*station, 0.45]), -24.0, full=True,
                   furniture=_desk(station[0] - 0.9, station[1] + 0.4, 0.0) + _desk(1.2, 0.5, 0.0),
                   turn_error_deg=2.0, turn_offset=(0.02, -0.03))
    sim = simulate(room, seed=7)
    result = Pipeline(scans_of(sim)).run_all()
    truth = np.array(sim.truth.to_dict()["footprint"])
    assert len(result.model.footprint) == 4
    # Every true corner has a modelled one within 3 cm (the halves share only the long walls, so the
    # shift along them is the registration prior's: about 2 cm here, which the short walls inherit).
    assert max(np.linalg.norm(result.model.footprint - c, axis=1).min() for c in truth) < 0.03
    assert "footprint_inferred" in [w["code"] for w in result.report["warnings"]]
