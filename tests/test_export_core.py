"""The pure-core exports read back with independent readers: the SVG plan (xml.etree),
IFC4 (ifcopenshell: validation with express rules, quantities, geometry) and the HTML report."""
import functools
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from conftest import layered_model
from presure_addon.core import geometry2d as g2
from presure_addon.core.errors import ParameterError
from presure_addon.core.io import read_scan
from presure_addon.core.model import Ceiling, Opening, RoomModel
from presure_addon.core.pipeline import Pipeline
from presure_addon.export.colours import COLOURS
from presure_addon.export.ifc import COVERING_DEPTH, room_ifc, write_ifc
from presure_addon.export.plan import plan_svg
from presure_addon.export.report_html import report_html

SAMPLES = Path(__file__).resolve().parents[1] / "sample_scans"
SVG = "{http://www.w3.org/2000/svg}"


@functools.lru_cache(maxsize=None)
def sample_result(room):
    scans = [read_scan(p) for p in sorted(SAMPLES.glob(f"{room}_?.txt"))]
    return Pipeline(scans).run_all()


def model_with_openings():
    """The layered room with a door (0.9 x 2.0 m) in the south wall under the soffit and a window
    (1.2 m wide, sill 0.9 m, head 2.1 m) in the east wall."""
    model = layered_model()
    model.openings = [Opening("door", 0, np.array([0.0, -1.0]), np.array([0.9, -1.0]), 0.0, 2.0),
                      Opening("window", 1, np.array([5.0, 0.5]), np.array([5.0, 1.7]), 0.9, 2.1)]
    return model


# --- SVG plan -------------------------------------------------------------------------
@pytest.mark.parametrize("model", [layered_model(), sample_result("room3").model], ids=["layered", "room3"])
def test_plan_polygon_is_the_footprint_at_the_stated_scale(model):
    root = ET.fromstring(plan_svg(model, "r"))
    polygon = root.find(f"{SVG}polygon[@id='footprint']")
    scale = int(polygon.get("data-scale"))
    paper = np.array([[float(v) for v in pair.split(",")] for pair in polygon.get("points").split()])
    metres = paper / (1000.0 / scale) * [1, -1]  # paper y grows downwards
    # Same shape up to a translation, at the scale the title states.
    assert np.allclose(metres - metres[0], model.footprint - model.footprint[0], atol=0.01 * scale / 1000 + 1e-3)
    assert f"scale 1:{scale}" in "".join(root.find(f"{SVG}text[@class='title']").itertext())
    # The whole drawing is in millimetres of paper: width = viewBox width.
    assert root.get("width") == root.get("viewBox").split()[2] + "mm"


def test_plan_labels_every_wall_and_the_room():
    model = layered_model()
    root = ET.fromstring(plan_svg(model, "r"))
    labels = {int(t.get("data-wall")): t.text for t in root.iter(f"{SVG}text") if t.get("class") == "wall-length"}
    assert labels == {0: "6.00 m", 1: "4.00 m", 2: "3.00 m", 3: "1.50 m", 4: "3.00 m", 5: "2.50 m"}
    dims = root.find(f"{SVG}text[@class='dimensions']").text
    # By hand: 6 x 4 m, 2.7 m high, 19.5 - 0.16 m2 net, 13.5 * 2.7 + 6 * 2.2 - 0.16 * 2.7 m3.
    for figure in ("6.00", "4.00", "2.70", "19.34", "49.22"):
        assert figure in dims
    assert len(root.findall(f"{SVG}polygon[@class='column']")) == 1
    assert len(root.findall(f"{SVG}polygon[@class='ceiling-level']")) == 1  # the soffit
    assert root.findall(f"{SVG}rect[@class='scale-bar']")
    assert root.find(f"{SVG}path[@class='scan-direction']") is not None


def paper_to_plan(root, model):
    """paper mm -> plan metres, from the footprint polygon's scale and its first corner."""
    polygon = root.find(f"{SVG}polygon[@id='footprint']")
    mm_per_m = 1000.0 / int(polygon.get("data-scale"))
    first = np.array([float(v) for v in polygon.get("points").split()[0].split(",")])
    return lambda paper: (np.atleast_2d(paper) - first) / mm_per_m * [1, -1] + model.footprint[0]


def points_of(element):
    return np.array([[float(v) for v in pair.split(",")] for pair in element.get("points").split()])


def text_box(text):
    """Paper corners of a text's box, rotated with it: sans-serif glyphs at most 0.6 em wide, body 0.75 em high,
    descenders 0.25 em (the font's size); anchor middle or start."""
    size, x, y = float(text.get("font-size")), float(text.get("x")), float(text.get("y"))
    width = 0.6 * size * len("".join(text.itertext()))
    left = -width / 2 if text.get("text-anchor") == "middle" else 0.0
    corners = np.array([[left, 0.25 * size], [left + width, 0.25 * size], [left + width, -0.75 * size],
                        [left, -0.75 * size]])
    transform = text.get("transform", "")
    angle = np.radians(float(transform.split("(")[1].split()[0])) if transform else 0.0
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return corners @ rotation.T + [x, y]


def convex_overlap(a, b):
    """Whether two convex polygons overlap (separating axis theorem)."""
    for poly in (a, b):
        for k in range(len(poly)):
            edge = poly[(k + 1) % len(poly)] - poly[k]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return False
    return True


@pytest.mark.parametrize("which", ["layered", "room3", "room4"])
def test_plan_walls_have_their_thickness_and_lengths_stand_outside(which):
    model = layered_model() if which == "layered" else sample_result(which).model
    if which == "layered":
        model.walls[2].thickness = 0.25
    root = ET.fromstring(plan_svg(model, "r"))
    to_plan = paper_to_plan(root, model)
    sections = {int(p.get("data-wall")): to_plan(points_of(p)) for p in root.findall(f"{SVG}polygon[@class='wall']")}
    assert sorted(sections) == list(range(len(model.walls)))
    for k, wall in enumerate(model.walls):
        plane = np.array(model.wall_plane(k))
        offsets = sections[k] @ plane[:2] + plane[3]  # positive into the room
        assert offsets.max() == pytest.approx(0, abs=0.01) and \
            offsets.min() == pytest.approx(-wall.thickness, abs=0.01)
    for text in root.iter(f"{SVG}text"):
        if text.get("class") != "wall-length":
            continue
        k = int(text.get("data-wall"))
        plane = np.array(model.wall_plane(k))
        box = to_plan(text_box(text))
        # the whole label beyond the wall's outer face
        assert (box @ plane[:2] + plane[3]).max() < -model.walls[k].thickness, text.text


@pytest.mark.parametrize("which", ["layered", "room1", "room3", "room4", "room5"])
def test_plan_labels_do_not_overlap_each_other_or_the_station(which):
    model = model_with_openings() if which == "layered" else sample_result(which).model
    root = ET.fromstring(plan_svg(model, "r"))
    boxes = [(("".join(t.itertext())), text_box(t)) for t in root.iter(f"{SVG}text")]
    station = root.find(f"{SVG}circle[@class='station']")
    cx, cy, r = (float(station.get(k)) for k in ("cx", "cy", "r"))
    station_box = np.array([[cx - r, cy - r], [cx + r, cy - r], [cx + r, cy + r], [cx - r, cy + r]])
    for a in range(len(boxes)):
        assert not convex_overlap(boxes[a][1], station_box), boxes[a][0]
        for b in range(a + 1, len(boxes)):
            assert not convex_overlap(boxes[a][1], boxes[b][1]), (boxes[a][0], boxes[b][0])


def svg_arc_centre(x1, y1, r, large, sweep, x2, y2):
    """Centre of an SVG circular arc from its endpoint form (SVG 1.1 implementation notes F.6.5, no rotation)."""
    xp, yp = (x1 - x2) / 2, (y1 - y2) / 2
    sign = -1 if large == sweep else 1
    coef = sign * np.sqrt(max(r * r - xp * xp - yp * yp, 0) / (xp * xp + yp * yp))
    return np.array([coef * yp + (x1 + x2) / 2, -coef * xp + (y1 + y2) / 2])


def test_plan_draws_doors_windows_and_their_widths():
    model = model_with_openings()
    root = ET.fromstring(plan_svg(model, "r"))
    to_plan = paper_to_plan(root, model)
    door = root.find(f"{SVG}path[@class='door']").get("d").split()
    # M hinge L leaf-end A r r 0 large sweep jamb: the leaf square to the wall into the room, the swing about
    # the hinge from the leaf's end to the other jamb
    hinge, leaf = to_plan([float(door[1]), float(door[2])])[0], to_plan([float(door[4]), float(door[5])])[0]
    assert hinge == pytest.approx([0.0, -1.0], abs=0.01) and leaf == pytest.approx([0.0, -0.1], abs=0.01)
    r, large, sweep, x2, y2 = float(door[7]), int(door[10]), int(door[11]), float(door[12]), float(door[13])
    centre = svg_arc_centre(float(door[4]), float(door[5]), r, large, sweep, x2, y2)
    assert to_plan(centre)[0] == pytest.approx([0.0, -1.0], abs=0.01)
    assert to_plan([x2, y2])[0] == pytest.approx([0.9, -1.0], abs=0.01)
    window = root.find(f"{SVG}path[@class='window']").get("d")
    assert window.count("M") == 5  # both faces, the glass, both jambs
    widths = {int(t.get("data-opening")): t.text for t in root.iter(f"{SVG}text") if t.get("class") == "opening-width"}
    assert widths == {0: "0.90", 1: "1.20"}
    # the walls are broken at the openings: the south wall (x from -1 to 5) on either side of the door
    south = sorted((to_plan(points_of(p)) for p in root.findall(f"{SVG}polygon[@class='wall']")
                    if p.get("data-wall") == "0"), key=lambda piece: piece[:, 0].min())
    assert len(south) == 2
    assert south[0][:, 0].max() == pytest.approx(0.0, abs=0.01) and south[1][:, 0].min() == pytest.approx(0.9, abs=0.01)
    east = [p for p in root.findall(f"{SVG}polygon[@class='wall']") if p.get("data-wall") == "1"]
    assert len(east) == 2


def test_plan_paints_the_soffit_over_the_floor():
    root = ET.fromstring(plan_svg(layered_model(), "r"))
    order = [(e.tag, e.get("class") or e.get("id")) for e in root]
    floor = order.index((f"{SVG}polygon", "footprint"))
    soffit = order.index((f"{SVG}polygon", "ceiling-level"))
    label = next(k for k, e in enumerate(root) if e.tag == f"{SVG}text" and "ceiling 2.20 m" in (e.text or ""))
    walls = [k for k, (tag, cls) in enumerate(order) if cls == "wall"]
    assert floor < min(walls) and max(walls) < soffit < label


# --- IFC -------------------------------------------------------------------------------
ifcopenshell = pytest.importorskip("ifcopenshell")
import ifcopenshell.geom  # noqa: E402
import ifcopenshell.util.element as ifc_element  # noqa: E402
import ifcopenshell.validate  # noqa: E402


def validation_issues(path):
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(str(path), logger, express_rules=True)
    return logger.statements


@pytest.mark.parametrize("which", ["layered", "room5"])
def test_ifc_validates_with_express_rules(tmp_path, which):
    model = layered_model() if which == "layered" else sample_result("room5").model
    report = {} if which == "layered" else sample_result("room5").report
    path = tmp_path / "room.ifc"
    write_ifc(model, path, which, report, {"usage": "office", "occupancy": 2, "notes": "north wing"})
    assert validation_issues(path) == []


def test_ifc_reads_back_the_model(tmp_path):
    model = layered_model()
    path = tmp_path / "room.ifc"
    write_ifc(model, path, "lab", {"noise_percent": 3.5}, {"usage": "lab", "occupancy": 4, "notes": "n"})
    f = ifcopenshell.open(str(path))
    assert f.schema == "IFC4"
    storey = f.by_type("IfcBuildingStorey")[0]
    space = f.by_type("IfcSpace")[0]
    assert ifc_element.get_aggregate(space) == storey and ifc_element.get_container(space) is None
    elements = {cls: f.by_type(cls) for cls in ("IfcWall", "IfcSlab", "IfcCovering", "IfcColumn")}
    counts = {cls: len(v) for cls, v in elements.items()}
    assert counts == {"IfcWall": 6, "IfcSlab": 1, "IfcCovering": 2, "IfcColumn": 1}
    assert all(ifc_element.get_container(e) == storey for v in elements.values() for e in v)
    assert elements["IfcSlab"][0].PredefinedType == "FLOOR"
    assert {c.PredefinedType for c in elements["IfcCovering"]} == {"CEILING"}
    assert set(space.HasCoverings[0].RelatedCoverings) == set(elements["IfcCovering"])

    psets = ifc_element.get_psets(space)
    q = psets["Qto_SpaceBaseQuantities"]
    assert q["NetFloorArea"] == pytest.approx(19.34, abs=1e-3)  # the layered model's values by hand
    assert q["GrossFloorArea"] == pytest.approx(19.5, abs=1e-3)
    assert q["Height"] == pytest.approx(2.7, abs=1e-3)
    assert q["NetVolume"] == pytest.approx(49.218, abs=1e-3)
    occupancy = psets["Pset_SpaceOccupancyRequirements"]
    assert (occupancy["OccupancyType"], occupancy["OccupancyNumber"]) == ("lab", 4)
    assert psets["PreSuRe_FacilityData"]["Notes"] == "n" and psets["PreSuRe_ScanFit"]["NoisePercent"] == 3.5
    lengths = sorted(ifc_element.get_psets(w)["Qto_WallBaseQuantities"]["Length"] for w in elements["IfcWall"])
    assert lengths == pytest.approx([1.5, 2.5, 3.0, 3.0, 4.0, 6.0], abs=1e-3)


def ifc_shape(element):
    """(vertices, triangles) of an IFC element in world coordinates, through ifcopenshell.geom."""
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    product_shape = ifcopenshell.geom.create_shape(settings, element)  # .geometry dies with it: copy out
    geometry = product_shape.geometry
    return np.array(geometry.verts).reshape(-1, 3), np.array(geometry.faces).reshape(-1, 3)


def mesh_volume(verts, faces):
    triangles = verts[faces]
    return np.einsum("ij,ij->i", triangles[:, 0], np.cross(triangles[:, 1], triangles[:, 2])).sum() / 6


def test_ifc_geometry_floor_at_zero_walls_outward_of_the_scanned_faces():
    model = layered_model()
    model.walls[2].thickness = 0.25  # one thicker wall: its own offset, mitred with its neighbours
    f = room_ifc(model, "lab")
    assert f.by_type("IfcBuildingStorey")[0].Elevation == 0.0
    space_verts, space_faces = ifc_shape(f.by_type("IfcSpace")[0])
    # 6 x 4 m less the 3 x 1.5 m notch, 2.7 m high, from the floor at z = 0
    assert mesh_volume(space_verts, space_faces) == pytest.approx((24 - 4.5) * 2.7, rel=1e-4)
    assert space_verts[:, 2].min() == pytest.approx(0, abs=1e-9)
    slab_verts, _ = ifc_shape(f.by_type("IfcSlab")[0])
    assert slab_verts[:, 2].max() == pytest.approx(0, abs=1e-9)
    for k, wall in enumerate(sorted(f.by_type("IfcWall"), key=lambda w: w.Name)):
        verts, faces = ifc_shape(wall)
        plane = np.array(model.wall_plane(k))
        offsets = verts[:, :2] @ plane[:2] + plane[3]  # signed distance, positive into the room
        thickness = 0.25 if k == 2 else 0.1
        assert offsets.max() == pytest.approx(0, abs=1e-6) and offsets.min() == pytest.approx(-thickness, abs=1e-6)
        # the wall under the 2.2 m soffit (the south one, wall 0) stops at the soffit; the others at 2.7 m
        assert verts[:, 2].min() == pytest.approx(0, abs=1e-9)
        assert verts[:, 2].max() == pytest.approx(2.2 if k == 0 else 2.7, abs=1e-6)
        assert ifc_element.get_psets(wall)["Qto_WallBaseQuantities"]["Width"] == pytest.approx(thickness)
    # wall 2 (east of the notch, 6,4 -> 3,4 in the hand frame) meets walls 1 and 3 at mitred corners:
    # its outer corners are the footprint corners pushed out by 0.25 along its normal and 0.1 along theirs
    verts, _ = ifc_shape(sorted(f.by_type("IfcWall"), key=lambda w: w.Name)[2])
    for corner in ([5 + 0.1, 3 + 0.25], [2 - 0.1, 3 + 0.25]):
        assert np.linalg.norm(verts[:, :2] - corner, axis=1).min() < 1e-6


def test_ifc_soffit_covering_closes_the_step_to_the_main_ceiling():
    model = layered_model()  # soffit 6 x 1 m at 2.2 m under the 2.7 m ceiling
    f = room_ifc(model, "lab")
    coverings = {c.Name: c for c in f.by_type("IfcCovering")}
    verts, faces = ifc_shape(coverings["Ceiling.002"])
    assert verts[:, 2].min() == pytest.approx(2.2, abs=1e-9)
    assert verts[:, 2].max() == pytest.approx(2.7 + COVERING_DEPTH, abs=1e-9)
    assert mesh_volume(verts, faces) == pytest.approx(6 * 1 * (0.5 + COVERING_DEPTH), rel=1e-6)
    main_verts, _ = ifc_shape(coverings["Ceiling"])
    assert main_verts[:, 2].min() == pytest.approx(2.7, abs=1e-9)


def test_ifc_elements_have_the_label_colours():
    f = room_ifc(layered_model(), "lab")
    expected = {"IfcWall": "wall", "IfcSlab": "floor", "IfcCovering": "ceiling", "IfcColumn": "column"}
    for ifc_class, kind in expected.items():
        for element in f.by_type(ifc_class):
            items = [i for r in element.Representation.Representations for i in r.Items]
            styles = [s for item in items for styled in item.StyledByItem for s in styled.Styles]
            shading = [r for s in styles for r in s.Styles if r.is_a("IfcSurfaceStyleShading")]
            colour = shading[0].SurfaceColour
            # the sRGB a display shows for Blender's linear label colour (hand formula, IEC 61966-2-1)
            want = [1.055 * c ** (1 / 2.4) - 0.055 for c in COLOURS[kind]]
            assert [colour.Red, colour.Green, colour.Blue] == pytest.approx(want, abs=1e-9)
            assert ifc_element.get_material(element).Name == f"PreSuRe {kind}"


def test_ifc_global_ids_are_the_same_for_the_same_room(tmp_path):
    def ids(path):
        return {(e.is_a(), e.Name, e.GlobalId) for e in ifcopenshell.open(str(path)).by_type("IfcRoot")}
    write_ifc(layered_model(), tmp_path / "a.ifc", "lab")
    write_ifc(layered_model(), tmp_path / "b.ifc", "lab")
    write_ifc(layered_model(), tmp_path / "c.ifc", "office")
    a, b, c = ids(tmp_path / "a.ifc"), ids(tmp_path / "b.ifc"), ids(tmp_path / "c.ifc")
    assert a == b
    global_ids = [g for _, _, g in a]
    assert len(set(global_ids)) == len(global_ids)  # unique within the file
    assert not {g for _, _, g in a} & {g for _, _, g in c}  # another room, other ids
    header = ifcopenshell.open(str(tmp_path / "a.ifc")).header.file_name.name
    assert header == "a.ifc"
    # written through a staged name, the header names the file it becomes
    for staged_name in (".office.partial.ifc", ".office.ifc.partial.ifc"):
        write_ifc(layered_model(), tmp_path / staged_name, "lab")
        assert ifcopenshell.open(str(tmp_path / staged_name)).header.file_name.name == "office.ifc"


def test_ifc_wall_fit_holds_only_measured_figures():
    f = room_ifc(layered_model(), "lab")
    for wall in f.by_type("IfcWall"):
        fit = ifc_element.get_psets(wall)["PreSuRe_ScanFit"]
        assert set(fit) - {"id"} == {"Observed", "PointCount", "ThicknessAssumed", "HeightToCeiling"}
        assert fit["PointCount"] == 50 and fit["HeightToCeiling"] is True
    scan_fit = ifc_element.get_psets(f.by_type("IfcSpace")[0])["PreSuRe_ScanFit"]
    assert scan_fit["ScannerHeight"] == pytest.approx(0.45) and scan_fit["CeilingSeen"] is True


def test_ifc_of_a_room_with_no_ceiling_seen_has_walls_to_their_top_and_no_height():
    seen = layered_model()
    top = 2.58  # the highest wall point the scan saw
    model = RoomModel(seen.footprint, seen.floor_z, [Ceiling(top, seen.footprint)], seen.walls, ceiling_seen=False)
    f = room_ifc(model, "lab")
    assert not f.by_type("IfcCovering") and not f.by_type("IfcRelCoversSpaces")
    for wall in f.by_type("IfcWall"):
        psets = ifc_element.get_psets(wall)
        assert psets["Qto_WallBaseQuantities"]["Height"] == pytest.approx(top)
        assert psets["PreSuRe_ScanFit"]["HeightToCeiling"] is False
    space = ifc_element.get_psets(f.by_type("IfcSpace")[0])
    assert space["PreSuRe_ScanFit"]["CeilingSeen"] is False
    assert not {"Height", "GrossVolume", "NetVolume"} & set(space["Qto_SpaceBaseQuantities"])
    assert space["Qto_SpaceBaseQuantities"]["NetFloorArea"] == pytest.approx(6 * 4 - 3 * 1.5)  # the L, no column


def test_ifc_openings_void_their_walls_and_are_filled(tmp_path):
    path = tmp_path / "room.ifc"
    write_ifc(model_with_openings(), path, "lab")
    assert validation_issues(path) == []
    f = ifcopenshell.open(str(path))
    walls = sorted(f.by_type("IfcWall"), key=lambda w: w.Name)
    assert [len(w.HasOpenings) for w in walls] == [1, 1, 0, 0, 0, 0]
    door, window = f.by_type("IfcDoor"), f.by_type("IfcWindow")
    assert len(door) == 1 and len(window) == 1 and len(f.by_type("IfcOpeningElement")) == 2
    assert walls[0].HasOpenings[0].RelatedOpeningElement.HasFillings[0].RelatedBuildingElement == door[0]
    assert walls[1].HasOpenings[0].RelatedOpeningElement.HasFillings[0].RelatedBuildingElement == window[0]
    assert (door[0].OverallWidth, door[0].OverallHeight) == pytest.approx((0.9, 2.0))
    assert (window[0].OverallWidth, window[0].OverallHeight) == pytest.approx((1.2, 1.2))
    assert ifc_element.get_psets(window[0])["Qto_WindowBaseQuantities"]["Area"] == pytest.approx(1.44)
    for opening in f.by_type("IfcOpeningElement"):  # voids are not in the spatial structure
        assert not opening.ContainedInStructure
    assert ifc_element.get_container(door[0]) == f.by_type("IfcBuildingStorey")[0]
    # volumes with the voids cut, by hand: mitred sections (6 + 6.2) / 2 x 0.1 under the 2.2 m soffit less the
    # 0.9 x 2.0 door, and (4 + 4.2) / 2 x 0.1 x 2.7 m less the 1.2 x 1.2 window
    assert mesh_volume(*ifc_shape(walls[0])) == pytest.approx(0.61 * 2.2 - 0.9 * 2.0 * 0.1, rel=1e-6)
    assert mesh_volume(*ifc_shape(walls[1])) == pytest.approx(0.41 * 2.7 - 1.2 * 1.2 * 0.1, rel=1e-6)
    door_verts, door_faces = ifc_shape(door[0])
    assert mesh_volume(door_verts, door_faces) == pytest.approx(0.9 * 2.0 * 0.05, rel=1e-6)
    assert door_verts[:, 2].min() == pytest.approx(0) and door_verts[:, 2].max() == pytest.approx(2.0)


def test_ifc_refuses_a_bad_thickness():
    model = layered_model()
    model.walls[3].thickness = 0
    # Walls are numbered from 0, as in report.json, the HTML report and the warnings.
    with pytest.raises(ParameterError, match=r"\(wall 3: 0\)"):
        room_ifc(model, "r")


# --- HTML report -------------------------------------------------------------------------
def test_report_html_shows_the_assessment_and_embeds_the_plan():
    result = sample_result("room5")
    report = dict(result.report, assessment={"model": {"length": 8.19}, "asbuilt": {"length": 8.2},
                                             "accuracy_per_dimension": {"length": 99.9}, "accuracy_percent": 99.9})
    page = report_html(report, "room5")
    root = ET.fromstring(page.split("\n", 1)[1].replace("&nbsp;", " "))  # XHTML-clean apart from the doctype
    text = " ".join(root.itertext())
    for figure in ("noise", "registration", "99.9", str(report["noise_percent"])):
        assert figure in text
    assert root.find(f".//{SVG}polygon[@id='footprint']") is not None
    images = {img.get("src"): img.get("onerror") for img in root.iter("img")}
    assert set(images) == {"room5.cutaway.png", "room5.interior.png"}
    assert "not exported" not in text and all("remove()" in action for action in images.values())


@pytest.mark.parametrize("room", ["room3", "room4"])
def test_report_html_figures_are_report_json_s(room):
    import json
    report = json.loads(json.dumps(sample_result(room).report))  # what NAME.report.json holds
    root = ET.fromstring(report_html(report, room).split("\n", 1)[1])
    cells = [[" ".join(td.itertext()) for td in tr] for tr in root.iter("tr")]
    values = {row[0]: row[1] for row in cells if len(row) >= 2}
    r = report["room"]
    assert values["volume"] == str(r["volume"]) and values["floor area, less the columns"] == str(r["floor_area"])
    # walls numbered as report.json indexes them, as the warnings and the Blender objects name them
    assert [values[f"wall {k} length" + ("" if w["observed"] else " (open side, not scanned)")]
            for k, w in enumerate(r["walls"])] == [str(w["length"]) for w in r["walls"]]
    # the embedded plan prints what the standalone plan (from the pipeline's own model) prints
    embedded = root.find(f".//{SVG}text[@class='dimensions']").text
    standalone = ET.fromstring(plan_svg(sample_result(room).model, room)).find(f"{SVG}text[@class='dimensions']").text
    assert embedded == standalone and f"volume {r['volume']:.2f} m³" in standalone
    text = " ".join(root.itertext())
    for developer_label in ("rotation_deg", "inlier_points", "residual_m", "translation_m", "reference_walls"):
        assert developer_label not in text
    # what may be wrong, each warning as report.json has it; how far the scan supports each wall
    assert [" ".join(li.itertext()) for li in root.iter("li")] == [w["message"] for w in report["warnings"]]
    walls = [row for row in cells if row and row[0].startswith("wall ") and len(row) == 4]
    assert [(row[2], row[3]) for row in walls] == [(str(w["seen"]), str(w["confidence"])) for w in r["walls"]]
    assert values["confidence: how far the scan supports the room (0 to 1)"] == str(r["confidence"])
    doors_and_windows = [row for row in cells if row and row[0] in ("door", "window")]
    assert [(row[0], row[3], row[4]) for row in doors_and_windows] == [
        (o["kind"], str(o["sill"]), str(o["head"])) for o in r["openings"]]
