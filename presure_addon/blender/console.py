"""Blender's own console chatter kept out of the batch converter's output.

Blender writes to the process's standard streams from C and from Python: the
glTF exporter's INFO lines, "Info: Saved copy as ..." and, on a machine with
no display, EGL errors while the GPU backend probes for a context. Batch
conversion promises one line per room and one line per error, so while a
Blender writer runs, both streams go to the null device.
"""
from __future__ import annotations

import ctypes
import os
import sys
from contextlib import contextmanager


@contextmanager
def quiet_console():
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    try:
        with open(os.devnull, "w") as sink:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            try:
                yield
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                libc.fflush(None)  # C stdio buffers too, or they would reach the console later
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
