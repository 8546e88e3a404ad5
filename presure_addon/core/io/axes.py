"""Axis mapping specs such as "x,z,-y" (new x = old x, new y = old z, new z = -old y)."""
import numpy as np

from ..errors import ParameterError

_AXES = "xyz"


def parse_axes(spec):
    """3x3 signed permutation matrix M with ``new = M @ old`` for ``spec``.

    ``spec`` names, for each new axis x, y, z in turn, the old axis it takes
    with an optional sign: three comma-separated items from x, y, z, each
    used once.
    """
    if not isinstance(spec, str):
        raise ParameterError(f"axes must be a string like 'x,z,-y'; got {spec!r}")
    items = [item.strip().lower() for item in spec.split(",")]
    if len(items) != 3:
        raise ParameterError(f"axes {spec!r} must name three axes, like 'x,z,-y'")
    matrix = np.zeros((3, 3))
    for new_axis, item in enumerate(items):
        sign = -1.0 if item.startswith("-") else 1.0
        letter = item.lstrip("+-")
        if len(item) - len(letter) > 1 or letter not in ("x", "y", "z"):
            raise ParameterError(f"axes {spec!r}: {item!r} is not x, y or z with an optional sign")
        old_axis = _AXES.index(letter)
        if matrix[:, old_axis].any():
            raise ParameterError(f"axes {spec!r} uses {letter} twice; each axis must appear once")
        matrix[new_axis, old_axis] = sign
    return matrix
