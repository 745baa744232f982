"""Speed and fidelity of travlib's production physics against the high-fidelity reference.

Runs the SAME random straight runs (start poses drawn with a fixed seed on the
training terrains of :func:`travlib.terrain.generate_set`, or on numpy test
terrains when that is not available) with

* ``reference``: :meth:`travlib.sim.PhysicsConfig.reference` (240 Hz, 50 solver
  iterations, cylinder wheels, the whole 512 x 512 heightfield), and
* ``production``: ``PhysicsConfig()`` (the defaults),

plus ``reference_tiles`` (the reference with its heightfield built in tiles: a change
that only perturbs round-off, to show how chaotic the reference itself is near the
threshold) and any ``--candidate`` settings, and prints side by side:

* simulated robot-seconds per second per core, from each run's process CPU
  time (``x RT/core (cpu)``, robust to other load on the machine) and from its
  wall time (``x RT/core (wall)``; each worker is one process on one core);
  the simulated seconds are the driving time, settling excluded, while the
  times include building the world and settling;
* label agreement with the reference on the same runs: the paper's label
  (traversable iff the displacement from ``t`` to ``t + 1 s`` projected on the
  heading at ``t`` exceeds 0.12 m; 20 Hz samples; the last 1 s dropped, or, for a run
  that flipped or fell, non-traversable: :func:`travlib.sim.labels.traversability_labels`),
  compared sample by sample on the samples both runs have, over the runs
  that neither setting excluded (physics failures); also how often the end reasons agree.
  Agreement is split by the reference's class and into *clear* samples (reference
  progress more than ``--clear-margin`` = 3 cm from d) and *marginal* ones;
* the same agreement on *one-second windows* (``window_*`` figures): every other setting
  restarted from every ``--window-every``-th recorded state of the reference's straight runs
  (pose and velocities, :func:`travlib.sim.simulate_run` with ``state=``) and driven for
  T = 1 s, its label compared with the reference's label of that state. This is the
  fidelity of a label (what happens in the next second from one state), free of the
  divergence of whole runs: over 20 s a run that gets over an obstacle in one setting and
  stays in the other differs in every later sample, which is why the reference built in
  tiles agrees with itself on only 96-97 % of the clear samples of whole runs and on
  98-100 % of the windows.

The runs follow the datasets' protocol (``RunConfig()`` defaults: 20 s straight runs,
start poses where the footprint can rest).

Usage::

    python benchmarks/sim_speed.py                   # 40 runs, 2 workers
    python benchmarks/sim_speed.py --runs 8 --json out.json
    python benchmarks/sim_speed.py --candidate timestep_s=0.025,solver_iterations=50
    python benchmarks/sim_speed.py --runs 60 --reuse earlier.json --candidate ...  # only what is new
    python benchmarks/sim_speed.py --runs 40 --candidate heightfield_downsample=2,timestep_s=1/40 \
        --candidate-name "40 Hz, 1/2 res (previous production)" --candidate timestep_s=1/40 \
        --candidate-name "40 Hz, full res" --json run.json \
        --results benchmarks/results/sim_speed.json     # the committed figures, chapter 2 reads them

This is a script, not a test: it takes minutes (the reference runs at a few
times real time).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from travlib.heightmap import Heightmap
from travlib.sim import (
    FAILURE_REASONS,
    PhysicsConfig,
    RunConfig,
    is_turnable,
    sample_start_pose,
    simulate_run,
    turn_window_s,
    turned_angle_rad,
)
from travlib.sim.labels import LabelConfig, traversability_labels

LABELS = LabelConfig()


# ------------------------------------------------------------------- terrains
def _blur(z: np.ndarray, sigma_px: float) -> np.ndarray:
    """Separable gaussian blur with wrap-around (numpy only)."""
    r = int(3 * sigma_px) + 1
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_px) ** 2)
    k /= k.sum()
    for axis in (0, 1):
        z = sum(w * np.roll(z, s, axis=axis) for s, w in zip(range(-r, r + 1), k, strict=True))
    return z


def numpy_terrains(n_px: int = 512, resolution_m: float = 10.0 / 512, seed: int = 0) -> list[Heightmap]:
    """Test terrains without travlib.terrain: flat, steps, a wall, smooth bumps, hills."""
    rng = np.random.default_rng(seed)
    c = (np.arange(n_px) + 0.5) * resolution_m
    x, y = np.meshgrid(c, c)
    flat = np.zeros((n_px, n_px))
    steps = 0.05 * np.floor(x / 1.5) * (np.sin(y) > 0) + 0.08 * (np.floor(y / 2.0) % 2)
    wall = np.where((np.abs(x - 5.0) < 0.1) | (np.abs(y - 6.0) < 0.1), 0.30, 0.0)
    bumps = _blur(rng.normal(size=(n_px, n_px)), 8.0)
    bumps *= 0.15 / (bumps.max() - bumps.min())
    hills = (0.4 * np.sin(x / 1.3) * np.cos(y / 1.7) + 0.2 * np.sin(x / 0.5 + 2 * y / 0.9)
             + 0.05 * np.sin(3 * x + 5 * y))
    return [Heightmap(z.astype(np.float32), resolution_m, name=name)
            for name, z in [("flat", flat), ("steps", steps), ("wall", wall), ("bumps", bumps),
                            ("hills", hills)]]


def load_terrains(source: str) -> list[Heightmap]:
    """The training set if ``source == "training"`` and travlib.terrain is importable, else numpy ones."""
    if source == "training":
        try:
            from travlib.terrain import generate_set
        except ImportError:
            print("travlib.terrain.generate_set not available: using numpy terrains", file=sys.stderr)
        else:
            return generate_set("training")
    return numpy_terrains()


# ----------------------------------------------------------------------- runs
_TERRAINS: list[Heightmap] = []


def _init_worker(source: str) -> None:
    _TERRAINS[:] = load_terrains(source)


def _run_one(task: tuple) -> dict:
    setting, physics_dict, terrain_index, pose, mode, config_dict = task
    config = RunConfig.from_dict({**config_dict, "physics": physics_dict})
    result = simulate_run(_TERRAINS[terrain_index], pose, config, mode=mode)
    out = {"setting": setting, "mode": mode, "terrain": _TERRAINS[terrain_index].name, "pose": pose,
           "end_reason": result.end_reason, "excluded": result.excluded,
           "sim_time_s": result.sim_time_s, "cpu_time_s": result.cpu_time_s,
           "wall_time_s": result.wall_time_s}
    if mode == "straight":
        progress, labels = traversability_labels(result.poses, LABELS,
                                                 failed=result.end_reason in FAILURE_REASONS)
        known = ~np.isnan(progress)
        out["labels"] = labels[known].tolist()
        out["progress_m"] = np.round(progress[known], 4).tolist()
        if setting == "reference":     # the states the one-second windows restart from
            out["states"] = np.round(result.poses.to_numpy()[known], 7).tolist()
    else:
        out["turned_deg"] = round(math.degrees(turned_angle_rad(result.poses, turn_window_s(config))), 2)
        out["labels"] = [is_turnable(result)]
    return out


def _window_one(task: tuple) -> dict:
    """One-second windows restarted from recorded reference states under one setting."""
    setting, physics_dict, terrain_index, run_index, samples, states, config_dict = task
    config = RunConfig.from_dict({**config_dict, "physics": physics_dict,
                                  "max_duration_s": LABELS.horizon_s})
    cpu0 = time.process_time()
    progress, labels, sim_s = [], [], 0.0
    for row in states:
        result = simulate_run(_TERRAINS[terrain_index], None, config, state=row)
        sim_s += result.sim_time_s
        p, lab = traversability_labels(result.poses, LABELS, failed=result.end_reason in FAILURE_REASONS)
        known = not result.excluded and bool(len(p)) and not np.isnan(p[0])
        progress.append(round(float(p[0]), 4) if known else None)
        labels.append(bool(lab[0]) if known else None)
    return {"setting": setting, "run": run_index, "samples": samples, "labels": labels,
            "progress_m": progress, "sim_time_s": sim_s, "cpu_time_s": time.process_time() - cpu0}


def parse_candidate(text: str) -> PhysicsConfig:
    """``"timestep_s=1/40,solver_iterations=50"`` -> PhysicsConfig (fractions allowed)."""
    base = PhysicsConfig()
    changes = {}
    for item in filter(None, text.split(",")):
        key, _, value = item.partition("=")
        current = getattr(base, key.strip())
        if isinstance(current, bool):
            changes[key.strip()] = value.strip().lower() in ("1", "true", "yes")
        elif isinstance(current, int):
            changes[key.strip()] = int(value)
        elif isinstance(current, float):
            num, _, den = value.partition("/")
            changes[key.strip()] = float(num) / float(den) if den else float(num)
        else:
            changes[key.strip()] = value.strip()
    return replace(base, **changes)


def _ratio(a: int, b: int) -> float | None:
    return round(a / b, 4) if b else None


def summarise(results: dict[str, list[dict]], reference: str = "reference",
              clear_margin_m: float = 0.03) -> dict:
    """Speed per setting and agreement of each setting with ``reference``: straight runs
    (traversability labels, and the speed figures) and turn runs (turnability)."""
    out = {}
    for name, all_runs in results.items():
        out[name] = _summarise_straight([r for r in all_runs if r["mode"] == "straight"],
                                        [r for r in results[reference] if r["mode"] == "straight"],
                                        clear_margin_m)
        turns = [r for r in all_runs if r["mode"] != "straight"]
        ref_turns = [r for r in results[reference] if r["mode"] != "straight"]
        if turns:
            same = sum(a["labels"] == b["labels"] for a, b in zip(ref_turns, turns, strict=True))
            out[name].update({
                "turn_runs": len(turns),
                "turnable_fraction": round(float(np.mean([r["labels"][0] for r in turns])), 4),
                "turnable_agreement": round(same / len(turns), 4),
                "turn_angle_mean_abs_diff_deg": round(float(np.mean(
                    [abs(a["turned_deg"] - b["turned_deg"])
                     for a, b in zip(ref_turns, turns, strict=True)])), 2),
                "turn_x_realtime_per_core_cpu": round(sum(r["sim_time_s"] for r in turns)
                                                      / sum(r["cpu_time_s"] for r in turns), 2)})
    return out


def _summarise_straight(runs: list[dict], ref: list[dict], clear_margin_m: float) -> dict:
    """Speed and traversability-label agreement of straight runs against ``ref``, per reference
    class, on clear samples (reference progress farther than ``clear_margin_m`` from d) and
    marginal ones."""
    sim = sum(r["sim_time_s"] for r in runs)
    cpu = sum(r["cpu_time_s"] for r in runs)
    wall = sum(r["wall_time_s"] for r in runs)
    both_valid = same_end = 0
    triples = []
    for a, b in zip(ref, runs, strict=True):
        same_end += a["end_reason"] == b["end_reason"]
        if a["excluded"] or b["excluded"]:
            continue
        both_valid += 1
        n = min(len(a["labels"]), len(b["labels"]))
        triples += zip(a["labels"][:n], b["labels"][:n], a["progress_m"][:n], strict=True)
    all_labels = [x for r in runs for x in r["labels"]]
    ends: dict[str, int] = {}
    for r in runs:
        ends[r["end_reason"]] = ends.get(r["end_reason"], 0) + 1

    summary = {
        "runs": len(runs), "sim_time_s": round(sim, 2), "cpu_time_s": round(cpu, 2),
        "wall_time_s": round(wall, 2),
        "x_realtime_per_core_cpu": round(sim / cpu, 2) if cpu else None,
        "x_realtime_per_core_wall": round(sim / wall, 2) if wall else None,
        "labelled_samples": sum(len(r["labels"]) for r in runs),
        "traversable_fraction": round(float(np.mean(all_labels)), 4) if all_labels else None,
        "end_reasons": dict(sorted(ends.items())),
        "excluded_runs": sum(r["excluded"] for r in runs),
        "runs_valid_in_both": both_valid,
        "end_reason_agreement": round(same_end / len(runs), 4) if runs else None,
        **agreement(triples, clear_margin_m),
    }
    return summary


def agreement(triples, clear_margin_m: float, prefix: str = "") -> dict:
    """Label agreement from ``(reference label, label, reference progress [m])`` triples:
    overall (``label_agreement`` on ``compared_samples``) and per reference class, on
    clear samples (reference progress farther than ``clear_margin_m`` from d) and
    marginal ones; every key starts with ``prefix``."""
    per = {(c, k): [0, 0] for c in (True, False) for k in (True, False)}   # (class, clear) -> [same, n]
    for x, y, p in triples:
        cell = per[(x, abs(p - LABELS.threshold_m) > clear_margin_m)]
        cell[0] += x == y
        cell[1] += 1
    same, n = sum(v[0] for v in per.values()), sum(v[1] for v in per.values())
    out = {f"{prefix}compared_samples": n, f"{prefix}label_agreement": _ratio(same, n)}
    for cls, label in ((True, "traversable"), (False, "non_traversable")):
        for clear, part in ((None, ""), (True, "_clear"), (False, "_marginal")):
            cells = [per[(cls, k)] for k in (True, False) if clear is None or k == clear]
            n_cls = sum(c[1] for c in cells)
            out[f"{prefix}agreement_on_ref_{label}{part}"] = _ratio(sum(c[0] for c in cells), n_cls)
            out[f"{prefix}ref_{label}{part}_samples"] = n_cls
    return out


def summarise_windows(windows: dict[str, list[dict]], ref_runs: list[dict],
                      clear_margin_m: float = 0.03) -> dict:
    """Agreement of each setting's one-second windows (restarted from the reference's
    recorded states) with the reference's labels of those states; keys ``window_*``."""
    out = {}
    for name, parts in windows.items():
        triples, diffs, labels = [], [], []
        for w in parts:
            ref = ref_runs[w["run"]]
            for i, y, p in zip(w["samples"], w["labels"], w["progress_m"], strict=True):
                if y is None:
                    continue
                triples.append((ref["labels"][i], y, ref["progress_m"][i]))
                diffs.append(abs(p - ref["progress_m"][i]))
                labels.append(y)
        sim = sum(w["sim_time_s"] for w in parts)
        cpu = sum(w["cpu_time_s"] for w in parts)
        out[name] = {
            "window_states": sum(len(w["samples"]) for w in parts),
            "window_traversable_fraction": round(float(np.mean(labels)), 4) if labels else None,
            "window_progress_median_abs_diff_m": round(float(np.median(diffs)), 4) if diffs else None,
            "window_x_realtime_per_core_cpu": round(sim / cpu, 2) if cpu else None,
            **agreement(triples, clear_margin_m, prefix="window_")}
    return out


#: The fidelity and speed targets (issue "datasets that teach"), checked by :func:`targets`.
TARGETS = {"agreement_on_ref_traversable_clear": 0.98, "agreement_on_ref_non_traversable_clear": 0.98,
           "agreement_on_ref_non_traversable": 0.90, "x_realtime_per_core_cpu": 20.0}


def targets(summary: dict, setting: str = "production", prefix: str = "") -> dict:
    """Each target of :data:`TARGETS` with the measured value and whether it holds; with
    ``prefix="window_"`` the fidelity thresholds apply to the one-second windows (the speed
    target stays the runs': a window is too short to time)."""
    s = summary[setting]
    out = {}
    for k, v in TARGETS.items():
        key = k if k.startswith("x_realtime") else prefix + k
        out[key] = {"target": v, "measured": s.get(key), "holds": s.get(key) is not None and s[key] >= v}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=40, help="number of runs (default 40)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the start poses (default 0)")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                        help="worker processes, one core each (default 2)")
    parser.add_argument("--max-duration", type=float, default=RunConfig().max_duration_s,
                        help="max_duration_s of each run [s] (default: the datasets' 20 s)")
    parser.add_argument("--clear-margin", type=float, default=0.03,
                        help="a sample is clear when the reference progress is this far from d [m]")
    parser.add_argument("--no-reference-tiles", action="store_true",
                        help="skip the reference-against-reference run with a tiled heightfield")
    parser.add_argument("--terrains", choices=("training", "numpy"), default="training",
                        help="training set (travlib.terrain) or numpy test terrains")
    parser.add_argument("--turn-runs", type=int, default=None,
                        help="turn-in-place runs (alternately ccw and cw) from the first start poses "
                             "(default: as many as --runs)")
    parser.add_argument("--candidate", action="append", default=[], metavar="K=V,...",
                        help="extra PhysicsConfig to measure, as changes to the production defaults")
    parser.add_argument("--candidate-name", action="append", default=[], metavar="NAME",
                        help="name of the --candidate of the same position (default: candidateN)")
    parser.add_argument("--reuse", "--reuse-reference", dest="reuse", metavar="JSON",
                        help="take the runs (same terrain, start pose and mode) and windows of every setting "
                             "that an earlier --json output has with the same physics (the reference "
                             "included) instead of simulating them again")
    parser.add_argument("--window-every", type=int, default=10, metavar="N",
                        help="restart every other setting from every N-th labelled state of the "
                             "reference's straight runs for one second (T) and compare labels "
                             "(default 10; 0: no windows)")
    parser.add_argument("--json", metavar="PATH", help="also write the figures (and per-run results) as JSON")
    parser.add_argument("--results", metavar="PATH",
                        help="also write the figures alone, candidates apart (as in benchmarks/results/)")
    parser.add_argument("--note", default="", metavar="TEXT",
                        help="what the --results file should say about the machine and the run")
    args = parser.parse_args(argv)

    settings = {"reference": PhysicsConfig.reference(), "production": PhysicsConfig()}
    if not args.no_reference_tiles:
        settings = {"reference": settings["reference"],
                    "reference_tiles": replace(PhysicsConfig.reference(), crop=True),
                    "production": settings["production"]}
    if len(args.candidate_name) > len(args.candidate):
        parser.error("more --candidate-name than --candidate")
    names = args.candidate_name + [f"candidate{i + 1}" for i in range(len(args.candidate_name),
                                                                      len(args.candidate))]
    if len(set(names) | set(settings)) != len(names) + len(settings):
        parser.error("candidate names must differ from each other and from the built-in settings")
    candidates = dict(zip(names, map(parse_candidate, args.candidate), strict=True))
    settings.update(candidates)
    load_start = os.getloadavg()
    base = RunConfig(max_duration_s=args.max_duration)
    config_dict = {k: v for k, v in base.to_dict().items() if k != "physics"}

    terrains = load_terrains(args.terrains)
    rng = np.random.default_rng(args.seed)
    plan = []
    for i in range(args.runs):
        k = i % len(terrains)
        p = sample_start_pose(terrains[k], base, rng)
        plan.append((k, (p.x_m, p.y_m, p.yaw_rad)))

    n_turn = args.runs if args.turn_runs is None else args.turn_runs
    jobs = [(k, pose, "straight") for k, pose in plan]
    jobs += [(k, pose, ("turn_ccw", "turn_cw")[i % 2]) for i, (k, pose) in enumerate(plan[:n_turn])]
    reused: dict[str, dict[tuple, dict]] = {}          # setting -> (terrain, pose, mode) -> run
    reused_windows: dict[str, list[dict]] = {}
    if args.reuse:
        with open(args.reuse) as f:
            old = json.load(f)
        if old["args"]["max_duration"] != args.max_duration:
            parser.error(f"{args.reuse} was made with another max duration")
        same_windows = (args.window_every and all(old["args"].get(k) == getattr(args, k)
                                                  for k in ("runs", "seed", "terrains", "window_every")))
        for name, phys in settings.items():
            match = next((o for o, d in old["settings"].items() if d == phys.to_dict()), None)
            if match is None:
                continue
            reused[name] = {(r["terrain"], tuple(r["pose"]), r["mode"]): {**r, "setting": name}
                            for r in old["runs"][match]}
            if same_windows and match in old.get("windows", {}):
                reused_windows[name] = [{**w, "setting": name} for w in old["windows"][match]]
        if args.window_every and any(r["mode"] == "straight" and "states" not in r
                                     for r in reused.get("reference", {}).values()):
            parser.error(f"{args.reuse} has no reference states for the windows "
                         "(made by an older version): run without --reuse or with --window-every 0")

    def key(k: int, pose: tuple, mode: str) -> tuple:
        return terrains[k].name, tuple(pose), mode

    tasks = [(name, phys.to_dict(), k, pose, mode, config_dict)
             for name, phys in settings.items() for k, pose, mode in jobs
             if key(k, pose, mode) not in reused.get(name, {})]
    t0 = time.perf_counter()
    # "spawn": terrain generation may have started OpenMP threads, which fork() would break
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_init_worker, initargs=(args.terrains,)) as pool:
        done = list(pool.map(_run_one, tasks, chunksize=1))
        fresh = {(r["setting"], r["terrain"], tuple(r["pose"]), r["mode"]): r for r in done}
        results = {name: [fresh.get((name,) + key(k, pose, mode)) or reused[name][key(k, pose, mode)]
                          for k, pose, mode in jobs] for name in settings}
        straight_ref = [r for r in results["reference"] if r["mode"] == "straight"]
        window_tasks = []
        if args.window_every:
            for i, ((k, _, _), ref) in enumerate(zip(jobs, straight_ref, strict=False)):
                picked = list(range(0, len(ref["labels"]), args.window_every))
                if ref["excluded"] or not picked:
                    continue
                states = [ref["states"][j] for j in picked]
                window_tasks += [(name, phys.to_dict(), k, i, picked, states, config_dict)
                                 for name, phys in settings.items()
                                 if name != "reference" and name not in reused_windows]
        windows = {name: list(reused_windows.get(name, [])) for name in settings if name != "reference"}
        for w in pool.map(_window_one, window_tasks, chunksize=1):
            windows[w["setting"]].append(w)
        for parts in windows.values():
            parts.sort(key=lambda w: w["run"])
    elapsed = time.perf_counter() - t0
    summary = summarise(results, clear_margin_m=args.clear_margin)
    have_windows = bool(args.window_every) and any(windows.values())
    if have_windows:
        for name, figures in summarise_windows(windows, straight_ref, args.clear_margin).items():
            summary[name].update(figures)

    print(f"{args.runs} straight runs (seed {args.seed}, max {args.max_duration:g} s) and "
          f"{n_turn} turn runs on {len(terrains)} terrains ({args.terrains}); {args.workers} workers, "
          f"{elapsed:.0f} s wall in all\n")
    def class_rows(prefix: str) -> list[tuple]:
        """Agreement per reference class, clear and marginal (blank where a setting has none)."""
        def cell(n: str, c: str, p: str) -> str:
            value = summary[n].get(f"{prefix}agreement_on_ref_{c}{p}", "")
            return f'{value} of {summary[n][f"{prefix}ref_{c}{p}_samples"]}' if value != "" else ""
        return [(f"  ref {c[:8]}{p.replace('_', ' ')}", lambda n, c=c, p=p: cell(n, c, p))
                for c in ("traversable", "non_traversable") for p in ("", "_clear", "_marginal")]

    rows = [("physics", lambda n: n),
            ("timestep [Hz]", lambda n: f"{1 / settings[n].timestep_s:g}"),
            ("solver iterations", lambda n: settings[n].solver_iterations),
            ("wheel shape", lambda n: settings[n].wheel_shape),
            ("heightfield", lambda n: (f"1/{settings[n].heightfield_downsample} res, "
                                       + ("tiles" if settings[n].crop else "whole map"))),
            ("simulated robot-s", lambda n: summary[n]["sim_time_s"]),
            ("x RT/core (cpu)", lambda n: summary[n]["x_realtime_per_core_cpu"]),
            ("x RT/core (wall)", lambda n: summary[n]["x_realtime_per_core_wall"]),
            ("labelled samples", lambda n: summary[n]["labelled_samples"]),
            ("traversable frac.", lambda n: summary[n]["traversable_fraction"]),
            ("excluded runs", lambda n: summary[n]["excluded_runs"]),
            ("label agreement", lambda n: summary[n]["label_agreement"]),
            ("  on samples", lambda n: summary[n]["compared_samples"]),
            *class_rows(""),
            ("end reason agreement", lambda n: summary[n]["end_reason_agreement"]),
            ("end reasons", lambda n: ", ".join(f"{k} {v}" for k, v in summary[n]["end_reasons"].items()))]
    if n_turn:
        rows += [("turn runs: x RT (cpu)", lambda n: summary[n]["turn_x_realtime_per_core_cpu"]),
                 ("  turnable fraction", lambda n: summary[n]["turnable_fraction"]),
                 ("  turnable agreement", lambda n: summary[n]["turnable_agreement"]),
                 ("  |angle diff| [deg]", lambda n: summary[n]["turn_angle_mean_abs_diff_deg"])]
    if have_windows:
        def window_cell(n: str, key: str) -> str:
            return "(the reference)" if n == "reference" else str(summary[n][key])
        rows += [("1 s windows from ref", lambda n: "" if n == "reference" else (
                     f"{summary[n]['window_compared_samples']} of {summary[n]['window_states']} states")),
                 ("  x RT/core (cpu)", lambda n: window_cell(n, "window_x_realtime_per_core_cpu")),
                 ("  traversable frac.", lambda n: window_cell(n, "window_traversable_fraction")),
                 ("  median |dprogress|", lambda n: window_cell(n, "window_progress_median_abs_diff_m")),
                 ("  label agreement", lambda n: window_cell(n, "window_label_agreement")),
                 *class_rows("window_")]
    width = max(28, *(len(str(fn(n))) + 2 for _, fn in rows for n in settings))
    for label, fn in rows:
        print(f"{label:<22}" + "".join(f"{str(fn(n)):<{width}}" for n in settings))
    checks = targets(summary)
    window_checks = targets(summary, prefix="window_") if have_windows else {}
    for title, found in (("\ntargets (production)", checks),
                         ("the same thresholds on the one-second windows (production)", window_checks)):
        if found:
            print(f"{title}: " + ", ".join(f"{k} {v['measured']} {'>=' if v['holds'] else '<'} {v['target']}"
                                           for k, v in found.items()))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"args": vars(args), "settings": {n: s.to_dict() for n, s in settings.items()},
                       "summary": summary, "targets": checks, "window_targets": window_checks,
                       "runs": results, "windows": windows}, f, indent=1)
    if args.results:
        with open(args.results, "w") as f:
            json.dump(results_file(args, settings, summary, checks, window_checks, list(candidates),
                                   load_start), f, indent=1)
    return 0


def results_file(args, settings: dict, summary: dict, checks: dict, window_checks: dict,
                 candidates: list[str], load_start: tuple) -> dict:
    """The figures of a run without its per-run results: the built-in settings, and the
    ``--candidate`` settings apart under ``candidates`` (``settings`` and ``results``)."""
    main = [n for n in settings if n not in candidates]
    return {"args": {**vars(args), "json": None, "results": None, "note": None},
            "settings": {n: settings[n].to_dict() for n in main},
            "summary": {n: summary[n] for n in main},
            "targets": checks, "window_targets": window_checks,
            "candidates": {"note": "changes to the production settings, measured in the same run against "
                                   "the same reference runs and states (--candidate)",
                           "settings": {n: settings[n].to_dict() for n in candidates},
                           "results": {n: summary[n] for n in candidates}},
            "machine": {"cpu_count": os.cpu_count(), "load_avg_start": list(load_start),
                        "load_avg_end": list(os.getloadavg()),
                        "note": " ".join(filter(None, (args.note, "CPU-time speeds (x RT/core (cpu)) are the "
                                                                  "robust ones on a loaded machine")))}}


if __name__ == "__main__":
    sys.exit(main())
