"""How far can a turnability classifier get in this simulator? The turn label's repeatability.

A turn in place of the skid-steer robot depends on how its tyres grip, and that depends on
detail finer than the heightmap: the physics' 3 mm ground texture (``PhysicsConfig``), drawn
per map from ``ground_texture_seed``. A classifier that reads the 2 cm heightmap cannot see it,
so to the classifier the texture is noise, and it caps what any classifier can score. This
script measures the cap on the synthetic evaluation terrains (never trained on): from random
start poses it runs the same counter-clockwise turn ``--draws`` times, each with another
texture seed, and reports

* ``agreement``: how often two draws of the same pose agree;
* ``oracle_auc``: the AUC of the *repeat oracle*, which predicts each draw's label by the mean
  label of the pose's other draws (``draws - 1`` of them): an estimate of what a classifier
  that knew each pose's true turn probability would score, from below (its estimate of that
  probability is itself noisy: ``oracle_auc_by_draws`` shows it growing with the draws used);
* ``model_auc``: the shipped turn CNN on the same poses and draws (the patch at the start pose,
  in the frame of a counter-clockwise turn), to hold against the oracle;

per terrain family and for all. Writes ``benchmarks/results/turn_repeat.json``::

    python benchmarks/turn_repeat.py [--terrains 9] [--poses 40] [--draws 8] [--workers 2]

Issue 18 asks the turn CNN for AUC 0.874 on the synthetic evaluation (the paper's figure, with
Gazebo's robot); this is what our physics allows.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "turn_repeat.json"


def terrain_draws(args: tuple[int, int, int, int]) -> list[dict]:
    """``draws`` counter-clockwise turns, each with its own texture seed, from each of ``poses`` start
    poses of evaluation terrain ``index`` (one worker's share)."""
    from travlib.sim import RunConfig, simulate_run
    from travlib.sim.labels import is_turnable
    from travlib.sim.starts import sample_start_pose
    from travlib.terrain import generate_terrain, terrain_set

    index, poses, draws, seed = args
    spec = terrain_set("evaluation")[index]
    hm = generate_terrain(spec)
    base = RunConfig()
    seed0 = base.physics.ground_texture_seed
    configs = [replace(base, physics=replace(base.physics, ground_texture_seed=seed0 + d))
               for d in range(draws)]
    rng = np.random.default_rng([seed, index])
    rows = []
    for _ in range(poses):
        p = sample_start_pose(hm, base, rng)
        labels = [bool(is_turnable(simulate_run(hm, p, c, mode="turn_ccw"))) for c in configs]
        rows.append({"terrain_index": index, "family": spec.family, "x_m": p.x_m, "y_m": p.y_m,
                     "yaw_rad": p.yaw_rad, "labels": labels})
    return rows


def _auc(y: np.ndarray, s: np.ndarray) -> float | None:
    from sklearn.metrics import roc_auc_score

    return float(roc_auc_score(y, s)) if 0 < y.mean() < 1 else None


def summarise(rows: list[dict], model_p: np.ndarray | None) -> dict:
    lab = np.array([r["labels"] for r in rows], dtype=float)            # (poses, draws)
    n, k = lab.shape
    y = lab.ravel().astype(bool)
    loo = ((lab.sum(axis=1, keepdims=True) - lab) / (k - 1)).ravel()    # the other draws' mean
    pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
    agree = float(np.mean([(lab[:, i] == lab[:, j]).mean() for i, j in pairs]))
    by_draws = {}
    for m in sorted({1, 2, 4, k - 1}):
        if 1 <= m <= k - 1:                     # each draw against the mean of m of the others
            scores = np.empty_like(lab)
            for d in range(k):
                others = np.delete(np.arange(k), d)
                pick = others[:m]
                scores[:, d] = lab[:, pick].mean(axis=1)
            by_draws[str(m)] = _auc(y, scores.ravel())
    out = {"poses": int(n), "draws": int(k), "turnable_fraction": round(float(y.mean()), 4),
           "agreement": round(agree, 4), "oracle_auc": _auc(y, loo), "oracle_auc_by_draws": by_draws,
           "poses_always_or_never": round(float(np.mean(lab.min(1) == lab.max(1))), 4)}
    if model_p is not None:
        out["model_auc"] = _auc(y, np.repeat(model_p, k))
        out["model_auc_first_draw"] = _auc(lab[:, 0].astype(bool), model_p)
    return out


def model_probabilities(rows: list[dict]) -> np.ndarray | None:
    """The shipped turn CNN's P(turnable) at each row's start pose (NaN where the patch is not known)."""
    from travlib.classify import shipped_model
    from travlib.patches import extract_patches
    from travlib.terrain import generate_terrain, terrain_set

    model = shipped_model("turn-cnn")
    out = np.full(len(rows), np.nan)
    by_terrain: dict[int, list[int]] = {}
    for i, r in enumerate(rows):
        by_terrain.setdefault(r["terrain_index"], []).append(i)
    for index, idx in by_terrain.items():
        hm = generate_terrain(terrain_set("evaluation")[index])
        for i in idx:
            r = rows[i]
            patch, ok = extract_patches(hm, [r["x_m"]], [r["y_m"]], r["yaw_rad"], model.patch)
            if ok[0]:
                out[i] = model.predict_proba(patch)[0]
    return out


def main() -> None:
    from travlib.terrain import terrain_set

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrains", type=int, default=9, help="evaluation terrains (the first N)")
    ap.add_argument("--poses", type=int, default=40, help="start poses per terrain")
    ap.add_argument("--draws", type=int, default=8, help="texture draws per pose (at least 3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args()
    if args.draws < 3:
        ap.error("--draws must be at least 3")
    t0 = time.perf_counter()
    n_terrains = min(args.terrains, len(terrain_set("evaluation")))
    with ProcessPoolExecutor(args.workers) as pool:
        tasks = [(i, args.poses, args.draws, args.seed) for i in range(n_terrains)]
        rows = [r for chunk in pool.map(terrain_draws, tasks) for r in chunk]
    p = model_probabilities(rows)
    keep = np.isfinite(p)
    rows = [r for r, ok in zip(rows, keep, strict=True) if ok]
    p = p[keep]
    out: dict = {"args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
                 "all": summarise(rows, p), "by_family": {}}
    fam = np.array([r["family"] for r in rows])
    for f in sorted(set(fam)):
        sel = np.flatnonzero(fam == f)
        out["by_family"][f] = summarise([rows[i] for i in sel], p[sel])
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(json.dumps(out["all"]), f"wrote {args.json} in {out['wall_s']} s")


if __name__ == "__main__":
    main()
