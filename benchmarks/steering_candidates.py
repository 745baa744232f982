"""Which tyre-ground contact would let the simulated robot steer, without losing what the grounding fitted?

``benchmarks/steering.py`` found the P3-AT nearly straight under small tyre-speed differences in a
quarter of its poses (a dead band) and, with the 3 mm ground texture, failing to pivot or to turn
in place in some; a turn that fails on flat ground for a reason the heightmap cannot show is noise
in the turnability label (``benchmarks/turn_repeat.py``: two draws of the texture agree on 83 % of
the turns). Changing the contact changes every dataset and model, so this benchmark measures the
candidates first, each against the three things that depend on it:

* ``steering``: on a flat 8 m x 8 m heightmap with the production ground texture, from ``--poses``
  seeded poses, the yaw rate under tyre speeds ``(a v, v)`` over the no-slip rate (median, and the
  poses below a quarter of it), as ``benchmarks/steering.py`` measures it;
* ``gazebo``: the replay of the paper's published Gazebo runs (chapter 4; 259 straight and 106 turn
  runs of ``travlib/data/gazebo``): how often the replayed run's outcome and labels agree with the
  recorded ones, pooled and per terrain (the grounding fitted the production robot to these);
* ``hole``: the hole a wheel line drives over (:func:`travlib.sim.behaviour.hole_balance`): the largest
  roll [deg], which the ground texture exists for (Gazebo's robot tips in);
* ``probes``: the size probes of issue 19 (a 10 cm step, a 60 cm passage) crossed steered by the plan
  checks' follower from the starts of ``benchmarks/steering.py`` (0, 0.15, 0.3 m off the axis, heading 0
  or 15 degrees), by the P3-AT with the candidate's tyres and physics and by the Husky with its own
  tyres and the candidate's physics: how many of the 6 starts arrive.

Candidates change the robot's tyre parameters (``wheel_lateral_friction_ratio``, a compliant contact
``wheel_contact_stiffness_npm`` / ``wheel_contact_damping_nspm``) or the physics' texture. Writes
``benchmarks/results/steering_candidates.json``; about 70 s of 2 cores per candidate, 20 s once its
replays are cached (the 10 candidates: 196 s with the replays cached)::

    python benchmarks/steering_candidates.py [--candidates NAME ...] [--poses 24] [--workers 2]

A script, not a test: nothing here changes the production robot.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
from steering import _flat, crossing  # the same flat ground and steered crossings

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "steering_candidates.json"
RATIOS = (0.33, 0.0, -1.0)

#: name -> (changes to the P3-AT's RobotSpec, changes to PhysicsConfig)
CANDIDATES: dict[str, tuple[dict, dict]] = {
    "production": ({}, {}),
    "lateral 0.3": ({"wheel_lateral_friction_ratio": 0.3}, {}),
    "lateral 0.25": ({"wheel_lateral_friction_ratio": 0.25}, {}),
    "compliant 1e4": ({"wheel_contact_stiffness_npm": 1e4, "wheel_contact_damping_nspm": 1e3}, {}),
    "compliant 1e4, lateral 0.3": ({"wheel_contact_stiffness_npm": 1e4, "wheel_contact_damping_nspm": 1e3,
                                    "wheel_lateral_friction_ratio": 0.3}, {}),
    "texture 8 cm": ({}, {"ground_texture_length_m": 0.08}),
    "pyramid": ({}, {"friction_cone": False}),
    "pyramid, lateral 0.5": ({"wheel_lateral_friction_ratio": 0.5}, {"friction_cone": False}),
    "pyramid, compliant 1e4": ({"wheel_contact_stiffness_npm": 1e4, "wheel_contact_damping_nspm": 1e3},
                               {"friction_cone": False}),
    "pyramid, no texture": ({}, {"friction_cone": False, "ground_roughness_m": 0.0}),
}


def _robot(name: str):
    from travlib.sim import get_robot

    return replace(get_robot("p3at"), **CANDIDATES[name][0])


def _physics(name: str):
    from travlib.sim.physics import PhysicsConfig

    return replace(PhysicsConfig(), **CANDIDATES[name][1])


def arc_ratio(args: tuple) -> float:
    """Yaw rate after the first second under tyre speeds ``(a v, v)``, over the no-slip rate."""
    from travlib.sim import RunConfig
    from travlib.sim.behaviour import yaw_rate_ratio

    name, start, a, seconds = args
    config = RunConfig(robot=_robot(name), physics=_physics(name))
    return yaw_rate_ratio(config, start, a, 1.0 + seconds, _flat())


def probe_crossing(args: tuple) -> bool:
    """One size scene crossed by the plan checks' follower from one start: did it arrive?"""
    from travlib.sim import RunConfig

    name, robot, scene, offset_m, yaw_deg = args
    spec = _robot(name) if robot == "p3at" else robot
    run = RunConfig(robot=spec, physics=_physics(name))
    return crossing(run, scene, offset_m, yaw_deg)["outcome"] == "arrived"


def _agreement(rep: dict) -> dict:
    return {"run_agreement": rep["run_agreement"], "label_agreement": rep["label_agreement"],
            "non_traversable": rep["non_traversable_fraction"],
            "run_agreement_per_terrain": {t.removeprefix("gazebo_"): v["run_agreement"]
                                          for t, v in rep["per_terrain"].items()}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--candidates", nargs="+", default=list(CANDIDATES), choices=list(CANDIDATES))
    ap.add_argument("--poses", type=int, default=24)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", default=str(RESULTS))
    args = ap.parse_args()

    from travlib.recorded import PAPER_TERRAINS, PAPER_TURN_TERRAINS, cached_replay, paper_dataset
    from travlib.sim import RunConfig
    from travlib.sim.behaviour import CROSSING_OFFSETS_M, CROSSING_YAWS_DEG, hole_balance

    rng = np.random.default_rng(0)
    starts = [(4.0 + rng.uniform(-0.5, 0.5), 4.0 + rng.uniform(-0.5, 0.5), rng.uniform(0.0, 2 * math.pi))
              for _ in range(args.poses)]
    straight = [paper_dataset(t) for t in PAPER_TERRAINS]
    turns = [paper_dataset(t, "turn") for t in PAPER_TURN_TERRAINS]
    out = json.loads(Path(args.json).read_text()) if Path(args.json).exists() else {}
    out.setdefault("candidates", {})
    t_all = time.perf_counter()
    ctx = multiprocessing.get_context("spawn")
    for name in args.candidates:
        t0 = time.perf_counter()
        row: dict = {"robot": CANDIDATES[name][0], "physics": CANDIDATES[name][1], "steering": {}}
        jobs = [(name, s, a, args.seconds) for a in RATIOS for s in starts]
        with ProcessPoolExecutor(args.workers, mp_context=ctx) as pool:
            ratios = np.array(list(pool.map(arc_ratio, jobs, chunksize=4))).reshape(len(RATIOS), -1)
            probe_jobs = [(name, robot, scene, off, yaw) for robot in ("p3at", "husky")
                          for scene in ("step", "passage")
                          for off in CROSSING_OFFSETS_M for yaw in CROSSING_YAWS_DEG]
            arrived = list(pool.map(probe_crossing, probe_jobs))
        row["probes_arrived"] = {}
        for job, ok in zip(probe_jobs, arrived, strict=True):
            key = f"{job[1]} {job[2]}"
            row["probes_arrived"][key] = row["probes_arrived"].get(key, 0) + int(ok)
        for a, r in zip(RATIOS, ratios, strict=True):
            row["steering"][f"{a:g}"] = {"median": round(float(np.nanmedian(r)), 3),
                                        "below_quarter": int(np.sum(r < 0.25)), "poses": len(r)}
        physics = CANDIDATES[name][1] or None
        for kind, data in (("straight", straight), ("turn", turns)):
            rep, _ = cached_replay(data, robot=_robot(name), physics=physics, workers=args.workers,
                                   recording=False, patches=False)
            row[f"gazebo_{kind}"] = _agreement(rep)
        hole = hole_balance({"candidate": RunConfig(robot=_robot(name), physics=_physics(name))})
        row["hole_largest_roll_deg"] = float(hole.iloc[0, 0])
        row["wall_s"] = round(time.perf_counter() - t0, 1)
        out["candidates"][name] = row
        s = row["steering"]
        print(f"{name:28s} below 1/4 at a=0.33/0/-1: {s['0.33']['below_quarter']}/{s['0']['below_quarter']}/"
              f"{s['-1']['below_quarter']} of {args.poses}  gazebo runs straight "
              f"{row['gazebo_straight']['run_agreement']:.3f} "
              f"turn {row['gazebo_turn']['run_agreement']:.3f}  "
              f"hole roll {row['hole_largest_roll_deg']:.1f} deg  probes {row['probes_arrived']}  "
              f"({row['wall_s']:.0f} s)", flush=True)
        out["args"] = {"poses": args.poses, "seconds": args.seconds, "ratios": list(RATIOS), "seed": 0}
        out["wall_s"] = round(time.perf_counter() - t_all, 1)
        Path(args.json).write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")   # kept per candidate


if __name__ == "__main__":
    main()
