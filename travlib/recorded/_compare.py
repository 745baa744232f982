"""Holding replayed runs against the recorded ones (:func:`compare`, :class:`ReplayReport`): run
outcome, labels and turn labels over each pair's common horizon (the rules of
:mod:`travlib.recorded._replay`'s docstring, in :class:`ReplayRules`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

#: Keys of :meth:`ReplayReport.to_dict` (``travlib replay --json``).
REPORT_KEYS = (
    "runs",
    "rated",
    "skipped_by_reason",
    "run_agreement",
    "label_agreement",
    "non_traversable_fraction",
    "disagreements",
    "mean_final_distance_m",
    "per_terrain",
)
REPORT_FILE = "replay.json"
RUNS_FILE = "replay_runs.parquet"


@dataclass(frozen=True)
class ReplayRules:
    """How the pairs are judged (module docstring)."""

    stopped_distance_m: float = 0.10
    stopped_window_s: float = 3.0


def _stopped(poses: pd.DataFrame, horizon_s: float, rules: ReplayRules, flipped: bool) -> bool:
    if flipped:
        return True
    t = poses["t_s"].to_numpy()
    i1 = int(np.searchsorted(t, horizon_s + 1e-9, side="right")) - 1
    i0 = int(np.searchsorted(t, horizon_s - rules.stopped_window_s - 1e-9, side="left"))
    x, y, yaw = (poses[c].to_numpy() for c in ("x_m", "y_m", "yaw_rad"))
    fwd = (x[i1] - x[i0]) * math.cos(yaw[i0]) + (y[i1] - y[i0]) * math.sin(yaw[i0])
    return bool(fwd < rules.stopped_distance_m)


def _clip(poses: pd.DataFrame, horizon_s: float) -> pd.DataFrame:
    return poses[poses["t_s"] <= horizon_s + 1e-9].reset_index(drop=True)


@dataclass
class ReplayReport:
    """The comparison of a replay: per-run rows and the pooled figures (:data:`REPORT_KEYS`)."""

    rows: pd.DataFrame
    runs: int
    skipped: list[dict] = field(default_factory=list)
    mode: str = "straight"
    extra: dict = field(default_factory=dict)

    @staticmethod
    def _figures(rows: pd.DataFrame) -> dict:
        if rows.empty:
            return {
                "rated": 0,
                "run_agreement": None,
                "label_agreement": None,
                "non_traversable_fraction": {"recorded": None, "simulated": None},
                "disagreements": {
                    "recorded_stopped_simulated_moving": 0,
                    "recorded_moving_simulated_stopped": 0,
                },
                "mean_final_distance_m": None,
            }
        n = rows["n_samples"].sum()
        return {
            "rated": int(len(rows)),
            "run_agreement": round(float(rows["agree"].mean()), 4),
            "label_agreement": round(float(rows["label_agree"].sum() / n), 4) if n else None,
            "non_traversable_fraction": {
                "recorded": round(float(rows["recorded_negative"].sum() / n), 4) if n else None,
                "simulated": round(float(rows["simulated_negative"].sum() / n), 4) if n else None,
            },
            "disagreements": {
                "recorded_stopped_simulated_moving": int(
                    (rows["recorded_stopped"] & ~rows["simulated_stopped"]).sum()
                ),
                "recorded_moving_simulated_stopped": int(
                    (~rows["recorded_stopped"] & rows["simulated_stopped"]).sum()
                ),
            },
            "mean_final_distance_m": round(float(rows["final_distance_m"].mean()), 4),
        }

    def to_dict(self) -> dict:
        reasons: dict[str, int] = {}
        for s in self.skipped:
            reasons[s["reason"]] = reasons.get(s["reason"], 0) + 1
        out = {"runs": self.runs, "skipped_by_reason": reasons, **self._figures(self.rows)}
        out["per_terrain"] = {
            t: {"runs": int(len(g)), **self._figures(g)} for t, g in self.rows.groupby("terrain")
        }
        out["mode"] = self.mode
        out.update(self.extra)
        return out


def compare(
    starts,
    recorded_poses: pd.DataFrame,
    simulated,
    rules: ReplayRules = ReplayRules(),
    recorded_windows: dict | None = None,
) -> pd.DataFrame:
    """One row per replayed run: outcomes, label agreement, class counts, final distance.

    ``recorded_windows`` gives the turn window [s] of each recorded turn run by replay run id
    (default: travlib's robot's window).
    """
    from ..sim.labels import LabelConfig, traversability_labels, turnability_labels

    sim_traj = simulated.trajectories()
    sim_runs = simulated.runs().set_index("run_id")
    cfg = simulated.meta["config"]
    from ..sim.run_config import RunConfig, turn_window_s

    run_cfg = RunConfig.from_dict({k: v for k, v in cfg["run"].items() if k != "__type__"})
    labels_cfg = LabelConfig(**{k: v for k, v in cfg["labels"].items() if k != "__type__"})
    rows = []
    for rid, st in enumerate(starts):
        rec = recorded_poses[recorded_poses["run_id"] == rid].reset_index(drop=True)
        sim = sim_traj[sim_traj["run_id"] == rid].reset_index(drop=True)
        end = str(sim_runs.loc[rid, "end_reason"])
        rec_end = str(rec["end_reason"].iloc[0])
        if sim_runs.loc[rid, "excluded"]:
            rows.append(
                {
                    "run_id": rid,
                    "run": st.source_run,
                    "terrain": simulated.meta["terrains"][st.terrain_index]["name"],
                    "excluded": True,
                }
            )
            continue
        horizon = float(min(rec["t_s"].iloc[-1], sim["t_s"].iloc[-1]))
        row = {
            "run_id": rid,
            "run": st.source_run,
            "terrain": simulated.meta["terrains"][st.terrain_index]["name"],
            "mode": st.mode,
            "horizon_s": horizon,
            "simulated_end": end,
            "recorded_end": rec_end,
            "excluded": False,
        }
        if st.mode == "straight":
            rs = _stopped(rec, horizon, rules, rec_end == "flipped" and rec["t_s"].iloc[-1] <= horizon + 1e-9)
            ss = _stopped(
                sim, horizon, rules, end in ("flipped", "fell") and sim["t_s"].iloc[-1] <= horizon + 1e-9
            )
            rc, sc = _clip(rec, horizon), _clip(sim, horizon)
            pr, lr = traversability_labels(rc, labels_cfg)
            ps, ls = traversability_labels(sc, labels_cfg)
            n = min(len(lr), len(ls))
            ok = ~np.isnan(pr[:n]) & ~np.isnan(ps[:n])
            lr, ls = lr[:n][ok], ls[:n][ok]
            tr, tsim = rc.iloc[-1], sc.iloc[-1]
            row.update(
                recorded_stopped=rs,
                simulated_stopped=ss,
                agree=rs == ss,
                n_samples=int(ok.sum()),
                label_agree=int((lr == ls).sum()),
                recorded_negative=int((~lr).sum()),
                simulated_negative=int((~ls).sum()),
                final_distance_m=float(math.hypot(tr["x_m"] - tsim["x_m"], tr["y_m"] - tsim["y_m"])),
            )
        else:
            rec_window = (recorded_windows or {}).get(rid, turn_window_s(run_cfg))
            tr_, lr = turnability_labels(
                rec, st.mode, run_cfg, failed=rec_end == "flipped", window_s=rec_window
            )
            ts_, ls = turnability_labels(sim, st.mode, run_cfg, failed=end in ("flipped", "fell"))
            a, b = bool(lr[0]), bool(ls[0])
            known = not (np.isnan(tr_[0]) or np.isnan(ts_[0]))
            row.update(
                recorded_stopped=not a,
                simulated_stopped=not b,
                agree=(a == b) if known else np.nan,
                n_samples=int(known),
                label_agree=int(known and a == b),
                recorded_negative=int(known and not a),
                simulated_negative=int(known and not b),
                recorded_turned_rad=float(tr_[0]),
                simulated_turned_rad=float(ts_[0]),
                final_distance_m=float(
                    math.hypot(
                        rec["x_m"].iloc[0] - sim["x_m"].iloc[-1], rec["y_m"].iloc[0] - sim["y_m"].iloc[-1]
                    )
                ),
            )
        rows.append(row)
    out = pd.DataFrame(rows)
    return out
