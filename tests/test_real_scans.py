"""The real PCL room scans (two 360-degree scans of one room, from ../shared, not in the repo)."""
import numpy as np

from presure_addon.core.io import read_scan
from presure_addon.core.pipeline import Pipeline


def test_both_pcl_scans_give_the_same_sensible_room(real_dir):
    rooms = [Pipeline([read_scan(real_dir / "pcl-room-scans" / f"room_scan{k}.pcd")]).model_room().model
             for k in (1, 2)]
    for room in rooms:
        length, width = room.length_width
        assert not room.partial
        assert 10.0 < length < 12.0 and 4.5 < width < 5.0  # main room about 10.5 x 4.9 m
        assert 2.8 < room.height < 3.0
        assert abs(room.floor_z + 1.27) < 0.05  # the sensor stood about 1.27 m above the floor
    widths = [r.length_width[1] for r in rooms]
    heights = [r.height for r in rooms]
    assert abs(widths[0] - widths[1]) < 0.05 and abs(heights[0] - heights[1]) < 0.05
    assert np.isfinite([r.volume for r in rooms]).all()
