"""Open ground ahead of a robot that has just turned away from an obstacle: what the models say.

A planned robot that turns in place next to an obstacle and drives away starts its next move
with the obstacle right behind it, a pose the training runs (random start poses, then driving
forward) rarely hold. Issue 18's probe puts it against a 40 cm wall; this benchmark asks the same
of the synthetic evaluation terrains (never trained on). On each terrain it draws ``--poses``
*backed* start poses (:func:`travlib.sim.starts.backed_start_pose`: a random start moved back
against its heading until something rises or drops under the rear, then the last pose before)
and as many ordinary random ones (:func:`travlib.sim.sample_start_pose`), drives each for ``T``
plus a margin and labels its first pose as the datasets do (advanced more than ``d`` within ``T``,
:func:`travlib.sim.labels.start_label`). For both kinds it reports the observed rate
against the shipped CNN's P and its move probability (planning semantics, with each patch's
relief): ``move``, the move from rest (the card's ``from_rest`` map, or its ``clear_ahead`` map where
the ground ahead is clear, and gentle for a card that says so: what the planner multiplies for a move
after a turn in place),
``move_no_ahead`` (the same without the relief ahead), and ``move_driving``, the map of a robot
that arrives driving;
their ECE and AUC; and the starts from rest whose ground ahead is clear (relief ahead at most the
smooth threshold), gentle (its plane tilted at most ``AHEAD_TILT_MAX_DEG``) or steeper, by the CNN's P
(``clear_ahead``: how often the robot drives off where the network's P is low because of what lies
behind it). Writes ``benchmarks/results/backed_starts.json``::

    python benchmarks/backed_starts.py [--terrains 10] [--poses 40] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "backed_starts.json"


def terrain_starts(args: tuple[int, int, int]) -> list[dict]:
    """Backed and random starts on evaluation terrain ``index``, simulated and labelled (one worker's
    share)."""
    from travlib.sim import RunConfig, simulate_run
    from travlib.sim.labels import LabelConfig, start_label
    from travlib.sim.starts import start_pose_of_kind
    from travlib.terrain import generate_terrain, terrain_set

    index, poses, seed = args
    spec = terrain_set("evaluation")[index]
    hm = generate_terrain(spec)
    labels = LabelConfig()
    config = replace(RunConfig(), max_duration_s=labels.horizon_s + 1.0)
    rng = np.random.default_rng([seed, index])
    rows = []
    for _ in range(poses):
        for kind in ("backed", "random"):
            pose = start_pose_of_kind(hm, kind, config, rng)
            if pose is None:
                continue
            run = simulate_run(hm, pose, config)
            if run.excluded:
                continue
            progress, label = start_label(run, labels)
            rows.append({"terrain_index": index, "family": spec.family, "kind": kind, "x_m": pose.x_m,
                         "y_m": pose.y_m, "yaw_rad": pose.yaw_rad, "label": label, "progress_m": progress})
    return rows


def score(rows: list[dict]) -> None:
    """Add the shipped CNN's ``p``, ``move`` (planning semantics, from rest, with the relief ahead),
    ``move_no_ahead`` (the same without it: the card's ``from_rest`` map alone), ``move_driving``,
    ``relief_m``, ``ahead_relief_m`` and ``ahead_tilt_deg`` to each row."""
    from travlib.classify import ahead_relief_m, move_proba, patch_relief_m, shipped_model
    from travlib.patches import extract_patches
    from travlib.terrain import generate_terrain, terrain_set

    model = shipped_model("cnn")
    for index in sorted({r["terrain_index"] for r in rows}):
        hm = generate_terrain(terrain_set("evaluation")[index])
        mine = [r for r in rows if r["terrain_index"] == index]
        for r in mine:
            patch, ok = extract_patches(hm, [r["x_m"]], [r["y_m"]], r["yaw_rad"], model.patch)
            if not ok[0]:
                for key in ("p", "move", "move_no_ahead", "move_driving", "relief_m", "ahead_relief_m",
                            "ahead_tilt_deg"):
                    r[key] = float("nan")
                continue
            p = model.predict_proba(patch)
            relief = patch_relief_m(patch)
            ahead, tilt = ahead_relief_m(patch, model.robot_spec, model.patch, return_tilt=True)
            r["p"], r["relief_m"], r["ahead_relief_m"] = float(p[0]), float(relief[0]), float(ahead[0])
            r["ahead_tilt_deg"] = float(tilt[0])
            r["move"] = float(move_proba(model, p, relief, from_rest=True, ahead_relief_m=ahead,
                                         ahead_tilt_deg=tilt)[0])
            r["move_no_ahead"] = float(move_proba(model, p, relief, from_rest=True)[0])
            r["move_driving"] = float(move_proba(model, p, relief)[0])


def summarise(rows: list[dict]) -> dict:
    from sklearn.metrics import roc_auc_score

    from travlib.metrics import expected_calibration_error

    y = np.array([r["label"] for r in rows], dtype=bool)
    out = {"starts": len(rows), "observed": round(float(y.mean()), 4) if len(y) else None}
    for key in ("p", "move", "move_no_ahead", "move_driving"):
        v = np.array([r[key] for r in rows], dtype=float)
        ok = np.isfinite(v)
        out[f"mean_{key}"] = round(float(v[ok].mean()), 4)
        out[f"ece_{key}"] = round(float(expected_calibration_error(y[ok], v[ok])), 4)
        out[f"auc_{key}"] = round(float(roc_auc_score(y[ok], v[ok])), 4) if 0 < y[ok].mean() < 1 else None
        out[f"below_half_{key}"] = round(float(np.mean(v[ok] < 0.5)), 4)
    return out


def clear_ahead_table(rows: list[dict]) -> dict:
    """Starts from rest, not smooth, whose ground ahead is clear: gentle (tilt at most
    ``AHEAD_TILT_MAX_DEG``) or steeper, each by the CNN's P below or above 0.6: starts, how many drove off,
    the mean move probability."""
    from travlib.classify import smooth_relief_m
    from travlib.classify._planning import AHEAD_TILT_MAX_DEG

    limit = smooth_relief_m()
    out: dict = {"relief_max_m": limit, "tilt_max_deg": AHEAD_TILT_MAX_DEG}
    clear = [r for r in rows if r["ahead_relief_m"] <= limit and not r["relief_m"] <= limit]
    for ground, keep in (("gentle", lambda r: r["ahead_tilt_deg"] <= AHEAD_TILT_MAX_DEG),
                         ("steeper", lambda r: r["ahead_tilt_deg"] > AHEAD_TILT_MAX_DEG)):
        for band, inside in (("p_below_0.6", lambda r: r["p"] < 0.6),
                             ("p_from_0.6", lambda r: r["p"] >= 0.6)):
            mine = [r for r in clear if keep(r) and inside(r)]
            out[f"{ground}_{band}"] = {
                "starts": len(mine), "drove_off": sum(r["label"] for r in mine),
                "mean_move": round(float(np.mean([r["move"] for r in mine])), 4) if mine else None}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrains", type=int, default=10, help="evaluation terrains (the first N)")
    ap.add_argument("--poses", type=int, default=40, help="starts of each kind per terrain")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args()
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        tasks = [(i, args.poses, args.seed) for i in range(args.terrains)]
        rows = [r for chunk in pool.map(terrain_starts, tasks) for r in chunk]
    score(rows)
    out: dict = {"args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}}
    for kind in ("backed", "random"):
        mine = [r for r in rows if r["kind"] == kind]
        out[kind] = {"all": summarise(mine),
                     "by_family": {f: summarise([r for r in mine if r["family"] == f])
                                   for f in sorted({r["family"] for r in mine})}}
        print(kind, json.dumps(out[kind]["all"]), flush=True)
    out["clear_ahead"] = {kind: clear_ahead_table([r for r in rows if r["kind"] == kind])
                          for kind in ("backed", "random")}
    print("clear ahead", json.dumps(out["clear_ahead"]), flush=True)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.json} in {out['wall_s']} s")


if __name__ == "__main__":
    main()
