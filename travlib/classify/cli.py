"""Command line of :mod:`travlib.classify`: ``travlib train`` and ``travlib evaluate``.

::

    travlib train --kind cnn|turn-cnn|hog-rf|geometric|baseline --data DATASET... --out MODEL
                  [--seed S] [--epochs N] [--optimizer adadelta|adam] [--balance view|weights|none]
                  [--val-by terrain|run] [--calibration natural|natural-validation|balanced-temperature|none]
                  [--no-cache] [--robot NAME|FILE] [--json]
    travlib evaluate [--model MODEL] --data DATASET... [--balanced] [--n-boot N] [--json]

``DATASET`` is a folder written by ``travlib simulate`` or a named dataset of the profile
(``training``, ``evaluation``, ``quarry``, ..., ``*_turn``; generated and cached if missing).
``train --json`` prints one line with ``kind, out, label_kind, n_train, n_val, val_acc,
val_auc, calibration, temperature, bias, val_positive_fraction_natural, training_wall_s,
data_hash``. ``--calibration`` (the CNN kinds, ``hog-rf``, ``geometric``): ``natural``
(default: temperature and bias on the validation split, weighted to the natural class mix
of the training data), ``natural-validation`` (the validation split's own mix),
``balanced-temperature`` (temperature only, on the balanced validation view) or ``none``.
``evaluate`` uses the shipped model by default (the turnability model for turn datasets),
scores the natural class mix (``--balanced``: the class-balanced view, as Table I) and prints
a table; ``--json`` prints one line ``{"model": ..., "view": ..., "datasets": {NAME: {"n",
"acc", "auc", "acc_ci", "auc_ci", "ece", ...}}}`` (``"auc": null`` with an ``auc_note`` for a
single-class dataset).
A bad model file or a dataset the model does not fit is one line on stderr, exit status 2, and so
is, with ``train --robot``, a dataset simulated with another robot.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace


def _cmd_train(args: argparse.Namespace) -> int:
    from ..cache import atomic_path
    from ._data import SplitConfig
    from ._train import train_model, training_config

    changes = {}
    if args.seed is not None:
        changes["seed"] = args.seed
    cfg = training_config(args.kind, **changes)
    if args.calibration is not None:
        if not hasattr(cfg, "calibration"):
            from ..errors import ModelError

            raise ModelError(f"--calibration applies to cnn, turn-cnn, hog-rf and geometric, not {args.kind}")
        cfg = replace(cfg, calibration=args.calibration)
    if args.epochs is not None or args.optimizer is not None:
        if not hasattr(cfg, "max_epochs"):
            from ..errors import ModelError

            raise ModelError(f"--epochs and --optimizer apply to the CNN kinds, not {args.kind}")
        cfg = replace(cfg, **({"max_epochs": args.epochs} if args.epochs is not None else {}),
                      **({"optimizer": args.optimizer} if args.optimizer is not None else {}))
    split = cfg.split
    split_changes = {k: v for k, v in (("balance", args.balance), ("val_by", args.val_by)) if v is not None}
    if args.seed is not None:
        split_changes["seed"] = args.seed
    if split_changes:
        cfg = replace(cfg, split=SplitConfig(**{**split.__dict__, **split_changes}))
    datasets = list(args.data)
    if args.robot is not None:   # every dataset must be this robot's
        from ..robot_spec import require_same_robot
        from ..sim.run_config import robot_from_arg
        from ._data import resolve_dataset, robot_spec_of

        want, _ = robot_from_arg(args.robot)
        datasets = [resolve_dataset(d, progress=not args.json) for d in datasets]
        for name, ds in zip(args.data, datasets, strict=True):
            require_same_robot(robot_spec_of(ds.meta), want, f"dataset {name}")
    model = train_model(args.kind, datasets, cfg, progress=not args.json, cache=not args.no_cache)
    with atomic_path(args.out) as tmp:
        model.save(tmp)
    card = model.card
    val = card.get("metrics", {}).get("val", {})
    out = {"kind": model.kind, "out": str(args.out), "label_kind": model.label_kind, "robot": model.robot,
           "n_train": card["training"]["n_train"], "n_val": card["training"]["n_val"],
           "val_by": card["training"]["val_by"], "balance": card["training"]["balance"],
           "val_acc": val.get("acc"), "val_auc": val.get("auc"),
           "calibration": (card.get("calibration") or {}).get("mode"),
           "temperature": getattr(model, "temperature", None),
           "bias": (card.get("calibration") or {}).get("bias"),
           "val_positive_fraction_natural": card["training"].get("val_natural_positive_fraction"),
           "training_wall_s": card.get("training_wall_s"),
           "data_hash": card["training"]["data_hash"]}
    if args.json:
        print(json.dumps(out, sort_keys=True))
    else:
        auc = "-" if out["val_auc"] is None else f"{out['val_auc']:.3f}"
        acc = "-" if out["val_acc"] is None else f"{out['val_acc']:.3f}"
        print(f"{args.out}: {model.kind} ({model.label_kind}) trained on {out['n_train']} samples, "
              f"validation by {out['val_by']} on {out['n_val']}: ACC {acc}, AUC {auc}")
    return 0


def _fmt(v, digits=3) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from ._data import resolve_dataset
    from ._evaluate import evaluate
    from ._files import load_model

    model = load_model(args.model) if args.model else None
    datasets = [resolve_dataset(d, progress=not args.json) for d in args.data]
    res = evaluate(model, datasets, balanced=args.balanced, n_boot=args.n_boot,
                   name=str(args.model) if args.model else None)
    if args.json:
        print(json.dumps(res, sort_keys=True))
        return 0
    print(f"model: {res['model']}   view: {res['view']}   (95 % intervals: bootstrap over runs)")
    print(f"{'dataset':<18} {'n':>7} {'runs':>5} {'pos':>6} {'ACC':>6} {'ACC 95%':>15} {'AUC':>6} "
          f"{'AUC 95%':>15} {'ECE':>6}")
    for name, r in res["datasets"].items():
        aci = "-" if r["acc_ci"] is None else f"[{r['acc_ci'][0]:.3f}, {r['acc_ci'][1]:.3f}]"
        uci = "-" if r["auc_ci"] is None else f"[{r['auc_ci'][0]:.3f}, {r['auc_ci'][1]:.3f}]"
        print(f"{name:<18} {r['n']:>7} {r['runs']:>5} {_fmt(r['positive_fraction'], 2):>6} "
              f"{_fmt(r['acc']):>6} {aci:>15} {_fmt(r['auc']):>6} {uci:>15} {_fmt(r['ece']):>6}")
        if r.get("auc_note"):
            print(f"{'':<18} AUC undefined: {r['auc_note']}")
    return 0


def register(subparsers) -> None:
    """Add the ``train`` and ``evaluate`` commands."""
    from ._calibration import CALIBRATIONS

    kinds = ["cnn", "turn-cnn", "hog-rf", "geometric", "baseline"]
    p = subparsers.add_parser("train", help="train a traversability (or turnability) classifier",
                              description="Train a classifier of the given kind on one or more datasets "
                                          "(folders written by `travlib simulate` or named datasets of the "
                                          "profile) and write the model file. Trained models are cached.")
    p.add_argument("--kind", required=True, choices=kinds, help="which classifier")
    p.add_argument("--data", required=True, nargs="+", metavar="DATASET", help="training datasets")
    p.add_argument("--out", required=True, metavar="MODEL", help="model file to write (.npz)")
    p.add_argument("--seed", type=int, default=None, help="seed of the model and of the split")
    p.add_argument("--epochs", type=int, default=None, help="most epochs (CNN kinds; default: the profile's)")
    p.add_argument("--optimizer", choices=["adadelta", "adam"], default=None,
                   help="CNN optimizer (default: adadelta, the paper's)")
    p.add_argument("--balance", choices=["view", "weights", "none"], default=None,
                   help="class balance: the balanced view (default), class weights, or none")
    p.add_argument("--val-by", choices=["terrain", "run"], default=None,
                   help="hold out whole terrains (default) or runs for validation")
    p.add_argument("--calibration", choices=list(CALIBRATIONS),
                   default=None, help="calibration on the validation split: temperature and bias for the "
                   "training data's natural class mix (default) or the validation split's own, temperature "
                   "on its balanced view, or none")
    p.add_argument("--no-cache", action="store_true", help="train even if the cache has this model")
    p.add_argument("--robot", metavar="NAME|FILE", default=None,
                   help="refuse datasets simulated with another robot (a registered name or a robot file)")
    p.add_argument("--json", action="store_true", help="print one line of JSON (no progress bar)")
    p.set_defaults(func=_cmd_train)

    p = subparsers.add_parser("evaluate", help="score a classifier on datasets (ACC, AUC, ECE)",
                              description="Score a model (default: the shipped one; the turnability model "
                                          "for turn datasets) on datasets: ACC and AUC with 95 %% bootstrap "
                                          "intervals over runs, and the expected calibration error.")
    p.add_argument("--model", default=None, metavar="MODEL", help="model file (default: the shipped model)")
    p.add_argument("--data", required=True, nargs="+", metavar="DATASET", help="datasets to score")
    p.add_argument("--balanced", action="store_true", help="score the class-balanced view (as Table I)")
    p.add_argument("--n-boot", type=int, default=1000, metavar="N",
                   help="bootstrap replicates (default 1000)")
    p.add_argument("--json", action="store_true", help="print one line of JSON")
    p.set_defaults(func=_cmd_evaluate)
