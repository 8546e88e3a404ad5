"""Fast parsing of whitespace-separated numeric rows, with line-precise errors.

The block must use only spaces and b"\\n" as separators. Token boundaries are
found with numpy and numbers are parsed by np.fromstring, so a million rows
take well under a second; only a faulty block is re-scanned token by token to
name the first offending line.
"""
import warnings

import numpy as np

from ..errors import ScanFileError

_SENTINEL = b" 0"  # np.fromstring accepts a bad last token like "3e"; one more number exposes it


def parse_rows(path, block, first_line, ncols):
    """(values (rows, ncols) float64, row_lines (rows,) 1-based) from ``block``.

    Blank lines are skipped; ``first_line`` is the line number of the block's
    first line in the file.
    """
    buf = np.frombuffer(block, np.uint8)
    in_token = buf > 32
    starts = np.flatnonzero(in_token & ~np.r_[False, in_token[:-1]])
    newlines = np.flatnonzero(buf == 10)
    tokens_per_line = np.diff(np.r_[0, np.searchsorted(starts, newlines), starts.size])
    row_index = np.flatnonzero(tokens_per_line)
    row_lines = row_index + first_line
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # "could not be read to its end"
        values = np.fromstring(block + _SENTINEL, sep=" ")
    if values.size == starts.size + 1 and (tokens_per_line[row_index] == ncols).all():
        return values[:-1].reshape(-1, ncols), row_lines
    _raise_first_fault(path, block, starts, newlines, first_line, ncols,
                       tokens_per_line, row_index, values.size)


def _raise_first_fault(path, block, starts, newlines, first_line, ncols,
                       tokens_per_line, row_index, parsed):
    """Raise for the earliest line that has a bad token or the wrong number of them."""
    bad_rows = row_index[tokens_per_line[row_index] != ncols]
    count_line = bad_rows[0] if bad_rows.size else np.inf
    token = _first_bad_token(block, starts, parsed)
    token_line = np.searchsorted(newlines, starts[token]) if token is not None else np.inf
    if token_line <= count_line:
        text = _token_text(block, starts[token])[:40]
        raise ScanFileError(path, f"expected a number, found {text!r}", int(token_line) + first_line)
    found = tokens_per_line[count_line]
    raise ScanFileError(path, f"expected {ncols} numbers, found {found}", int(count_line) + first_line)


def _first_bad_token(block, starts, parsed):
    """Index of the first token that is not a number, or None.

    np.fromstring stops at the first bad token but may have taken a number
    from its start ("3e" -> 3), so the search starts one token earlier.
    """
    for index in range(max(0, parsed - 1), starts.size):
        if not is_number(_token_text(block, starts[index])):
            return index
    return None


def _token_text(block, start):
    ends = [end for end in (block.find(b" ", start), block.find(b"\n", start)) if end >= 0]
    return block[start:min(ends, default=len(block))].decode("utf-8", "replace")


def is_number(text):
    try:
        float(text)
    except ValueError:
        return False
    return "_" not in text  # float() accepts "1_0", np.fromstring does not
