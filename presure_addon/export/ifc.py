"""IFC4 of one room through ifcopenshell (pure core: no bpy).

Spatial tree IfcProject / IfcSite / IfcBuilding / IfcBuildingStorey (elevation =
floor_z), the room an IfcSpace *aggregated* under the storey; the walls
(IfcWall), floor (IfcSlab FLOOR), ceilings (IfcCovering CEILING, also related
to the space by IfcRelCoversSpaces) and columns (IfcColumn) *contained* in the
storey. All geometry is SweptSolid extrusions in metres in SCAN_A's levelled
frame. The scan sees a wall's inner face only, so each wall is built outward of
it with an assumed thickness, mitred at the corners; the room's measured sizes
stay those of the scanned faces.

Quantities: Qto_SpaceBaseQuantities (net of columns, as RoomModel measures
them), Qto_WallBaseQuantities, Qto_SlabBaseQuantities, Qto_CoveringBaseQuantities,
Qto_ColumnBaseQuantities. Facility data: Pset_SpaceCommon,
Pset_SpaceOccupancyRequirements and PreSuRe_FacilityData (notes); scan figures:
PreSuRe_ScanFit on the space and each wall.
"""
from __future__ import annotations

import numpy as np

from ..core import geometry2d as g2
from ..core.errors import ParameterError
from ..core.model import RoomModel

WALL_THICKNESS = 0.1  # m, assumed: a scan from inside cannot see it
SLAB_DEPTH = 0.2  # m, floor slab below the scanned floor
COVERING_DEPTH = 0.02  # m, ceiling finish above the scanned ceiling face
MISSING = "IFC export needs ifcopenshell (pip install ifcopenshell in Blender's Python, or install Bonsai)"


def _ifcopenshell():
    try:
        import ifcopenshell
        import ifcopenshell.api
        import ifcopenshell.api.project
        import ifcopenshell.guid
    except ImportError:
        raise ParameterError(MISSING) from None
    return ifcopenshell


def write_ifc(model: RoomModel, path, name: str, report: dict | None = None, facility: dict | None = None,
              wall_thickness: float = WALL_THICKNESS) -> None:
    room_ifc(model, name, report, facility, wall_thickness).write(str(path))


def room_ifc(model: RoomModel, name: str, report: dict | None = None, facility: dict | None = None,
             wall_thickness: float = WALL_THICKNESS):
    """The room as an ifcopenshell file (IFC4)."""
    if wall_thickness <= 0:
        raise ParameterError(f"wall thickness must be positive (got {wall_thickness})")
    return _RoomIfc(_ifcopenshell(), model, name, report or {}, facility or {}, wall_thickness).build()


def outer_corners(footprint: np.ndarray, thickness: float) -> np.ndarray:
    """The footprint offset outward by `thickness`, corner by corner (mitred joints)."""
    fp = np.asarray(footprint, float)  # CCW by contract; indices must stay the walls' corner indices
    n = len(fp)
    out = np.empty_like(fp)
    for k in range(n):
        prev, here, nxt = fp[k - 1], fp[k], fp[(k + 1) % n]
        lines = []
        for a, b in ((prev, here), (here, nxt)):
            d = (b - a) / np.linalg.norm(b - a)
            lines.append((a + np.array([d[1], -d[0]]) * thickness, d))  # right of a CCW edge = outside
        hit = g2.line_intersection(lines[0][0], lines[0][1], lines[1][0], lines[1][1])
        out[k] = lines[1][0] if hit is None else hit  # collinear neighbours: no mitre needed
    return out


class _RoomIfc:
    def __init__(self, ifcopenshell, model, name, report, facility, thickness):
        self.ios, self.api = ifcopenshell, ifcopenshell.api
        self.model, self.name, self.report, self.facility, self.thickness = model, name, report, facility, thickness
        self.file = self.api.project.create_file(version="IFC4")
        self.run = lambda usecase, **kw: self.api.run(usecase, self.file, **kw)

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
        self.storey.Elevation = float(self.model.floor_z)
        for parent, child in ((project, site), (site, building), (building, self.storey)):
            self.run("aggregate.assign_object", products=[child], relating_object=parent)
        for product in (site, building, self.storey):
            self.place(product, 0.0)
        space = self.space()
        elements = self.walls() + [self.floor()] + self.ceilings(space) + self.columns()
        self.run("spatial.assign_container", products=elements, relating_structure=self.storey)
        return self.file

    # --- helpers ------------------------------------------------------------
    def place(self, product, z):
        matrix = np.eye(4)
        matrix[2, 3] = z
        self.run("geometry.edit_object_placement", product=product, matrix=matrix)

    def extrusion(self, product, polygon, z, depth):
        """Body: `polygon` (plan, CCW) extruded upward by `depth` from height `z`."""
        self.place(product, z)
        polyline = [tuple(map(float, xy)) for xy in g2.ensure_ccw(np.asarray(polygon, float))]
        shape = self.run("geometry.add_slab_representation", context=self.body, depth=float(depth),
                         polyline=polyline + polyline[:1])
        self.run("geometry.assign_representation", product=product, representation=shape)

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

    # --- the room -----------------------------------------------------------
    def space(self):
        m, fp = self.model, self.model.footprint
        space = self.element("IfcSpace", self.name, "INTERNAL")
        space.LongName = self.facility.get("usage") or None
        self.run("aggregate.assign_object", products=[space], relating_object=self.storey)
        self.extrusion(space, fp, m.floor_z, m.height)
        gross_area = g2.polygon_area(fp)
        perimeter = float(np.linalg.norm(np.roll(fp, -1, axis=0) - fp, axis=1).sum())
        self.qto(space, "Qto_SpaceBaseQuantities", {
            "Height": m.height, "FinishCeilingHeight": m.height, "GrossPerimeter": perimeter,
            "NetPerimeter": perimeter, "GrossFloorArea": gross_area, "NetFloorArea": m.floor_area,
            "GrossCeilingArea": gross_area, "NetCeilingArea": m.floor_area,
            "GrossVolume": gross_area * m.height, "NetVolume": m.volume})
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
            "PartialScan": bool(m.partial), "WallThicknessAssumed": self.thickness})
        return space

    def walls(self):
        m = self.model
        outer = outer_corners(m.footprint, self.thickness)
        walls = []
        for k, wall in enumerate(m.walls):
            i, j = wall.corners
            length, height = m.wall_length(k), m.wall_height(k)
            element = self.element("IfcWall", f"Wall.{k + 1:03d}", "STANDARD")
            self.extrusion(element, [m.footprint[i], outer[i], outer[j], m.footprint[j]], m.floor_z, height)
            self.qto(element, "Qto_WallBaseQuantities", {
                "Length": length, "Width": self.thickness, "Height": height, "GrossSideArea": length * height})
            self.pset(element, "PreSuRe_ScanFit", {"Observed": bool(wall.observed), "PointCount": int(wall.point_count),
                                                   "RMS": float(wall.rms)})
            walls.append(element)
        return walls

    def floor(self):
        m, fp = self.model, self.model.footprint
        slab = self.element("IfcSlab", "Floor", "FLOOR")
        self.extrusion(slab, fp, m.floor_z - SLAB_DEPTH, SLAB_DEPTH)
        perimeter = float(np.linalg.norm(np.roll(fp, -1, axis=0) - fp, axis=1).sum())
        self.qto(slab, "Qto_SlabBaseQuantities", {"Depth": SLAB_DEPTH, "Perimeter": perimeter,
                                                   "GrossArea": g2.polygon_area(fp), "NetArea": m.floor_area})
        return slab

    def ceilings(self, space):
        coverings = []
        for level, ceiling in enumerate(sorted(self.model.ceilings, key=lambda c: -c.height)):
            covering = self.element("IfcCovering", "Ceiling" if level == 0 else f"Ceiling.{level + 1:03d}", "CEILING")
            self.extrusion(covering, ceiling.polygon, self.model.floor_z + ceiling.height, COVERING_DEPTH)
            area = g2.polygon_area(ceiling.polygon)
            self.qto(covering, "Qto_CoveringBaseQuantities", {"Width": COVERING_DEPTH, "GrossArea": area,
                                                              "NetArea": area})
            coverings.append(covering)
        self.file.create_entity("IfcRelCoversSpaces", GlobalId=self.ios.guid.new(), RelatingSpace=space,
                                RelatedCoverings=coverings)
        return coverings

    def columns(self):
        m, columns = self.model, []
        for k, column in enumerate(m.columns):
            height = m.ceiling_height_at(np.asarray(column.polygon).mean(axis=0))
            element = self.element("IfcColumn", f"Column.{k + 1:03d}", "COLUMN")
            self.extrusion(element, column.polygon, m.floor_z, height)
            section = g2.polygon_area(column.polygon)
            self.qto(element, "Qto_ColumnBaseQuantities", {"Length": height, "CrossSectionArea": section,
                                                           "NetVolume": section * height})
            columns.append(element)
        return columns
