"""Benchmark: quality on the sample rooms and speed/memory against scan size.

    .venv/bin/python benchmarks/bench_pipeline.py            # both tables
    .venv/bin/python benchmarks/bench_pipeline.py quality    # the quality table only
    .venv/bin/python benchmarks/bench_pipeline.py speed 50000 200000 1000000 5000000
    .venv/bin/python benchmarks/bench_pipeline.py real [TRIALS]   # the PCL scans as they are and perturbed
    .venv/bin/python benchmarks/bench_pipeline.py classes [NAME ...]  # the simulated room classes
    .venv/bin/python benchmarks/bench_pipeline.py confidence  # confidence and warnings, samples and classes
    .venv/bin/python benchmarks/bench_pipeline.py stations    # rooms from several registered stations

Large scans are simulated once (a denser rig over Room 5, both halves) and
cached in benchmarks/.cache/. Each size runs in a fresh process so its peak
memory is its own. The speed table gives issue 13's targets and, where the
Open3D environment .venv-open3d exists (docs/benchmarks.md), the Open3D
baseline on the same points, each size run just after ours.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from presure_addon.core import geometry2d as g2  # noqa: E402
from presure_addon.core.assessment import assess  # noqa: E402
from presure_addon.core.errors import PresureError  # noqa: E402
from presure_addon.core.io import Scan, read_scan  # noqa: E402
from presure_addon.core.model import RoomModel  # noqa: E402
from presure_addon.core.pipeline import Pipeline, PipelineParams  # noqa: E402

CACHE = REPO / "benchmarks" / ".cache"
SAMPLES = REPO / "sample_scans"


def f1(pred, true):
    tp = np.count_nonzero(pred & true)
    return 2 * tp / max(np.count_nonzero(pred) + np.count_nonzero(true), 1)


def score_room(name, model: RoomModel, labels, rotation_deg, seconds, translation=None, registration=None) -> dict:
    """One quality row of a sample room (its truth read from sample_scans/)."""
    truth = json.loads((SAMPLES / f"{name}.truth.json").read_text())
    true = np.loadtxt(SAMPLES / f"{name}.truth.labels", dtype=int)
    return score_model(name, truth["model"], truth["asbuilt"], truth["registration"], true, model, labels,
                       rotation_deg, seconds, translation, registration)


def score_model(name, tm: dict, asb: dict, true_registration, true, model: RoomModel, labels, rotation_deg,
                seconds, translation=None, registration=None) -> dict:
    """One quality row: `model` in SCAN_A's levelled frame (where the truth `tm`, a RoomModel dict,
    is), `labels` per input point (SCAN_A then SCAN_B) against the `true` ones, `rotation_deg` and
    `translation` the registration's turn after the half turn and shift (None for one scan),
    `seconds` the time the conversion took, `registration` the report's registration figures (for
    the directions its shift is fixed in)."""
    fp_true = np.array(tm["footprint"])
    corners = [np.linalg.norm(fp_true - c, axis=1).min() for c in model.footprint]
    ceil_err = max(min(abs(c.height - t["height"]) for c in model.ceilings) for t in tm["ceilings"])
    structure_t, structure_p = np.isin(true, (2, 3, 4, 5)), np.isin(labels, (2, 3, 4, 5))
    cols_found = sum(any(g2.polygon_iou(c.polygon, np.array(t)) > 0.3 for c in model.columns)
                     for t in tm["columns"])
    shift_err = fixed_err = float("nan")
    if true_registration and translation is not None:
        error = np.asarray(translation[:2]) - true_registration["translation"]
        shift_err = 100 * float(np.linalg.norm(error))
        free = registration.get("free_bearing_deg") if registration else None
        # The error in the directions the shared walls fix: all of it, or across the free one.
        fixed_err = shift_err if free is None else 100 * abs(float(error @ [-np.sin(np.radians(free)),
                                                                            np.cos(np.radians(free))]))
    return {
        "room": name,
        "iou": g2.polygon_iou(model.footprint, fp_true),
        "corner_cm": 100 * float(np.median(corners)),
        "height_cm": 100 * abs(model.height - tm["height"]),
        "ceiling_cm": 100 * ceil_err,
        "columns": f"{cols_found}/{len(tm['columns'])}+{len(model.columns) - cols_found}",
        "accuracy": assess(model, 0.0, 0.0, (asb["length"], asb["width"], asb["height"])).accuracy_percent,
        "noise_recall": np.count_nonzero((labels == 0) & (true == 0)) / max(np.count_nonzero(true == 0), 1),
        "structure_lost": np.count_nonzero((labels == 0) & structure_t) / structure_t.sum(),
        "f1_structure": f1(structure_p, structure_t),
        "f1_clutter": f1(labels == 1, true == 1),
        "rotation_err_deg": (abs(rotation_deg - true_registration["rotation_deg"])
                             if true_registration and rotation_deg is not None else float("nan")),
        "shift_err_cm": shift_err,
        "fixed_directions": registration["fixed_directions"] if registration else float("nan"),
        "shift_fixed_err_cm": fixed_err,
        "seconds": seconds,
    }


def room_scans(name) -> list[Scan]:
    """The sample room's half scans, SCAN_A first."""
    truth = json.loads((SAMPLES / f"{name}.truth.json").read_text())
    return [read_scan(SAMPLES / s) for s in truth["scans"]]


def quality_row(name, params=PipelineParams()):
    asb = json.loads((SAMPLES / f"{name}.truth.json").read_text())["asbuilt"]
    params = PipelineParams(params.noise_method, params.clutter_method, params.radius,
                            (asb["length"], asb["width"], asb["height"]))
    res = Pipeline(room_scans(name), params).run_all()
    reg = res.report.get("registration")
    return score_room(name, res.model, res.labels, reg["rotation_deg"] if reg else None,
                      res.report["timings_s"]["total"], reg["translation_m"] if reg else None, reg)


def class_rows(names=None):
    """Quality rows of the simulated room classes (presure_addon/core/simulate/room_classes.py), one
    per class and seed; a room the pipeline refuses is a row saying why."""
    from presure_addon.core.simulate.room_classes import ROOM_CLASSES
    from presure_addon.core.simulate.samples import asbuilt, simulate

    for room_class in (ROOM_CLASSES[n] for n in names) if names else ROOM_CLASSES.values():
        for seed in room_class.seeds:
            sim = simulate(room_class.build(), seed=seed, rig=room_class.rig)
            scans = [Scan(h.points, f"{sim.room.name}_{'ab'[k]}", "m", ["x", "y", "z"], {})
                     for k, h in enumerate(sim.halves)]
            name = f"{room_class.name} (seed {seed})"
            try:
                res = Pipeline(scans).run_all()
            except PresureError as err:
                yield {"room": name, "failed": str(err)}
                continue
            reg = res.report.get("registration")
            yield score_model(name, sim.truth.to_dict(), asbuilt(sim.truth), sim.registration, sim.labels,
                              res.model, res.labels, reg["rotation_deg"] if reg else None,
                              res.report["timings_s"]["total"], reg["translation_m"] if reg else None, reg)


QUALITY_COLUMNS = [("room", "{}"), ("iou", "{:.4f}"), ("corner_cm", "{:.2f}"), ("height_cm", "{:.2f}"),
                   ("ceiling_cm", "{:.2f}"), ("columns", "{}"), ("accuracy", "{:.3f}"), ("noise_recall", "{:.3f}"),
                   ("structure_lost", "{:.4f}"), ("f1_structure", "{:.4f}"), ("f1_clutter", "{:.3f}"),
                   ("rotation_err_deg", "{:.3f}"), ("shift_err_cm", "{:.2f}"), ("fixed_directions", "{}"),
                   ("shift_fixed_err_cm", "{:.2f}"), ("seconds", "{:.2f}")]


def print_quality(rows):
    print("| " + " | ".join(c for c, _ in QUALITY_COLUMNS) + " |")
    print("|" + "---|" * len(QUALITY_COLUMNS))
    for r in rows:
        if "failed" in r:
            print(f"| {r['room']} | failed: {r['failed']} |")
            continue
        print("| " + " | ".join(fmt.format(r[c]) for c, fmt in QUALITY_COLUMNS) + " |", flush=True)


def quality_table():
    print_quality([quality_row(f"room{k}") for k in range(1, 6)])


def big_scan(points: int) -> list[Path]:
    """Room 5 scanned by a rig dense enough to give about `points` points over both halves."""
    CACHE.mkdir(parents=True, exist_ok=True)
    paths = [CACHE / f"room5_{points}_{h}.npy" for h in "ab"]
    if all(p.exists() for p in paths):
        return paths
    from presure_addon.core.simulate.samples import simulate
    from presure_addon.core.simulate.scanner import RigParams

    scale = np.sqrt(points / 50_000)
    rig = RigParams(pan_steps=int(141 * scale), beam_step_deg=1.0 / scale)
    sim = simulate("room5", seed=3, rig=rig)
    for p, half in zip(paths, sim.halves):
        np.save(p, half.points.astype(np.float64))
    return paths


def peak_mb() -> float:
    """This process's own peak resident memory. Not getrusage's ru_maxrss: Linux carries the
    parent's peak over into a child it spawns, so every child would report at least the parent's."""
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmHWM:")) / 1024


def speed_one(points: int) -> dict:
    scans = [Scan(np.load(p), str(p), "m", ["x", "y", "z"], {}) for p in big_scan(points)]
    start = time.perf_counter()
    res = Pipeline(scans).run_all()
    total = time.perf_counter() - start
    t = res.report["timings_s"]
    return {"points": sum(len(s.points) for s in scans), "total_s": total, "peak_mb": peak_mb(),
            **{k: t.get(k, 0.0) for k in STAGES}}


STAGES = ("noise", "registration", "surfacing", "modelling", "openings")


# Issue 13's targets per nominal size: (seconds, peak MB); also at least 3 times as fast as Open3D.
TARGETS = {50_000: (0.25, None), 1_000_000: (2.0, 1000), 10_000_000: (20.0, 4000)}
OPEN3D_PYTHON = REPO / ".venv-open3d" / "bin" / "python"


def _measure(python, script, n):
    """The row `script _speed_one n` prints, run by `python` in a fresh process; or the error's last line."""
    out = subprocess.run([str(python), str(script), "_speed_one", str(n)], capture_output=True, text=True)
    if out.returncode:
        return out.stderr.strip().splitlines()[-1]
    return json.loads(out.stdout)


def speed_table(sizes, script=__file__,
                stage_names=("noise+levelling", "registration", "surfacing", "modelling", "openings"),
                against_open3d=False):
    """One row per size, each measured by `script _speed_one N` in a fresh process; the child
    prints {"points", "total_s", "peak_mb", and a time per entry of STAGES} (the first as many as
    `stage_names` names). `against_open3d`: beside each row, the target and the Open3D baseline
    (benchmarks/bench_open3d.py in .venv-open3d, when that exists) on the same points, run just after."""
    open3d = against_open3d and OPEN3D_PYTHON.exists()
    extra = " | target s, MB" + (" | Open3D s | Open3D peak MB | Open3D / ours" if open3d else "") if against_open3d else ""
    print("| points | total s | " + " | ".join(f"{name} s" for name in stage_names) + " | peak MB" + extra + " |")
    print("|---|---|" + "---|" * len(stage_names) + "---|" + "---|" * (extra.count("|")))
    for n in sizes:
        big_scan(n)  # simulate outside the timed child
        r = _measure(sys.executable, script, n)
        if isinstance(r, str):
            print(f"| {n} | failed: {r} |")
            continue
        stages = " | ".join(f"{r[k]:.2f}" for k in STAGES[:len(stage_names)])
        row = f"| {r['points']:,} | {r['total_s']:.2f} | " + stages + f" | {r['peak_mb']:.0f}"
        if against_open3d:
            seconds, mb = TARGETS.get(n, (None, None))
            row += " | " + (f"<= {seconds:g}" if seconds else "") + (f", <= {mb}" if mb else "")
        if open3d:
            o = _measure(OPEN3D_PYTHON, REPO / "benchmarks" / "bench_open3d.py", n)
            row += (f" | failed: {o} | | " if isinstance(o, str)
                    else f" | {o['total_s']:.2f} | {o['peak_mb']:.0f} | {o['total_s'] / r['total_s']:.2f}")
        print(row + " |", flush=True)


REAL = REPO.parent / "shared" / "data" / "real" / "pcl-room-scans"


def _turned(points, degrees):
    """The points turned about the scanner's vertical axis (the file's z)."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return points @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T


def _without_sector(points, start_deg, width_deg=15.0):
    """Every point whose bearing from the scanner lies in a `width_deg` sector: a person standing there."""
    bearing = np.degrees(np.arctan2(points[:, 1], points[:, 0]))
    return np.mod(bearing - start_deg, 360.0) >= width_deg


def perturbations(points, dropout_trials):
    """(name, points) of one scan: as it is, turned about the vertical, with points dropped at
    random, at half density, and with a 15-degree sector occluded."""
    yield "none", points
    for degrees in (37.0, -113.0):
        yield f"turned {degrees:+.0f} deg", _turned(points, degrees)
    for seed in range(1, dropout_trials + 1):
        yield f"1 % dropped (seed {seed})", points[np.random.default_rng(seed).random(len(points)) > 0.01]
    yield "5 % dropped (seed 1)", points[np.random.default_rng(1).random(len(points)) > 0.05]
    yield "every other point", points[::2]
    for start in (0.0, 100.0, 200.0):
        yield f"15 deg sector at {start:.0f} deg occluded", points[_without_sector(points, start)]


def real_table(trials=3):
    """The PCL scans as they are and perturbed (see `perturbations`; `trials` random 1 % dropouts
    each); then per scan how many trials stay within 3 cm of its unperturbed length and width."""
    print("| scan | perturbation | length m | width m | height m | corners |")
    print("|---|---|---|---|---|---|")
    summary = []
    for name in ("room_scan1", "room_scan2"):
        scan = read_scan(REAL / f"{name}.pcd")
        reference, close, count = None, 0, 0
        for label, points in perturbations(scan.points, trials):
            pipeline = Pipeline([Scan(points, scan.path, scan.unit, scan.columns, {})])
            try:
                model = pipeline.run_all().model
            except PresureError as err:
                print(f"| {name} | {label} | failed: {err} |")
                count += 1
                continue
            length, width = model.length_width
            if reference is None:
                reference = (length, width)
            else:
                count += 1
                close += max(abs(length - reference[0]), abs(width - reference[1])) <= 0.03
            print(f"| {name} | {label} | {length:.3f} | {width:.3f} | {model.height:.3f} | {len(model.footprint)} |",
                  flush=True)
        summary.append(f"{name}: {close} of {count} perturbed trials within 3 cm of the unperturbed length and width")
    print()
    print("\n".join(summary))


def confidence_table():
    """Each sample room's and room class's confidence, its walls' and its warnings' codes."""
    from presure_addon.core.simulate.room_classes import ROOM_CLASSES
    from presure_addon.core.simulate.samples import simulate

    rooms = [(name, lambda name=name: room_scans(name)) for name in ("room1", "room2", "room3", "room4", "room5")]
    for room_class in ROOM_CLASSES.values():
        def scans(room_class=room_class):
            sim = simulate(room_class.build(), seed=room_class.seeds[0], rig=room_class.rig)
            return [Scan(h.points, f"{sim.room.name}_{'ab'[k]}", "m", ["x", "y", "z"], {})
                    for k, h in enumerate(sim.halves)]
        rooms.append((f"{room_class.name} (seed {room_class.seeds[0]})", scans))
    print("| room | confidence | walls | ceiling cover | floor beyond | warnings |")
    print("|---|---|---|---|---|---|")
    for name, scans in rooms:
        try:
            pipe = Pipeline(scans())
            pipe.run_all()
        except PresureError as err:
            print(f"| {name} | refused: {err} | | | | |")
            continue
        c = pipe.confidence
        walls = " ".join(f"{w.confidence:.2f}" for w in c.walls)
        codes = ", ".join(w["code"] for w in pipe.warnings) or "–"
        print(f"| {name} | {c.room:.3f} | {walls} | {c.ceiling_cover:.2f} | {c.floor_beyond:.2f} | {codes} |")


def station_rows():
    """Quality rows of rooms scanned from several stations and registered in one frame (one Scan, as
    a multi-station E57 reads): Room 5 from three stations and the L office from two, each in the
    simulator's order and with the last station listed first; the truth moved into the model's frame
    (levelled, centred on the station the report names)."""
    from presure_addon.core.model import RoomModel
    from presure_addon.core.simulate.room_classes import ROOM_CLASSES
    from presure_addon.core.simulate.rooms import get_room
    from presure_addon.core.simulate.samples import asbuilt
    from presure_addon.core.simulate.stations import L_OFFICE_STATIONS, ROOM5_STATIONS, scan_from_stations

    l_office = ROOM_CLASSES["l_office"]
    for name, room, stations, rig in (("room5", get_room("room5"), ROOM5_STATIONS, None),
                                      ("l_office", l_office.build(), L_OFFICE_STATIONS, l_office.rig)):
        halves = scan_from_stations(room, stations, **({"rig": rig} if rig else {}))
        last_first = [k for s in reversed(range(len(stations))) for k in (2 * s, 2 * s + 1)]
        for how, order in (("", range(len(halves))), (", last first", last_first)):
            chosen = [halves[k] for k in order]
            label = f"{name}, {len(stations)} stations{how}"
            scan = Scan(np.vstack([h.points @ h.rotation.T + h.origin for h in chosen]), label, "m",
                        ["x", "y", "z"], {}, stations=np.array([h.origin for h in chosen]),
                        station_index=np.repeat(np.arange(len(chosen)), [len(h.points) for h in chosen]).astype(np.uint16))
            res = Pipeline([scan]).run_all()
            world = room.truth_model()
            centre = chosen[res.report["registration"]["centred_on"]].origin
            truth = RoomModel(world.footprint - centre[:2], -centre[2], [type(c)(c.height, c.polygon - centre[:2])
                                                                          for c in world.ceilings],
                              world.walls, [type(c)(c.polygon - centre[:2]) for c in world.columns])
            yield score_model(label, truth.to_dict(), asbuilt(truth), None, np.concatenate([h.labels for h in chosen]),
                              res.model, res.labels, None, res.report["timings_s"]["total"])


if __name__ == "__main__":
    args = sys.argv[1:]
    if args and args[0] == "_speed_one":
        print(json.dumps(speed_one(int(args[1]))))
    elif args and args[0] == "quality":
        quality_table()
    elif args and args[0] == "classes":
        print_quality(class_rows(args[1:]))
    elif args and args[0] == "confidence":
        confidence_table()
    elif args and args[0] == "stations":
        print_quality(station_rows())
    elif args and args[0] == "real":
        real_table(*(int(a) for a in args[1:2]))
    elif args and args[0] == "speed":
        speed_table([int(a) for a in args[1:]] or [50_000, 200_000, 1_000_000, 5_000_000], against_open3d=True)
    else:
        quality_table()
        print()
        speed_table([50_000, 200_000, 1_000_000, 5_000_000])
