"""Issue 18's check at every length: long planned paths executed in simulation, per band of length.

Chapter 8's check draws start and goal 1 to 3.5 m apart on Quarry (240 plans, all shorter than
6 m): it says nothing about long paths, where a product of slightly wrong edges drifts furthest.
This benchmark draws pairs ``--min-distance`` to ``--max-distance`` apart (default 6 to 24 m,
paths up to 40 m) on two maps made with the shipped CNNs (32 headings, 0.1 m):

* ``quarry``: chapter 8's map of Quarry (:func:`travlib.plan.planning_map`);
* ``holes`` and ``bumps``: procedural terrains of those families, 30 m x 30 m at the training
  terrains' resolution, seeded apart from every dataset; the families' weights are modulated
  along x and y, so each holds easy and hard stretches and long easy paths exist (of the
  families, these two have the most ground a move is sure on: move probability above 0.99 on
  63 % and 48 % of cells x headings; ``mixed``, the evaluation's hardest, has no long path
  the robot can drive: 80 of 80 planned paths there were predicted below 0.01 and failed);

executes ``--paths`` plans on each (135: 405 in all, issue 18's 400): half drawn as chapter 8
draws them (the path of each pair's front nearest to a uniform draw in [0, 1]), half among easy
pairs (``CheckConfig.min_target_probability`` = 0.5: the draw in [0.5, 1], pairs whose most
probable path is less probable skipped), since over 6 to 24 m most pairs' fronts hold nothing
above 0.1 and the uniform draw alone gives few long easy paths (:func:`travlib.plan.check_plans`,
cached) and writes, per map
and for both pooled, the per-bin table by predicted probability and by length band (under 10,
10-20, over 20 m), the arrival-rate ECE, the edges' bias by kind (move, turn; moves also by whether the robot
starts them driving or at rest, after a rotation), every failure's
edge kind and predicted probability, per bin of path probability and kind of edge the failures
observed against those the attempted edges predict (:meth:`travlib.plan.PlanCheck.failures_by_path_bin`:
which edges make a bin of paths arrive more or less often than predicted), and the same scores
with every edge corrected by the planner's-choice calibration fitted on the other half of the
plans (cross-fitted,
:meth:`travlib.plan.PlanCheck.cross_fitted_predictions`), and with every path's product raised to
the power its arrivals say (:func:`travlib.plan.fit_path_exponent`: the edges' correlation; pooled,
each map's paths get the exponent fitted on the other two maps' paths), into
``benchmarks/results/plan_check_lengths.json``::

    python benchmarks/plan_check_lengths.py [--paths 135] [--json PATH]

About 9 minutes of 2 cores when none of its checks is cached (7.5 hours of simulated driving),
a minute when all are.

The target (issue 18): every bin with at least 20 paths within 0.1 of its observed arrival rate,
in each band, and an arrival-rate ECE of at most 0.05.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "plan_check_lengths.json"

#: The synthetic maps: terrains 30 m on a side at the training terrains' 10 m / 512 px.
SYNTHETIC = {family: {"family": family, "seed": 918_273, "size_px": 1536, "side_m": 30.0,
                      "label": "long-check"} for family in ("holes", "bumps")}


def _records(df: pd.DataFrame) -> list[dict]:
    return json.loads(df.to_json(orient="records", double_precision=4)) if len(df) else []


def _summary(check, by: str | None = None) -> dict:
    from travlib.plan import calibration_summary

    v = check.valid
    by_length = check.calibration_by_length()
    bands = {}
    for band, t in (by_length.groupby("length_band", sort=False) if len(by_length) else []):
        bands[band] = {"paths": int(t["paths"].sum()), **calibration_summary(t)}
    failed = check.failed_edges()
    corrected = {"arrival_ece": check.arrival_ece(predictor="cross_fitted"),
                 "calibration": calibration_summary(check.calibration("cross_fitted"))}
    powered = check.path_exponent_predictions(by=by)
    exponent = {"grouped_by": by or "2 folds by position", "exponents": powered.attrs["exponents"],
                "arrival_ece": check.arrival_ece(predictor=powered),
                "calibration": calibration_summary(check.calibration(powered)),
                "by_length": {band: {"paths": int(t["paths"].sum()), **calibration_summary(t)}
                              for band, t in check.calibration_by_length(predictor=powered)
                              .groupby("length_band", sort=False)}}
    return {"paths": int(len(v)), "excluded": int(len(check.results) - len(v)),
            "arrived": float(v["arrived"].mean()) if len(v) else None,
            "mean_predicted": float(v["predicted"].mean()) if len(v) else None,
            "length_m": {"median": float(v["length_m"].median()), "max": float(v["length_m"].max()),
                         "at_least_20": int((v["length_m"] >= 20).sum())} if len(v) else {},
            "arrival_ece": check.arrival_ece(), "calibration": calibration_summary(check.calibration()),
            "bins": _records(check.calibration()), "by_length": bands, "by_length_bins": _records(by_length),
            "edge_bias": json.loads(check.edge_bias().to_json(orient="index", double_precision=4)),
            "move_bias_by_arrival": json.loads(check.move_bias_by_arrival().to_json(orient="index",
                                                                                   double_precision=4)),
            "failures": {"by_kind": failed["kind"].value_counts().to_dict() if len(failed) else {},
                         "rows": _records(failed)},
            "failures_by_path_bin": _records(check.failures_by_path_bin()),
            "simulated_min": float(v["sim_time_s"].sum() / 60) if len(v) else 0.0,
            "cross_fitted_correction": corrected, "path_exponent": exponent}


def main() -> None:
    from travlib.mapping import dense_map
    from travlib.plan import CheckConfig, PlanCheck, check_plans, planning_map
    from travlib.terrain import TerrainConfig, generate_terrain

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=135, help="plans per map (default 135)")
    ap.add_argument("--min-distance", type=float, default=6.0)
    ap.add_argument("--max-distance", type=float, default=24.0)
    ap.add_argument("--max-length", type=float, default=40.0)
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args()
    t0 = time.perf_counter()
    sources = {"quarry": "quarry", **{k: generate_terrain(TerrainConfig(**v)) for k, v in SYNTHETIC.items()}}
    maps = {k: planning_map("quarry")[0] if k == "quarry" else
            dense_map(v, None, None, 32, 0.1, progress=True) for k, v in sources.items()}
    def config(n: int, seed: int, easy: float) -> CheckConfig:
        return CheckConfig(n_paths=n, seed=seed, min_distance_m=args.min_distance,
                           max_distance_m=args.max_distance, max_length_m=args.max_length,
                           min_target_probability=easy)

    halves = ((args.paths - args.paths // 2, 18, 0.0), (args.paths // 2, 19, 0.5))
    out: dict = {"config": {"paths_per_map": args.paths, "min_distance_m": args.min_distance,
                            "max_distance_m": args.max_distance, "max_length_m": args.max_length,
                            "synthetic": SYNTHETIC},
                 "target": "every bin of >= 20 paths within 0.1 of its arrival rate, in each length band; "
                           "arrival-rate ECE <= 0.05"}
    checks = {}
    for name, tmap in maps.items():
        t = time.perf_counter()
        parts = [check_plans(sources[name], tmap, config(*h), progress=True) for h in halves]
        tagged = [c.results.assign(check_id=c.results["check_id"].astype(str) + f"/{i}")
                  for i, c in enumerate(parts)]
        checks[name] = PlanCheck(pd.concat(tagged, ignore_index=True), {})
        out[name] = {**_summary(checks[name]), "wall_s": round(time.perf_counter() - t, 1),
                     "easy_half": _summary(parts[1])["calibration"]}
        print(name, json.dumps({k: out[name][k] for k in ("paths", "arrived", "mean_predicted", "arrival_ece",
                                                          "calibration", "length_m")}), flush=True)
    pooled = PlanCheck(pd.concat([c.results.assign(check_id=c.results["check_id"].astype(str) + f"@{n}",
                                                   map=n) for n, c in checks.items()], ignore_index=True), {})
    out["pooled"] = _summary(pooled, by="map")   # the path exponent: each map's from the other two
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1, sort_keys=True, default=float) + "\n")
    print(json.dumps({k: out["pooled"][k] for k in ("paths", "arrival_ece", "calibration", "by_length")}),
          f"wrote {args.json} in {out['wall_s']} s")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
