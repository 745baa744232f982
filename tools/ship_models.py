"""Train and write the shipped models: ``travlib/data/models/{robot}_cnn.npz`` and ``{robot}_turn_cnn.npz``.

The one command that reproduces the P3-AT's (the default ``--robot p3at``)::

    TRAVLIB_PROFILE=paper .venv/bin/python tools/ship_models.py

and the Husky's (at the default profile, so marked provisional)::

    .venv/bin/python tools/ship_models.py --robot husky --provisional "trained at the default profile"

What it does, for ``cnn`` on the profile's ``training`` dataset, then ``turn-cnn`` on
``training_turn`` (simulated first if the cache does not hold them):

1. :func:`travlib.classify.train_model` with :func:`travlib.classify.training_config` of the
   profile (seeded; at the paper profile the CNN draws 15,000 samples per epoch for at most
   100 epochs (the profile's ``cnn_epochs``) from the balanced view, with early stopping on the
   balanced view of the held-out terrains; the turn CNN makes full passes, at most 40 epochs,
   over every sample with class weights and the patch's 180-degree symmetry, in the frame of a
   counter-clockwise turn (clockwise turns mirrored; see ``TurnCNNConfig``)). A model already in
   the cache (same config, datasets and training procedure) is loaded instead.
2. Calibration is the config's default, ``"natural"``: a temperature and a bias fitted on every
   sample of the held-out terrains, their classes weighted to the natural class mix of all
   training samples (:mod:`travlib.classify._calibration`), the bias folded into
   ``net.fc2.bias[1]`` so that ``predict_proba == softmax(net(x) / temperature)[:, 1]``. The
   card records the method, ``T``, ``b``, the class mixes and the ECE before and after on the
   natural and the balanced validation view, and the same for every other method.
3. The traversability model's card gets its planning map (``card["planning"]``, the move
   probability of :mod:`travlib.classify._planning`, fitted on the arrival samples of the same
   held-out terrains).
4. Scores on ``evaluation`` (``evaluation_turn`` and ``quarry_turn``), written into the card:
   ``metrics.evaluation`` on the balanced view (Table I's protocol; what
   ``benchmarks/train_speed.py`` compares with), ``metrics.evaluation_natural`` on the natural
   class mix (ACC, AUC with bootstrap intervals over runs, ECE), and ``metrics.calibration``
   (mean P against the observed positive fraction and the ECE before and after calibration,
   per dataset and view).
5. Writes each model and a readable copy of its card (``*.card.json``) and prints one JSON
   line per model.

Time at the paper profile with the datasets cached, measured on 2 cores: 5 min 40 s for both
models before the turn datasets grew to 20,000 runs (the CNN stopped early after 20 epochs;
the rest is inference for the validation, the evaluation and the calibration table).
Simulating the paper-profile datasets when they are not cached takes hours.

``--refit-planning`` changes only the shipped traversability model's planning map
(``card["planning"]``, :mod:`travlib.classify._planning`): it loads the shipped model, fits the
map on the arrival samples of the same held-out terrains of the profile's ``training`` dataset
(the split of the model's own config), and with ``--rest-starts N`` on N starts from rest
simulated on each of those terrains too (half random, half backed against an obstacle:
:mod:`travlib.classify._rest_starts`; cached like any dataset), and writes model and card,
network and every other figure unchanged. The shipped cards are fitted without them (the
default 0): with 100 per terrain (590 starts for the P3-AT) the from-rest maps were better on
random and backed spawns of the evaluation terrains (``benchmarks/backed_starts.py``: ECE 0.083
-> 0.043 backed, 0.069 -> 0.050 random) and worse on the planner's own moves from rest
(``benchmarks/plan_check_lengths.py``: predicted 0.9853, observed 0.9752 over 1,452 edges, before
0.9804 / 0.9788; arrival-rate ECE 0.051 -> 0.063): a planner's robot at rest has just turned in
place, which a spawn has not. Training is deterministic (a retrain at the same
procedure reproduces the network bit for bit, checked when the planning map was introduced), so
this gives what a full run gives, in a few minutes instead of 40. A model trained on other data
(``--training DIR`` ...) or at a smaller profile must be marked ``--provisional "why"``: its card
then says so.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "travlib" / "data" / "models"


def ship(kind: str, training, evaluation: list, out_dir: Path, provisional: str | None, n_boot: int,
         balance: str | None = None, robot: str | None = None) -> dict:
    from dataclasses import replace

    from travlib.cache import write_json
    from travlib.classify import calibration_table, evaluate, shipped_file, train_model, training_config
    from travlib.profiles import current_profile
    from travlib.robot_spec import DEFAULT_ROBOT

    config = training_config(kind)
    if balance is not None:
        config = replace(config, split=replace(config.split, balance=balance))
    model = train_model(kind, [training], config, progress=True)
    natural, res, cal = {"datasets": {}}, {"datasets": {}}, None
    if evaluation:  # one pass of the model over each dataset serves both views and the calibration table
        p, raw = {}, {}
        natural = evaluate(model, evaluation, n_boot=n_boot, predictions=p, raw_predictions=raw)
        res = evaluate(model, evaluation, balanced=True, n_boot=n_boot, predictions=p)
        cal = calibration_table(model, evaluation, name=kind,
                                predictions={(kind, k): v for k, v in p.items()},
                                raw_predictions={(kind, k): v for k, v in raw.items()}).reset_index()
    card = model.card
    robot = robot or DEFAULT_ROBOT
    card["name"] = f"shipped:{kind}" if robot == DEFAULT_ROBOT else f"shipped:{robot}:{kind}"
    card["profile"] = current_profile().name
    card["metrics"]["evaluation"] = {"view": "balanced", **res["datasets"]}
    card["metrics"]["evaluation_natural"] = {"view": "natural", **natural["datasets"]}
    card["metrics"]["calibration"] = [] if cal is None else cal.to_dict(orient="records")
    card["provisional"] = provisional is not None
    card["note"] = provisional or f"trained at the {current_profile().name} profile by tools/ship_models.py"
    path = out_dir / shipped_file(kind, robot)
    model.save(path)
    write_json(path.with_suffix(".card.json"), card)
    c = card["calibration"] or {}
    return {"kind": kind, "file": str(path), "size_bytes": path.stat().st_size,
            "calibration": {k: c.get(k) for k in ("mode", "temperature", "bias", "validation", "ece")},
            "evaluation": {k: {m: v.get(m) for m in ("n", "acc", "auc", "ece")}
                           for k, v in res["datasets"].items()},
            "evaluation_natural": {k: {m: v.get(m) for m in ("n", "positive_fraction", "acc", "auc", "ece")}
                                   for k, v in natural["datasets"].items()}}


def refit_planning(training, out_dir: Path, robot: str | None = None, training_spec=None,
                   rest_starts: int = 0, workers: int | None = None) -> dict:
    """Fit the planning map of the shipped CNN again (module docstring) and write model and card; with
    ``rest_starts`` (per held-out terrain) and the training dataset's ``training_spec``, on the starts from
    rest simulated there too (:mod:`travlib.classify._rest_starts`)."""
    from travlib.cache import write_json
    from travlib.classify import make_split, shipped_file, shipped_model
    from travlib.classify._rest_starts import rest_starts_spec
    from travlib.classify._train import PROCEDURE_VERSION
    from travlib.sim.dataset import cached_dataset

    model = shipped_model("cnn", robot)
    split = make_split([training], model.config.split)
    starts = None
    if rest_starts:
        spec = rest_starts_spec(training_spec, split.val_groups, rest_starts)
        print(f"{len(spec.starts)} starts from rest on {len(set(s.terrain_index for s in spec.starts))} "
              "held-out terrains", file=sys.stderr)
        starts = cached_dataset(spec, workers=workers, progress=True)
    before = model.card.get("planning") or {}
    model.card.pop("planning", None)
    model._add_planning(split, rest_starts=starts)
    planning = model.card.get("planning") or {}
    note = model.card.get("note", "").split("; planning map refitted by")[0]   # the last refit says it
    model.card["note"] = (note + f"; planning map refitted by tools/ship_models.py "
                          f"--refit-planning (training procedure {PROCEDURE_VERSION})")
    path = out_dir / shipped_file("cnn", robot)
    model.save(path)
    write_json(path.with_suffix(".card.json"), model.card)
    return {"kind": "cnn", "file": str(path), "planning_n": planning.get("n"),
            "ece_after": planning.get("ece_after"), "ece_after_before_refit": before.get("ece_after"),
            "smooth": {k: v for k, v in (planning.get("smooth") or {}).items()
                       if k not in ("knots_p", "knots_q")}}


def main(argv=None) -> int:
    from travlib.classify import resolve_dataset
    from travlib.classify._rest_starts import REST_STARTS_PER_TERRAIN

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
    ap.add_argument("--robot", default=None, help="a registered robot (default: the default robot, p3at)")
    ap.add_argument("--refit-planning", action="store_true",
                    help="only fit the shipped CNN's planning map again (module docstring)")
    ap.add_argument("--rest-starts", type=int, default=0, metavar="N",
                    help="with --refit-planning: starts from rest simulated on each held-out terrain "
                         f"(default 0: the held-out runs' first poses only; {REST_STARTS_PER_TERRAIN} was "
                         "measured, module docstring)")
    ap.add_argument("--workers", type=int, default=None, help="simulation workers (default: the profile's)")
    args = ap.parse_args(argv)
    from travlib.profiles import current_profile

    if current_profile().name != "paper" and args.provisional is None:
        ap.error(f"profile {current_profile().name!r}: models not trained at the paper profile must be "
                 "marked --provisional WHY")
    if args.refit_planning:
        spec = None
        if args.rest_starts:
            from travlib.sim.dataset import DATASET_KINDS, dataset_spec

            if args.training not in DATASET_KINDS:
                ap.error("--rest-starts needs a named training dataset (its spec draws the starts)")
            spec = dataset_spec(args.training, **({} if args.robot is None else {"robot": args.robot}))
        summary = refit_planning(resolve_dataset(args.training, progress=True, robot=args.robot), args.out,
                                 args.robot, spec, args.rest_starts, args.workers)
        print(json.dumps(summary, sort_keys=True))
        return 0
    for kind in args.kinds:
        train, evals = (args.training, args.evaluation) if kind == "cnn" else (args.training_turn,
                                                                               args.evaluation_turn)
        evals = [resolve_dataset(e, progress=True, robot=args.robot) for e in evals]
        train = resolve_dataset(train, progress=True, robot=args.robot)
        summary = ship(kind, train, evals, args.out, args.provisional, args.n_boot, args.balance, args.robot)
        print(json.dumps(summary, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
