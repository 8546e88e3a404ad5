"""Metamorphic tests: the same room scanned with fewer points must give the same room (issue 10).

Each perturbation is applied to every half in its own scanner frame; the dimensions must stay
within 2 cm of the unperturbed conversion and of the simulated truth.
"""
import functools

import numpy as np
import pytest

from conftest import scans_of, simulated
from presure_addon.core.io import Scan
from presure_addon.core.pipeline import Pipeline


def _dropped(share, seed):
    return lambda points, half: points[np.random.default_rng(seed + half).random(len(points)) >= share]


def _sector_occluded(start_deg, width_deg=15.0):
    """A person standing in a `width_deg` sector of the view: its points are missing."""
    def occlude(points, half):
        bearing = np.degrees(np.arctan2(points[:, 1], points[:, 0]))
        return points[np.mod(bearing - start_deg, 360.0) >= width_deg]
    return occlude


PERTURBATIONS = {
    "1 % dropped": _dropped(0.01, 7),
    "5 % dropped": _dropped(0.05, 9),
    "half density": lambda points, half: points[::2],
    "15 deg sector at 30 deg": _sector_occluded(30.0),
    "15 deg sector at 250 deg": _sector_occluded(250.0),
}


@functools.lru_cache(maxsize=None)
def _dimensions(room, perturbation=None):
    scans = scans_of(simulated(room))
    if perturbation is not None:
        change = PERTURBATIONS[perturbation]
        scans = [Scan(change(s.points, k), s.path, s.unit, s.columns, {}) for k, s in enumerate(scans)]
    model = Pipeline(scans).run_all().model
    return np.array([*model.length_width, model.height])


def _check(room, perturbation):
    truth = simulated(room).truth
    perturbed = _dimensions(room, perturbation)
    assert np.abs(perturbed - _dimensions(room)).max() < 0.02
    assert np.abs(perturbed - np.array([*truth.length_width, truth.height])).max() < 0.02


@pytest.mark.parametrize("perturbation", list(PERTURBATIONS))
def test_fewer_points_give_the_same_trapezium_room(perturbation):
    _check("room5", perturbation)


@pytest.mark.parametrize("perturbation", [
    "5 % dropped",
    pytest.param("half density", marks=pytest.mark.xfail(
        strict=True, reason="at half density the lab's two 5 m end walls leave fewer than 12 returns above the "
                            "furniture in the fitting sample: no line to close the footprint with")),
])
def test_fewer_points_give_the_same_long_lab(perturbation):
    _check("room3", perturbation)
