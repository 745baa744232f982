"""A planner's move from rest, as a plan makes it: a turn in place by 45 degrees, then one edge ahead.

The planning card's ``from_rest`` and ``clear_ahead`` maps rate the move out of a pose reached by a
rotation in place. They are fitted on poses where the robot was *spawned* at rest (the held-out runs'
first poses; ``tools/ship_models.py --rest-starts`` adds spawned starts on the same terrains), and a
spawned robot has not just turned. This benchmark makes the planner's own situation: on each terrain
it draws ``--poses`` start poses (half random spawns, :func:`travlib.sim.sample_start_pose`, half backed
against an obstacle, :func:`travlib.sim.starts.backed_start_pose`), and executes the two-edge path
*turn by +45 or -45 degrees, then one move of the planning graph* (0.18 m, or 0.25 m on a diagonal
heading) with the plan checks' follower (:func:`travlib.plan._execute.execute_plan`). A path whose
turn fails says nothing of the move and is left out, and so is one that ends on the terrain's edge
margin (a start drawn at the margin whose move takes the robot inside it: the terrain's border, not
the move); of the others the move succeeded or not.

Each move is rated by the shipped CNN at the pose after the turn, the planner's: ``move`` with the
shipped card's maps (from rest, the relief ahead and its tilt), ``move_driving`` the map of a robot
that arrives driving, and, with ``--card FILE`` (e.g. a card refitted with ``--rest-starts``,
``git show <commit>:travlib/data/models/p3at_cnn.card.json``), ``move_other`` with that card's planning
entry. On the held-out terrains the shipped card was fitted on (``--terrains held-out``) and on the
synthetic evaluation terrains (``--terrains evaluation``, never fitted on); per start kind and per
stratum of the card (smooth, clear ahead, the rest), with the failed moves' outcomes. About 40 s of 2
cores for the defaults. Writes ``benchmarks/results/turn_then_move.json``::

    python benchmarks/turn_then_move.py [--terrains held-out evaluation] [--poses 60] [--card FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "turn_then_move.json"


def _terrain(kind: str, index: int):
    from travlib.terrain import generate_terrain, terrain_set

    return generate_terrain(terrain_set("training" if kind == "held-out" else "evaluation")[index])


def terrain_moves(args: tuple[str, int, int, int]) -> list[dict]:
    """Turn-then-move paths on one terrain, executed (one worker's share)."""
    from travlib.plan import CheckConfig
    from travlib.plan._execute import execute_plan
    from travlib.robot_spec import DEFAULT_ROBOT, ROBOTS
    from travlib.sim import RunConfig
    from travlib.sim.starts import start_pose_of_kind

    kind, index, poses, seed = args
    hm = _terrain(kind, index)
    config, check = RunConfig(), CheckConfig()
    spacing = float(ROBOTS[DEFAULT_ROBOT].scaled.plan_spacing_m)
    rng = np.random.default_rng([seed, index, 0 if kind == "held-out" else 1])
    rows = []
    for i in range(poses):
        start_kind = "backed" if i % 2 else "random"
        pose = start_pose_of_kind(hm, start_kind, config, rng)
        if pose is None:
            continue
        sign = 1.0 if rng.random() < 0.5 else -1.0
        # the graph's headings are multiples of 45 degrees: snap the start, turn by one step
        h0 = round(pose.yaw_rad / (math.pi / 4)) * (math.pi / 4)
        h1 = h0 + sign * math.pi / 4
        step = spacing * (math.sqrt(2.0) if round(h1 / (math.pi / 4)) % 2 else 1.0)
        path = np.array([[pose.x_m, pose.y_m, h0], [pose.x_m, pose.y_m, h1],
                         [pose.x_m + step * math.cos(h1), pose.y_m + step * math.sin(h1), h1]])
        out = execute_plan(hm, path, check, config)
        if out["excluded"] or out["outcome"] == "edge":   # physics failure, or ended on the edge margin
            continue
        turned = out["arrived"] or out["edge_reached"] >= 1
        rows.append({"terrains": kind, "terrain_index": index, "start": start_kind, "x_m": pose.x_m,
                     "y_m": pose.y_m, "yaw_rad": h1, "direction": "ccw" if sign > 0 else "cw",
                     "turned": bool(turned), "moved": bool(out["arrived"]), "outcome": out["outcome"]})
    return rows


def score(rows: list[dict], other: dict | None) -> None:
    """Add the shipped CNN's ``p`` and the move probabilities at each row's post-turn pose."""
    from travlib.classify import (
        ahead_relief_m,
        apply_planning_calibration,
        move_proba,
        patch_relief_m,
        shipped_model,
    )
    from travlib.patches import extract_patches

    model = shipped_model("cnn")
    for kind, index in sorted({(r["terrains"], r["terrain_index"]) for r in rows}):
        mine = [r for r in rows if (r["terrains"], r["terrain_index"]) == (kind, index)]
        x, y, yaw = ([r[c] for r in mine] for c in ("x_m", "y_m", "yaw_rad"))
        patches, ok = extract_patches(_terrain(kind, index), x, y, yaw, model.patch)
        for r in (r for r, good in zip(mine, ok, strict=True) if not good):
            r["p"] = float("nan")
        mine, patches = [r for r, good in zip(mine, ok, strict=True) if good], patches[ok]
        if not mine:
            continue
        p = model.predict_proba(patches)
        relief = patch_relief_m(patches)
        ahead, tilt = ahead_relief_m(patches, model.robot_spec, model.patch, return_tilt=True)
        move = move_proba(model, p, relief, from_rest=True, ahead_relief_m=ahead, ahead_tilt_deg=tilt)
        driving = move_proba(model, p, relief)
        other_move = None if other is None else apply_planning_calibration(
            other, p, relief, from_rest=True, ahead_relief_m=ahead, ahead_tilt_deg=tilt)
        for k, r in enumerate(mine):
            r.update(p=float(p[k]), relief_m=float(relief[k]), ahead_relief_m=float(ahead[k]),
                     ahead_tilt_deg=float(tilt[k]), move=float(move[k]), move_driving=float(driving[k]),
                     stratum=_stratum(model.card["planning"], p[k:k + 1], relief[k:k + 1], ahead[k:k + 1],
                                      tilt[k:k + 1]))
            if other_move is not None:
                r["move_other"] = float(other_move[k])


def _stratum(planning: dict, p, relief, ahead, tilt) -> str:
    """Which of the card's maps rates a move from rest there: ``smooth``, ``clear_ahead`` or ``from_rest``."""
    from travlib.classify import stratum_mask

    if planning.get("smooth") and stratum_mask(planning["smooth"], p, relief)[0]:
        return "smooth"
    if planning.get("clear_ahead") and stratum_mask(planning["clear_ahead"], p, ahead, tilt)[0]:
        return "clear_ahead"
    return "from_rest"


def summarise(rows: list[dict]) -> dict:
    from travlib.metrics import expected_calibration_error

    rows = [r for r in rows if r["turned"] and np.isfinite(r.get("p", np.nan))]
    y = np.array([r["moved"] for r in rows], dtype=bool)
    out = {"moves": len(rows), "observed": round(float(y.mean()), 4) if len(rows) else None,
           "failed_by_outcome": dict(Counter(r["outcome"] for r in rows if not r["moved"]))}
    for key in ("p", "move", "move_driving", "move_other"):
        if rows and key in rows[0]:
            v = np.array([r[key] for r in rows], dtype=float)
            out[f"mean_{key}"] = round(float(v.mean()), 4)
            out[f"ece_{key}"] = round(float(expected_calibration_error(y, v)), 4)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrains", nargs="+", choices=["held-out", "evaluation"], default=["held-out",
                                                                                            "evaluation"])
    ap.add_argument("--poses", type=int, default=60, help="start poses per terrain: half random, half backed")
    ap.add_argument("--evaluation-terrains", type=int, default=10)
    ap.add_argument("--card", type=Path, default=None, help="another card whose planning entry to score")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args()
    from travlib.classify import shipped_model
    from travlib.terrain import terrain_set

    t0 = time.perf_counter()
    names = [c.name for c in terrain_set("training")]
    held = [names.index(g.split("/", 1)[1]) for g in shipped_model("cnn").card["planning"]["fitted_on"]]
    tasks = []
    for kind in args.terrains:
        indices = held if kind == "held-out" else range(args.evaluation_terrains)
        tasks += [(kind, int(i), args.poses, args.seed) for i in indices]
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        rows = [r for chunk in pool.map(terrain_moves, tasks) for r in chunk]
    other = json.loads(args.card.read_text())["planning"] if args.card else None
    score(rows, other)
    out: dict = {"args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}}
    for kind in args.terrains:
        mine = [r for r in rows if r["terrains"] == kind]
        out[kind] = {"turns": len(mine), "turned": round(float(np.mean([r["turned"] for r in mine])), 4),
                     "all": summarise(mine),
                     "by_start": {s: summarise([r for r in mine if r["start"] == s])
                                  for s in ("random", "backed")},
                     "by_stratum": {s: summarise([r for r in mine if r.get("stratum") == s])
                                    for s in ("smooth", "clear_ahead", "from_rest")}}
        print(kind, json.dumps(out[kind]), flush=True)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    from travlib.cache import write_json

    write_json(args.json, out)
    print(f"wrote {args.json} in {out['wall_s']} s")


if __name__ == "__main__":
    main()
