"""A sweep over real pseudo-terminals, turned into the simulated room by the core."""
import numpy as np

from presure_addon.core import geometry2d as g2
from presure_addon.core.io import read_scan
from presure_addon.core.pipeline import Pipeline
from presure_addon.core.simulate.samples import simulate
from presure_addon.device.rehearsal import capture_simulated_room


def test_captured_room_is_the_simulated_room(tmp_path):
    paths = capture_simulated_room("room1", tmp_path)
    model = Pipeline([read_scan(p) for p in paths]).model_room().model
    truth = simulate("room1").truth
    assert g2.polygon_iou(model.footprint, truth.footprint) > 0.99
    assert abs(model.height - truth.height) < 0.01
    assert model.partial
