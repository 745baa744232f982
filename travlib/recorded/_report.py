"""Tables and pictures of recorded runs and their replays (chapter 4)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..maps import GAZEBO_WORLD_HEIGHTS_M
from ._paper import PAPER_ROBOT


def paper_runs_table(robot=PAPER_ROBOT) -> pd.DataFrame:
    """One row per shipped terrain: straight and turn runs, the ``.world`` height, the height scale
    used and where it comes from (with the fit's residuals)."""
    from importlib.resources import as_file

    from ._shipped import PAPER_TERRAINS, PAPER_TURN_TERRAINS, paper_height_scales, paper_runs_file
    from ._table import read_table

    scales = paper_height_scales(robot)
    rows = []
    for t in PAPER_TERRAINS:
        n = {}
        for kind in ("straight", "turn"):
            if kind == "turn" and t not in PAPER_TURN_TERRAINS:
                n[kind] = 0
                continue
            with as_file(paper_runs_file(t, kind)) as f:
                n[kind] = len(read_table(f)[0])
        s = scales[t]
        fit = s.get("fit", {})
        rows.append(
            {
                "terrain": t,
                "straight runs": n["straight"],
                "turn runs": n["turn"],
                ".world height [m]": GAZEBO_WORLD_HEIGHTS_M[t],
                "height scale": s["scale"],
                "residual at 1 [mm]": None if not fit else round(1000 * fit["rms_at_1_m"], 1),
                "residual fitted [mm]": None if not fit else round(1000 * fit["rms_m"], 1),
            }
        )
    return pd.DataFrame(rows).set_index("terrain")


def replay_table(reports: dict) -> pd.DataFrame:
    """Per terrain (and pooled), for each labelled replay report: rated runs, run-outcome agreement,
    label agreement and the non-traversable fraction recorded / simulated."""
    frames = {}
    for label, rep in reports.items():
        rows = {}
        for t, v in [*rep["per_terrain"].items(), ("pooled", rep)]:
            nt = v["non_traversable_fraction"]
            rows[t.removeprefix("gazebo_")] = {
                "runs": v["rated"],
                "outcome agrees": v["run_agreement"],
                "labels agree": v["label_agreement"],
                "NT recorded": nt["recorded"],
                "NT simulated": nt["simulated"],
                "NT gap": None
                if nt["recorded"] is None or nt["simulated"] is None
                else round(abs(nt["recorded"] - nt["simulated"]), 3),
            }
        frames[label] = pd.DataFrame(rows).T
    return pd.concat(frames, axis=1)


def fit_table(fits: dict) -> pd.DataFrame:
    """The ``fits`` of ``benchmarks/results/gazebo_grounding.json`` as a table: per fit's start,
    training and held-out terrains, before and after: outcome and label agreement and the score."""
    rows = []
    for start, fit in fits.items():
        for split in ("train", "holdout"):
            for when in ("before", "after"):
                f = fit[when][split]
                rows.append({"fit from": start, "terrains": split, "": when,
                             "outcome agrees": f["run_agreement"], "labels agree": f["label_agreement"],
                             "score": f["score"]})
    return pd.DataFrame(rows).set_index(["fit from", "terrains", ""])


def drive_table(drive: dict) -> pd.DataFrame:
    """``benchmarks/results/gazebo_drive.json`` as a table: per robot, the 6 cm bar crossed (of the
    trials) and each replayed terrain's simulated non-traversable fraction (Gazebo's in the header)."""
    rows = {}
    for label, r in drive["robots"].items():
        row = {f"6 cm bar {case}": f"{v['crossed']}/{v['trials']}" for case, v in r["bar_6cm"].items()}
        for t, v in r["replay"].items():
            nt = v["non_traversable_fraction"]
            row[f"{t} NT (Gazebo {nt['recorded']:.2f})"] = round(nt["simulated"], 3)
        rows[label] = row
    return pd.DataFrame(rows).T


def steering_candidates_table(results: dict) -> pd.DataFrame:
    """``benchmarks/results/steering_candidates.json`` as a table, production first: per tyre contact,
    the flat-ground poses below a quarter of the no-slip yaw rate at each speed ratio ``a``, the Gazebo
    runs whose outcome agrees (straight, turns, steps1), the hole's largest roll and the size probes'
    arrivals (of 6 steered starts)."""
    cands = results["candidates"]
    rows = {}
    for name in sorted(cands, key=lambda n: n != "production"):
        r = cands[name]
        below = {f"below 1/4, a = {a}": r["steering"][a]["below_quarter"] for a in ("0.33", "0", "-1")}
        rows[name] = {**below,
                      "Gazebo straight runs agree": r["gazebo_straight"]["run_agreement"],
                      "Gazebo turns agree": r["gazebo_turn"]["run_agreement"],
                      "steps1 runs agree": r["gazebo_straight"]["run_agreement_per_terrain"]["steps1"],
                      "hole: largest roll [deg]": r["hole_largest_roll_deg"],
                      "Husky over 10 cm step (of 6)": r["probes_arrived"]["husky step"],
                      "P3-AT through 60 cm (of 6)": r["probes_arrived"]["p3at passage"]}
    return pd.DataFrame.from_dict(rows, orient="index").round(3)


def turn_physics_table(results: dict) -> pd.DataFrame:
    """``benchmarks/results/turn_physics.json`` as a table: the AUC [95 % interval] of the turn CNN
    trained on each physics setting's turns, scored on each setting's evaluation sets."""
    rows = {}
    for key, row in results["scores"].items():
        trained, scored = key.removeprefix("model ").split(", data ")
        rows[(trained, scored)] = {d: f"{v['auc']:.3f} [{v['auc_ci'][0]:.3f}, {v['auc_ci'][1]:.3f}]"
                                   for d, v in row.items()}
    out = pd.DataFrame(rows).T
    out.index.names = ["turn CNN trained on", "scored on"]
    return out


def parting_runs(replay_dir, n: int = 4) -> pd.DataFrame:
    """Up to ``n`` replayed runs where the two robots' outcomes differ (both kinds of disagreement,
    largest final distance first), from a replay folder's ``replay_runs.parquet``."""
    from pathlib import Path

    from ._compare import RUNS_FILE

    rows = pd.read_parquet(Path(replay_dir) / RUNS_FILE)
    rows = rows[~rows["excluded"].astype(bool)]
    differ = rows[rows["recorded_stopped"] != rows["simulated_stopped"]].sort_values(
        "final_distance_m", ascending=False
    )
    a = differ[differ["recorded_stopped"]].head((n + 1) // 2)
    b = differ[~differ["recorded_stopped"]].head(n - len(a))
    return pd.concat([a, b])


def plot_replay_pairs(simulated, recorded: dict, rows: pd.DataFrame, axes, pad_m: float = 1.0):
    """Draw each of ``rows`` (replayed runs) on its heightmap: the recorded path (blue) and travlib's
    (orange) from the common start (a dot, and an arrow along the start heading), on ``axes`` (one per row).

    ``recorded`` maps a terrain name to its recorded dataset.
    """
    from ..plot import plot_heightmap

    traj = simulated.trajectories()
    terrains = simulated.terrains()
    for ax, (_, r) in zip(np.ravel(axes), rows.iterrows(), strict=False):
        rec = recorded[r["terrain"]]
        rt = rec.trajectories()
        src = rec.runs().set_index("source_run").loc[r["run"], "run_id"]
        p_rec = rt[rt["run_id"] == src]
        p_sim = traj[traj["run_id"] == r["run_id"]]
        x0, y0 = float(p_sim["x_m"].iloc[0]), float(p_sim["y_m"].iloc[0])
        i0 = int(np.argmin(np.hypot(p_rec["x_m"] - x0, p_rec["y_m"] - y0)))
        p_rec = p_rec.iloc[i0:]
        plot_heightmap(terrains[r["terrain"]], ax=ax, colorbar=False, cmap="gray")
        ax.plot(p_rec["x_m"], p_rec["y_m"], color="tab:blue", lw=2, label="Gazebo (recorded)")
        ax.plot(p_sim["x_m"], p_sim["y_m"], color="tab:orange", lw=2, label="travlib (replay)")
        yaw0 = float(p_sim["yaw_rad"].iloc[0])
        ax.plot([x0], [y0], "o", color="lime", mec="k", ms=7)
        ax.annotate("", xy=(x0 + 0.3 * np.cos(yaw0), y0 + 0.3 * np.sin(yaw0)), xytext=(x0, y0),
                    arrowprops={"arrowstyle": "-|>", "color": "lime", "lw": 2})
        ax.set(
            xlim=(x0 - pad_m, x0 + pad_m),
            ylim=(y0 - pad_m, y0 + pad_m),
            title=f"{r['terrain'].removeprefix('gazebo_')} {r['run'].removesuffix('.csv')}\n"
            f"Gazebo {'stopped' if r['recorded_stopped'] else 'moving'}, "
            f"travlib {'stopped' if r['simulated_stopped'] else 'moving'}",
        )
    return axes
