"""glTF 2.0 (.glb) of one room through Blender's own exporter.

What is exported: the room empty (its custom properties, i.e. name, ceiling
heights, floor_z and the facility data usage/occupancy/notes, become the node's
extras), one node per labelled surface (extras presure_label, area, plane and
the rest of the scripting contract) and, optionally, the room's clean points as
one POINTS primitive. The control empties, dimension objects and the scans'
display meshes stay out. Hooks are applied (export_apply) so edited corners
export where they were moved; glTF is +Y up, so Blender (x, y, z) becomes
(x, z, -y).
"""

import bpy
import numpy as np

from ..export.staging import staged
from ..core.model import NOISE
from . import room as rooms
from .points import read_attribute, read_points
from .materials import UNLABELLED

POINTS_NAME = "points"


def export_room_gltf(room, path, *, with_points=True):
    """Write `room` (a room empty) to `path` (.glb) through a temporary file, renamed when complete."""
    cloud = _clean_point_mesh(room) if with_points else None
    chosen = [room] + rooms.parts(room, "presure_label") + ([cloud] if cloud else [])
    selected = [obj for obj in bpy.context.view_layer.objects if obj.select_get()]
    try:
        with staged(path, "write the glTF file") as partial:
            _select(chosen)
            result = bpy.ops.export_scene.gltf(
                filepath=str(partial), export_format="GLB", use_selection=True, export_extras=True,
                export_apply=True, export_yup=True, use_mesh_vertices=True, export_materials="EXPORT",
                export_animations=False)
            if "FINISHED" not in result:
                raise RuntimeError(f"exporter returned {result}")
    finally:
        if cloud is not None:
            rooms.remove_objects([cloud])
        _select(selected)


def _select(objects):
    """Exactly `objects` selected (the exporter's use_selection reads the selection state)."""
    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)
    for obj in objects:
        obj.select_set(True)


def _clean_point_mesh(room):
    """A plain loose-vertex mesh of the room's non-noise scan points (room space), or None without scans.

    The scans' own objects draw through a geometry-nodes point cloud, which the
    exporter would write as an empty node; loose vertices export as POINTS.
    """
    clouds = [obj for obj in rooms.parts(room, "presure_scan") if obj.type == "MESH"]
    if not clouds:
        return None
    picked = []
    for obj in clouds:
        labels = read_attribute(obj, "label")
        keep = np.ones(len(obj.data.vertices), bool) if labels is None else (labels != NOISE) & (labels != UNLABELLED)
        to_room = np.array(room.matrix_world.inverted() @ obj.matrix_world)
        picked.append(read_points(obj)[keep] @ to_room[:3, :3].T + to_room[:3, 3])
    points = np.vstack(picked)
    mesh = bpy.data.meshes.new(f"{room.name} {POINTS_NAME}")
    mesh.vertices.add(len(points))
    mesh.attributes["position"].data.foreach_set("vector", np.ascontiguousarray(points, np.float32).ravel())
    mesh.update()
    obj = bpy.data.objects.new(mesh.name, mesh)
    rooms.collection_of(room).objects.link(obj)
    obj.parent = room
    obj["presure_points"] = "clean scan points, levelled frame"
    return obj
