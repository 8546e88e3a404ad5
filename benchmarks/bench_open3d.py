"""Benchmark: what a user would pick instead of PreSuRe, built from Open3D, scored like ours.

    bash scripts/setup.sh .venv-open3d benchmarks/requirements-open3d.txt
    .venv-open3d/bin/python benchmarks/bench_open3d.py                  # all three tables
    .venv-open3d/bin/python benchmarks/bench_open3d.py quality          # the sample rooms
    .venv-open3d/bin/python benchmarks/bench_open3d.py quality --levelled   # each half levelled first
    .venv-open3d/bin/python benchmarks/bench_open3d.py speed 50000 200000 1000000
    .venv-open3d/bin/python benchmarks/bench_open3d.py ball-pivoting --timeout 120

Open3D is an optional benchmark dependency, never a runtime one. The inputs and the scoring are
bench_pipeline.py's (`score_room`, `big_scan`); each speed size and the ball pivoting run in a
fresh process, so peak memory is their own and a ball pivoting that does not finish is killed.

The baseline is the pipeline a competent user writes in an afternoon from Open3D's documented
API, with the parameters chosen from the scanner's figures, not fitted to the truth:

1. Each half: `remove_statistical_outlier(nb_neighbors=20, std_ratio=2.0)` (the tutorial's
   values). What it removes is noise.
2. Two halves (the second turned by hand by about 180 degrees at the same station): half B is
   turned by 180 degrees about z and point-to-plane `registration_icp` takes it onto half A
   coarse to fine, as Open3D's multi-scale ICP tutorial does: on copies voxel-downsampled to
   0.1 m within 0.25 m (a few degrees of hand-turn error at 4-5 m), then to 0.05 m within 0.05 m
   (about the range noise), normals estimated on each (radius 0.2 m, at most 30 neighbours).
   `rotation_deg` is the yaw of the result after the half turn, as in NAME.truth.json.
3. Repeated `segment_plane` (RANSAC: 0.05 m, about 3 sigma of the range noise at 4 m; 3 points;
   1000 iterations) on what is left of both halves together, until a plane holds fewer than 0.4 %
   of the points or 30 planes are found. No levelling: the scanner's z is taken as vertical. A
   plane within 10 degrees of horizontal is a floor, ceiling or table top by its height at the
   scanner (x = y = 0): the lowest is the floor, those at least 2 m above it are ceilings (table
   and cabinet tops are lower), the rest clutter; planes within 0.1 m of each other are one level
   (RANSAC splits a noisy surface into parallel slabs), whose height is its largest plane's. A
   plane within 10 degrees of vertical is a wall; any other plane, and every point in no plane, is
   clutter.
4. Footprint: each wall plane as a line in plan at the scanner's height, ordered by the bearing
   of its points' centroid around the scanner; a half scan is closed by the line x = 0 behind
   the scanner (the edge of its hemisphere). Of two neighbours within 20 degrees of parallel
   (a wall and furniture or a corridor wall in front of or behind it) the one with fewer points
   goes, and neighbouring lines are intersected into the corners. Height = highest ceiling -
   floor; each ceiling level covers the footprint; columns: none (the baseline has no notion).

Our pipeline reports everything in SCAN_A's levelled frame, where the truth is; the baseline's
model is in SCAN_A's scanner frame and is compared with the truth as it is: the error that not
levelling costs is part of what is measured. `quality --levelled` measures that part: each half
is first turned so that its largest RANSAC plane (the floor in every sample room) is horizontal
(outside the timing). A second table explains the quality one from the truth labels: how many
wall planes and footprint edges lie on something that is not a wall, how much of what the
baseline calls clutter is noise, and the ICP result against the true registration.

Ball pivoting (`create_from_point_cloud_ball_pivoting`, the usual recipe: outlier removal,
normals oriented towards the scanner, radii 3 and 6 times the mean nearest-neighbour distance)
runs on one 25k-point half, room4_a.txt, under a timeout.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_pipeline as bench  # noqa: E402  (puts the repo on sys.path too)

from presure_addon.core import geometry2d as g2  # noqa: E402
from presure_addon.core.frames import minimal_rotation, rotation_z, yaw_of  # noqa: E402
from presure_addon.core.io import read_scan  # noqa: E402
from presure_addon.core.model import CEILING, CLUTTER, FLOOR, NOISE, WALL, Ceiling, RoomModel, Wall  # noqa: E402

SOR_NEIGHBOURS, SOR_STD_RATIO = 20, 2.0
NORMAL_SEARCH = dict(radius=0.2, max_nn=30)
ICP_STAGES = ((0.10, 0.25), (0.05, 0.05))  # (voxel, max correspondence distance) in metres
ICP_ITERATIONS = 50
RANSAC_DISTANCE, RANSAC_ITERATIONS = 0.05, 1000
MIN_PLANE_SHARE = 0.004
MAX_PLANES = 30
AXIS_TOLERANCE_DEG = 10.0
SAME_LEVEL_M = 0.10
MIN_CEILING_M = 2.0
PARALLEL_DEG = 20.0
BALL_PIVOTING_SCAN = "room4_a.txt"
BALL_PIVOTING_RADII = (3.0, 6.0)  # times the mean nearest-neighbour distance


class BaselineError(RuntimeError):
    pass


@dataclass
class Plane:
    normal: np.ndarray  # unit
    offset: float  # normal . p + offset = 0
    members: np.ndarray  # indices into the input points
    centroid: np.ndarray

    @property
    def height_at_scanner(self) -> float:
        return -self.offset / self.normal[2]


@dataclass
class BaselineResult:
    model: RoomModel
    labels: np.ndarray
    rotation_deg: float | None
    translation: np.ndarray | None
    timings: dict
    walls: list[Plane]  # every near-vertical plane
    edges: list[Plane | None]  # the planes the footprint's edges lie on (None: the closing line x = 0)


def cloud(points) -> o3d.geometry.PointCloud:
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, float)))


def run_baseline(halves: list[np.ndarray]) -> BaselineResult:
    """Steps 1-4 of the module docstring on one scan or two half scans (scanner frames, metres)."""
    timings = {}
    start = time.perf_counter()
    clouds, kept = [], []
    first = 0
    for points in halves:
        clean, keep = cloud(points).remove_statistical_outlier(nb_neighbors=SOR_NEIGHBOURS, std_ratio=SOR_STD_RATIO)
        clouds.append(clean)
        kept.append(first + np.asarray(keep, int))
        first += len(points)
    timings["noise"] = time.perf_counter() - start

    rotation_deg = translation = None
    if len(clouds) == 2:
        mark = time.perf_counter()
        transform = register(*clouds)
        clouds[1].transform(transform)
        rotation_deg = float(np.degrees(yaw_of(transform[:3, :3])) % 360.0 - 180.0)  # the yaw less 180, wrapped
        translation = transform[:3, 3].copy()
        timings["registration"] = time.perf_counter() - mark

    mark = time.perf_counter()
    merged, members = clouds[0], np.concatenate(kept)
    for extra in clouds[1:]:
        merged = merged + extra
    planes = detect_planes(merged, members)
    labels = np.full(first, NOISE, np.uint8)
    labels[members] = CLUTTER
    floor_z, ceiling_heights, walls = classify(planes, labels)
    timings["surfacing"] = time.perf_counter() - mark

    mark = time.perf_counter()
    footprint, edges = footprint_from_walls(walls, closed=len(halves) == 2)
    model = RoomModel(footprint, floor_z, [Ceiling(h, footprint) for h in ceiling_heights],
                      [Wall((k, (k + 1) % len(footprint))) for k in range(len(footprint))], [],
                      partial=len(halves) == 1)
    timings["modelling"] = time.perf_counter() - mark
    timings["total"] = time.perf_counter() - start
    return BaselineResult(model, labels, rotation_deg, translation, timings, walls, edges)


def register(a: o3d.geometry.PointCloud, b: o3d.geometry.PointCloud) -> np.ndarray:
    """(4, 4) transform taking half B onto half A: the half turn, then multi-scale point-to-plane ICP."""
    reg = o3d.pipelines.registration
    transform = np.eye(4)
    transform[:3, :3] = rotation_z(np.pi)
    for voxel, distance in ICP_STAGES:
        a_down, b_down = a.voxel_down_sample(voxel), b.voxel_down_sample(voxel)
        for c in (a_down, b_down):
            c.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(**NORMAL_SEARCH))
        transform = reg.registration_icp(b_down, a_down, distance, transform,
                                         reg.TransformationEstimationPointToPlane(),
                                         reg.ICPConvergenceCriteria(max_iteration=ICP_ITERATIONS)).transformation
    return transform


def detect_planes(pcd: o3d.geometry.PointCloud, members: np.ndarray) -> list[Plane]:
    """Repeated RANSAC, each plane's inliers taken out before the next; `members` maps the
    cloud's points to input indices."""
    o3d.utility.random.seed(0)  # Open3D's RANSAC draws in parallel threads: runs come close, not identical
    min_points = MIN_PLANE_SHARE * len(members)
    planes = []
    while len(planes) < MAX_PLANES and len(members) >= min_points:
        model, inliers = pcd.segment_plane(RANSAC_DISTANCE, 3, RANSAC_ITERATIONS)
        if len(inliers) < min_points:
            break
        scale = np.linalg.norm(model[:3])
        planes.append(Plane(np.asarray(model[:3]) / scale, float(model[3]) / scale, members[inliers],
                            np.asarray(pcd.points)[inliers].mean(axis=0)))
        pcd = pcd.select_by_index(inliers, invert=True)
        members = np.delete(members, inliers)
    return planes


def classify(planes: list[Plane], labels: np.ndarray):
    """(floor z, ceiling heights above it, wall planes); writes the plane labels."""
    horizontal = [p for p in planes if abs(p.normal[2]) >= np.cos(np.radians(AXIS_TOLERANCE_DEG))]
    walls = [p for p in planes if abs(p.normal[2]) <= np.sin(np.radians(AXIS_TOLERANCE_DEG))]
    if not horizontal:
        raise BaselineError("no horizontal plane")
    levels = levels_of(horizontal)
    floor_z, floor_planes = levels[0]
    ceilings = [(z - floor_z, group) for z, group in levels[1:] if z - floor_z >= MIN_CEILING_M]
    if not ceilings:
        raise BaselineError(f"no horizontal plane {MIN_CEILING_M} m above the floor")
    for label, group in [(FLOOR, floor_planes), *((CEILING, g) for _, g in ceilings), *((WALL, [w]) for w in walls)]:
        for plane in group:
            labels[plane.members] = label
    return floor_z, [h for h, _ in ceilings], walls


def levels_of(horizontal: list[Plane]) -> list[tuple[float, list[Plane]]]:
    """Horizontal planes grouped into levels, lowest first: (height of the level's largest plane, planes)."""
    levels: list[list[Plane]] = []
    for plane in sorted(horizontal, key=lambda p: p.height_at_scanner):
        if levels and plane.height_at_scanner - levels[-1][-1].height_at_scanner < SAME_LEVEL_M:
            levels[-1].append(plane)
        else:
            levels.append([plane])
    return [(max(group, key=lambda p: len(p.members)).height_at_scanner, group) for group in levels]


@dataclass
class PlanLine:
    """A wall plane in plan at the scanner's height: normal . p = offset."""

    normal: np.ndarray
    offset: float
    bearing: float  # of its points' centroid around the scanner
    points: float  # inf for the closing line, so it is never the one dropped
    plane: Plane | None

    @classmethod
    def of(cls, plane: Plane) -> "PlanLine":
        scale = np.linalg.norm(plane.normal[:2])
        return cls(plane.normal[:2] / scale, -plane.offset / scale,
                   float(np.arctan2(plane.centroid[1], plane.centroid[0])), len(plane.members), plane)

    def intersect(self, other: "PlanLine"):
        along = lambda n: np.array([-n[1], n[0]])  # noqa: E731
        return g2.line_intersection(self.normal * self.offset, along(self.normal),
                                    other.normal * other.offset, along(other.normal))


def footprint_from_walls(walls: list[Plane], closed: bool) -> tuple[np.ndarray, list[Plane | None]]:
    """Wall lines ordered by bearing around the scanner, neighbours intersected: (footprint, the
    planes its edges lie on)."""
    lines = [PlanLine.of(w) for w in walls]
    if not closed:
        lines.append(PlanLine(np.array([1.0, 0.0]), 0.0, np.pi, np.inf, None))
    lines.sort(key=lambda line: line.bearing)
    while len(lines) >= 3:
        parallel = [k for k in range(len(lines))
                    if abs(lines[k].normal @ lines[k - 1].normal) > np.cos(np.radians(PARALLEL_DEG))]
        if not parallel:
            break
        k = parallel[0]
        del lines[k if lines[k].points < lines[k - 1].points else k - 1]
    if len(lines) < 3:
        raise BaselineError(f"{len(lines)} wall lines left to intersect")
    # corner k ends edge k - 1 and starts edge k
    corners = np.array([lines[k - 1].intersect(lines[k]) for k in range(len(lines))])
    return g2.ensure_ccw(corners), [line.plane for line in lines]


# -- Quality --------------------------------------------------------------------------------
def level_on_floor(points) -> np.ndarray:
    """The half turned so that its largest RANSAC plane (the floor in every sample room) is horizontal."""
    o3d.utility.random.seed(0)
    model, _ = cloud(points).segment_plane(RANSAC_DISTANCE, 3, RANSAC_ITERATIONS)
    up = np.asarray(model[:3]) * np.sign(model[2])
    return points @ minimal_rotation(up, np.array([0.0, 0.0, 1.0])).T


def is_wall(plane: Plane, true: np.ndarray) -> bool:
    """Most of the plane's points are wall points in the truth."""
    return np.count_nonzero(true[plane.members] == WALL) > len(plane.members) / 2


def quality_table(levelled: bool):
    rows, failed, why = [], [], []
    for k in range(1, 6):
        name = f"room{k}"
        truth = json.loads((bench.SAMPLES / f"{name}.truth.json").read_text())
        true = np.loadtxt(bench.SAMPLES / f"{name}.truth.labels", dtype=int)
        halves = [s.points for s in bench.room_scans(name)]
        if levelled:
            halves = [level_on_floor(h) for h in halves]
        try:
            res = run_baseline(halves)
        except BaselineError as err:
            failed.append(f"| {name} | failed: {err} |")
            continue
        rows.append(bench.score_room(name, res.model, res.labels, res.rotation_deg, res.timings["total"]))
        edges = [e for e in res.edges if e is not None]
        clutter = res.labels == CLUTTER
        noise_in_clutter = 100 * np.count_nonzero(clutter & (true == NOISE)) / max(np.count_nonzero(clutter), 1)
        icp = "– | –"
        if res.rotation_deg is not None:
            reg = truth["registration"]
            icp = (f"{res.rotation_deg:.2f} ({reg['rotation_deg']:.2f}) | {res.translation[0]:.2f}, "
                   f"{res.translation[1]:.2f} ({reg['translation'][0]:.2f}, {reg['translation'][1]:.2f})")
        why.append(f"| {name} | {len(res.walls)} | {sum(not is_wall(w, true) for w in res.walls)} | "
                   f"{len(res.edges)} | {sum(not is_wall(e, true) for e in edges)} | "
                   f"{noise_in_clutter:.0f} | {icp} |")
    bench.print_quality(rows)
    for line in failed:
        print(line)
    print()
    print("| room | wall planes | not walls in the truth | footprint edges | on non-walls | clutter points "
          "that are noise % | ICP rotation_deg (true) | ICP translation x, y m (true) |")
    print("|---|---|---|---|---|---|---|---|")
    for line in why:
        print(line)


# -- Speed ----------------------------------------------------------------------------------
def speed_one(points: int) -> dict:
    halves = [np.load(p) for p in bench.big_scan(points)]
    res = run_baseline(halves)
    timings = dict(res.timings, total_s=res.timings["total"])
    return {"points": sum(len(h) for h in halves), "peak_mb": bench.peak_mb(), **timings}


def speed_table(sizes):
    bench.speed_table(sizes, __file__, ("outlier removal", "ICP", "RANSAC planes", "footprint"))

# -- Ball pivoting --------------------------------------------------------------------------
def ball_pivoting_one():
    """Prints one JSON line before meshing (so a parent that kills it still knows the input), one after."""
    scan = read_scan(bench.SAMPLES / BALL_PIVOTING_SCAN)
    pcd, _ = cloud(scan.points).remove_statistical_outlier(nb_neighbors=SOR_NEIGHBOURS, std_ratio=SOR_STD_RATIO)
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(**NORMAL_SEARCH))
    pcd.orient_normals_towards_camera_location(np.zeros(3))
    spacing = float(np.mean(pcd.compute_nearest_neighbor_distance()))
    radii = [f * spacing for f in BALL_PIVOTING_RADII]
    print(json.dumps({"points": len(scan.points), "radii": radii}), flush=True)
    start = time.perf_counter()
    mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(pcd, o3d.utility.DoubleVector(radii))
    print(json.dumps({"seconds": time.perf_counter() - start, "triangles": len(mesh.triangles),
                      "peak_mb": bench.peak_mb()}))


def ball_pivoting_table(timeout: float):
    print("| scan | points | radii m | ball pivoting s | triangles | peak MB |")
    print("|---|---|---|---|---|---|")
    try:
        out = subprocess.run([sys.executable, __file__, "_ball_pivoting"], capture_output=True, text=True,
                             timeout=timeout)
    except subprocess.TimeoutExpired as killed:  # run() has killed the child; what it printed is bytes
        lines = (killed.stdout or b"").decode().splitlines()
        if not lines:
            print(f"| {BALL_PIVOTING_SCAN} | | | did not finish in {timeout:g} s (nor its preparation) | | |")
            return
        r = json.loads(lines[0])
        print(f"| {BALL_PIVOTING_SCAN} | {r['points']:,} | {', '.join(f'{x:.3f}' for x in r['radii'])} | "
              f"did not finish in {timeout:g} s | | |")
        return
    if out.returncode:
        print(f"| {BALL_PIVOTING_SCAN} | failed: {out.stderr.strip().splitlines()[-1]} |")
        return
    first, result = (json.loads(line) for line in out.stdout.splitlines())
    print(f"| {BALL_PIVOTING_SCAN} | {first['points']:,} | {', '.join(f'{x:.3f}' for x in first['radii'])} | "
          f"{result['seconds']:.2f} | {result['triangles']:,} | {result['peak_mb']:.0f} |")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", nargs="?", choices=["quality", "speed", "ball-pivoting", "_speed_one",
                                                        "_ball_pivoting"])
    parser.add_argument("sizes", nargs="*", type=int, help="speed: scan sizes in points")
    parser.add_argument("--timeout", type=float, default=120.0, help="ball pivoting: seconds before it is killed")
    parser.add_argument("--levelled", action="store_true",
                        help="quality: level each half on its largest plane first, to measure what not levelling costs")
    args = parser.parse_args(argv)
    if args.command == "_speed_one":
        print(json.dumps(speed_one(args.sizes[0])))
    elif args.command == "_ball_pivoting":
        ball_pivoting_one()
    elif args.command == "quality":
        quality_table(args.levelled)
    elif args.command == "speed":
        speed_table(args.sizes or [50_000, 200_000, 1_000_000])
    elif args.command == "ball-pivoting":
        ball_pivoting_table(args.timeout)
    else:
        quality_table(args.levelled)
        print()
        speed_table([50_000, 200_000, 1_000_000])
        print()
        ball_pivoting_table(args.timeout)


if __name__ == "__main__":
    main()
