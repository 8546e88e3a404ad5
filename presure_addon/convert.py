"""Converting rooms: scans in, NAME.report.json / NAME.labels.txt / other formats out.

Outputs are written next to their final names and renamed into place only
when every format of the room succeeded, so a failure or an interrupt leaves
OUT_DIR as it was. Conversions into one OUT_DIR take turns at writing (a lock
on the folder), so the files of a room are always one run's complete set.
"""
from __future__ import annotations

import dataclasses
import errno
import importlib
import json
import os
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import interrupts
from .core.errors import ParameterError, PresureError
from .core.io import read_scan
from .core.io.axes import parse_axes
from .core.io.units import METRES_PER_UNIT
from .core.pipeline import Pipeline, PipelineParams, PipelineResult
from .export.staging import partial_path

try:
    import fcntl
except ImportError:  # Windows: no advisory locks; concurrent runs into one OUT_DIR are not serialised there
    fcntl = None

SCAN_SUFFIXES = {".txt", ".asc", ".xyz", ".pts", ".csv", ".ply", ".pcd", ".e57", ".las", ".laz"}


def _write_json(result: PipelineResult, path: Path, name: str) -> None:
    path.write_text(json.dumps(result.report, indent=1))


def _write_labels(result: PipelineResult, path: Path, name: str) -> None:
    np.savetxt(path, result.labels, fmt="%d")


def _blender_module(fmt, module):
    """presure_addon.blender.`module`, imported only when a Blender format is asked for."""
    from .blender import console  # plain Python, no bpy
    try:
        with console.quiet_console():  # importing bpy may speak: "Using OCIO=..." when $OCIO is set
            return importlib.import_module(f".blender.{module}", __package__)
    except ImportError as err:
        raise ParameterError(f"--formats {fmt} needs Blender or the bpy module ({err})") from None


@contextmanager
def _blender_file(fmt):
    """An empty factory-settings Blender file to build in, Blender's console chatter kept quiet."""
    console = _blender_module(fmt, "console")
    import bpy
    with console.quiet_console():
        bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
        yield bpy.context.scene


def _write_blend(result: PipelineResult, path: Path, name: str) -> None:
    blend_writer, console = _blender_module("blend", "blend_writer"), _blender_module("blend", "console")
    with console.quiet_console():  # write_blend starts its own empty file
        blend_writer.write_blend(result, path, name)


def _write_glb(result: PipelineResult, path: Path, name: str) -> None:
    blend_writer, export_gltf = _blender_module("glb", "blend_writer"), _blender_module("glb", "export_gltf")
    with _blender_file("glb") as scene:
        export_gltf.export_room_gltf(blend_writer.build_room(result, name, scene), path)


def _render_writer(view):
    def write(result: PipelineResult, path: Path, name: str) -> None:
        render, linked_model = _blender_module("png", "render"), _blender_module("png", "linked_model")
        rooms = _blender_module("png", "room")
        with _blender_file("png") as scene:
            room = rooms.new_room(name, scene.collection)
            linked_model.build_model(room, result.model)
            render.render_room(room, path, view)
    return write


def _write_ifc(result: PipelineResult, path: Path, name: str) -> None:
    from .export.ifc import write_ifc
    write_ifc(result.model, path, name, result.report)


def _write_plan(result: PipelineResult, path: Path, name: str) -> None:
    from .export.plan import write_plan
    write_plan(result.model, path, name)


def _write_html(result: PipelineResult, path: Path, name: str) -> None:
    from .export.report_html import write_report_html
    write_report_html(result.report, path, name)


# format -> (file suffix, writer). One file per format: "png" is the cutaway
# render, "interior" the interior one.
WRITERS = {
    "json": (".report.json", _write_json),
    "labels": (".labels.txt", _write_labels),
    "blend": (".blend", _write_blend),
    "glb": (".glb", _write_glb),
    "ifc": (".ifc", _write_ifc),
    "svg": (".plan.svg", _write_plan),
    "png": (".cutaway.png", _render_writer("cutaway")),
    "interior": (".interior.png", _render_writer("interior")),
    "html": (".report.html", _write_html),
}


@dataclass
class Room:
    name: str
    scans: list[Path]


def check_room_name(name: str) -> str:
    """A room name is a file name in OUT_DIR: no folder, no way out of it."""
    if not name or name in (".", "..") or any(c in name for c in ("/", "\\", "\0")) \
            or (os.altsep and os.altsep in name):
        raise ParameterError(f"--name {name!r}: a room name is a file name, without '/', '\\' or '..'")
    return name


def station_in_metres(station, unit, axes=None) -> tuple:
    """A station given in a scan file's units and frame, in the scan's metres (axes mapped as its points)."""
    xyz = np.asarray(station, float) * METRES_PER_UNIT[unit]
    if axes is not None:
        xyz = parse_axes(axes) @ xyz
    return tuple(float(v) for v in xyz)


def parse_formats(text: str) -> list[str]:
    formats = [f.strip() for f in text.split(",") if f.strip()]
    unknown = [f for f in formats if f not in WRITERS]
    if unknown or not formats:
        raise ParameterError(f"unknown format {', '.join(unknown) or text!r}; available: {', '.join(WRITERS)}")
    return formats


def rooms_from_paths(paths, each: bool, name: str | None, registered: bool = False) -> list[Room]:
    """One room of one or two half scans, or with `each` (or folders) one room per scan; with
    `registered`, one room of every file given (a folder: of every scan in it).

    In a folder, NAME_a.* and NAME_b.* pair up as the two halves of room NAME.
    """
    paths = [Path(p) for p in paths]
    if registered:
        if each:
            raise ParameterError("--registered makes the files one room and --each every file its own: give one")
        files = [f for p in paths for f in (_scans_in(p) if p.is_dir() else [p])]
        return [Room(check_room_name(name) if name is not None else room_name(files[0]), files)]
    if not each and not any(p.is_dir() for p in paths):
        if len(paths) > 2:
            raise ParameterError("one room takes one scan or two half scans; use --each for several rooms, "
                                 "or --registered for registered clouds of one room")
        return [Room(check_room_name(name) if name is not None else room_name(paths[0]), paths)]
    files = [f for p in paths for f in (_scans_in(p) if p.is_dir() else [p])]
    rooms: dict[str, list[Path]] = {}
    for f in files:
        rooms.setdefault(room_name(f), []).append(f)
    return [Room(k, sorted(v)) for k, v in rooms.items()]


def _scans_in(folder: Path) -> list[Path]:
    scans = sorted(f for f in folder.iterdir() if f.suffix.lower() in SCAN_SUFFIXES)
    if not scans:
        raise ParameterError(f"{folder}: no scan files in the folder ({' '.join(sorted(SCAN_SUFFIXES))})")
    return scans


def room_name(path) -> str:
    """A room is named after its scan A: NAME_a.txt -> NAME."""
    stem = Path(path).stem
    for half in ("_a", "_b"):
        if stem.endswith(half):
            return stem[: -len(half)]
    return stem


def check_out_dir(out_dir: Path) -> None:
    """Refuse an OUT_DIR that cannot be one before any work is done."""
    if out_dir.exists() and not out_dir.is_dir():
        raise PresureError(f"{out_dir}: OUT_DIR is a file, not a folder")


def convert_room(room: Room, out_dir: Path, formats, params: PipelineParams, units="auto", axes=None,
                 progress=None, stations=None) -> tuple[PipelineResult, list[Path]]:
    """`stations`: None, or its scanner's position in the file's own units and frame: per scan, or with
    `params.registered` per scan that records none (E57 records its own)."""
    scans = [read_scan(p, units=units, axes=axes) for p in room.scans]
    if stations is not None or params.registered:
        params = dataclasses.replace(params, stations=_given_stations(scans, stations or [], params.registered,
                                                                      axes))
    result = Pipeline(scans, params, progress).run_all()
    with _writing_into(out_dir):
        finals = [out_dir / f"{room.name}{WRITERS[fmt][0]}" for fmt in formats]
        staged = []
        try:
            for fmt, final in zip(formats, finals):
                staged.append(partial_path(final))
                # Held: bpy, numpy and ifcopenshell turn an interrupt in their imports or
                # operators into crashes or other errors; it takes effect when the file is written.
                with interrupts.held():
                    WRITERS[fmt][1](result, staged[-1], room.name)
            with interrupts.held():  # all renamed or none
                for temp, final in zip(staged, finals):
                    os.replace(temp, final)
        except BaseException as err:
            with interrupts.held():
                for temp in staged:
                    if os.path.lexists(temp):  # unlink raises even for a missing file on a read-only disk
                        temp.unlink()
            if isinstance(err, OSError):
                raise _write_error(out_dir, err) from None
            raise
    return result, finals


def _given_stations(scans, stations, registered, axes) -> tuple:
    """Per scan, the --station given for it in metres, or None where its file records its own."""
    takes = [k for k, scan in enumerate(scans) if scan.stations is None] if registered else range(len(scans))
    if registered and len(stations) != len(takes):
        bare = ", ".join(str(scans[k].path) for k in takes)
        raise ParameterError(f"--registered: one --station per file that records none, in order ({bare}): "
                             f"{len(stations)} given for {len(takes)}")
    if len(stations) != len(takes):
        raise ParameterError(f"one --station per scan: {len(stations)} given for {len(scans)} scans")
    given = [None] * len(scans)
    for k, station in zip(takes, stations):
        given[k] = station_in_metres(station, scans[k].unit, axes)
    return tuple(given)


@contextmanager
def _writing_into(out_dir: Path):
    """OUT_DIR, created if need be (and removed again if the block fails), locked for the block."""
    check_out_dir(out_dir)
    created = not out_dir.exists()
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise _write_error(out_dir, err) from None
    try:
        with _locked(out_dir):
            yield
    except BaseException:
        if created:
            with interrupts.held():
                _remove_if_empty(out_dir)
        raise


@contextmanager
def _locked(folder: Path):
    """An exclusive lock on `folder` for the block: another run's writing into it waits."""
    if fcntl is None:
        yield
        return
    try:
        handle = os.open(folder, os.O_RDONLY)
    except OSError as err:
        raise _write_error(folder, err) from None
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        os.close(handle)


def _remove_if_empty(folder: Path) -> None:
    try:
        folder.rmdir()
    except OSError:  # another run wrote into it meanwhile
        pass


def _write_error(out_dir: Path, err: OSError) -> PresureError:
    what = "disk full" if err.errno == errno.ENOSPC else (err.strerror or str(err))
    name = f" ({Path(err.filename).name})" if err.filename else ""
    return PresureError(f"{out_dir}: cannot write the outputs{name}: {what}")
