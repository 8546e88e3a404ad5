"""The room's model as it stands in the scene: read back for edits and exports, checked, rebuilt.

The linked model is only as good as its controls: a deleted corner, a Shift+D copy of one, or a
deleted wall leaves surfaces that no longer close. `problems` names each such fault in one line;
the panel shows them with a Repair button, and every export and edit refuses a broken model.
`fitted` remembers the last Model Room fit, so re-running it can tell an edited model from a fitted one.
"""
import numpy as np

from ..core import geometry2d as g2
from ..core.errors import PresureError
from ..core.model import WALL_THICKNESS, Ceiling, Column, RoomModel, Wall
from . import linked_model, measure
from . import room as rooms

FITTED_KEY = "presure_fitted"  # the last Model Room fit: flattened corners, then the ceiling heights
CORNER_COUNT_KEY = linked_model.CORNER_COUNT_KEY
EDIT_TOLERANCE_M = 1e-4


def problems(room):
    """One line per fault that breaks the room's linked model; empty when it holds together."""
    corners = rooms.parts(room, "presure_corner")
    if not corners:
        return []
    found = []
    by_index = {}
    for corner in corners:
        by_index.setdefault(corner["presure_corner"], []).append(corner)
    for index, same in sorted(by_index.items()):
        if len(same) > 1:
            copies = [o.name for o in same if not _controls_a_surface(room, o)] or [o.name for o in same[1:]]
            found.append(f"{', '.join(copies)}: a copy of corner {index} (Shift+D) that moves nothing")
    count = int(room.get(CORNER_COUNT_KEY, len(by_index)))
    found += [f"corner {index} was deleted" for index in range(count) if index not in by_index]
    walls = {w["presure_wall"] for w in rooms.parts(room, "presure_wall")}
    found += [f"wall {index} was deleted" for index in range(count) if index not in walls]
    labels = {o["presure_label"] for o in rooms.parts(room, "presure_label")}
    surfaces = ("floor", "ceiling") if room.get(rooms.CEILING_SEEN_KEY, True) else ("floor",)  # none built unseen
    found += [f"the {label} was deleted" for label in surfaces if label not in labels]
    if not found and any(_orphans(obj) for obj in rooms.parts(room, "presure_label")):
        found.append("a control point of the model was deleted")
    return found


def _controls_a_surface(room, control):
    return any(m.type == "HOOK" and m.object == control
               for obj in rooms.parts(room, "presure_label") for m in obj.modifiers)


def require_intact(room):
    faults = problems(room)
    if faults:
        raise PresureError(f"{room.name}: {faults[0]}; run Repair Model first")


def scene_model(room, depsgraph) -> RoomModel:
    """The room's model as it stands in the scene (hooks and drivers evaluated), in room space."""
    require_intact(room)
    return _read_model(room, depsgraph)


def repair(room, depsgraph):
    """Rebuild the links from what survives: Shift+D copies of corners are removed, the surviving
    corners (in their order) make the footprint, walls join neighbouring corners again, and each
    ceiling and column keeps its outline less the points whose controls were deleted. Returns the
    rebuilt model."""
    by_index = {}
    for corner in rooms.parts(room, "presure_corner"):
        by_index.setdefault(corner["presure_corner"], []).append(corner)
    copies = [o for same in by_index.values() if len(same) > 1
              for o in (same[1:] if all(_controls_a_surface(room, c) for c in same)
                        else [c for c in same if not _controls_a_surface(room, c)])]
    rooms.remove_objects(copies)
    old_walls = {w["presure_wall"]: w for w in rooms.parts(room, "presure_wall")}
    corners = sorted(rooms.parts(room, "presure_corner"), key=lambda c: c["presure_corner"])
    if len(corners) < 3:
        raise PresureError(f"{room.name}: only {len(corners)} corners are left; run Model Room again")
    model = _read_model(room, depsgraph, skip_orphans=True)
    starts = [c["presure_corner"] for c in corners]
    count = max(int(room.get(CORNER_COUNT_KEY, 0)), starts[-1] + 1)
    walls = []
    for k, start in enumerate(starts):  # the wall to the next surviving corner takes in the lost walls
        end = starts[(k + 1) % len(starts)] + (count if k + 1 == len(starts) else 0)
        spanned = [old_walls[w % count] for w in range(start, end) if w % count in old_walls]
        walls.append(Wall((k, (k + 1) % len(starts)), sum(int(w.get("point_count", 0)) for w in spanned),
                          not spanned or any(bool(w.get("observed", True)) for w in spanned),
                          float(spanned[0].get("thickness", WALL_THICKNESS)) if spanned else WALL_THICKNESS))
    model = RoomModel(model.footprint, model.floor_z, model.ceilings, walls, model.columns,
                      any(not w.observed for w in walls), ceiling_seen=model.ceiling_seen)
    rebuild(room, model)
    return model


def _read_model(room, depsgraph, skip_orphans=False):
    to_room = room.matrix_world.inverted()

    def plan_polygon(obj):  # first face: the floor n-gon, a ceiling's underside, a column's bottom cap
        evaluated = obj.evaluated_get(depsgraph)
        local = to_room @ evaluated.matrix_world
        lost = _orphans(obj) if skip_orphans else set()
        face = [v for v in evaluated.data.polygons[0].vertices if v not in lost]
        return g2.ensure_ccw(np.array([(local @ evaluated.data.vertices[v].co)[:2] for v in face]).reshape(-1, 2))

    corners = sorted(rooms.parts(room, "presure_corner"), key=lambda c: c["presure_corner"])
    footprint = np.array([(to_room @ c.matrix_world.translation)[:2] for c in corners])
    heights = rooms.level_heights(room)
    parts = {label: [o for o in rooms.parts(room, "presure_label") if o["presure_label"] == label]
             for label in ("ceiling", "wall", "column")}
    ceilings = [Ceiling(float(heights[c["presure_level"]]), plan_polygon(c), int(c.get("point_count", 0)))
                for c in parts["ceiling"]]
    walls = [Wall(tuple(w["corners"]), int(w.get("point_count", 0)), bool(w.get("observed", True)),
                  float(w.get("thickness", WALL_THICKNESS)))
             for w in sorted(parts["wall"], key=lambda w: w["presure_wall"])]
    columns = [Column(plan_polygon(c), int(c.get("point_count", 0)))
               for c in sorted(parts["column"], key=lambda c: c["presure_column"])]
    ceilings = [c for c in ceilings if len(c.polygon) >= 3]
    ceiling_seen = bool(room.get(rooms.CEILING_SEEN_KEY, True))
    if not ceiling_seen and len(footprint) >= 3:  # no ceiling surface: the walls' top over the whole room
        ceilings = [Ceiling(float(heights[0]), g2.ensure_ccw(footprint))]
    columns = [c for c in columns if len(c.polygon) >= 3]
    if not ceilings or len(footprint) < 3:
        raise PresureError(f"{room.name}: no model to export (run Model Room first)")
    partial = any(not w.observed for w in walls)
    openings = [] if skip_orphans else measure.openings_of(room)  # a repair rebuilds walls: they go
    return RoomModel(footprint, float(room["floor_z"]), ceilings, walls, columns, partial, openings,
                     ceiling_seen=ceiling_seen)


def _orphans(surface):
    """Vertices of `surface` whose control is gone: its hook lost its object, or the control's
    drivers lost theirs (a ceiling point over a deleted corner). Hook k moves vertex k."""
    hooks = [m for m in surface.modifiers if m.type == "HOOK"]
    return {k for k, hook in enumerate(hooks) if hook.object is None or _lost_driver(hook.object)}


def _lost_driver(control):
    drivers = control.animation_data.drivers if control.animation_data else []
    return any(t.id is None for fc in drivers for v in fc.driver.variables for t in v.targets[:1])


def remember_fit(room, model):
    """Record `model` as the room's fitted model (called where Model Room's result is built)."""
    heights = sorted((c.height for c in model.ceilings), reverse=True)
    room[FITTED_KEY] = [float(v) for v in np.asarray(model.footprint, float).ravel()] + [float(h) for h in heights]


def is_edited(room):
    """Whether the scene's model differs from the last Model Room fit (corners moved, added or
    removed, or a ceiling height changed)."""
    fitted = room.get(FITTED_KEY)
    corners = sorted(rooms.parts(room, "presure_corner"), key=lambda c: c["presure_corner"])
    if fitted is None or not corners or problems(room):
        return bool(corners)
    # Corners are untransformed children of the room: their locations are the footprint in room space.
    now = [float(v) for c in corners for v in c.location[:2]] + rooms.level_heights(room)
    return len(now) != len(fitted) or bool(np.abs(np.subtract(now, list(fitted))).max() > EDIT_TOLERANCE_M)


def rebuild(room, model):
    """Replace the room's linked model by `model`, keeping what the scene adds to it: the floor's
    point count and source, the dimension display and the cutaway."""
    floor = next((o for o in rooms.parts(room, "presure_label") if o["presure_label"] == "floor"), None)
    source = floor.get("source_scan", "") if floor else ""
    floor_points = int(floor.get("point_count", 0)) if floor else 0
    dimensions, cutaway = measure.dimensions_shown(room), measure.ceilings_hidden(room)
    surfaces = linked_model.build_model(room, model, source_scan=source, floor_points=floor_points)
    measure.show_dimensions(room, dimensions)
    measure.set_ceilings_hidden(room, cutaway)
    return surfaces
