"""The command line: `python -m presure_addon ...` and `blender -b -c presure ...` both land here.

Every failure a user can cause prints one line (`presure: error: ...`) and
returns a non-zero code; tracebacks appear only with PRESURE_DEBUG=1. Exit
codes: 0 done, 1 bad input or parameters, 2 internal error, 130 / 143
interrupted by SIGINT / SIGTERM.
"""
from __future__ import annotations

import argparse
import os
import sys
import threading
from pathlib import Path

from . import interrupts
from .convert import WRITERS, check_out_dir, convert_room, parse_formats, rooms_from_paths
from .core.assessment import check_asbuilt
from .core.errors import PresureError
from .core.io import parse_axes
from .core.noise import METHODS as NOISE_METHODS, RANGE_NOISE, check_range_noise
from .core.pipeline import PipelineParams
from .core.surfacing import METHODS as CLUTTER_METHODS


class UsageError(PresureError):
    """A command line argparse refused (an unknown option, an invalid choice)."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad command line as one `presure: error:` line, not the whole usage."""

    def error(self, message):
        raise UsageError(f"{message} (see {self.prog} --help)")


def build_parser(prog=None) -> argparse.ArgumentParser:
    parser = _Parser(prog=prog or "python -m presure_addon",
                     description="PreSuRe: scans of building interiors to measured room models.")
    sub = parser.add_subparsers(dest="command", required=True)
    conv = sub.add_parser("convert", help="run the pipeline on a room's scans and write its model",
                          description="Run noise removal, registration, clutter removal, modelling and assessment.")
    conv.add_argument("scans", nargs="+", metavar="SCAN",
                      help="SCAN_A [SCAN_B] (two halves of one room), or with --each / folders: one room per scan "
                           "(NAME_a.* and NAME_b.* in a folder pair up), or with --registered: registered clouds "
                           "of one room")
    conv.add_argument("-o", "--output", required=True, type=Path, metavar="OUT_DIR")
    conv.add_argument("--name", help="room name for the output files (default: SCAN_A's name)")
    conv.add_argument("--each", action="store_true", help="every scan (or pair) is its own room")
    conv.add_argument("--units", default="auto", choices=["auto", "m", "cm", "mm"])
    conv.add_argument("--axes", help="axis mapping for data in the sensor's own frame, e.g. x,z,-y")
    conv.add_argument("--asbuilt", nargs=3, type=float, metavar=("L", "W", "H"),
                      help="as-built length, width, height in metres (a 2D drawing) for the accuracy")
    conv.add_argument("--radius", type=float, help="ball radius rho in metres (default: from the scan)")
    conv.add_argument("--noise-method", default="neighbourhood", choices=NOISE_METHODS)
    conv.add_argument("--range-noise", nargs=2, type=float, metavar=("A", "B"), default=RANGE_NOISE,
                      help="the scanner's range noise, sigma = A + B * range, in metres "
                           f"(default: {RANGE_NOISE[0]} {RANGE_NOISE[1]}, the SICK PLS 101 rig)")
    conv.add_argument("--clutter-method", default="structure", choices=CLUTTER_METHODS)
    conv.add_argument("--station", nargs=3, type=float, action="append", metavar=("X", "Y", "Z"),
                      help="where the scanner stood, in the file's own units and frame; once per input "
                           "file, in order (default: the origin); with --registered once per file that records "
                           "no station (E57 records its own)")
    conv.add_argument("--registered", action="store_true",
                      help="the files are registered clouds of one room in one frame, from several stations: "
                           "no registration between them")
    conv.add_argument("--formats", default="json,labels", help=f"comma list of: {', '.join(WRITERS)}")
    conv.add_argument("-q", "--quiet", action="store_true")
    conv.set_defaults(func=run_convert)
    try:
        from .device.cli import add_subcommands
    except ImportError:  # pyserial missing: capture is unavailable, convert still works
        pass
    else:
        add_subcommands(sub)
    return parser


def run_convert(args) -> int:
    formats = parse_formats(args.formats)
    if args.axes:
        parse_axes(args.axes)
    if args.asbuilt:
        check_asbuilt(args.asbuilt)
    check_range_noise(args.range_noise)
    check_out_dir(args.output)
    params = PipelineParams(args.noise_method, args.clutter_method, args.radius,
                            tuple(args.asbuilt) if args.asbuilt else None, range_noise=tuple(args.range_noise),
                            registered=args.registered)
    rooms = rooms_from_paths(args.scans, args.each, args.name, args.registered)
    failed = 0
    for room in rooms:
        try:
            result, written = convert_room(room, args.output, formats, params, args.units, args.axes,
                                           stations=args.station)
        except PresureError as err:
            failed += 1
            print(f"presure: error: {room.name}: {err}", file=sys.stderr)
            continue
        for warning in result.report["warnings"]:
            print(f"presure: warning: {room.name}: {warning['message']}", file=sys.stderr)
        if not args.quiet:
            print(summary(room.name, result.report, written))
    if failed and len(rooms) > 1:
        print(f"presure: {failed} of {len(rooms)} rooms failed", file=sys.stderr)
    return 1 if failed else 0


def summary(name, report, written) -> str:
    room = report["room"]
    height = "(height unknown: no ceiling seen)" if room["height"] is None else f"{room['height']:.3f}"
    parts = [f"{name}: {room['length']:.3f} x {room['width']:.3f} x {height} m",
             f"floor {room['floor_area']:.2f} m2", f"noise {report['noise_percent']:.2f}%",
             f"clutter {report['clutter_percent']:.2f}%"]
    if "stations" in report:
        parts.append(f"{len(report['stations'])} stations registered in the files")
    elif "registration" in report:
        parts.append(f"rotation {report['registration']['rotation_deg']:+.2f} deg")
    if "assessment" in report:
        parts.append(f"accuracy {report['assessment']['accuracy_percent']:.2f}%")
    parts.append(f"{report['timings_s']['total']:.2f} s")
    if room["partial"]:
        parts.append("partial scan")
    return ", ".join(parts) + "\n  " + "\n  ".join(str(p) for p in written)


def main(argv=None, prog=None) -> int:
    if threading.current_thread() is threading.main_thread():
        interrupts.install()
    try:
        args = build_parser(prog).parse_args(sys.argv[1:] if argv is None else argv)
        return args.func(args)
    except PresureError as err:
        print(f"presure: error: {err}", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, interrupts.Terminated) as interrupt:
        return interrupts.report(interrupt)
    except BrokenPipeError:  # output piped into a reader that stopped (e.g. head)
        sys.stderr.close()
        return 0
    except Exception as err:  # a bug, not bad input: still one line unless debugging
        if os.environ.get("PRESURE_DEBUG"):
            raise
        print(f"presure: internal error: {type(err).__name__}: {err} (set PRESURE_DEBUG=1 for details)",
              file=sys.stderr)
        return 2
