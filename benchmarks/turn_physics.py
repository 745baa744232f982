"""Does the friction model limit the turn CNN? The default-profile turn CNN under two physics settings.

``benchmarks/steering_candidates.py`` found that with pybullet's default friction cone the P3-AT's
tyres steer according to its heading in the world frame (90-degree period): a turn in place may
fail on flat ground heading 75 degrees and succeed heading 15. The turn CNN reads a patch rotated
into the robot's frame and cannot see the world heading, so that part of the label is noise to
it. This script builds the turn datasets of the current profile (``training_turn``,
``evaluation_turn``, ``quarry_turn``) with production physics and with ``--physics`` (default: the
friction pyramid, ``PhysicsConfig(friction_cone=False)``) and ``--robot`` (changes to the P3-AT's
tyres), trains a turn CNN on each training set
by the shipped procedure (:func:`travlib.classify.training_config`; no calibration, which does
not change an AUC) and scores both models on both physics' evaluation sets (balanced view,
bootstrap intervals over runs), with each set's turnable fraction.

Usage::

    python benchmarks/turn_physics.py --json benchmarks/results/turn_physics.json \\
        --robot '{"wheel_contact_stiffness_npm": 1e4, "wheel_contact_damping_nspm": 1e3}'
    # default profile: about 25 minutes of 2 cores with an empty cache (the six turn datasets)

A script, not a test.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from second_robot import _row  # the same rows as the second robot's benchmark


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--physics", default='{"friction_cone": false}',
                    help="PhysicsConfig fields of the candidate, as JSON (default: the friction pyramid)")
    ap.add_argument("--robot", default="{}",
                    help="changes to the P3-AT's RobotSpec of the candidate, as JSON (default: none)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--n-boot", type=int, default=200)
    args = ap.parse_args(argv)

    from travlib import current_profile
    from travlib.classify import evaluate, train_model, training_config
    from travlib.sim import RunConfig, get_robot
    from travlib.sim.dataset import cached_dataset, dataset_spec
    from travlib.sim.physics import PhysicsConfig

    t0 = time.perf_counter()
    profile = current_profile()
    candidate = PhysicsConfig(**json.loads(args.physics))
    robot = replace(get_robot("p3at"), **json.loads(args.robot))
    settings = {"production": None, "candidate": RunConfig(robot=robot, physics=candidate)}
    sets = ("evaluation_turn", "quarry_turn")
    data, models, build_s = {}, {}, {}
    for name, run in settings.items():
        extra = {} if run is None else {"run": run, "robot": run.robot}
        data[name] = {k: cached_dataset(dataset_spec(k, **extra), progress=True)
                      for k in ("training_turn", *sets)}
        build_s[name] = {k: ds.meta.get("wall_seconds") for k, ds in data[name].items()}
        t = time.perf_counter()
        models[name] = train_model("turn-cnn", [data[name]["training_turn"]], training_config("turn-cnn"),
                                   progress=True)
        build_s[name]["train_turn_cnn"] = round(time.perf_counter() - t, 1)
    out: dict = {"profile": profile.name, "candidate_physics": json.loads(args.physics),
                 "candidate_robot_changes": json.loads(args.robot),
                 "turn_runs": {"training": profile.turn_runs, "evaluation": profile.turn_eval_runs},
                 "turnable_fraction": {name: {k: round(float(ds.labels.mean()), 4) for k, ds in d.items()}
                                       for name, d in data.items()},
                 "seconds": build_s, "scores": {}}
    for m_name, model in models.items():
        for d_name in settings:
            res = evaluate(model, [data[d_name][k] for k in sets], balanced=True, n_boot=args.n_boot)
            key = f"model {m_name}, data {d_name}"
            out["scores"][key] = {k: _row(v) for k, v in res["datasets"].items()}
            print(key, {k: round(v["auc"], 3) for k, v in res["datasets"].items()}, file=sys.stderr,
                  flush=True)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    text = json.dumps(out, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
