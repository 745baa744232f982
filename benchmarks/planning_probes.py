"""Issue 18's probe scenes with the shipped models: flat ground, the rear against a wall, a gap in a wall.

Maps the three scenes of :func:`travlib.plan.probe_scenes` (32 headings, 0.1 m) with the shipped
traversability and turnability CNNs, plans on them and drives the flat path in simulation (the
robot's own arrival is the reference), then writes ``benchmarks/results/planning_probes.json``
with the issue's targets beside the figures::

    python benchmarks/planning_probes.py [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "planning_probes.json"

TARGETS = {"flat_path_probability": 0.9, "flat_min_move_prob": 0.995, "rear_wall_move_prob": 0.9,
           "gap_poses_in_wall": 0}


def main() -> None:
    from travlib.plan import planning_probes

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args()
    t0 = time.perf_counter()
    out = planning_probes(execute=True)
    rear = out["rear_wall"][0]
    out["targets"] = TARGETS
    flat = out["flat"]
    out["met"] = {"flat_path_probability": flat["path_probability"] >= TARGETS["flat_path_probability"],
                  "flat_min_move_prob": flat["min_move_prob"] >= TARGETS["flat_min_move_prob"],
                  # the robot there is at rest (it has just turned away): the at-rest move when the map has it
                  "rear_wall_move_prob": (rear["move_prob"] if rear.get("move_prob_rest") is None
                                          else rear["move_prob_rest"]) >= TARGETS["rear_wall_move_prob"],
                  "gap_poses_in_wall": out["gap"]["feasible poses"]["poses_in_wall"] == 0}
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(json.dumps(out["met"]), f"wrote {args.json} in {out['wall_s']} s")


if __name__ == "__main__":
    main()
