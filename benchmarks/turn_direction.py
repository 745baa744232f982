"""The direction-aware turn CNN where issue 18 measures it: Quarry's turn runs and Gazebo's.

With the shipped models (and, with ``--model``, another turn model file for comparison): the
turnability map of Quarry (32 headings, 0.1 m; ``turn_prob_ccw`` / ``turn_prob_cw`` looked up by
each run's direction) against the paper-profile ``quarry_turn`` runs, AUC on the balanced and the
natural view, the model on the runs' own patches beside it; how far the two directions differ on
the map; and the model on the Gazebo turn runs of the paper (pooled and per terrain). Writes
``benchmarks/results/turn_direction.json``::

    TRAVLIB_PROFILE=paper python benchmarks/turn_direction.py [--model OTHER.npz --name before]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "turn_direction.json"


def measure(turn_model) -> dict:
    from travlib.classify import pooled_scores, resolve_dataset, shipped_model
    from travlib.mapping import dataset_agreement, dense_map
    from travlib.maps import load_map
    from travlib.recorded import PAPER_TURN_TERRAINS, paper_dataset

    tmap = dense_map(load_map("quarry"), shipped_model("cnn"), turn_model, 32, 0.1)
    runs = resolve_dataset("quarry_turn", progress=True)
    out = {"quarry_turn_runs": len(runs)}
    for view, balanced in (("balanced", True), ("natural", False)):
        _, sc = dataset_agreement(tmap, runs, model=turn_model, balanced=balanced, n_boot=200)
        out[view] = {how: {k: sc[how].get(k) for k in ("n", "auc", "auc_ci")} for how in ("map", "patch")}
    both = np.isfinite(tmap.turn_prob_ccw) & np.isfinite(tmap.turn_prob_cw)
    diff = np.abs(tmap.turn_prob_ccw - tmap.turn_prob_cw)[both]
    out["quarry_abs_ccw_minus_cw"] = {"median": float(np.median(diff)), "p90": float(np.percentile(diff, 90))}
    gz = pooled_scores(turn_model, [paper_dataset(t, "turn") for t in PAPER_TURN_TERRAINS], n_boot=200)
    out["gazebo_auc"] = {str(k): float(v) for k, v in gz["auc"].items()}
    return out


def main() -> None:
    from travlib.classify import load_model, shipped_model

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=None, help="another turn model file to measure beside")
    ap.add_argument("--name", default="other")
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args()
    t0 = time.perf_counter()
    shipped = shipped_model("turn-cnn")
    out = {"shipped": measure(shipped), "shipped_card_evaluation": shipped.card["metrics"]["evaluation"]}
    if args.model is not None:
        out[args.name] = measure(load_model(args.model))
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1, sort_keys=True, default=str) + "\n")
    print(f"wrote {args.json} in {out['wall_s']} s")


if __name__ == "__main__":
    main()
