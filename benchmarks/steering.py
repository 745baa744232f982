"""Does the simulated robot steer while it drives? Yaw rate under differential tyre speeds, on flat ground.

A skid-steer robot turns by driving its two sides at different speeds: with tyre speeds ``(l, r)`` and
track width ``b`` it would turn at ``(r - l) / b`` without slip, and a real one reaches a good part of
that. The planning graph turns in place and drives straight, so a plan needs steering only to correct
drift, but a path follower needs that much (the plan checks' pure pursuit, a passage a few centimetres
wider than the robot). This benchmark measures, on a flat 8 m x 8 m heightmap, from ``--poses`` random
start poses (seeded), the yaw rate of each robot under constant tyre speeds ``(a v, v)`` for ``a`` in
``--ratios`` (``v`` the robot's drive speed; ``a = -1`` is the turn in place of the turnability label),
over ``--seconds`` after the first second, as a fraction of the no-slip rate, with three physics
settings: ``production`` (:class:`travlib.sim.PhysicsConfig`: 20 Hz, the 3 mm ground texture),
``production, no texture`` (``ground_roughness_m=0``) and ``reference`` (240 Hz, texture, built in
tiles as production).

It also drives the two size probes of issue 19 (:func:`travlib.plan.size_scenes`: a 10 cm step, a 60 cm
passage) *steered*: the plan checks' follower (:func:`travlib.plan._execute.execute_plan`) on a path that
starts 0, 0.15 or 0.3 m off the scene's axis (heading 0 or 15 degrees), rejoins the axis 1.2 m further
and follows it across, where :func:`travlib.sim.behaviour.crossing_trials` drives straight ahead from
the same starts. Writes ``benchmarks/results/steering.json``; about 15 minutes of 2 cores (the 240 Hz runs
are most of it)::

    python benchmarks/steering.py [--poses 40] [--ratios 0.67 0.33 0 -1] [--seconds 5] [--workers 2]

Measured (40 poses; median of the no-slip rate, poses below a quarter of it): the P3-AT at production
settings 0.63 / 0.38 / 0.39 / 0.50 for ``a`` = 0.67 / 0.33 / 0 / -1, with 10 / 13 / 12 / 6 of 40 poses
below a quarter; without the ground texture 9 / 7 / 0 / 0 of 40; at 240 Hz with it 6 / 11 / 15 / 9. A
small speed difference leaves a quarter of the poses nearly straight with or without the texture (a
dead band of skid steering in this contact model: pybullet's default friction cone steers the robot by
its heading in the world, ``benchmarks/steering_candidates.py`` measures the friction pyramid and a
compliant tyre instead); pivoting on a stopped side and turning in place
fail only with the texture (a turn in place below a quarter of the no-slip rate misses the turnability
label's window). The Husky: 9 / 7 / 8 / 0 of 40 at production settings. Steered, the P3-AT goes
through the 60 cm passage from both starts on the axis and from none 0.15 or 0.3 m off it (the follower
corrects 0.15 m of offset by 6 cm over 2 m, with or without texture, and meets the wall's face), the
Husky through none; the Husky climbs the 10 cm step in 2 of 6 steered runs (4 of 6 driving straight),
the P3-AT in none.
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

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "steering.json"

PHYSICS = ("production", "production, no texture", "reference")
ROBOTS = ("p3at", "husky")


def _physics(name: str):
    from travlib.sim.physics import PhysicsConfig

    return {"production": PhysicsConfig(), "production, no texture": PhysicsConfig(ground_roughness_m=0.0),
            "reference": replace(PhysicsConfig.reference(), crop=True)}[name]


def _flat():
    from travlib.heightmap import Heightmap

    return Heightmap(np.zeros((400, 400), np.float32), 0.02, name="flat-8m")


def arc_ratio(args: tuple) -> float:
    """Yaw rate after the first second under tyre speeds ``(a v, v)``, over the no-slip rate."""
    from travlib.sim import RunConfig
    from travlib.sim.behaviour import yaw_rate_ratio

    robot, physics, start, a, seconds = args
    return yaw_rate_ratio(RunConfig(robot=robot, physics=_physics(physics)), start, a, 1.0 + seconds, _flat())


def crossing(run_config, scene: str, offset_m: float, yaw_deg: float) -> dict:
    """One size scene crossed by the plan checks' follower from one start (module docstring)."""
    from travlib.plan import CheckConfig
    from travlib.plan._execute import execute_plan
    from travlib.plan._size_probes import size_scenes

    hm = size_scenes()[scene]
    yc = hm.height_m / 2
    poses = np.array([[2.0, yc + offset_m, math.radians(yaw_deg)], [3.2, yc, 0.0], [7.5, yc, 0.0]])
    r = execute_plan(hm, poses, CheckConfig(), run_config=run_config)
    return {"outcome": r["outcome"] or r["end_reason"], "x_end_m": round(float(r["trajectory"][-1, 1]), 3)}


def steered_crossing(args: tuple) -> dict:
    """:func:`crossing` of ``(robot, scene, offset_m, yaw_deg)`` with production physics."""
    from travlib.sim import RunConfig

    robot, scene, offset_m, yaw_deg = args
    return crossing(RunConfig(robot=robot), scene, offset_m, yaw_deg)


def _summary(values: list[float]) -> dict:
    a = np.asarray(values, dtype=float)
    return {"mean": round(float(np.nanmean(a)), 3), "median": round(float(np.nanmedian(a)), 3),
            "min": round(float(np.nanmin(a)), 3), "max": round(float(np.nanmax(a)), 3),
            "below_0.25": int(np.sum(a < 0.25)), "poses": int(len(a))}


def main() -> None:
    from travlib.sim.behaviour import CROSSING_OFFSETS_M, CROSSING_YAWS_DEG, SIZE_CASES, crossing_trials
    from travlib.sim.robots import get_robot

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=40)
    ap.add_argument("--ratios", type=float, nargs="+", default=[0.67, 0.33, 0.0, -1.0],
                    help="left tyre speed over right (a in the module docstring)")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args()
    t0 = time.perf_counter()
    rng = np.random.default_rng(args.seed)
    starts = [(float(rng.uniform(3, 5)), float(rng.uniform(3, 5)), float(rng.uniform(-math.pi, math.pi)))
              for _ in range(args.poses)]
    jobs = [(robot, phys, s, a, args.seconds) for robot in ROBOTS for phys in PHYSICS for a in args.ratios
            for s in starts]
    crossings = [(robot, scene, o, y) for robot in ROBOTS for scene in ("step", "passage")
                 for o in CROSSING_OFFSETS_M for y in CROSSING_YAWS_DEG]
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        ratios = list(pool.map(arc_ratio, jobs, chunksize=4))
        steered = list(pool.map(steered_crossing, crossings))
    out: dict = {"args": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
                 "robots": {r: {"track_width_m": get_robot(r).track_width_m,
                                "width_m": get_robot(r).width_m,
                                "drive_speed_mps": get_robot(r).scaled.drive_speed_mps} for r in ROBOTS},
                 "yaw_rate_over_no_slip": {}}
    rates = out["yaw_rate_over_no_slip"]
    by_case: dict = {}
    for (robot, phys, _, a, _), ratio in zip(jobs, ratios, strict=True):
        by_case.setdefault((robot, phys, f"{a:g}"), []).append(ratio)
    for (robot, phys, a), vals in by_case.items():
        rates.setdefault(robot, {}).setdefault(phys, {})[a] = _summary(vals)
    out["steered_crossing"] = {}
    for (robot, scene, o, y), run in zip(crossings, steered, strict=True):
        cell = out["steered_crossing"].setdefault(scene, {}).setdefault(robot, {"arrived": 0, "trials": 0,
                                                                                "runs": []})
        cell["runs"].append(dict(run, offset_m=o, yaw_deg=y))
        cell["trials"] += 1
        cell["arrived"] += run["outcome"] == "arrived"
    out["straight_crossing"] = {c.name: crossing_trials(c, ROBOTS, workers=args.workers)
                                .to_dict(orient="index") for c in (SIZE_CASES[0], SIZE_CASES[2])}
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    for robot in ROBOTS:
        for phys in PHYSICS:
            print(robot, f"{phys:24s}", "  ".join(f"a={a}: {s['median']:.2f} [{s['min']:.2f}, {s['max']:.2f}]"
                                                   for a, s in rates[robot][phys].items()))
    print({s: {r: f"{v['arrived']}/{v['trials']}" for r, v in d.items()}
           for s, d in out["steered_crossing"].items()}, f"wrote {args.json} in {out['wall_s']} s")


if __name__ == "__main__":
    main()
