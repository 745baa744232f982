"""The two robots' turn CNNs at the same profile (issue 19: "its turn CNN at least the P3-AT's").

The Husky's shipped turn CNN is trained at the default profile (3,000 turn runs); the P3-AT's at the
paper profile (20,000), so ``benchmarks/second_robot.py`` compares a default-profile model with a
paper-profile one. This script trains the P3-AT's turn CNN at the *current* profile by the same
procedure (:func:`travlib.classify.training_config`, its own ``training_turn``; calibration, which
ship_models adds, does not change an AUC) and scores it, the Husky's shipped turn CNN and the P3-AT's
shipped one on each robot's own ``evaluation_turn`` and ``quarry_turn`` (balanced view, bootstrap
intervals over runs).

Usage::

    python benchmarks/turn_same_profile.py --json benchmarks/results/turn_same_profile.json
    # about 25 minutes on 2 cores at the default profile with an empty cache (the turn datasets)

A script, not a test.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from second_robot import _row  # the same rows as the second robot's benchmark


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--n-boot", type=int, default=200)
    args = ap.parse_args(argv)

    from travlib import current_profile
    from travlib.classify import evaluate, resolve_dataset, shipped_model, train_model, training_config

    t0 = time.perf_counter()
    profile = current_profile()
    sets = ("evaluation_turn", "quarry_turn")
    data = {r: [resolve_dataset(n, progress=True, robot=r) for n in sets] for r in ("p3at", "husky")}
    p3at_train = resolve_dataset("training_turn", progress=True, robot="p3at")
    here = train_model("turn-cnn", [p3at_train], training_config("turn-cnn"), progress=True)
    models = {
        "p3at, trained here": here,
        "p3at, shipped (paper profile)": shipped_model("turn-cnn", "p3at"),
        "husky, shipped (default profile)": shipped_model("turn-cnn", "husky"),
    }
    out = {"profile": profile.name, "training_turn_runs": {"p3at": profile.turn_runs}, "scores": {}}
    for name, model in models.items():
        robot = name.split(",")[0]
        res = evaluate(model, data[robot], balanced=True, n_boot=args.n_boot)
        out["scores"][name] = {k: _row(v) for k, v in res["datasets"].items()}
        print(name, {k: round(v["auc"], 3) for k, v in res["datasets"].items()}, file=sys.stderr)
    husky = out["scores"]["husky, shipped (default profile)"]
    same = out["scores"]["p3at, trained here"]
    out["husky_at_least_p3at_same_profile"] = {k: bool(husky[k]["auc"] >= same[k]["auc"]) for k in sets}
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    text = json.dumps(out, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
