"""Is a clockwise turn a mirrored counter-clockwise one? The experiment issue 18 asks for first.

Before a turnability classifier may label one turn direction and take the other from the
mirrored patch, the simulated robot must be left-right symmetric *in the simulator*. This
script checks that on the training terrains: from random start poses ``(x, y, yaw)`` it runs

* ``ccw``: a counter-clockwise turn in place on the terrain;
* ``mirror``: a clockwise turn on the terrain mirrored across ``y = H / 2`` (rows reversed),
  from the mirrored pose ``(x, H - y, -yaw)``: what ``ccw`` is, if the world is symmetric;
* ``ccw again``: ``ccw`` once more with another draw of the ground texture (the ceiling:
  how well a run agrees with itself when only sub-resolution detail changes);
* ``cw``: a clockwise turn from the same pose on the same terrain (how much the direction
  of the turn matters at all);

with the production physics (3 mm ground texture, fixed per map: the mirrored map gets its
own texture, not the mirrored one) and with the texture off (then only the heightfield's
triangulation, whose diagonals do not mirror, breaks the symmetry). It reports how often
each run's label (turnable: 45 degrees in the commanded direction within the turn window)
agrees with ``ccw``'s, and writes ``benchmarks/results/turn_mirror.json``::

    python benchmarks/turn_mirror.py [--terrains 9] [--poses 40] [--workers 2] [--json PATH]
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
RESULTS = ROOT / "benchmarks" / "results" / "turn_mirror.json"


def mirrored(hm):
    """``hm`` mirrored across ``y = H / 2`` (its rows reversed)."""
    from travlib.heightmap import Heightmap

    return Heightmap(np.ascontiguousarray(hm.heights_m[::-1]), hm.resolution_m, name=f"{hm.name}-mirrored")


def terrain_labels(args: tuple[int, int, int, bool]) -> list[dict]:
    """The four runs of every start pose on training terrain ``index`` (one worker's share)."""
    from travlib.sim import RunConfig, simulate_run
    from travlib.sim.labels import is_turnable
    from travlib.sim.starts import sample_start_pose
    from travlib.terrain import generate_terrain, terrain_set

    index, poses, seed, texture = args
    hm = generate_terrain(terrain_set("training")[index])
    mh = mirrored(hm)
    base = RunConfig()
    physics = base.physics if texture else replace(base.physics, ground_roughness_m=0.0)
    config = replace(base, physics=physics)
    other = replace(base, physics=replace(physics, ground_texture_seed=physics.ground_texture_seed + 1))
    rng = np.random.default_rng([seed, index])
    height_m = hm.shape[0] * hm.resolution_m
    rows = []
    for _ in range(poses):
        p = sample_start_pose(hm, config, rng)
        q = (p.x_m, height_m - p.y_m, -p.yaw_rad)
        rows.append({
            "terrain": hm.name, "family": terrain_set("training")[index].family,
            "ccw": is_turnable(simulate_run(hm, p, config, mode="turn_ccw")),
            "mirror": is_turnable(simulate_run(mh, q, config, mode="turn_cw")),
            "ccw again": is_turnable(simulate_run(hm, p, other, mode="turn_ccw")) if texture else None,
            "cw": is_turnable(simulate_run(hm, p, config, mode="turn_cw")),
        })
    return rows


def summarise(rows: list[dict]) -> dict:
    ccw = np.array([r["ccw"] for r in rows])
    out = {"poses": len(rows), "turnable_fraction_ccw": round(float(ccw.mean()), 4)}
    for key in ("mirror", "ccw again", "cw"):
        vals = [r[key] for r in rows]
        if vals[0] is None:
            continue
        v = np.array(vals)
        out[f"agreement_{key.replace(' ', '_')}"] = round(float((v == ccw).mean()), 4)
        out[f"turnable_fraction_{key.replace(' ', '_')}"] = round(float(v.mean()), 4)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--terrains", type=int, default=9, help="training terrains (the first N: one per family)")
    ap.add_argument("--poses", type=int, default=40, help="start poses per terrain")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args()
    t0 = time.perf_counter()
    out: dict = {"args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}}
    picks = list(range(args.terrains))  # the training set cycles through its 9 families
    with ProcessPoolExecutor(args.workers) as pool:
        for texture in (True, False):
            tasks = [(i, args.poses, args.seed, texture) for i in picks]
            rows = [r for chunk in pool.map(terrain_labels, tasks) for r in chunk]
            name = "production (3 mm texture)" if texture else "no texture"
            by_family = {}
            for fam in sorted({r["family"] for r in rows}):
                by_family[fam] = summarise([r for r in rows if r["family"] == fam])
            out[name] = {"all": summarise(rows), "by_family": by_family}
            print(name, json.dumps(out[name]["all"]), flush=True)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.json} in {out['wall_s']} s")


if __name__ == "__main__":
    main()
