"""Chapter 4's grounding again, under the friction model the P3-AT would move to.

``benchmarks/steering_candidates.py`` found the candidate "Bullet's friction pyramid
(``friction_cone=False``) and a compliant tyre contact (1e4 N/m, 1e3 N s/m)" steering in every pose
and agreeing with the paper's Gazebo runs more often than production, with the torque, tyre friction
and lateral ratio that ``travlib fit-robot`` fitted under the cone. Before the P3-AT moves to it (every
P3-AT dataset and shipped model made again), this runs the same fit (:func:`travlib.recorded.fit_robot`:
coordinate descent over torque, friction, lateral ratio, tyre, contact and texture, 2 rounds, trained on
4 of the 8 published straight-run terrains and held out on the other 4, as
``benchmarks/gazebo_grounding.py`` does) from the candidate, so that the move takes the values fitted
under the physics it will run with.

Measured (December 2026): the fit moves friction to 0.85, the lateral ratio to 1.0, the contact to
``softer`` and the texture to 0, which raises the run agreement on its training terrains from 0.842 to
0.907 and *lowers* it on the held-out ones from 0.875 to 0.833 (score 1.253 -> 1.210): it fits the
training terrains' runs (9 more of 139 agree), not the physics. The candidate with the values
fitted under the cone holds out better than anything the fit found, and better than production after
its own fit (1.245); a move to the pyramid keeps them. The fit sees straight runs only, which say
little about the lateral ratio that turning depends on.

Writes ``benchmarks/results/pyramid_grounding.json``: what the fit changed, the run and label agreement
before and after on the training and the held-out terrains, and the production fit's figures beside
them (from ``benchmarks/results/gazebo_grounding.json``). About 25 min of 2 cores (1,529 s measured, another
job sharing the cores; the evaluations are cached, so a second run reads them in seconds and its
``wall_seconds`` says so)::

    python benchmarks/pyramid_grounding.py [--workers 2]

A script, not a test: nothing here changes the production robot.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "pyramid_grounding.json"
PRODUCTION = ROOT / "benchmarks" / "results" / "gazebo_grounding.json"

#: The candidate of ``benchmarks/steering_candidates.py`` ("pyramid + P3-AT compliant tyre").
CANDIDATE_ROBOT = {"wheel_contact_stiffness_npm": 1.0e4, "wheel_contact_damping_nspm": 1.0e3}
CANDIDATE_PHYSICS = {"friction_cone": False}


def _brief(figures: dict) -> dict:
    return {split: {k: figures[split][k] for k in ("rated", "run_agreement", "label_agreement", "score")}
            for split in ("train", "holdout")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()

    from travlib.recorded import PAPER_TERRAINS, fit_robot, paper_dataset
    from travlib.sim import get_robot

    t0 = time.perf_counter()
    straight = [paper_dataset(t) for t in PAPER_TERRAINS]
    robot = replace(get_robot("p3at"), **CANDIDATE_ROBOT)
    res = fit_robot([d.folder for d in straight], robot=robot, physics=dict(CANDIDATE_PHYSICS),
                    workers=args.workers, progress=True)
    d = res.to_dict()
    out = {
        "candidate": {"robot": CANDIDATE_ROBOT, "physics": CANDIDATE_PHYSICS},
        "changed": d["changed"],
        "physics": d["physics"],
        "train_terrains": [Path(p).name for p in d["train_terrains"]],
        "holdout_terrains": [Path(p).name for p in d["holdout_terrains"]],
        "before": d["before"],
        "after": d["after"],
        "brief": {"candidate_before_fit": _brief(d["before"]), "candidate_after_fit": _brief(d["after"])},
        "evaluations": d["evaluations"],
        "history": d["history"],
        "wall_seconds": round(time.perf_counter() - t0, 1),
    }
    if PRODUCTION.exists():
        prod = json.loads(PRODUCTION.read_text()).get("fits", {}).get("after")
        if prod:
            out["brief"]["production_after_its_fit"] = _brief(prod["after"])
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(out, indent=1, sort_keys=True, default=float) + "\n")
    print(json.dumps(out["brief"], indent=1))
    print(f"changed: {out['changed']}; wrote {RESULTS} in {out['wall_seconds']:.0f} s")


if __name__ == "__main__":
    main()
