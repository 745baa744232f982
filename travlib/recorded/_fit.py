"""Fitting the robot to recorded runs (``travlib fit-robot``).

:func:`fit_robot` searches a few parameters that decide where the robot stops
(:data:`FIT_PARAMS`: wheel torque limit, tyre friction and its lateral ratio, the wheel's
collision shape, the tyre-ground contact model, the ground's texture and the heightfield's
resolution) for the values under which travlib's robot, replayed from the recorded poses
(:func:`~travlib.recorded.replay`), agrees best with the recorded runs. The terrains are split
in two: the search sees only the *training* terrains; the *held-out* ones measure, before and
after, whether what was fitted holds elsewhere.

Search
    Coordinate descent from the base robot: for each parameter in turn, every candidate value
    is replayed (the others fixed) and the best kept; rounds repeat until a round changes
    nothing (at most ``rounds``). Each evaluation is remembered in the cache (a resumed fit
    replays nothing twice).

Score (higher is better), over the training terrains, each terrain weighing the same
    ``mean(label agreement) + 0.5 mean(run agreement) - mean(|non-traversable fraction
    recorded - simulated|)``.

The result is a robot file (``base`` = the base robot, the changed values, and a ``[physics]``
table for the texture and heightfield) and a report with the figures before and after.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import TravlibError
from ..robot_spec import TYRE_CANDIDATES
from ._paper import PAPER_ROBOT

#: Wheel collision shapes the ``wheel`` parameter tries: (radius, width) of the cylinder, or the
#: sphere ring of the current tyre (the sourced tyres live beside the robots' specs).
WHEELS = dict(TYRE_CANDIDATES)
#: Contact models the ``contact`` parameter tries: (stiffness N/m, damping N s/m) or rigid.
CONTACTS = {"rigid": (None, None), "soft": (1.0e5, 300.0), "softer": (3.0e4, 150.0)}

#: The parameters ``--params`` may name, with their candidate values.
FIT_PARAMS = {
    "torque": (1.5, 2.0, 2.5, 3.5, 5.0, 10.0),
    "friction": (0.5, 0.6, 0.7, 0.85, 1.0),
    "lateral": (0.3, 0.5, 0.75, 1.0),
    "wheel": tuple(WHEELS),
    "contact": tuple(CONTACTS),
    "roughness": (0.0, 0.002, 0.004, 0.006),
    "heightfield": (1, 2),
}
DEFAULT_PARAMS = ("torque", "friction", "lateral", "wheel", "contact", "roughness")


@dataclass(frozen=True)
class Candidate:
    """A robot and physics options under trial (the values of :data:`FIT_PARAMS`)."""

    values: tuple  # ((param, value), ...)

    def get(self, name: str):
        return dict(self.values)[name]

    def with_value(self, name: str, value) -> Candidate:
        d = dict(self.values)
        d[name] = value
        return Candidate(tuple(sorted(d.items())))


def current_values(robot, physics) -> dict:
    """The values of :data:`FIT_PARAMS` that ``robot`` and ``physics`` have now."""
    wheel = next((k for k, v in WHEELS.items() if v == (robot.wheel_radius_m, robot.wheel_width_m)), None)
    if physics.wheel_shape == "sphere_ring":
        wheel = "sphere_ring"
    contact = next(
        (
            k
            for k, v in CONTACTS.items()
            if v == (robot.wheel_contact_stiffness_npm, robot.wheel_contact_damping_nspm)
        ),
        None,
    )
    return {
        "torque": robot.max_wheel_torque_nm,
        "friction": robot.wheel_friction,
        "lateral": robot.wheel_lateral_friction_ratio,
        "wheel": wheel or "own",
        "contact": contact or "own",
        "roughness": physics.ground_roughness_m,
        "heightfield": physics.heightfield_downsample,
    }


def apply(candidate: Candidate, robot, physics):
    """The robot and physics of ``candidate`` (changing a wheel's radius moves everything above
    the axle with it, so the chassis keeps its height over the wheels)."""
    values = dict(candidate.values)
    r_changes: dict = {}
    p_changes: dict = {}
    if "torque" in values:
        r_changes["max_wheel_torque_nm"] = float(values["torque"])
    if "friction" in values:
        r_changes["wheel_friction"] = float(values["friction"])
    if "lateral" in values:
        r_changes["wheel_lateral_friction_ratio"] = float(values["lateral"])
    if "contact" in values and values["contact"] != "own":
        k, c = CONTACTS[values["contact"]]
        r_changes.update(wheel_contact_stiffness_npm=k, wheel_contact_damping_nspm=c)
    if "wheel" in values and values["wheel"] != "own":
        shape = WHEELS[values["wheel"]]
        p_changes["wheel_shape"] = "sphere_ring" if shape is None else "cylinder"
        if shape is not None:
            r, w = shape
            dr = r - robot.wheel_radius_m
            r_changes.update(
                wheel_radius_m=r,
                wheel_width_m=w,
                base_height_m=robot.base_height_m + dr,
                ground_clearance_m=robot.ground_clearance_m + dr,
                height_m=robot.height_m + dr,
                width_m=robot.track_width_m + w,
                max_wheel_speed_radps=max(robot.max_wheel_speed_radps, 0.5 / r),
            )
    if "roughness" in values:
        p_changes["ground_roughness_m"] = float(values["roughness"])
    if "heightfield" in values:
        p_changes["heightfield_downsample"] = int(values["heightfield"])
    return replace(robot, **r_changes), replace(physics, **p_changes)


def score(report: dict) -> float:
    """The search's score of a replay report (module docstring)."""
    per = [v for v in report["per_terrain"].values() if v.get("rated")]
    if not per:
        return float("-inf")
    lab = sum(v["label_agreement"] or 0.0 for v in per) / len(per)
    run = sum(v["run_agreement"] or 0.0 for v in per) / len(per)
    gap = sum(
        abs(
            (v["non_traversable_fraction"]["recorded"] or 0.0)
            - (v["non_traversable_fraction"]["simulated"] or 0.0)
        )
        for v in per
    ) / len(per)
    return lab + 0.5 * run - gap


def split_terrains(dirs, holdout=None) -> tuple[list, list]:
    """Training and held-out recorded datasets: ``holdout`` names terrains (or dataset names) to
    hold out; default every second one in name order."""
    from ..sim.dataset import load_dataset

    named = sorted((load_dataset(d).meta["terrains"][0]["name"], str(d)) for d in dirs)
    if len(named) < 2:
        raise TravlibError(
            "fit-robot needs recorded runs of at least two terrains (one to fit, one to check)"
        )
    if holdout:
        wanted = set(holdout)
        test = [d for n, d in named if n in wanted or n.removeprefix("gazebo_") in wanted]
        found = {n for n, _ in named if n in wanted or n.removeprefix("gazebo_") in wanted}
        missing = wanted - found - {n.removeprefix("gazebo_") for n in found}
        if missing:
            raise TravlibError(f"--holdout names terrains not in the data: {', '.join(sorted(missing))}")
    else:
        test = [d for i, (_, d) in enumerate(named) if i % 2 == 1]
    train = [d for _, d in named if d not in test]
    if not train or not test:
        raise TravlibError("fit-robot needs at least one training and one held-out terrain")
    return train, test


@dataclass
class FitResult:
    """What :func:`fit_robot` found: the fitted robot and physics options, and the figures."""

    robot: object
    physics: dict
    changed: dict
    before: dict
    after: dict
    history: list
    train: list
    holdout: list
    seconds: float

    def to_dict(self) -> dict:
        return {
            "robot": self.robot.name,
            "changed": self.changed,
            "physics": self.physics,
            "train_terrains": self.train,
            "holdout_terrains": self.holdout,
            "before": self.before,
            "after": self.after,
            "evaluations": len(self.history),
            "history": self.history,
            "wall_seconds": round(self.seconds, 1),
        }


def _figures(report: dict) -> dict:
    keep = ("rated", "run_agreement", "label_agreement", "non_traversable_fraction", "disagreements")
    return {
        **{k: report[k] for k in keep},
        "score": round(score(report), 4),
        "per_terrain": {t: {k: v[k] for k in keep} for t, v in report["per_terrain"].items()},
    }


def fit_robot(
    recorded_dirs,
    *,
    robot=PAPER_ROBOT,
    physics: dict | None = None,
    params=DEFAULT_PARAMS,
    holdout=None,
    rounds: int = 2,
    start_s: float = 2.0,
    workers: int | None = None,
    scheduler=None,
    progress: bool = True,
) -> FitResult:
    """Fit ``robot``'s parameters ``params`` to the recorded datasets ``recorded_dirs`` (module docstring).

    Returns
    -------
    FitResult
        ``before`` / ``after``: figures of the base and the fitted robot on the training and the
        held-out terrains (``{"train": ..., "holdout": ...}``).
    """
    from tqdm import tqdm

    from ..cache import entry_path
    from ..config import config_hash
    from ..sim.physics import PhysicsConfig
    from ..sim.robots import get_robot
    from ._replay import replay

    t0 = time.perf_counter()
    unknown = [p for p in params if p not in FIT_PARAMS]
    if unknown or not params:
        raise TravlibError(
            f"unknown fit parameter{'s' if len(unknown) > 1 else ''} {', '.join(unknown) or '(none)'}; "
            f"known: {', '.join(FIT_PARAMS)}"
        )
    base_robot = get_robot(robot)
    base_physics = replace(PhysicsConfig(), **(physics or {}))
    train, test = split_terrains(recorded_dirs, holdout)
    from ..sim.dataset import load_dataset

    hashes = {d: load_dataset(d).meta["config_hash"] for d in recorded_dirs}
    log_dir = entry_path(
        "robot_fit",
        {"data": sorted(hashes.values()), "robot": base_robot, "physics": base_physics, "start_s": start_s},
    )
    log_dir.mkdir(parents=True, exist_ok=True)
    log_file = log_dir / "evaluations.jsonl"
    memo = {}
    if log_file.exists():
        for line in log_file.read_text().splitlines():
            e = json.loads(line)
            memo[(e["key"], e["split"])] = e["report"]

    def evaluate(cand: Candidate, split: str) -> dict:
        r, ph = apply(cand, base_robot, base_physics)
        key = config_hash({"robot": r, "physics": ph})
        if (key, split) in memo:
            return memo[(key, split)]
        dirs = train if split == "train" else test
        with tempfile.TemporaryDirectory(prefix="travlib-fit-") as tmp:
            rep = replay(
                dirs,
                Path(tmp) / "replay",
                start_s=start_s,
                robot=r,
                physics=ph,
                workers=workers,
                scheduler=scheduler,
                progress=False,
                recording=False,
                patches=False,
            ).to_dict()
        rep = {
            k: rep[k]
            for k in (
                "rated",
                "run_agreement",
                "label_agreement",
                "non_traversable_fraction",
                "disagreements",
                "per_terrain",
                "runs",
                "skipped_by_reason",
            )
        }
        memo[(key, split)] = rep
        with open(log_file, "a") as fh:
            fh.write(
                json.dumps({"key": key, "split": split, "values": dict(cand.values), "report": rep}) + "\n"
            )
        return rep

    start = Candidate(
        tuple(sorted((p, v) for p, v in current_values(base_robot, base_physics).items() if p in params))
    )
    n_evals = rounds * sum(len(FIT_PARAMS[p]) for p in params) + 2
    bar = tqdm(total=n_evals, desc="fit-robot", unit="replay", disable=None if progress else True)
    history = []
    best, best_score = start, score(evaluate(start, "train"))
    bar.update(1)
    history.append({"values": dict(best.values), "score": round(best_score, 4)})
    for _ in range(rounds):
        changed = False
        for p in params:
            for v in FIT_PARAMS[p]:
                cand = best.with_value(p, v)
                s = score(evaluate(cand, "train"))
                bar.update(1)
                history.append({"values": dict(cand.values), "score": round(s, 4)})
                if s > best_score + 1e-6:
                    best, best_score, changed = cand, s, True
            bar.set_postfix(score=f"{best_score:.3f}")
        if not changed:
            break
    before = {"train": _figures(evaluate(start, "train")), "holdout": _figures(evaluate(start, "holdout"))}
    after = {"train": _figures(evaluate(best, "train")), "holdout": _figures(evaluate(best, "holdout"))}
    bar.close()
    fitted, fitted_physics = apply(best, base_robot, base_physics)
    changed_values = {p: v for p, v in best.values if dict(start.values).get(p) != v}
    fitted = replace(
        fitted,
        name=f"{base_robot.name}-fitted",
        description=f"{base_robot.name} fitted to recorded runs ({', '.join(params)})",
    )
    ph_changes = {
        f.name: getattr(fitted_physics, f.name)
        for f in dataclasses.fields(fitted_physics)
        if getattr(fitted_physics, f.name) != getattr(PhysicsConfig(), f.name)
    }
    return FitResult(
        robot=fitted,
        physics=ph_changes,
        changed=changed_values,
        before=before,
        after=after,
        history=history,
        train=[str(d) for d in train],
        holdout=[str(d) for d in test],
        seconds=time.perf_counter() - t0,
    )


def write_fit(result: FitResult, out, base: str = PAPER_ROBOT) -> Path:
    """Write the fitted robot file ``out`` (TOML) and ``<out>.json`` with the report."""
    from ..cache import atomic_write
    from ..sim.robots import save_robot_file

    out = Path(out)
    b, a = result.before, result.after
    comment = (
        f"fitted by travlib fit-robot on {len(result.train)} terrains, checked on {len(result.holdout)}\n"
        f"held-out run agreement {b['holdout']['run_agreement']} -> {a['holdout']['run_agreement']}, "
        f"label agreement {b['holdout']['label_agreement']} -> {a['holdout']['label_agreement']}"
    )
    save_robot_file(result.robot, out, physics=result.physics, base=base, comment=comment)
    with atomic_write(out.with_suffix(out.suffix + ".json"), "w") as fh:
        json.dump(result.to_dict(), fh, indent=2, sort_keys=True, default=str)
    return out
