"""A room captured end to end through the simulated rig: real ptys, the real capture code.

For checks and demos: each half of one of the core's simulated rooms is swept over the PLS and
Maestro simulators, the platform turned in between, and the scan files written as a real
capture writes them. The servo is idealised (instant, no settle time) and the line unpaced, so
a room takes seconds, not minutes.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..core.simulate.rooms import get_room
from .faults import Faults
from .pls import Timing
from .ranges import RoomRanges
from .servo import ServoSettings
from .simulator import DeviceSimulator
from .sweep import PanRange, SweepSettings, run_sweep

INSTANT_SERVO_DEG_PER_S = 1e6


def capture_simulated_room(name: str, out_dir, pan: PanRange = PanRange(), faults: Faults = Faults(),
                           seed: int = 0) -> list[Path]:
    """Scan paths `<out_dir>/<name>_a.txt` (and `_b.txt` for a full room), as `presure convert` takes them."""
    room = get_room(name)
    out_dir = Path(out_dir)
    paths = []
    with DeviceSimulator(RoomRanges(room, seed=seed), faults, pace=False,
                         slew_deg_per_s=INSTANT_SERVO_DEG_PER_S) as sim:
        settings = SweepSettings(port=sim.scanner_path, output=out_dir / f"{name}_a.txt", pan=pan,
                                 servo=ServoSettings(port=sim.servo_path, settle_s=0.0,
                                                     slew_deg_per_s=INSTANT_SERVO_DEG_PER_S),
                                 timing=Timing(baud_settle_s=0.01))
        paths.append(run_sweep(settings).scan_path)
        if room.full:
            sim.turn_platform()
            second = replace(settings, output=out_dir / f"{name}_b.txt", second_half=True)
            paths.append(run_sweep(second).scan_path)
    return paths
