"""The real PCL room scans (two 360-degree scans of one room, from ../shared, not in the repo)."""
import subprocess
import sys

from conftest import REPO
from presure_addon.core.io import read_scan
from presure_addon.core.pipeline import Pipeline


def test_first_pcl_scan_gives_the_main_room(real_dir):
    room = Pipeline([read_scan(real_dir / "pcl-room-scans" / "room_scan1.pcd")]).model_room().model
    length, width = room.length_width
    assert not room.partial and len(room.footprint) == 4
    assert 10.0 < length < 11.5 and 4.4 < width < 5.0  # main room about 10.5 x 4.9 m
    assert 2.8 < room.height < 3.0
    assert abs(room.floor_z + 1.27) < 0.05  # the sensor stood about 1.27 m above the floor


def test_second_pcl_scan_converts_or_fails_in_one_line(real_dir, tmp_path):
    # Its room opens onto adjoining spaces on several sides; the footprint is not yet found
    # reliably (see README), but the command must never leave a traceback or a partial output.
    out = subprocess.run([sys.executable, "-m", "presure_addon", "convert",
                          str(real_dir / "pcl-room-scans" / "room_scan2.pcd"), "-o", str(tmp_path / "out")],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    if out.returncode:
        assert out.stderr.startswith("presure: error: room_scan2:") and len(out.stderr.splitlines()) == 1
        assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
    else:
        assert (tmp_path / "out" / "room_scan2.report.json").exists()
