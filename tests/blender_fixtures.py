"""Shared fixtures for the Blender-layer tests (real bpy from PyPI, headless, no mocks).

Imported by tests/test_blender_*.py (not a conftest, so the core's tests never load bpy).
"""
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import presure_addon  # noqa: E402
from presure_addon.core.model import Ceiling, Column, RoomModel, Wall  # noqa: E402


@pytest.fixture(scope="session")
def addon():
    presure_addon.register()
    yield presure_addon
    presure_addon.unregister()


@pytest.fixture
def fresh_file(addon):
    """An empty factory-settings file before each test."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    yield bpy.context.scene


def _walls(n):
    return [Wall((k, (k + 1) % n), point_count=100 + k) for k in range(n)]


def box_model(length=4.0, width=3.0, height=2.5, floor_z=-1.2):
    footprint = np.array([[0, 0], [length, 0], [length, width], [0, width]], float)
    return RoomModel(footprint, floor_z, [Ceiling(height, footprint.copy(), 500)], _walls(4))


def layered_model():
    """L-shaped room, a soffit (2.2 m) along the long south wall under a 2.7 m ceiling, one column."""
    footprint = np.array([[0, 0], [6, 0], [6, 4], [3, 4], [3, 2.5], [0, 2.5]], float)
    soffit = np.array([[0, 0], [6, 0], [6, 1], [0, 1]], float)
    main = np.array([[0, 1], [6, 1], [6, 4], [3, 4], [3, 2.5], [0, 2.5]], float)
    column = np.array([[4, 2], [4.4, 2], [4.4, 2.4], [4, 2.4]], float)
    return RoomModel(footprint, 0.0, [Ceiling(2.7, main, 300), Ceiling(2.2, soffit, 80)], _walls(6),
                     [Column(column, 40)])


def write_ascii_scan(path, points):
    np.savetxt(path, points, fmt="%.4f")
    return path


SAMPLES = Path(__file__).resolve().parents[1] / "sample_scans"


@pytest.fixture(scope="session")
def sample_scans():
    """The repository's simulated SICK ASCII scans: {room: [paths]} (room1: one partial scan;
    room4: two halves under a layered ceiling)."""
    return {"room1": [SAMPLES / "room1_a.txt"], "room4": [SAMPLES / "room4_a.txt", SAMPLES / "room4_b.txt"]}
