"""glTF, renders, the File > Export operators and every format from the CLI, read back
independently: a small GLB parser (header, JSON and BIN chunks, accessors through
numpy), a small PNG decoder (zlib), ifcopenshell, xml.etree. Real bpy, no mocks."""
import json
import struct
import subprocess
import sys
import xml.etree.ElementTree as ET
import zlib
from pathlib import Path

import numpy as np
import pytest

from blender_fixtures import SAMPLES, bpy, box_model, layered_model  # noqa: F401  (fixtures below)
from blender_fixtures import addon, fresh_file, sample_scans  # noqa: F401
from presure_addon.blender import linked_model
from presure_addon.blender import room as rooms
from presure_addon.blender.blend_writer import build_room
from presure_addon.blender.export_gltf import export_room_gltf
from presure_addon.blender.render import render_room
from presure_addon.core.io import read_scan
from presure_addon.core.model import NOISE, Opening
from presure_addon.core.pipeline import Pipeline

REPO = Path(__file__).resolve().parents[1]


# --- independent readers -------------------------------------------------------------
def read_glb(path):
    """(gltf JSON, accessor(index) -> numpy array) of a .glb file."""
    data = Path(path).read_bytes()
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    json_length, json_type = struct.unpack_from("<I4s", data, 12)
    assert json_type == b"JSON"
    gltf = json.loads(data[20:20 + json_length])
    bin_start = 20 + json_length
    bin_length, bin_type = struct.unpack_from("<I4s", data, bin_start)
    assert bin_type == b"BIN\0"
    blob = data[bin_start + 8:bin_start + 8 + bin_length]
    dtypes = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
    widths = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}

    def accessor(index):
        a = gltf["accessors"][index]
        view = gltf["bufferViews"][a["bufferView"]]
        dtype, width = np.dtype(dtypes[a["componentType"]]), widths[a["type"]]
        start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = view.get("byteStride", dtype.itemsize * width)
        rows = [np.frombuffer(blob, dtype, width, start + k * stride) for k in range(a["count"])]
        return np.array(rows).reshape(a["count"], width)
    return gltf, accessor


def png_size(path):
    """(width, height) from a PNG's IHDR chunk."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack_from(">II", data, 16)


def read_png(path):
    """(width, height, pixels (h, w, channels) uint8) of an 8-bit RGB/RGBA PNG."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        length, kind = struct.unpack_from(">I4s", data, pos)
        chunks.setdefault(kind, []).append(data[pos + 8:pos + 8 + length])
        pos += 12 + length
    width, height, depth, colour = struct.unpack_from(">IIBB", chunks[b"IHDR"][0])
    assert depth == 8 and colour in (2, 6)
    channels = 3 if colour == 2 else 4
    raw = zlib.decompress(b"".join(chunks[b"IDAT"]))
    stride = width * channels
    out = np.zeros((height, stride), np.int32)
    for y in range(height):
        kind, line = raw[y * (stride + 1)], np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        up = out[y - 1] if y else np.zeros(stride, np.int32)
        row = out[y]
        for x in range(stride):
            left = row[x - channels] if x >= channels else 0
            corner = up[x - channels] if x >= channels else 0
            if kind == 0:
                pred = 0
            elif kind == 1:
                pred = left
            elif kind == 2:
                pred = up[x]
            elif kind == 3:
                pred = (left + up[x]) // 2
            else:
                p = left + up[x] - corner
                pa, pb, pc = abs(p - left), abs(p - up[x]), abs(p - corner)
                pred = left if pa <= pb and pa <= pc else (up[x] if pb <= pc else corner)
            row[x] = (line[x] + pred) & 0xFF
    return width, height, out.reshape(height, width, channels).astype(np.uint8)


def nodes_by_name(gltf):
    return {n["name"]: n for n in gltf["nodes"]}


def positions(gltf, accessor, node):
    """(world positions, primitive mode) of a mesh node: its vertices through its and its ancestors' transforms."""
    primitive = gltf["meshes"][node["mesh"]]["primitives"][0]
    points = accessor(primitive["attributes"]["POSITION"]).astype(float)
    parents = {child: k for k, n in enumerate(gltf["nodes"]) for child in n.get("children", [])}
    index = gltf["nodes"].index(node)
    while index is not None:
        points = node_matrix(gltf["nodes"][index]) @ np.c_[points, np.ones(len(points))].T
        points = points[:3].T
        index = parents.get(index)
    return points, primitive.get("mode", 4)


def node_matrix(node):
    """A glTF node's local 4x4 matrix: T * R * S (glTF 2.0 spec 5.25), or its `matrix` (column-major)."""
    if "matrix" in node:
        return np.array(node["matrix"], float).reshape(4, 4).T
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    matrix = np.eye(4)
    matrix[:3, :3] = rotation * np.array(node.get("scale", [1, 1, 1]))
    matrix[:3, 3] = node.get("translation", [0, 0, 0])
    return matrix


# --- glTF --------------------------------------------------------------------------------
def built_room(scene, model, name="office"):
    room = rooms.new_room(name, scene.collection)
    linked_model.build_model(room, model)
    return room


def test_gltf_has_one_node_per_surface_with_extras_and_the_room_data(fresh_file, tmp_path):
    room = built_room(fresh_file, layered_model())
    room["usage"], room["occupancy"] = "office", 3
    path = tmp_path / "office.glb"
    export_room_gltf(room, path)
    gltf, _ = read_glb(path)
    nodes = nodes_by_name(gltf)
    surfaces = {n: v for n, v in nodes.items() if "presure_label" in v.get("extras", {})}
    walls = [f"Wall.{k:03d}" for k in range(1, 7)]
    assert sorted(surfaces) == ["Ceiling.001", "Ceiling.002", "Column.001", "Floor"] + walls
    for node in surfaces.values():
        assert {"presure_label", "area"} <= set(node["extras"]) and "mesh" in node
    assert all("plane" in surfaces[n]["extras"] for n in surfaces if not n.startswith("Column"))
    extras = nodes["office"]["extras"]
    assert extras["presure_room"] == "office" and extras["usage"] == "office" and extras["occupancy"] == 3
    assert extras["height"] == pytest.approx(2.7) and extras["height_2"] == pytest.approx(2.2)
    assert set(nodes["office"]["children"]) == {gltf["nodes"].index(v) for v in surfaces.values()}
    assert not any(n.startswith("Corner") for n in nodes)  # controls stay out
    assert sorted(tmp_path.iterdir()) == [path]  # no temporary file left


def test_gltf_has_no_coincident_faces_at_the_column_top(fresh_file, tmp_path):
    room = built_room(fresh_file, layered_model())  # the column stands under the 2.7 m ceiling
    column_faces = len(next(o for o in bpy.data.objects if o.get("presure_label") == "column").data.polygons)
    export_room_gltf(room, tmp_path / "office.glb")
    gltf, accessor = read_glb(tmp_path / "office.glb")
    nodes = nodes_by_name(gltf)
    column, _ = positions(gltf, accessor, nodes["Column.001"])
    primitive = gltf["meshes"][nodes["Column.001"]["mesh"]]["primitives"][0]
    triangles = column[accessor(primitive["indices"]).ravel()].reshape(-1, 3, 3)
    at_ceiling = np.all(np.abs(triangles[:, :, 1] - 2.7) < 1e-5, axis=1)  # glTF y is up
    assert not at_ceiling.any() and column[:, 1].max() == pytest.approx(2.7)  # sides up to the ceiling, no cap
    ceiling, _ = positions(gltf, accessor, nodes["Ceiling.001"])
    assert np.abs(ceiling[:, 1] - 2.7).min() < 1e-5
    # the scene's own column keeps its cap
    assert len(next(o for o in bpy.data.objects if o.get("presure_label") == "column").data.polygons) == column_faces


def test_gltf_walls_carry_their_thickness(fresh_file, tmp_path):
    model = box_model()
    model.walls[1].thickness = 0.3
    export_room_gltf(built_room(fresh_file, model), tmp_path / "box.glb")
    gltf, _ = read_glb(tmp_path / "box.glb")
    nodes = nodes_by_name(gltf)
    assert [nodes[f"Wall.{k:03d}"]["extras"]["thickness"] for k in range(1, 5)] == pytest.approx([0.1, 0.3, 0.1, 0.1])


def test_gltf_exports_edited_corners_y_up(fresh_file, tmp_path):
    model = box_model(4.0, 3.0, 2.5, floor_z=-1.2)
    room = built_room(fresh_file, model)
    corner = next(c for c in rooms.parts(room, "presure_corner") if c["presure_corner"] == 2)
    corner.location.x += 0.5  # corner 2 = (4, 3) moves to (4.5, 3)
    rooms.set_height(room, 2.8)
    export_room_gltf(room, tmp_path / "box.glb")
    gltf, accessor = read_glb(tmp_path / "box.glb")
    nodes = nodes_by_name(gltf)
    floor, mode = positions(gltf, accessor, nodes["Floor"])
    assert mode == 4
    # glTF is +Y up: Blender (x, y, z) -> (x, z, -y).
    blender = np.column_stack([floor[:, 0], -floor[:, 2], floor[:, 1]])
    expected = [[0, 0], [4, 0], [4.5, 3], [0, 3]]
    assert sorted(map(tuple, np.round(blender[:, :2], 4))) == sorted(map(tuple, expected))
    assert np.allclose(blender[:, 2], 0, atol=1e-5)  # the floor at y = 0, the scanner 1.2 m above it
    assert nodes["office"]["extras"]["scanner_position"] == pytest.approx([0, 1.2, 0], abs=1e-6)
    wall, _ = positions(gltf, accessor, nodes["Wall.002"])  # corner 1 -> corner 2
    assert wall[:, 1].max() == pytest.approx(2.8, abs=1e-5)
    assert np.linalg.norm(wall[:, [0, 2]] - [4.5, -3], axis=1).min() < 1e-5


def test_gltf_openings_are_nodes_with_extras_at_their_place(fresh_file, tmp_path):
    model = box_model(4.0, 3.0, 2.5, floor_z=-0.45)
    model.openings = [Opening("door", 3, np.array([0.0, 2.5]), np.array([0.0, 1.6]), 0.0, 2.05),
                      Opening("window", 0, np.array([1.0, 0.0]), np.array([2.8, 0.0]), 0.9, 2.1)]
    room = built_room(fresh_file, model)
    export_room_gltf(room, tmp_path / "box.glb")
    gltf, _ = read_glb(tmp_path / "box.glb")
    nodes = nodes_by_name(gltf)
    door, window = nodes["Door.001"], nodes["Window.001"]
    assert door["extras"]["presure_label"] == "door" and window["extras"]["presure_label"] == "window"
    assert window["extras"]["width"] == pytest.approx(1.8) and window["extras"]["height"] == pytest.approx(1.2)
    assert door["extras"]["wall"] == 3 and door["extras"]["start"] == pytest.approx([0.0, 2.5])
    index = {name: k for k, name in enumerate(n["name"] for n in gltf["nodes"])}
    assert {index["Door.001"], index["Window.001"]} <= set(nodes["office"]["children"])
    # world position (y up, floor at 0): the window's foot mid-width at its sill, (1.9, 0) in plan -> (1.9, 0.9, -0)
    world = node_matrix(nodes["office"]) @ node_matrix(window) @ [0, 0, 0, 1]
    assert world[:3] == pytest.approx([1.9, 0.9, 0.0], abs=1e-6)
    assert "mesh" not in door and "mesh" not in window  # nodes, not the boxes that cut the walls


def test_gltf_points_and_reimport(fresh_file, tmp_path):
    result = Pipeline([read_scan(SAMPLES / "room1_a.txt")]).run_all()
    room = build_room(result, "room1", fresh_file)
    path = tmp_path / "room1.glb"
    export_room_gltf(room, path, with_points=True)
    gltf, accessor = read_glb(path)
    cloud, mode = positions(gltf, accessor, nodes_by_name(gltf)["room1 points"])
    clean = result.points[result.labels != NOISE] - [0, 0, result.model.floor_z]  # the floor at y = 0
    assert mode == 0 and len(cloud) == len(clean)
    assert np.allclose(np.sort(cloud[:, 1]), np.sort(clean[:, 2]), atol=1e-4)  # Blender z = glTF y
    primitive = gltf["meshes"][nodes_by_name(gltf)["room1 points"]["mesh"]]["primitives"][0]
    label = accessor(primitive["attributes"]["_LABEL"])[:, 0].round().astype(int)
    clean_labels = result.labels[result.labels != NOISE]
    for kind in range(1, 6):  # each point keeps its own label: the same heights per label
        assert np.allclose(np.sort(cloud[label == kind, 1]), np.sort(clean[clean_labels == kind, 2]), atol=1e-4)

    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    bpy.ops.import_scene.gltf(filepath=str(path))
    imported = {o.name: o for o in bpy.data.objects}
    walls = [o for o in imported.values() if o.get("presure_label") == "wall"]
    assert len(walls) == len(result.model.walls)
    floor = next(o for o in imported.values() if o.get("presure_label") == "floor")
    xy = np.array([(floor.matrix_world @ v.co)[:2] for v in floor.data.vertices])
    assert sorted(map(tuple, np.round(xy, 3))) == sorted(map(tuple, np.round(result.model.footprint, 3)))
    assert imported["room1"]["presure_room"] == "room1"


def test_gltf_of_a_room_without_labelled_points_has_no_points_node(fresh_file, tmp_path):
    room = built_room(fresh_file, box_model())
    export_room_gltf(room, tmp_path / "box.glb", with_points=True)
    gltf, _ = read_glb(tmp_path / "box.glb")
    assert "Floor" in nodes_by_name(gltf) and not any(n["name"].endswith(" points") for n in gltf["nodes"])


# --- renders -------------------------------------------------------------------------------
@pytest.mark.parametrize("view", ["cutaway", "interior"])
def test_render_is_a_coloured_png_of_the_asked_size(fresh_file, tmp_path, view):
    room = built_room(fresh_file, layered_model())
    before = sorted(o.name for o in bpy.data.objects), fresh_file.camera, fresh_file.render.engine
    path = tmp_path / f"office.{view}.png"
    render_room(room, path, view, resolution=(160, 120))
    width, height, pixels = read_png(path)
    assert (width, height) == (160, 120)
    colours = np.unique(pixels[..., :3].reshape(-1, 3), axis=0)
    assert len(colours) > 20  # surfaces, shading, legend: not one flat colour
    r, b = pixels[..., 0].astype(int), pixels[..., 2].astype(int)
    assert np.count_nonzero(r > b + 25) > 0.02 * width * height  # the floor's brown label colour shows
    assert (sorted(o.name for o in bpy.data.objects), fresh_file.camera, fresh_file.render.engine) == before
    assert sorted(tmp_path.iterdir()) == [path]


@pytest.mark.parametrize("view, shares", [("cutaway", {"floor": 0.1, "wall": 0.05, "column": 0.002}),
                                         ("interior", {"floor": 0.1, "wall": 0.15, "ceiling": 0.05})])
def test_render_surfaces_show_their_legend_colour(fresh_file, tmp_path, view, shares):
    from presure_addon.export.colours import COLOURS
    room = built_room(fresh_file, layered_model())
    path = tmp_path / f"office.{view}.png"
    render_room(room, path, view, resolution=(320, 240))
    _, _, pixels = read_png(path)
    rgb = pixels[..., :3].reshape(-1, 3).astype(float)
    for label, share in shares.items():
        # the sRGB an 8-bit PNG holds for the label's linear colour (IEC 61966-2-1, by hand)
        want = np.array([1.055 * c ** (1 / 2.4) - 0.055 for c in COLOURS[label]]) * 255
        near = np.abs(rgb - want).max(axis=1) <= 10
        assert near.mean() > share, (label, near.mean())


def test_cutaway_shows_the_openings_in_their_legend_colours(fresh_file, tmp_path):
    from presure_addon.export.colours import COLOURS
    model = layered_model()
    model.openings = [  # on the far walls of the cutaway (seen from the south-west)
        Opening("window", 1, np.array([6.0, 1.5]), np.array([6.0, 3.0]), 0.9, 2.1),
        Opening("door", 2, np.array([5.5, 4.0]), np.array([4.6, 4.0]), 0.0, 2.0)]
    room = built_room(fresh_file, model)
    before = sorted(o.name for o in bpy.data.objects)
    render_room(room, tmp_path / "c.png", "cutaway", resolution=(320, 240))
    _, _, pixels = read_png(tmp_path / "c.png")
    rgb = pixels[..., :3].reshape(-1, 3).astype(float)
    for kind in ("door", "window"):
        want = np.array([1.055 * c ** (1 / 2.4) - 0.055 for c in COLOURS[kind]]) * 255
        assert (np.abs(rgb - want).max(axis=1) <= 10).mean() > 0.005, kind
    assert sorted(o.name for o in bpy.data.objects) == before


# --- File > Export operators -----------------------------------------------------------------
def test_export_operators_write_the_edited_room(fresh_file, tmp_path):
    import ifcopenshell
    import ifcopenshell.util.element as ifc_element
    room = built_room(fresh_file, box_model(4.0, 3.0, 2.5, floor_z=0.0))
    fresh_file.presure.room = room
    corner = next(c for c in rooms.parts(room, "presure_corner") if c["presure_corner"] == 1)
    corner.location.x += 1.0  # the south wall grows from 4 m to 5 m
    assert bpy.ops.presure.export_plan(filepath=str(tmp_path / "plan.svg")) == {"FINISHED"}
    assert bpy.ops.presure.export_ifc(filepath=str(tmp_path / "room.ifc")) == {"FINISHED"}
    assert bpy.ops.presure.export_gltf(filepath=str(tmp_path / "room.glb"), with_points=False) == {"FINISHED"}
    svg = ET.parse(tmp_path / "plan.svg").getroot()
    labels = [t.text for t in svg.iter("{http://www.w3.org/2000/svg}text") if t.get("class") == "wall-length"]
    assert labels[0] == "5.00 m"
    f = ifcopenshell.open(str(tmp_path / "room.ifc"))
    space = ifc_element.get_psets(f.by_type("IfcSpace")[0])["Qto_SpaceBaseQuantities"]
    assert space["GrossFloorArea"] == pytest.approx((4 + 5) / 2 * 3, abs=1e-3)
    gltf, _ = read_glb(tmp_path / "room.glb")
    assert nodes_by_name(gltf)["Wall.001"]["extras"]["length"] == pytest.approx(5.0, abs=1e-4)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.svg", "room.glb", "room.ifc"]


def test_render_and_report_operators_write_the_named_files(fresh_file, tmp_path):
    room = built_room(fresh_file, box_model(4.0, 3.0, 2.5, floor_z=0.0))
    fresh_file.presure.room = room
    fresh_file.render.resolution_x, fresh_file.render.resolution_y = 160, 120
    assert bpy.ops.presure.export_render(filepath=str(tmp_path / "look.png"), view="interior") == {"FINISHED"}
    assert bpy.ops.presure.export_report(filepath=str(tmp_path / "room.html")) == {"FINISHED"}
    width, height, pixels = read_png(tmp_path / "look.png")
    assert width > 0 and len(np.unique(pixels[..., :3].reshape(-1, 3), axis=0)) > 20
    page = ET.fromstring((tmp_path / "room.html").read_text().split("\n", 1)[1])  # after the doctype
    cells = [td.text for td in page.iter("td")]
    assert any(c and c.startswith("length") for c in cells) and 4.0 in [float(c) for c in cells if c and c.replace(".", "").isdigit()]
    assert page.find(".//{http://www.w3.org/2000/svg}svg") is not None  # the plan is inline
    assert sorted(p.name for p in tmp_path.iterdir()) == ["look.png", "room.html"]


def test_failed_export_leaves_no_file(fresh_file, tmp_path):
    fresh_file.presure.room = built_room(fresh_file, box_model())
    (tmp_path / "taken.svg").mkdir()  # the rename onto a folder fails after the file was written
    with pytest.raises(RuntimeError):
        bpy.ops.presure.export_plan(filepath=str(tmp_path / "taken.svg"))
    assert [p.name for p in tmp_path.iterdir()] == ["taken.svg"] and not any((tmp_path / "taken.svg").iterdir())


def test_export_menu_entries(addon):
    drawn = [getattr(f, "__name__", "") for f in bpy.types.TOPBAR_MT_file_export._dyn_ui_initialize()]
    assert "export_menu" in drawn


# --- the command line ----------------------------------------------------------------------------
def test_cli_writes_every_format_for_every_sample_room(tmp_path):
    import ifcopenshell
    import ifcopenshell.util.element as ifc_element
    formats = "json,labels,glb,ifc,svg,png,interior,html"
    run = subprocess.run([sys.executable, "-m", "presure_addon", "convert", str(SAMPLES), "-o", str(tmp_path),
                          "--formats", formats], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    names = sorted(p.stem[:-2] for p in SAMPLES.glob("*_a.txt"))  # room1_a.txt -> room1
    # Only the converter speaks: a line per room and its files, a line per warning its report lists
    # (room4 and room5: their halves share parallel walls only; room3: walls seen too coarsely for openings),
    # none of Blender's console chatter.
    warned = [f"presure: warning: {n}: {w['message']}" for n in names
              for w in json.loads((tmp_path / f"{n}.report.json").read_text())["warnings"]]
    assert run.stderr.splitlines() == warned
    assert sorted({line.split(":")[2].strip() for line in warned}) == ["room3", "room4", "room5"]
    assert [line.split(":")[0] for line in run.stdout.splitlines() if not line.startswith("  ")] == names
    suffixes = [".report.json", ".labels.txt", ".glb", ".ifc", ".plan.svg", ".cutaway.png", ".interior.png",
                ".report.html"]
    expected = sorted(n + s for n in names for s in suffixes)
    assert sorted(p.name for p in tmp_path.iterdir()) == expected  # and no staged file left
    assert len(names) == 5
    for name in names:
        room = json.loads((tmp_path / f"{name}.report.json").read_text())["room"]
        gltf, _ = read_glb(tmp_path / f"{name}.glb")
        labels = [n["extras"]["presure_label"] for n in gltf["nodes"] if "presure_label" in n.get("extras", {})]
        assert labels.count("wall") == len(room["walls"]) and labels.count("floor") == 1
        f = ifcopenshell.open(str(tmp_path / f"{name}.ifc"))
        assert f.header.file_name.name == f"{name}.ifc"
        assert len(f.by_type("IfcWall")) == len(room["walls"]) and len(f.by_type("IfcColumn")) == len(room["columns"])
        q = ifc_element.get_psets(f.by_type("IfcSpace")[0])["Qto_SpaceBaseQuantities"]
        truth = json.loads((SAMPLES / f"{name}.truth.json").read_text())["model"]
        # Against the simulator's truth: the samples' models are within 0.25 % in area, 0.36 % in volume.
        assert q["NetFloorArea"] == pytest.approx(truth["floor_area"], rel=0.005)
        assert q["NetVolume"] == pytest.approx(truth["volume"], rel=0.006)
        svg = ET.parse(tmp_path / f"{name}.plan.svg").getroot()
        assert len([t for t in svg.iter("{http://www.w3.org/2000/svg}text") if t.get("class") == "wall-length"]) \
            == len(room["walls"])
        for view in ("cutaway", "interior"):
            assert png_size(tmp_path / f"{name}.{view}.png") == (640, 480)
        assert "<svg" in (tmp_path / f"{name}.report.html").read_text()
        # the openings in every format, as many of each kind as report.json holds
        kinds = [o["kind"] for o in room["openings"]]
        assert sorted(label for label in labels if label in ("door", "window")) == sorted(kinds)
        assert (len(f.by_type("IfcDoor")), len(f.by_type("IfcWindow"))) == (kinds.count("door"), kinds.count("window"))
        assert sum(len(w.HasOpenings) for w in f.by_type("IfcWall")) == len(kinds)
        symbols = [p.get("class") for p in svg.iter("{http://www.w3.org/2000/svg}path") if p.get("class") in kinds]
        assert sorted(symbols) == sorted(kinds)
        page = ET.fromstring((tmp_path / f"{name}.report.html").read_text().split("\n", 1)[1])
        rows = [tr.find("td").text for tr in page.iter("tr") if tr.find("td") is not None]
        assert sorted(r for r in rows if r in ("door", "window")) == sorted(kinds)
    assert any(json.loads((tmp_path / f"{n}.report.json").read_text())["room"]["openings"] for n in names)


def test_every_export_entry_with_its_defaults_on_a_room_built_by_the_operators(fresh_file, tmp_path, sample_scans):
    """The panel's flow: import two halves, Run All, then each File > Export entry with its default options."""
    scan_a, scan_b = sample_scans["room4"]
    assert bpy.ops.presure.import_scan(filepath=str(scan_a), second_half=str(scan_b)) == {"FINISHED"}
    assert bpy.ops.presure.run_all() == {"FINISHED"}
    fresh_file.render.resolution_x, fresh_file.render.resolution_y = 160, 120  # a quicker render
    files = {"presure.export_gltf": "room.glb", "presure.export_ifc": "room.ifc", "presure.export_plan": "plan.svg",
             "presure.export_render": "look.png", "presure.export_report": "room.html"}
    for idname, name in files.items():
        category, operator = idname.split(".")
        assert getattr(getattr(bpy.ops, category), operator)(filepath=str(tmp_path / name)) == {"FINISHED"}
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(files.values())

    # The clean points carry their labels (_LABEL, core labels): floor points on the true floor,
    # ceiling points at one of the true ceiling levels, and no noise or unlabelled point.
    truth = json.loads((SAMPLES / "room4.truth.json").read_text())["model"]
    gltf, accessor = read_glb(tmp_path / "room.glb")
    cloud = gltf["meshes"][nodes_by_name(gltf)[f"{bpy.context.scene.presure.room.name} points"]["mesh"]]
    primitive = cloud["primitives"][0]
    assert primitive.get("mode") == 0
    xyz = accessor(primitive["attributes"]["POSITION"])
    label = accessor(primitive["attributes"]["_LABEL"])[:, 0].round().astype(int)
    assert len(label) == len(xyz) > 20000 and set(label) <= {1, 2, 3, 4, 5} and {2, 3, 4} <= set(label)
    # Within the rig's range noise (median |error| 0.67 sigma, sigma 1-2 cm here); mislabelled points
    # would lie tens of centimetres off.
    height = xyz[:, 1]  # glTF +Y up
    assert np.median(np.abs(height[label == 2] - truth["floor_z"])) < 0.015
    levels = truth["floor_z"] + np.array([c["height"] for c in truth["ceilings"]])
    assert np.median(np.abs(height[label == 3][:, None] - levels).min(axis=1)) < 0.015


def test_a_room_with_no_ceiling_seen_has_walls_to_their_top_and_no_ceiling(fresh_file, tmp_path):
    from presure_addon.blender import measure, scene_model
    from presure_addon.core.model import RoomModel
    from blender_fixtures import box_model

    seen = box_model(height=2.62)  # 4 x 3 m; 2.62 m: where the scan's highest wall point was
    model = RoomModel(seen.footprint, seen.floor_z, seen.ceilings, seen.walls, ceiling_seen=False)
    room = built_room(fresh_file, model)
    labels = sorted(o["presure_label"] for o in rooms.parts(room, "presure_label"))
    assert labels == ["floor"] + ["wall"] * 4  # no ceiling surface drawn where none was seen
    depsgraph = bpy.context.evaluated_depsgraph_get()
    for wall in rooms.parts(room, "presure_wall"):
        evaluated = wall.evaluated_get(depsgraph)
        heights = {round((wall.matrix_world @ v.co).z - model.floor_z, 4) for v in evaluated.data.vertices}
        assert max(heights) == pytest.approx(2.62)
    dims = measure.dimensions(room, depsgraph)
    assert dims["volume"] is None and dims["floor_area"] == pytest.approx(12.0)
    room["volume"] = 30.0  # left from a model that had a ceiling: Dimensions takes it away
    measure.update_properties(room, depsgraph)
    assert "volume" not in room and room["floor_area"] == pytest.approx(12.0)
    back = scene_model.scene_model(room, depsgraph)  # what File > Export reads
    assert not back.ceiling_seen and back.height == pytest.approx(2.62)
    assert back.to_dict()["height"] is None and back.to_dict()["wall_top_seen"] == pytest.approx(2.62)
    path = tmp_path / "office.glb"
    export_room_gltf(room, path)
    nodes = nodes_by_name(read_glb(path)[0])
    assert not any(name.startswith("Ceiling") for name in nodes)
    assert nodes["office"]["extras"]["presure_ceiling_seen"] in (False, 0)
