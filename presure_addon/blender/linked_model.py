"""RoomModel -> labelled surfaces whose shared edges stay shared (thesis 5.4, 7.1, Fig. 7.2).

Every mesh vertex is hooked to one control empty, and surfaces meeting at a
point hook to the same empty, so moving it moves all of them. The controls,
all children of the room empty (room space = the scan's levelled frame):

* plan points at floor level:
  - ``Corner.001``... one per footprint corner (``presure_corner`` = its
    0-based index); free to move;
  - ``Edge point.001``... a ceiling-polygon vertex on a footprint edge; drivers
    keep it at its fraction of the edge between the edge's two corners;
  - ``Point.001``... any other plan vertex (column corners, inner soffit
    corners); free to move;
* level points ``<plan point> ceiling [k]``: one per plan point and ceiling
  level that uses it; drivers copy the plan point's x, y and set
  z = plan z + room[level property] (``height``, ``height_2``, ...).

Drivers are single-property sums or simple expressions, which Blender runs
without Python, so the links still work in a reopened .blend with auto-run off.
"""
import bpy
import numpy as np
from mathutils import Matrix

from ..core import geometry2d as g2
from . import materials
from . import room as rooms

MODEL_KEYS = ("presure_label", "presure_control")
CORNER_COUNT_KEY = "presure_corners"  # on the room: how many corners the model was built with
WALL_SOLID = "Thickness"  # each wall's Solidify modifier
_SNAP = 1e-4  # plan points closer than this are the same point (m)


def build_model(room, model, *, source_scan="", floor_points=0):
    """Replace the room's model by `model`; returns the new surface objects."""
    rooms.remove_objects([obj for key in MODEL_KEYS for obj in rooms.parts(room, key)])
    built = _LinkedModel(room, model, source_scan)
    surfaces = (built.ceilings() if model.ceiling_seen else []) + built.columns() + built.walls() + [
        built.floor(floor_points)]
    built.bind_hooks()
    built.thicken_walls()
    surfaces += built.openings()
    room["floor_z"] = float(model.floor_z)
    room[CORNER_COUNT_KEY] = len(model.footprint)
    room[rooms.CEILING_SEEN_KEY] = bool(model.ceiling_seen)
    rooms.set_level_heights(room, [c.height for c in built.levels])
    return surfaces


class _LinkedModel:
    def __init__(self, room, model, source_scan):
        self.room, self.model, self.source_scan = room, model, source_scan
        self.collection = rooms.collection_of(room)
        self.footprint = np.asarray(model.footprint, float)
        self.floor_z = float(model.floor_z)
        self.levels = sorted(model.ceilings, key=lambda c: -c.height)  # level 0 = highest
        self.hooked = []  # (surface, control per vertex)
        self.points = {}  # plan key -> plan empty
        self.level_points = {}  # (plan empty, level) -> empty
        self.edge_points = {i: [] for i in range(len(self.footprint))}  # edge -> [(t, empty)]
        self.counts = {"Edge point": 0, "Point": 0}
        self.corners = [self._corner(i, xy) for i, xy in enumerate(self.footprint)]

    # --- controls -----------------------------------------------------------
    def _empty(self, name, kind, location, size):
        """A child empty of the room; `kind` tags a control point (None: a labelled part, not a control)."""
        empty = bpy.data.objects.new(name, None)
        empty.empty_display_type = "SPHERE" if kind == "corner" else "PLAIN_AXES"
        empty.empty_display_size = size
        empty.location = location
        empty.parent = self.room
        if kind is not None:
            empty["presure_control"] = kind
        self.collection.objects.link(empty)
        return empty

    def _corner(self, index, xy):
        corner = self._empty(f"Corner.{index + 1:03d}", "corner", (*xy, self.floor_z), 0.08)
        corner["presure_corner"] = index
        self.points[_key(xy)] = corner
        return corner

    def plan_point(self, xy):
        xy = np.asarray(xy, float)
        key = _key(xy)
        if key in self.points:
            return self.points[key]
        distances = np.linalg.norm(self.footprint - xy, axis=1)
        if distances.min() < _SNAP:
            return self.corners[int(distances.argmin())]
        edge = self._edge_of(xy)
        kind = "Point" if edge is None else "Edge point"
        self.counts[kind] += 1
        empty = self._empty(f"{kind}.{self.counts[kind]:03d}", "free" if edge is None else "edge",
                            (*xy, self.floor_z), 0.05)
        if edge is not None:
            i, t = edge
            a, b = self.corners[i], self.corners[(i + 1) % len(self.corners)]
            for axis in range(3):  # stays at fraction t of the edge a -> b
                _drive(empty, axis, [("a", a, f"location[{axis}]"), ("b", b, f"location[{axis}]")],
                       f"a + {t!r} * (b - a)")
            self.edge_points[i].append((t, empty))
        self.points[key] = empty
        return empty

    def _edge_of(self, xy):
        n = len(self.footprint)
        for i in range(n):
            p, q = self.footprint[i], self.footprint[(i + 1) % n]
            d = q - p
            t = float((xy - p) @ d / (d @ d))
            if 0 < t < 1 and np.linalg.norm(p + t * d - xy) < _SNAP:
                return i, t
        return None

    def level_point(self, plan, level):
        key = (plan, level)
        if key not in self.level_points:
            suffix = " ceiling" if level == 0 else f" ceiling {level + 1}"
            x, y, z = plan.location
            empty = self._empty(plan.name + suffix, "level", (x, y, z + self.levels[level].height), 0.04)
            empty["presure_level"] = level
            _drive(empty, 0, [("x", plan, "location[0]")])
            _drive(empty, 1, [("y", plan, "location[1]")])
            _drive(empty, 2, [("z", plan, "location[2]"), ("h", self.room, f'["{rooms.level_key(level)}"]')])
            self.level_points[key] = empty
        return self.level_points[key]

    def level_at(self, xy):
        """The lowest ceiling level over plan point `xy` (0 where none contains it)."""
        for level in reversed(range(len(self.levels))):
            if g2.point_in_polygon(np.asarray(xy, float)[None], self.levels[level].polygon)[0]:
                return level
        return 0

    # --- surfaces -----------------------------------------------------------
    def _surface(self, name, label, faces, **props):
        """A mesh from `faces` given as lists of controls; one vertex per distinct control."""
        controls = list(dict.fromkeys(c for face in faces for c in face))
        index = {c: i for i, c in enumerate(controls)}
        mesh = bpy.data.meshes.new(name)
        mesh.from_pydata([tuple(c.location) for c in controls], [], [[index[c] for c in f] for f in faces])
        mesh.materials.append(materials.material(label))
        mesh.update()
        obj = bpy.data.objects.new(name, mesh)
        obj.parent = self.room
        self.collection.objects.link(obj)
        obj["presure_label"] = label
        obj["area"] = round(sum(polygon.area for polygon in mesh.polygons), 4)
        obj["source_scan"] = self.source_scan
        for key, value in props.items():
            obj[key] = value
        self.hooked.append((obj, controls))
        return obj

    def ceilings(self):
        surfaces = []
        for level, ceiling in enumerate(self.levels):
            polygon = g2.ensure_ccw(np.asarray(ceiling.polygon, float))
            plan = [self.plan_point(xy) for xy in polygon]
            faces = [[self.level_point(p, level) for p in reversed(plan)]]  # facing down into the room
            for k, (a, b) in enumerate(zip(polygon, np.roll(polygon, -1, axis=0))):
                higher = self._step_up(a, b, level)
                if higher is not None:  # vertical soffit face up to the higher neighbour, facing it
                    pa, pb = plan[k], plan[(k + 1) % len(plan)]
                    faces.append([self.level_point(pa, level), self.level_point(pb, level),
                                  self.level_point(pb, higher), self.level_point(pa, higher)])
            z = self.floor_z + ceiling.height
            name = "Ceiling" if len(self.levels) == 1 else f"Ceiling.{level + 1:03d}"
            surfaces.append(self._surface(name, "ceiling", faces, presure_level=level,
                                          height=round(ceiling.height, 4), plane=[0.0, 0.0, -1.0, z],
                                          point_count=int(ceiling.point_count)))
        return surfaces

    def _step_up(self, a, b, level):
        """The level across polygon edge a-b if it is higher than `level` (interior edges only)."""
        mid = (a + b) / 2
        if g2.distance_to_boundary(mid[None], self.footprint)[0] < _SNAP:
            return None
        t = (b - a) / np.linalg.norm(b - a)
        other = self.level_at(mid + np.array([t[1], -t[0]]) * 1e-3)  # right of a CCW edge = outside
        return other if self.levels[other].height > self.levels[level].height else None

    def columns(self):
        surfaces = []
        for k, column in enumerate(self.model.columns):
            polygon = g2.ensure_ccw(np.asarray(column.polygon, float))
            level = self.level_at(polygon.mean(axis=0))
            bottom = [self.plan_point(xy) for xy in polygon]
            top = [self.level_point(p, level) for p in bottom]
            # Caps first (bottom cap = polygon 0 = the cross-section), then the sides facing out.
            faces = [bottom[::-1], top] + [[bottom[i - 1], bottom[i], top[i], top[i - 1]] for i in range(len(bottom))]
            surfaces.append(self._surface(f"Column.{k + 1:03d}", "column", faces, presure_column=k,
                                          presure_level=level, section_area=round(g2.polygon_area(polygon), 4),
                                          point_count=int(column.point_count)))
        return surfaces

    def walls(self):
        surfaces = []
        n = len(self.corners)
        for k, wall in enumerate(self.model.walls):
            i, j = wall.corners
            p, q = self.footprint[i], self.footprint[j]
            inward = np.array(self.model.wall_plane(k)[:2]) * 1e-3
            cuts = sorted(self.edge_points[i], key=lambda cut: cut[0]) if j == (i + 1) % n else []
            stops = [(0.0, self.corners[i])] + cuts + [(1.0, self.corners[j])]
            spans = [self.level_at(p + (s + t) / 2 * (q - p) + inward) for (s, _), (t, _) in zip(stops, stops[1:])]
            top = []  # wall top from corner j back to corner i, stepping where the ceiling level changes
            for m in reversed(range(1, len(stops))):
                top.append(self.level_point(stops[m][1], spans[m - 1]))
                if m > 1 and spans[m - 2] != spans[m - 1]:
                    top.append(self.level_point(stops[m - 1][1], spans[m - 1]))
            top.append(self.level_point(stops[0][1], spans[0]))
            face = [self.corners[i]] + top[::-1] + [self.corners[j]]  # facing into the room
            surfaces.append(self._surface(
                f"Wall.{k + 1:03d}", "wall", [face], presure_wall=k, corners=[int(i), int(j)],
                length=round(self.model.wall_length(k), 4), height=round(self.model.wall_height(k), 4),
                plane=[round(v, 6) for v in self.model.wall_plane(k)], point_count=int(wall.point_count),
                observed=bool(wall.observed), thickness=float(wall.thickness)))
        return surfaces

    def floor(self, point_count):
        return self._surface("Floor", "floor", [list(self.corners)],
                             net_area=round(self.model.floor_area, 4), plane=[0.0, 0.0, 1.0, -self.floor_z],
                             point_count=int(point_count))

    def thicken_walls(self):
        """Each wall solid outward of its scanned face (which faces into the room) by its own
        "thickness" property, through a Solidify modifier after the hooks; a driver reads the property,
        so typing a thickness needs no Python."""
        for surface, _ in self.hooked:
            if surface["presure_label"] != "wall":
                continue
            solid = surface.modifiers.new(WALL_SOLID, "SOLIDIFY")
            solid.offset, solid.use_even_offset = -1.0, True  # behind the face: outward
            solid.thickness = surface["thickness"]
            _drive(solid, None, [("t", surface, '["thickness"]')], path="thickness")

    def openings(self):
        """One empty per door and window (presure_label = its kind) at the foot of its middle, turned
        along its wall, its ends kept as fractions of the wall ("start_fraction", "end_fraction") and
        its "sill" and "head" above the floor: editing them moves and resizes it. A child box cuts the
        wall through its thickness (Boolean after the Solidify). Drivers with simple expressions place
        both from the wall's corners, so they follow the corners without Python."""
        walls = {obj["presure_wall"]: obj for obj, _ in self.hooked if obj["presure_label"] == "wall"}
        made, count = [], {}
        for opening in self.model.openings:
            i, j = self.model.walls[opening.wall].corners
            p, q = self.footprint[i], self.footprint[j]
            along = q - p
            fractions = sorted(float((np.asarray(xy, float) - p) @ along / (along @ along))
                               for xy in (opening.start, opening.end))
            count[opening.kind] = count.get(opening.kind, 0) + 1
            name = f"{opening.kind.capitalize()}.{count[opening.kind]:03d}"
            empty = self._empty(name, None, (0.0, 0.0, 0.0), 0.3)
            empty.empty_display_type = "SINGLE_ARROW"
            empty["presure_label"], empty["wall"] = opening.kind, int(opening.wall)
            empty["start_fraction"], empty["end_fraction"] = fractions
            empty["sill"], empty["head"] = float(opening.sill), float(opening.head)
            a, b = self.corners[i], self.corners[j]
            ends = [("ax", a, "location[0]"), ("ay", a, "location[1]"), ("bx", b, "location[0]"),
                    ("by", b, "location[1]")]
            own = [("s", empty, '["start_fraction"]'), ("e", empty, '["end_fraction"]')]
            _drive(empty, 0, ends[::2] + own, "ax + (s + e) / 2 * (bx - ax)")
            _drive(empty, 1, ends[1::2] + own, "ay + (s + e) / 2 * (by - ay)")
            _drive(empty, 2, [("az", a, "location[2]"), ("sill", empty, '["sill"]')], "az + sill")
            _drive(empty, 2, ends, "atan2(by - ay, bx - ax)", path="rotation_euler")
            empty["start"], empty["end"] = np.round(opening.start, 4).tolist(), np.round(opening.end, 4).tolist()
            empty["width"], empty["height"] = round(opening.width, 4), round(opening.height, 4)
            made.append(empty)
            self._cut(walls[opening.wall], empty, ends + own)
        return made

    def _cut(self, wall, opening, variables):
        mesh = bpy.data.meshes.new(f"{opening.name} cut")
        corners = [(x, y, z) for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]
        mesh.from_pydata(corners, [], [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4),
                                       (1, 5, 7, 3)])
        cutter = bpy.data.objects.new(mesh.name, mesh)
        cutter.parent = opening
        cutter.display_type, cutter.hide_render = "WIRE", True
        cutter["presure_control"] = "cutter"
        self.collection.objects.link(cutter)
        span = "sqrt((bx - ax) * (bx - ax) + (by - ay) * (by - ay))"
        heights = [("sill", opening, '["sill"]'), ("head", opening, '["head"]')]
        _drive(cutter, 0, variables, f"(e - s) * {span}", path="scale")
        _drive(cutter, 1, [("t", wall, '["thickness"]')], "2 * t + 0.2", path="scale")  # through the solid wall
        _drive(cutter, 2, heights, "head - sill", path="scale")
        _drive(cutter, 2, heights, "(head - sill) / 2")
        cut = wall.modifiers.new(f"Cut {opening.name}", "BOOLEAN")
        cut.operation, cut.object = "DIFFERENCE", cutter

    def bind_hooks(self):
        """One hook per control and surface. Controls and surfaces are untransformed children of
        the room, so the bind matrix (control.matrix_world^-1 @ surface.matrix_world) is just the
        control's rest offset; no depsgraph evaluation needed."""
        for surface, controls in self.hooked:
            for index, control in enumerate(controls):
                hook = surface.modifiers.new(f"Hook {control.name}", "HOOK")
                hook.object = control
                hook.vertex_indices_set([index])
                hook.matrix_inverse = Matrix.Translation(-control.location)


def _drive(obj, axis, variables, expression=None, path="location"):
    """Drive obj.<path>[axis] (axis None: a single value): the sum of single-property `variables`, or a
    simple `expression`."""
    driver = (obj.driver_add(path) if axis is None else obj.driver_add(path, axis)).driver
    driver.type = "SCRIPTED" if expression else "SUM"
    for name, target, path in variables:
        var = driver.variables.new()
        var.name, var.type = name, "SINGLE_PROP"
        var.targets[0].id, var.targets[0].data_path = target, path
    if expression:
        driver.expression = expression


def _key(xy):
    return tuple(np.round(np.asarray(xy, float) / _SNAP).astype(int))
