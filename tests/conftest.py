"""Shared fixtures: simulated rooms with ground truth, computed once per session."""
import functools
from pathlib import Path

import numpy as np
import pytest

from presure_addon.core.io import Scan
from presure_addon.core.simulate.samples import simulate

REPO = Path(__file__).resolve().parents[1]
SHARED_REAL = REPO.parent / "shared" / "data" / "real"


@functools.lru_cache(maxsize=None)
def simulated(name, seed=11):
    return simulate(name, seed=seed)


def scans_of(sim):
    return [Scan(h.points, f"{sim.room.name}_{'ab'[k]}", "m", ["x", "y", "z"], {}) for k, h in enumerate(sim.halves)]


@pytest.fixture
def real_dir():
    if not SHARED_REAL.is_dir():
        pytest.skip(f"real scans not available: {SHARED_REAL} is absent (it ships beside the repo, not in it)")
    return SHARED_REAL


def f1(pred, true):
    tp = np.count_nonzero(pred & true)
    return 2 * tp / max(np.count_nonzero(pred) + np.count_nonzero(true), 1)
