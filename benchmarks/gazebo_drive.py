"""The authors' Gazebo drive and mass on travlib's robot: does it close the gap on holes?

The authors' Gazebo P3-AT (``pioneer3at.urdf.xacro`` of romarcg/traversability_estimation) drives
its wheels through a skid-steer plugin with a 200 N m limit (a velocity servo: traction, not
torque, limits it) and weighs about 28 kg (a 21 kg chassis, 1.7 kg wheels); travlib's weighs 12 kg
and limits each wheel to 2.0 N m, the largest at which the paper's 6 cm bar stops it head-on.
This runs four robots, today's and the three mixes of the authors' drive and mass, through

* the 6 cm bar of the Bars map, head-on and with one wheel side on it (5 start poses of each of
  its cases, as ``benchmarks/gazebo_grounding.py``), and
* replays of the published runs of holes1, bars1, steps1 and bumps1 (run agreement, and the
  non-traversable fraction recorded / simulated),

and writes ``benchmarks/results/gazebo_drive.json``. About 8 minutes on 2 cores.

    python benchmarks/gazebo_drive.py [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "gazebo_drive.json"
TERRAINS = ("holes1", "bars1", "steps1", "bumps1")


def robots():
    from travlib.sim import get_robot

    base = get_robot("p3at")
    heavy = {"mass_kg": 28.2, "wheel_mass_kg": 1.7}
    return {
        "travlib (2.0 N m, 12 kg)": base,
        "authors' drive and mass (200 N m, 28 kg)": dataclasses.replace(
            base, name="p3at-gazebo-drive-mass", max_wheel_torque_nm=200.0, **heavy),
        "authors' drive (200 N m, 12 kg)": dataclasses.replace(
            base, name="p3at-gazebo-drive", max_wheel_torque_nm=200.0),
        "authors' mass (2.0 N m, 28 kg)": dataclasses.replace(base, name="p3at-gazebo-mass", **heavy),
    }


def bar_6cm(robot, offsets=(-0.2, -0.1, 0.0, 0.1, 0.2)) -> dict:
    """Crossings of the 6 cm bar, head-on and with one wheel side on it."""
    from travlib.classify import bars_cases
    from travlib.sim import RunConfig, StartPose, simulate_run
    from travlib.sources import read_heightmap

    hm = read_heightmap("bars")
    out: dict = {}
    for _, c in bars_cases(hm).iterrows():
        if abs(c["height_m"] - 0.06) > 0.005:
            continue
        for dx in offsets:
            x = c["x_m"] + (dx if c["case"] == "head-on" else 0.2 * dx)
            start = StartPose(x, c["y0_m"], c["yaw_rad"] + 0.05 * dx)
            p = simulate_run(hm, start, RunConfig(robot=robot)).poses
            crossed = bool(np.any(c["sign"] * (p["y_m"].to_numpy() - c["far_m"]) > 0.25))
            out.setdefault(c["case"], []).append(crossed)
    return {k: {"trials": len(v), "crossed": int(sum(v))} for k, v in out.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    from travlib.recorded import cached_replay, paper_dataset

    t0 = time.perf_counter()
    data = [paper_dataset(t) for t in TERRAINS]
    out: dict = {"terrains": list(TERRAINS), "robots": {}}
    for label, robot in robots().items():
        rep, _ = cached_replay(data, robot=robot, recording=False, patches=False, workers=args.workers)
        out["robots"][label] = {
            "bar_6cm": bar_6cm(robot),
            "replay": {t.removeprefix("gazebo_"): {"run_agreement": v["run_agreement"],
                                                    "non_traversable_fraction": v["non_traversable_fraction"]}
                       for t, v in rep["per_terrain"].items()},
            "robot": {k: getattr(robot, k) for k in ("mass_kg", "wheel_mass_kg", "max_wheel_torque_nm")},
        }
        print(f"{label}: {time.perf_counter() - t0:.0f} s", flush=True)
    out["wall_seconds"] = round(time.perf_counter() - t0, 1)
    RESULTS.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
