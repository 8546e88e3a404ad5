"""IFC4 of one room through ifcopenshell (pure core: no bpy).

Spatial tree IfcProject / IfcSite / IfcBuilding / IfcBuildingStorey, the room
an IfcSpace *aggregated* under the storey; the walls (IfcWall), floor (IfcSlab
FLOOR), ceilings (IfcCovering CEILING, also related to the space by
IfcRelCoversSpaces) and columns (IfcColumn) *contained* in the storey; each
door and window an IfcOpeningElement voiding its wall (IfcRelVoidsElement)
filled by an IfcDoor or IfcWindow (IfcRelFillsElement) in the storey. All
geometry is SweptSolid extrusions in metres in SCAN_A's levelled frame moved
down to the floor: the storey's elevation is the floor, at z = 0, and the
scanner stands at (0, 0, -floor_z). The scan sees a wall's inner face only, so
each wall is built outward of it by its thickness, mitred at the corners; the
room's measured sizes stay those of the scanned faces. A lower ceiling level
(a soffit) is a covering that fills up to the main ceiling, so the step
between the two is closed.

Every element carries the colour of its label (export/colours.py) as an
IfcSurfaceStyle on its body and through an IfcMaterial of that name. GlobalIds
are derived from the room's name and each entity's role, so the same model
exports the same ids.

Quantities: Qto_SpaceBaseQuantities (net of columns, as RoomModel measures
them), Qto_WallBaseQuantities, Qto_SlabBaseQuantities, Qto_CoveringBaseQuantities,
Qto_ColumnBaseQuantities. Facility data: Pset_SpaceCommon,
Pset_SpaceOccupancyRequirements and PreSuRe_FacilityData (notes); scan figures:
PreSuRe_ScanFit on the space and each wall (only figures the scan measured; CeilingSeen and
HeightToCeiling false: no ceiling was seen, no covering is built and the walls and the space
stop at the highest wall point seen, without height or volume quantities).
"""
from __future__ import annotations

import uuid

import numpy as np

from ..core import geometry2d as g2
from ..core.errors import ParameterError
from ..core.model import RoomModel
from .colours import COLOURS, srgb
from .staging import target_name

SLAB_DEPTH = 0.2  # m, floor slab below the scanned floor
COVERING_DEPTH = 0.02  # m, ceiling finish above the scanned ceiling face
OPENING_CLEARANCE = 0.01  # m, an opening's void runs this far past both faces of its wall
FILLING_DEPTH = 0.05  # m, a door leaf's or window frame's depth, centred in the wall (a scan sees neither)
MISSING = "IFC export needs ifcopenshell (pip install ifcopenshell in Blender's Python, or install Bonsai)"
GLOBAL_ID_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "presure:ifc")


def _ifcopenshell():
    try:
        import ifcopenshell
        import ifcopenshell.api
        import ifcopenshell.api.project
        import ifcopenshell.guid
    except ImportError:
        raise ParameterError(MISSING) from None
    return ifcopenshell


def write_ifc(model: RoomModel, path, name: str, report: dict | None = None, facility: dict | None = None) -> None:
    f = room_ifc(model, name, report, facility)
    f.header.file_name.name = target_name(path)  # the name it will have, not the staged one's
    f.write(str(path))


def room_ifc(model: RoomModel, name: str, report: dict | None = None, facility: dict | None = None):
    """The room as an ifcopenshell file (IFC4)."""
    bad = [k for k, w in enumerate(model.walls) if not w.thickness > 0]
    if bad:
        raise ParameterError(f"wall thickness must be positive (wall {bad[0]}: {model.walls[bad[0]].thickness})")
    return _RoomIfc(_ifcopenshell(), model, name, report or {}, facility or {}).build()


class _RoomIfc:
    def __init__(self, ifcopenshell, model, name, report, facility):
        self.ios, self.api = ifcopenshell, ifcopenshell.api
        self.model, self.name, self.report, self.facility = model, name, report, facility
        self.file = self.api.project.create_file(version="IFC4")
        self.run = lambda usecase, **kw: self.api.run(usecase, self.file, **kw)
        self.styles = {}

    def build(self):
        project = self.run("root.create_entity", ifc_class="IfcProject", name=self.name)
        units = [self.run("unit.add_si_unit", unit_type=t) for t in ("LENGTHUNIT", "AREAUNIT", "VOLUMEUNIT")]
        self.run("unit.assign_unit", units=units)
        model_context = self.run("context.add_context", context_type="Model")
        self.body = self.run("context.add_context", context_type="Model", context_identifier="Body",
                             target_view="MODEL_VIEW", parent=model_context)
        site = self.run("root.create_entity", ifc_class="IfcSite", name="Site")
        building = self.run("root.create_entity", ifc_class="IfcBuilding", name="Building")
        self.storey = self.run("root.create_entity", ifc_class="IfcBuildingStorey", name="Scanned storey")
        self.storey.Elevation = 0.0  # the scanned floor
        for parent, child in ((project, site), (site, building), (building, self.storey)):
            self.run("aggregate.assign_object", products=[child], relating_object=parent)
        for product in (site, building, self.storey):
            self.place(product, 0.0)
        space = self.space()
        walls = self.walls()
        elements = walls + self.openings(walls) + [self.floor()] + self.ceilings(space) + self.columns()
        self.run("spatial.assign_container", products=elements, relating_structure=self.storey)
        self.stable_global_ids()
        return self.file

    # --- helpers ------------------------------------------------------------
    def place(self, product, z):
        matrix = np.eye(4)
        matrix[2, 3] = z
        self.run("geometry.edit_object_placement", product=product, matrix=matrix)

    def extrusion(self, product, polygon, z, depth, kind=None):
        """Body: `polygon` (plan, CCW) extruded upward by `depth` from `z` above the floor, in `kind`'s colour."""
        self.place(product, z)
        polyline = [tuple(map(float, xy)) for xy in g2.ensure_ccw(np.asarray(polygon, float))]
        shape = self.run("geometry.add_slab_representation", context=self.body, depth=float(depth),
                         polyline=polyline + polyline[:1])
        self.run("geometry.assign_representation", product=product, representation=shape)
        if kind is not None:
            style, material = self.style(kind)
            self.run("style.assign_representation_styles", shape_representation=shape, styles=[style])
            self.run("material.assign_material", products=[product], type="IfcMaterial", material=material)

    def style(self, kind):
        """(IfcSurfaceStyle, IfcMaterial) of a label, made once: the colour Blender's label material shows."""
        if kind not in self.styles:
            style = self.run("style.add_style", name=f"PreSuRe {kind}")
            red, green, blue = (srgb(c) for c in COLOURS[kind])
            self.run("style.add_surface_style", style=style, ifc_class="IfcSurfaceStyleShading", attributes={
                "SurfaceColour": {"Name": kind, "Red": red, "Green": green, "Blue": blue}})
            material = self.run("material.add_material", name=f"PreSuRe {kind}", category=kind)
            self.run("style.assign_material_style", material=material, style=style, context=self.body)
            self.styles[kind] = style, material
        return self.styles[kind]

    def element(self, ifc_class, name, predefined_type=None):
        return self.run("root.create_entity", ifc_class=ifc_class, name=name, predefined_type=predefined_type)

    def pset(self, product, pset_name, properties):
        properties = {k: v for k, v in properties.items() if v is not None and v != ""}
        if properties:
            pset = self.run("pset.add_pset", product=product, name=pset_name)
            self.run("pset.edit_pset", pset=pset, properties=properties)

    def qto(self, product, qto_name, quantities):
        qto = self.run("pset.add_qto", product=product, name=qto_name)
        self.run("pset.edit_qto", qto=qto, properties={k: float(v) for k, v in quantities.items()})

    def stable_global_ids(self):
        """GlobalIds from the room's name and each entity's role: its class and name, and for entities that
        share both (relationships, property sets) their place among them in the build order, which the model fixes."""
        seen = {}
        for entity in sorted(self.file.by_type("IfcRoot"), key=lambda e: e.id()):
            role = f"{entity.is_a()}/{entity.Name or ''}"
            seen[role] = seen.get(role, -1) + 1
            key = f"{self.name}/{role}/{seen[role]}"
            entity.GlobalId = self.ios.guid.compress(uuid.uuid5(GLOBAL_ID_NAMESPACE, key).hex)

    # --- the room -----------------------------------------------------------
    def space(self):
        m, fp = self.model, self.model.footprint
        space = self.element("IfcSpace", self.name, "INTERNAL")
        space.LongName = self.facility.get("usage") or None
        self.run("aggregate.assign_object", products=[space], relating_object=self.storey)
        self.extrusion(space, fp, 0.0, m.height)
        gross_area = g2.polygon_area(fp)
        perimeter = float(np.linalg.norm(np.roll(fp, -1, axis=0) - fp, axis=1).sum())
        quantities = {"GrossPerimeter": perimeter, "NetPerimeter": perimeter, "GrossFloorArea": gross_area,
                      "NetFloorArea": m.floor_area}
        if m.ceiling_seen:  # else the height is unknown: the space is drawn to its walls' top, not measured
            quantities.update({"Height": m.height, "FinishCeilingHeight": m.height, "GrossCeilingArea": gross_area,
                               "NetCeilingArea": m.floor_area, "GrossVolume": gross_area * m.height,
                               "NetVolume": m.volume})
        self.qto(space, "Qto_SpaceBaseQuantities", quantities)
        self.pset(space, "Pset_SpaceCommon", {"Reference": self.name, "IsExternal": False})
        occupancy = self.facility.get("occupancy")
        self.pset(space, "Pset_SpaceOccupancyRequirements", {
            "OccupancyType": self.facility.get("usage"), "OccupancyNumber": int(occupancy) if occupancy else None})
        self.pset(space, "PreSuRe_FacilityData", {"Notes": self.facility.get("notes")})
        r = self.report
        registration = r.get("registration") or {}
        self.pset(space, "PreSuRe_ScanFit", {
            "NoisePercent": r.get("noise_percent"), "ClutterPercent": r.get("clutter_percent"),
            "AccuracyPercent": (r.get("assessment") or {}).get("accuracy_percent"),
            "RegistrationRotationDeg": registration.get("rotation_deg"),
            "RegistrationResidual": registration.get("residual_m"),
            "ScannerHeight": -float(m.floor_z), "PartialScan": bool(m.partial), "CeilingSeen": bool(m.ceiling_seen)})
        return space

    def walls(self):
        m = self.model
        outer = m.outer_corners()
        walls = []
        for k, wall in enumerate(m.walls):
            i, j = wall.corners
            length, height = m.wall_length(k), m.wall_height(k)
            element = self.element("IfcWall", f"Wall.{k + 1:03d}", "STANDARD")
            self.extrusion(element, [m.footprint[i], outer[i], outer[j], m.footprint[j]], 0.0, height, "wall")
            voids = sum(o.width * o.height for o in m.openings if o.wall == k)
            self.qto(element, "Qto_WallBaseQuantities", {
                "Length": length, "Width": wall.thickness, "Height": height, "GrossSideArea": length * height,
                "NetSideArea": length * height - voids})
            # The thickness is assumed (a scan from inside sees one face); point count and observed are measured.
            # HeightToCeiling false: no ceiling was seen, the wall stops at the highest wall point seen.
            self.pset(element, "PreSuRe_ScanFit", {"Observed": bool(wall.observed), "PointCount": int(wall.point_count),
                                                   "ThicknessAssumed": float(wall.thickness),
                                                   "HeightToCeiling": bool(m.ceiling_seen)})
            walls.append(element)
        return walls

    def openings(self, walls):
        """Each door or window: an IfcOpeningElement voiding its wall through its whole thickness, filled by an
        IfcDoor or IfcWindow, a panel in the middle of the wall, of the opening's size."""
        m, fillings, count = self.model, [], {"door": 0, "window": 0}
        for opening in m.openings:
            wall = m.walls[opening.wall]
            start, end = np.asarray(opening.start, float), np.asarray(opening.end, float)
            along = (end - start) / np.linalg.norm(end - start)
            inward = np.array(m.wall_plane(opening.wall)[:2])
            count[opening.kind] += 1
            name = f"{opening.kind.capitalize()}.{count[opening.kind]:03d}"
            void = self.element("IfcOpeningElement", f"{name} opening", "OPENING")
            clear = OPENING_CLEARANCE  # past both faces, so the void cuts the wall cleanly
            self.extrusion(void, [start + inward * clear, start - inward * (wall.thickness + clear),
                                  end - inward * (wall.thickness + clear), end + inward * clear],
                           opening.sill, opening.height)
            self.qto(void, "Qto_OpeningElementBaseQuantities", {
                "Width": opening.width, "Height": opening.height, "Depth": wall.thickness,
                "Area": opening.width * opening.height})
            self.run("feature.add_feature", feature=void, element=walls[opening.wall])
            ifc_class = "IfcDoor" if opening.kind == "door" else "IfcWindow"
            filling = self.element(ifc_class, name, opening.kind.upper())
            filling.OverallWidth, filling.OverallHeight = float(opening.width), float(opening.height)
            middle = -inward * (wall.thickness - FILLING_DEPTH) / 2
            self.extrusion(filling, [start + middle, start + middle - inward * FILLING_DEPTH,
                                     end + middle - inward * FILLING_DEPTH, end + middle],
                           opening.sill, opening.height, opening.kind)
            qto = "Qto_DoorBaseQuantities" if opening.kind == "door" else "Qto_WindowBaseQuantities"
            self.qto(filling, qto, {"Width": opening.width, "Height": opening.height,
                                    "Perimeter": 2 * (opening.width + opening.height),
                                    "Area": opening.width * opening.height})
            self.run("feature.add_filling", opening=void, element=filling)
            fillings.append(filling)
        return fillings

    def floor(self):
        m, fp = self.model, self.model.footprint
        slab = self.element("IfcSlab", "Floor", "FLOOR")
        self.extrusion(slab, fp, -SLAB_DEPTH, SLAB_DEPTH, "floor")
        perimeter = float(np.linalg.norm(np.roll(fp, -1, axis=0) - fp, axis=1).sum())
        self.qto(slab, "Qto_SlabBaseQuantities", {"Depth": SLAB_DEPTH, "Perimeter": perimeter,
                                                   "GrossArea": g2.polygon_area(fp), "NetArea": m.floor_area})
        return slab

    def ceilings(self, space):
        """One covering per ceiling level; a lower level's fills up to the main ceiling, closing the step.
        None where no ceiling was seen: the walls stand open at the top of what the scan showed."""
        if not self.model.ceiling_seen:
            return []
        coverings, top = [], self.model.height
        for level, ceiling in enumerate(sorted(self.model.ceilings, key=lambda c: -c.height)):
            covering = self.element("IfcCovering", "Ceiling" if level == 0 else f"Ceiling.{level + 1:03d}", "CEILING")
            depth = top - ceiling.height + COVERING_DEPTH
            self.extrusion(covering, ceiling.polygon, ceiling.height, depth, "ceiling")
            area = g2.polygon_area(ceiling.polygon)
            self.qto(covering, "Qto_CoveringBaseQuantities", {"Width": depth, "GrossArea": area, "NetArea": area})
            coverings.append(covering)
        self.file.create_entity("IfcRelCoversSpaces", GlobalId=self.ios.guid.new(), RelatingSpace=space,
                                RelatedCoverings=coverings)
        return coverings

    def columns(self):
        m, columns = self.model, []
        for k, column in enumerate(m.columns):
            height = m.ceiling_height_at(np.asarray(column.polygon).mean(axis=0))
            element = self.element("IfcColumn", f"Column.{k + 1:03d}", "COLUMN")
            self.extrusion(element, column.polygon, 0.0, height, "column")
            section = g2.polygon_area(column.polygon)
            self.qto(element, "Qto_ColumnBaseQuantities", {"Length": height, "CrossSectionArea": section,
                                                           "NetVolume": section * height})
            columns.append(element)
        return columns
