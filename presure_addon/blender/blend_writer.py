"""NAME.blend for the CLI's --formats blend: the whole room in a fresh file.

Same scene as the operators build: the room collection and empty, one point
object per scan (levelled frame, coloured by label), the linked model and its
dimension objects. Written to a temporary file and renamed, so a failure
leaves no half-written .blend behind.
"""
import os

import bpy
import numpy as np

from ..export.staging import staged
from ..core.model import FLOOR
from . import figures, linked_model, measure, scene_model, stages
from . import room as rooms
from .points import point_object


def write_blend(result, path, name):
    """Build `result` (a core PipelineResult) as room `name` in a fresh file and save it to `path`."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    build_room(result, name, bpy.context.scene)
    with staged(path, "write the .blend file") as partial:
        bpy.ops.wm.save_as_mainfile(filepath=str(partial), copy=True, check_existing=False)


def build_room(result, name, scene):
    room = rooms.new_room(name, scene.collection)
    paths, labels, source = result.report["scans"], np.asarray(result.labels), np.asarray(result.source)
    for index, path in enumerate(paths):
        mine = source == index
        letter = chr(ord("A") + index)  # scans A, B and, registered, C, D, ...
        obj = point_object(f"{room.name} scan {letter}", result.points[mine], rooms.collection_of(room),
                           parent=room, source=source[mine], label=labels[mine])
        obj["presure_scan"], obj["path"], obj["unit"] = letter, str(path), "m"  # levelled frame, metres
    linked_model.build_model(room, result.model, source_scan=", ".join(os.path.basename(p) for p in paths),
                             floor_points=int(np.count_nonzero(labels == FLOOR)))
    scene_model.remember_fit(room, result.model)
    for stage in figures.STAGES:
        stages.store_figures(room, stage, figures.stage_figures(stage, result.stages.get(stage)))
    measure.show_dimensions(room)
    return room
