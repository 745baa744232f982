"""travlib's robot against the paper's own Gazebo runs: the figures chapter 4 reads.

Replays the shipped published runs (``travlib/data/gazebo``) with the robot before the grounding
(``travlib/data/robots/p3at_before_grounding.toml``) and with today's P3-AT, straight and turn
runs; measures how far the outcome of a run is reproducible at all (today's robot against its
own replays on another draw of the ground texture); runs ``fit-robot`` from both robots
(coordinate descent on 4 terrains, held out on the other 4); repeats the Bars test with more
start poses; and writes everything to ``benchmarks/results/gazebo_grounding.json``.

    python benchmarks/gazebo_grounding.py [--skip-fits] [--old-cnn OLD.npz] [--workers 2]

``--old-cnn`` / ``--old-turn-cnn`` score models shipped before (their AUC on Gazebo's labels
goes into the file as the "before" row); without them the figures already in the file are kept.
About 1 h on 2 cores with the fits, 5 min without.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "gazebo_grounding.json"
KEEP = (
    "rated",
    "run_agreement",
    "label_agreement",
    "non_traversable_fraction",
    "disagreements",
    "mean_final_distance_m",
)


def summary(rep: dict) -> dict:
    return {
        **{k: rep[k] for k in KEEP},
        "per_terrain": {t: {k: v[k] for k in KEEP} for t, v in rep["per_terrain"].items()},
    }


def own_runs_ceiling(replay_ds, workers: int) -> dict:
    """Today's robot against itself: its replays of the Gazebo runs, imported as recorded runs and
    replayed again on another draw of the ground texture (same statistics)."""
    from travlib.recorded import RecordedRun, import_runs, replay, write_table

    traj = replay_ds.trajectories()
    runs = replay_ds.runs()
    with tempfile.TemporaryDirectory(prefix="travlib-ceiling-") as tmp:
        dirs = []
        for k, t in enumerate(replay_ds.meta["terrains"]):
            ids = runs.loc[runs["terrain"] == t["name"], "run_id"]
            recs = [
                RecordedRun(
                    str(i),
                    traj[traj["run_id"] == i][
                        ["t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"]
                    ].reset_index(drop=True),
                )
                for i in ids
            ]
            path = write_table(recs, Path(tmp) / f"{k}.parquet")
            import_runs([path], str(replay_ds.folder / t["file"]), Path(tmp) / f"rec{k}", recording=False)
            dirs.append(Path(tmp) / f"rec{k}")
        rep = replay(
            dirs,
            Path(tmp) / "again",
            start_s=0.0,
            physics={"ground_texture_seed": 1},
            workers=workers,
            progress=False,
            recording=False,
            patches=False,
        )
        return summary(rep.to_dict())


def bars_trials(offsets=(-0.2, -0.1, 0.0, 0.1, 0.2)) -> dict:
    """The 6 cm bar of the Bars map head-on and with one wheel side on it, from more start poses
    (each case shifted along the bar and turned by up to 0.01 rad)."""
    from travlib.classify import bars_cases
    from travlib.sim import RunConfig, StartPose, simulate_run
    from travlib.sources import read_heightmap

    hm = read_heightmap("bars")
    cases = bars_cases(hm)
    out: dict = {}
    for _, c in cases.iterrows():
        for dx in offsets:
            x = c["x_m"] + (dx if c["case"] == "head-on" else 0.2 * dx)
            p = simulate_run(hm, StartPose(x, c["y0_m"], c["yaw_rad"] + 0.05 * dx), RunConfig()).poses
            crossed = bool(np.any(c["sign"] * (p["y_m"].to_numpy() - c["far_m"]) > 0.25))
            key = f"{c['height_m']:.2f} m {c['case']}"
            out.setdefault(key, []).append(crossed)
    return {
        k: {"trials": len(v), "crossed_fraction": round(float(np.mean(v)), 3)} for k, v in sorted(out.items())
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip-fits", action="store_true", help="keep the fits already in the results file")
    ap.add_argument("--old-cnn", default=None, help="a CNN shipped before, to score as the 'before' row")
    ap.add_argument("--old-turn-cnn", default=None, help="the turn CNN shipped before")
    args = ap.parse_args()

    from travlib.classify import load_model, pooled_scores, shipped_model
    from travlib.recorded import (
        PAPER_TERRAINS,
        PAPER_TURN_TERRAINS,
        cached_replay,
        fit_robot,
        paper_dataset,
        paper_height_scales,
        robot_file,
    )
    from travlib.sim import get_robot
    from travlib.sim.robots import load_robot_file

    old = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    t0 = time.perf_counter()
    before, before_physics = load_robot_file(robot_file("p3at_before_grounding.toml"))
    after = get_robot("p3at")
    straight = [paper_dataset(t) for t in PAPER_TERRAINS]
    turns = [paper_dataset(t, "turn") for t in PAPER_TURN_TERRAINS]
    out: dict = {"height_scales": {t: v["scale"] for t, v in paper_height_scales().items()}, "replays": {}}
    for label, robot, physics in (("before", before, before_physics), ("after", after, None)):
        for kind, data in (("straight", straight), ("turn", turns)):
            rep, ds = cached_replay(
                data, robot=robot, physics=physics, workers=args.workers, recording=False, patches=False
            )
            out["replays"][f"{label}_{kind}"] = summary(rep)
            if label == "after" and kind == "straight":
                after_ds = ds
        print(f"replays {label}: {time.perf_counter() - t0:.0f} s", flush=True)
    out["own_runs_ceiling"] = own_runs_ceiling(after_ds, args.workers)
    print(f"ceiling: {time.perf_counter() - t0:.0f} s", flush=True)
    out["bars"] = bars_trials()
    cnn = pooled_scores(shipped_model("cnn"), straight, n_boot=200)
    turn = pooled_scores(shipped_model("turn-cnn"), turns, n_boot=200)
    out["cnn_auc"] = {k.removeprefix("gazebo_"): v for k, v in cnn["auc"].items()}
    out["turn_cnn_auc"] = {k.removeprefix("gazebo_").removesuffix("_turn"): v for k, v in turn["auc"].items()}
    for key, path, data in (
        ("cnn_auc_before", args.old_cnn, straight),
        ("turn_cnn_auc_before", args.old_turn_cnn, turns),
    ):
        if path:
            s = pooled_scores(load_model(path), data, n_boot=50)
            out[key] = {k.removeprefix("gazebo_").removesuffix("_turn"): v for k, v in s["auc"].items()}
        elif key in old:
            out[key] = old[key]
    if args.skip_fits and "fits" in old:
        out["fits"] = old["fits"]
    else:
        out["fits"] = {}
        for label, robot, physics in (("before", before, before_physics), ("after", after, {})):
            dirs = [d.folder for d in straight]
            res = fit_robot(dirs, robot=robot, physics=physics, workers=args.workers, progress=True)
            d = res.to_dict()
            out["fits"][label] = {
                k: d[k]
                for k in (
                    "changed",
                    "physics",
                    "train_terrains",
                    "holdout_terrains",
                    "before",
                    "after",
                    "evaluations",
                    "wall_seconds",
                )
            }
            out["fits"][label]["train_terrains"] = [Path(p).name for p in d["train_terrains"]]
            out["fits"][label]["holdout_terrains"] = [Path(p).name for p in d["holdout_terrains"]]
            print(f"fit from {label}: {time.perf_counter() - t0:.0f} s", flush=True)
    out["wall_seconds"] = round(time.perf_counter() - t0, 1)
    out["robot"] = {k: v for k, v in after.to_dict().items() if k not in ("sources", "description")}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(out, indent=1, sort_keys=True, default=float) + "\n")
    print(f"wrote {RESULTS} in {out['wall_seconds']:.0f} s")


if __name__ == "__main__":
    main()
