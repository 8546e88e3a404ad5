"""How the thesis rig turns (range, beam angle, pan angle) into x y z.

The SICK PLS lies on its side on a servo (thesis 4.1.2, Fig. 4.12): its 180-degree
fan is a vertical plane, beam angle 0 pointing at the floor, 90 forward, 180 at
the ceiling. The servo pans that plane about the vertical axis: pan 0 is forward
(+x), positive pans to the left (+y). The scanner frame has its origin on the pan
axis at the optical centre's height, x forward, y left, z up: the frame the
core reads SICK ASCII scans in.
"""
from __future__ import annotations

import numpy as np


def beam_directions(beam_deg, pan_deg) -> np.ndarray:
    """Unit vectors (N, 3) in the scanner frame for paired beam and pan angles."""
    elevation = np.radians(np.asarray(beam_deg, float) - 90.0)
    pan = np.radians(np.asarray(pan_deg, float))
    ce = np.cos(elevation)
    return np.column_stack([ce * np.cos(pan), ce * np.sin(pan), np.sin(elevation)])


def polar_to_xyz(range_m, beam_deg, pan_deg, mount_forward=0.0) -> np.ndarray:
    """Points (N, 3): the optical centre sits `mount_forward` metres ahead of the pan axis."""
    dirs = beam_directions(beam_deg, pan_deg)
    pan = np.radians(np.asarray(pan_deg, float))
    centre = mount_forward * np.column_stack([np.cos(pan), np.sin(pan), np.zeros_like(pan)])
    return centre + np.asarray(range_m, float)[:, None] * dirs
