"""What every format reader returns: named per-point columns, before any checks."""
from dataclasses import dataclass

import numpy as np

from ..errors import ScanFileError


@dataclass
class Table:
    columns: dict[str, np.ndarray]  # column name -> (N,) array, in file order
    row_lines: np.ndarray | None = None  # 1-based source line of each row (text formats only)

    def where(self, row):
        """(line, suffix) locating ``row`` for an error message."""
        if self.row_lines is not None:
            return int(self.row_lines[row]), ""
        return None, f" (point {row + 1})"

    def take(self, keep):
        """The rows selected by index or mask ``keep``."""
        lines = None if self.row_lines is None else self.row_lines[keep]
        return Table({name: values[keep] for name, values in self.columns.items()}, lines)


def require_unique(path, names, line=None):
    seen = set()
    for name in names:
        if name in seen:
            raise ScanFileError(path, f"column '{name}' is named twice", line)
        seen.add(name)
