"""Benchmark: doors and windows found against the simulator's truth, at the beam spacing the rig gives.

    .venv/bin/python benchmarks/bench_openings.py [--beam-step DEG] [SEED ...]

Rooms: the opening test rooms (core/simulate/openings.py) and the sample rooms
with openings, each simulated with every seed given (default 3 4 5), on the
thesis rig (1-degree beams, 141 servo steps over a half turn) or a finer one
(--beam-step: both steps scaled alike). A scanner places an edge no closer
than its beams sample the wall, so every true edge gets its *spacing*: the
distance between neighbouring beams on the wall there, from the rig's nominal
steps and the true geometry (servo steps along the wall, beam steps up it). An
opening is *resolvable* when its ends' spacing is at most 30 cm, the smallest
opening side; beyond that the detector looks for none.

Per room: openings found / resolvable + spurious (+ unresolvable ones found
all the same), kinds wrong, the median and worst error of the seen ends (cm),
the share of the seen edges (ends, sill, head) within 3 cm (the issue's target) and within max(3 cm,
their spacing),
the worst error of a seen edge in spacings, edges reported unseen, and the
detector's time.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from presure_addon.core.io import Scan  # noqa: E402
from presure_addon.core.pipeline import Pipeline  # noqa: E402
from presure_addon.core.simulate.openings import OPENING_ROOMS, edge_spacing  # noqa: E402
from presure_addon.core.simulate.rooms import get_room  # noqa: E402
from presure_addon.core.simulate.samples import simulate  # noqa: E402
from presure_addon.core.simulate.scanner import RigParams  # noqa: E402

ROOMS = ("glass_office", "partial_lab", "room1", "room2", "room3", "room4", "room5")
THESIS = RigParams()
TARGET_CM = 3.0
RESOLVABLE_M = 0.3


def rig_for(beam_step_deg: float) -> RigParams:
    pan_step = 180.0 / (THESIS.pan_steps - 1) * beam_step_deg / THESIS.beam_step_deg
    return RigParams(pan_steps=int(round(180.0 / pan_step)) + 1, beam_step_deg=beam_step_deg)


def score(name, seed, rig):
    room = OPENING_ROOMS[name]() if name in OPENING_ROOMS else get_room(name)
    sim = simulate(room, seed=seed, rig=rig)
    scans = [Scan(h.points, f"{name}_{'ab'[k]}", "m", ["x", "y", "z"], {}) for k, h in enumerate(sim.halves)]
    result = Pipeline(scans).run_all()
    truth, found = sim.truth.openings, result.model.openings
    row = {"found": 0, "resolvable": 0, "beyond": 0, "kind_wrong": 0, "ends": [], "ratios": [], "within": [], "within_target": [],
           "unseen": 0, "seconds": result.report["timings_s"]["openings"]}
    used = set()
    for t in truth:
        spacing = edge_spacing(sim.truth, t, rig)
        resolvable = max(spacing["start"], spacing["end"]) <= RESOLVABLE_M
        row["resolvable"] += resolvable
        # by place, not by wall index: the found footprint may start its walls at another corner
        candidates = [k for k in range(len(found)) if k not in used]
        if not candidates:
            continue
        k = min(candidates, key=lambda k: np.linalg.norm(found[k].start - t.start) + np.linalg.norm(found[k].end - t.end))
        f = found[k]
        if np.linalg.norm(f.start - t.start) + np.linalg.norm(f.end - t.end) > 1.0:
            continue  # not this opening
        used.add(k)
        row["found" if resolvable else "beyond"] += 1
        row["kind_wrong"] += f.kind != t.kind
        errors = {"start": np.linalg.norm(f.start - t.start), "end": np.linalg.norm(f.end - t.end),
                  "sill": abs(f.sill - t.sill), "head": abs(f.head - t.head)}
        for edge, error in errors.items():
            if edge == "sill" and t.kind == "door":
                continue
            if edge in f.unseen:
                row["unseen"] += 1
                continue
            if edge in ("start", "end"):
                row["ends"].append(error * 100)
            row["ratios"].append(error / spacing[edge])
            row["within"].append(error * 100 <= max(TARGET_CM, spacing[edge] * 100))
            row["within_target"].append(error * 100 <= TARGET_CM)
    row["spurious"] = len(found) - len(used)
    return row


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--beam-step", type=float, default=THESIS.beam_step_deg)
    parser.add_argument("seeds", nargs="*", type=int, default=[3, 4, 5])
    parser.add_argument("--rooms", nargs="*", default=ROOMS)
    args = parser.parse_args(argv)
    rig = rig_for(args.beam_step)
    print(f"beams {args.beam_step:g} deg apart, {rig.pan_steps} servo steps a half turn; seeds "
          f"{' '.join(map(str, args.seeds))}")
    print("| room | found/resolvable+spurious (+beyond) | kinds wrong | ends median cm | ends worst cm |"
          " edges within 3 cm | edges within max(3 cm, spacing) | worst error in spacings | unseen edges | seconds |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.rooms:
        rows = [score(name, seed, rig) for seed in args.seeds]
        total = {key: sum(r[key] for r in rows) for key in ("found", "resolvable", "spurious", "beyond", "kind_wrong",
                                                              "unseen")}
        ends = np.concatenate([r["ends"] for r in rows])
        ratios = np.concatenate([r["ratios"] for r in rows])
        within = np.concatenate([r["within"] for r in rows])
        within_target = np.concatenate([r["within_target"] for r in rows])
        print(f"| {name} | {total['found']}/{total['resolvable']}+{total['spurious']} (+{total['beyond']}) | "
              f"{total['kind_wrong']} | {np.median(ends):.1f} | {ends.max():.1f} | {100 * within_target.mean():.0f} % | "
              f"{100 * within.mean():.0f} % | "
              f"{ratios.max():.2f} | {total['unseen']} | {max(r['seconds'] for r in rows):.2f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
