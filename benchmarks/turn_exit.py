"""What ending a turn run once it has turned 45 degrees costs and changes (``RunConfig.turn_exit``).

Drawn turn datasets end a turn run at the first pose past ``turn_angle_rad`` in the commanded
direction (end reason ``"turned"``): its label is decided there. This script simulates the same
runs both ways and reports, per dataset kind,

* the wall time of :func:`travlib.sim.dataset.generate_dataset` on ``--workers`` processes,
  with and without ``turn_exit`` (``--runs`` runs each, no recording);
* how many runs' labels differ (a robot that turned 45 degrees and slid back below by the
  end of the window is turnable with the rule and not without);
* with ``--cnn``: the default profile's turn CNN trained on each version of ``training_turn`` and
  scored on each version of ``evaluation_turn`` and ``quarry_turn`` (balanced view; the
  datasets come from the cache, or are simulated: about 8 minutes of 2 cores for the
  whole-window ones).

Writes ``benchmarks/results/turn_exit.json``::

    python benchmarks/turn_exit.py [--runs 600] [--workers 2] [--cnn] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "turn_exit.json"
KINDS = ("training_turn", "quarry_turn")


def with_exit(spec, turn_exit: bool):
    """``spec`` with its runs' ``turn_exit`` set."""
    return replace(spec, run=replace(spec.run, turn_exit=bool(turn_exit)))


def timing(kind: str, runs: int, workers: int) -> dict:
    """Wall time and labels of ``runs`` runs of ``kind``, with and without the rule."""
    from travlib.sim.dataset import dataset_spec, generate_dataset

    out, labels = {}, {}
    for turn_exit in (False, True):
        spec = with_exit(dataset_spec(kind, n_runs=runs), turn_exit)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            ds = generate_dataset(spec, Path(tmp) / "ds", workers=workers, progress=False, recording=False)
            wall = time.perf_counter() - t0
            s = ds.samples.set_index("run_id")
            labels[turn_exit] = s["turnable"]
            key = "turn_exit" if turn_exit else "whole_window"
            ends = ds.runs()["end_reason"].value_counts()
            out[key] = {"wall_s": round(wall, 1), "samples": int(len(s)),
                        "turnable": round(float(s["turnable"].mean()), 4),
                        "end_reasons": {str(k): int(v) for k, v in ends.items()}}
    common = labels[False].index.intersection(labels[True].index)
    out["labels_differ"] = int((labels[False][common] != labels[True][common]).sum())
    out["labelled_runs_both"] = int(len(common))
    out["saved_fraction"] = round(1 - out["turn_exit"]["wall_s"] / out["whole_window"]["wall_s"], 3)
    return out


def turn_cnn_scores() -> dict:
    """The default turn CNN on each version of the turn datasets (balanced view, 1,000 bootstraps)."""
    from travlib.classify import evaluation_table, train_model, training_config
    from travlib.sim.dataset import cached_dataset, dataset_spec

    out = {}
    for turn_exit in (True, False):
        ds = {k: cached_dataset(with_exit(dataset_spec(k), turn_exit), progress=True)
              for k in ("training_turn", "evaluation_turn", "quarry_turn")}
        model = train_model("turn-cnn", [ds["training_turn"]], training_config("turn-cnn"), progress=False)
        table = evaluation_table({"turn CNN": model}, [ds["evaluation_turn"], ds["quarry_turn"]], n_boot=1000)
        table = table[table["view"] == "balanced"]
        out["turn_exit" if turn_exit else "whole_window"] = {
            row["dataset"]: {"n": int(row["n"]), "acc": round(float(row["acc"]), 3),
                             "auc": round(float(row["auc"]), 3),
                             "auc_95": [round(float(row["auc_lo"]), 3), round(float(row["auc_hi"]), 3)]}
            for _, row in table.iterrows()}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=600)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cnn", action="store_true", help="also train and score the turn CNN both ways")
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args()
    from travlib import current_profile

    result = {"profile": current_profile().name, "args": {"runs": args.runs, "workers": args.workers},
              "timing": {}}
    for kind in KINDS:
        result["timing"][kind] = timing(kind, args.runs, args.workers)
        print(kind, json.dumps(result["timing"][kind]), flush=True)
    if args.cnn:
        result["turn_cnn"] = turn_cnn_scores()
        print(json.dumps(result["turn_cnn"]), flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
