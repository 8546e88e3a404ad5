"""The fast paths against slow, independent computations of the same thing on small inputs."""
import numpy as np

from conftest import layered_model, simulated
from presure_addon.core import labels as labels_module
from presure_addon.core import noise
from presure_addon.core.labels import label_points
from presure_addon.core.model import CEILING, COLUMN, FLOOR, NOISE, WALL
from presure_addon.core.openings import RADIUS, _Station


def test_sparse_rows_keep_what_was_written_as_they_grow():
    store = noise._Sparse(1000)
    store.add("value", (2,), np.int32)
    rng = np.random.default_rng(0)
    written = {}
    for _ in range(40):  # many small placements: the arrays grow several times
        rows = np.unique(rng.integers(0, 1000, 30))
        at = store.place(rows)
        store.arrays["value"][:, at] = [rows, 2 * rows]
        written.update({int(r): (int(r), 2 * int(r)) for r in rows})
    slots = store.slot[list(written)]
    assert len(np.unique(slots)) == len(written) == store.used  # one slot a row, none shared
    assert (store.slot >= 0).sum() == len(written)
    assert [tuple(store.arrays["value"][:, s]) for s in slots] == list(written.values())


def test_noise_deciding_on_demand_equals_the_lattice_filled_for_every_point_first():
    """The lattice and the fits are filled only where a test needs them, in slots given in that order; filled
    for every beam up front, in another order, they give the same decisions."""
    pts = simulated("room3").halves[0].points
    on_demand = noise.remove_noise(pts).keep

    ensure = noise._Beams.ensure

    def everything_first(self, rows):
        if not self.has_far.any():
            ensure(self, np.arange(len(self.q))[::-1])
        ensure(self, rows)

    noise._Beams.ensure = everything_first
    try:
        filled_first = noise.remove_noise(pts).keep
    finally:
        noise._Beams.ensure = ensure
    assert 0 < np.count_nonzero(~on_demand) < len(pts) // 5
    assert np.array_equal(on_demand, filled_first)


def test_labels_in_chunks_equal_each_point_labelled_alone(monkeypatch):
    model = layered_model()
    rng = np.random.default_rng(3)
    n = 3000
    # Points over the room and past it, at floor, soffit, ceiling and wall heights and between.
    xy = rng.uniform([-1.5, -1.5], [5.5, 3.5], (n, 2))
    z = rng.choice([-0.45, 1.75, 2.25, 0.5, 3.0], n) + rng.normal(0, 0.02, n)
    pts = np.column_stack([xy, z])
    ranges = np.linalg.norm(pts - [1.0, 1.0, 0.0], axis=1)
    keep = rng.random(n) < 0.9
    station_z = rng.choice([0.0, 0.2], n)
    alone = np.array([label_points(pts[i:i + 1], ranges[i:i + 1], keep[i:i + 1], model, station_z[i:i + 1])[0]
                      for i in range(n)])
    monkeypatch.setattr(labels_module, "_CHUNK", 257)
    chunked = label_points(pts, ranges, keep, model, station_z)
    assert set(np.unique(alone)) >= {FLOOR, CEILING, WALL, COLUMN, NOISE}
    assert np.array_equal(chunked, alone)


def test_station_shares_count_the_beams_a_brute_force_search_finds():
    """A station's KD-tree (built unbalanced) finds, for each wall sample, every beam within the judging radius:
    the counts equal those of distances to every beam."""
    points = simulated("room1").halves[0].points
    station = _Station(points, np.zeros(3), noise.RANGE_NOISE)
    rng = np.random.default_rng(5)
    targets = points[rng.choice(len(points), 100, replace=False)] * 1.01  # just beyond returns: near many beams
    d = targets / np.linalg.norm(targets, axis=1)[:, None]
    _, near = station.tree.query(d, k=16, distance_upper_bound=station.radius)
    by_tree = (near < len(station.xy)).sum(axis=1)
    chord = np.linalg.norm(station.directions[None, :, :] - d[:, None, :], axis=2)
    by_brute_force = np.minimum((chord <= station.radius).sum(axis=1), 16)
    assert station.radius == RADIUS * station.step
    assert by_brute_force.max() > 1
    assert np.array_equal(by_tree, by_brute_force)
