"""Stage results -> new objects and room properties, leaving earlier results in place.

Each stage's points become their own object in the room's collection
(``presure_stage`` = noise / registration / surfacing / modelling), so stages can be
compared side by side like the thesis's figures; re-running a stage replaces
only that stage's object. Figures are stored on the room empty as
``room["presure_figures"][stage]``.
"""
import os

import bpy
import numpy as np

from ..core.io import Scan
from ..core.model import FLOOR
from . import linked_model, points, scene_model
from . import room as rooms

RGB = ("red", "green", "blue")
TITLES = {"noise": "1 noise", "registration": "2 registered", "surfacing": "3 structure", "modelling": "4 labelled"}


def add_scans(room, scans):
    """The imported scans as point objects (scan A, scan B), in the scanner's colours, else by source.

    A scanner file's intensity, colour and station of each point become attributes; its stations
    are kept on the object as ``stations`` (flat x, y, z per station, metres) for scan_of.
    """
    made = []
    for index, scan in enumerate(scans, start=len(rooms.parts(room, "presure_scan"))):
        letter = "AB"[index]
        rgb = [scan.extra[c] for c in RGB] if all(c in scan.extra for c in RGB) else None
        obj = points.point_object(f"{room.name} scan {letter}", scan.points, rooms.collection_of(room),
                                  parent=room, source=np.full(len(scan.points), index, np.int8),
                                  intensity=scan.extra.get("intensity"), rgb=rgb, station=scan.station_index,
                                  colour_by_source=True)
        obj["presure_scan"], obj["path"], obj["unit"] = letter, str(scan.path), scan.unit
        if scan.stations is not None:
            obj["stations"] = scan.stations.ravel().tolist()
        made.append(obj)
    return made


def scans_of(room):
    return sorted(rooms.parts(room, "presure_scan"), key=lambda obj: obj["presure_scan"])


def scan_of(obj):
    """A scan object's current points (edits included) as the core's Scan, with its stations if it has them."""
    stations = station_index = None
    if "stations" in obj:
        stations = np.array(obj["stations"], float).reshape(-1, 3)
        station_index = points.read_attribute(obj, "station", np.int32).astype(np.uint16)
    return Scan(points.read_points(obj), obj.get("path", obj.name), obj.get("unit", "m"), ["x", "y", "z"], {},
                stations=stations, station_index=station_index)


def add_stage(room, output):
    """Store one StageOutput: a point object (not for assessment), the model, the figures; with the
    assessment, the run's warnings as ``room["presure_warnings"]``, one message a line."""
    store_figures(room, output.stage, output.figures)
    if output.stage == "assessment":
        room["presure_warnings"] = "\n".join(output.warnings)
    elif output.stage == "modelling":  # a new model: the last assessment's warnings were of the old one
        room.pop("presure_warnings", None)
    if output.points is None:
        return None
    rooms.remove_objects([o for o in rooms.parts(room, "presure_stage") if o["presure_stage"] == output.stage])
    for other in rooms.parts(room, "presure_stage") + scans_of(room):
        if other.name in bpy.context.view_layer.objects:
            other.hide_set(True)  # show the newest stage; the others stay for comparison
        other.hide_render = True  # F12 renders what the viewport shows
    obj = points.point_object(f"{room.name} {TITLES[output.stage]}", output.points, rooms.collection_of(room),
                              parent=room, source=output.source, label=output.labels,
                              colour_by_source=output.stage == "registration")
    obj["presure_stage"] = output.stage
    if output.model is not None:
        names = ", ".join(os.path.basename(s["path"]) for s in scans_of(room))
        linked_model.build_model(room, output.model, source_scan=names,
                                 floor_points=int(np.count_nonzero(output.labels == FLOOR)))
        scene_model.remember_fit(room, output.model)
    return obj


def store_figures(room, stage, values):
    if "presure_figures" not in room:
        room["presure_figures"] = {}
    room["presure_figures"][stage] = {}
    group = room["presure_figures"][stage]
    for key, value in values.items():
        try:
            group[key] = value
        except TypeError:  # e.g. a list mixing numbers and text: not a custom property
            group[key] = str(value)


def stored_warnings(room) -> list[str]:
    """The warnings of the room's last assessment (none before one)."""
    return [line for line in room.get("presure_warnings", "").split("\n") if line]


def stored_figures(room, stage):
    group = room.get("presure_figures", {}).get(stage)
    return {} if group is None else group.to_dict()
