"""Train and write the shipped models: ``travlib/data/models/p3at_cnn.npz`` and ``p3at_turn_cnn.npz``.

The one command that reproduces them (about an hour on 2 cores at the paper profile, most
of it simulating the datasets if they are not cached yet)::

    TRAVLIB_PROFILE=paper .venv/bin/python tools/ship_models.py

It trains ``cnn`` on the profile's ``training`` dataset and ``turn-cnn`` on ``training_turn``
with :func:`travlib.classify.training_config` (the seed is the config's), scores them on
``evaluation`` (balanced view) and ``evaluation_turn`` / ``quarry_turn``, writes the scores
into the model cards and writes each model with a readable copy of its card
(``*.card.json``). A model trained on other data (``--training DIR`` ...) or at a smaller
profile must be marked ``--provisional "why"``: its card then says so.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "travlib" / "data" / "models"


def ship(kind: str, training, evaluation: list, out_dir: Path, provisional: str | None, n_boot: int,
         balance: str | None = None) -> dict:
    from dataclasses import replace

    from travlib.cache import write_json
    from travlib.classify import SHIPPED_FILES, evaluate, train_model, training_config
    from travlib.profiles import current_profile

    config = training_config(kind)
    if balance is not None:
        config = replace(config, split=replace(config.split, balance=balance))
    model = train_model(kind, [training], config, progress=True)
    res = evaluate(model, evaluation, balanced=True, n_boot=n_boot) if evaluation else {"datasets": {}}
    card = model.card
    card["name"] = f"shipped:{kind}"
    card["profile"] = current_profile().name
    card["metrics"]["evaluation"] = {"view": "balanced", **res["datasets"]}
    card["provisional"] = provisional is not None
    card["note"] = provisional or f"trained at the {current_profile().name} profile by tools/ship_models.py"
    path = out_dir / SHIPPED_FILES[kind]
    model.save(path)
    write_json(path.with_suffix(".card.json"), card)
    return {"kind": kind, "file": str(path), "size_bytes": path.stat().st_size,
            "evaluation": {k: {m: v.get(m) for m in ("n", "acc", "auc", "ece")}
                           for k, v in res["datasets"].items()}}


def main(argv=None) -> int:
    from travlib.classify import resolve_dataset

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kinds", nargs="+", default=["cnn", "turn-cnn"], choices=["cnn", "turn-cnn"])
    ap.add_argument("--training", default="training", help="dataset folder or name (default: training)")
    ap.add_argument("--evaluation", nargs="*", default=["evaluation"])
    ap.add_argument("--training-turn", default="training_turn")
    ap.add_argument("--evaluation-turn", nargs="*", default=["evaluation_turn", "quarry_turn"])
    ap.add_argument("--provisional", metavar="WHY", default=None,
                    help="mark the models provisional and say why (stand-ins, not the paper-profile models)")
    ap.add_argument("--n-boot", type=int, default=1000)
    ap.add_argument("--balance", choices=["view", "weights", "none"], default=None,
                    help="class balance of the training split (default: the config's, the balanced view)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    from travlib.profiles import current_profile

    if current_profile().name != "paper" and args.provisional is None:
        ap.error(f"profile {current_profile().name!r}: models not trained at the paper profile must be "
                 "marked --provisional WHY")
    for kind in args.kinds:
        train, evals = (args.training, args.evaluation) if kind == "cnn" else (args.training_turn,
                                                                               args.evaluation_turn)
        evals = [resolve_dataset(e, progress=True) for e in evals]
        train = resolve_dataset(train, progress=True)
        summary = ship(kind, train, evals, args.out, args.provisional, args.n_boot, args.balance)
        print(json.dumps(summary, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
