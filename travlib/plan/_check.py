"""Checking plans in simulation: execute planned paths in pybullet and compare with their probability.

The paper checked a few paths with the real robot; here many short plans are executed
on the *same heightmap* the traversability map was computed from:

1. :func:`draw_plans` draws start/goal pairs ``min_distance_m`` to ``max_distance_m``
   apart (start: a node whose footprint could rest on the terrain, the simulation's
   start rule; goal: a known grid position, for a fraction ``ahead_fraction`` of the
   pairs within 30 degrees of the start heading, so that some paths need no turn),
   computes the Pareto front of each pair on a crop of the map around it, and picks
   *one* path of each front no longer than ``max_length_m``: the one whose probability
   is nearest to a uniform draw in ``[0, 1]``, so that the predicted probabilities
   spread over as much of the range as the map allows (the choice depends on the
   predictions only, never on outcomes, so it does not bias the comparison).
2. :func:`run_plans` executes each path from its start node with
   :class:`~travlib.plan._follow.PathFollower` in :func:`travlib.sim.simulate_run`
   (``mode="follow"``), on worker processes (``spawn``); the run may last
   ``time_factor`` times the path's nominal duration plus ``time_margin_s``.
3. :func:`calibration_table` bins the predicted path probabilities and compares each
   bin's mean with the observed arrival rate (95 % Wilson intervals).

An executed path *arrived* if the controller reached its end (outcome ``"arrived"``);
runs ended by a physics failure (``fell_through``, ``blew_up``) are excluded. For the
analysis every attempted edge gets an outcome: the edges before the one the robot
failed on succeeded, that one failed, the later ones were not attempted
(:meth:`PlanCheck.edge_outcomes`): if edges are calibrated but paths are not, the
Markov assumption (independent edges) is at fault rather than the classifier.

:func:`check_plans` caches the whole result (:mod:`travlib.cache`, kind ``plan_checks``)
keyed by the check config, the map's digest and the heightmap.
"""

from __future__ import annotations

import hashlib
import math
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import TravlibError
from ._follow import FollowConfig, PathFollower
from ._graph import PlanningGraph
from ._plan import GoalSearch, pareto_front

#: The pose columns kept from each executed run (down-sampled).
TRAJECTORY_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")


@dataclass(frozen=True)
class CheckConfig:
    """How plans are drawn and executed (module docstring).

    Attributes
    ----------
    n_paths : int
        Planned paths to execute.
    seed : int
        Seed of the start/goal pairs and of the choice of path on each front.
    min_distance_m, max_distance_m : float
        Straight-line distance between start and goal [m].
    ahead_fraction : float
        Fraction of the pairs whose goal lies within 30 degrees of the start heading.
    max_length_m : float
        Longest path executed [m] (longer paths of a front are not chosen).
    crop_margin_m : float
        Margin around the pair's bounding box of the map crop the front is computed on [m].
    time_factor, time_margin_s : float
        A run may last ``time_factor * nominal + time_margin_s`` [s] (nominal: length at
        ``follow.speed_mps`` plus one turn window per rotation).
    trajectory_rate_hz : float
        Rate at which executed poses are kept [Hz].
    follow : FollowConfig
    physics_timestep_s : float or None
        Override of the simulation's physics step (None: production physics).
    """

    n_paths: int = 240
    seed: int = 7
    min_distance_m: float = 1.0
    max_distance_m: float = 3.5
    ahead_fraction: float = 0.5
    max_length_m: float = 6.0
    crop_margin_m: float = 2.5
    time_factor: float = 2.0
    time_margin_s: float = 10.0
    trajectory_rate_hz: float = 5.0
    follow: FollowConfig = field(default_factory=FollowConfig)

    def __post_init__(self) -> None:
        if self.n_paths < 1:
            raise TravlibError(f"n_paths must be >= 1, got {self.n_paths}")
        if not 0 < self.min_distance_m <= self.max_distance_m:
            raise TravlibError("need 0 < min_distance_m <= max_distance_m")


# ------------------------------------------------------------------ drawing plans
def crop_map(tmap, x_range_m: tuple[float, float], y_range_m: tuple[float, float]):
    """The part of a map whose cell centres fall in the given ranges (:meth:`TraversabilityMap.crop`)."""
    return tmap.crop(x_range_m, y_range_m)


def _restable(heightmap, poses: np.ndarray, run_config) -> np.ndarray:
    """Whether the robot's footprint could rest at each pose (the simulation's start rule)."""
    from ..sim.starts import footprint_fit

    spread, slope = footprint_fit(heightmap, poses[:, 0], poses[:, 1], poses[:, 2], run_config.robot_spec)
    with np.errstate(invalid="ignore"):
        return (spread <= run_config.start_max_spread_m) & (slope <= run_config.start_max_slope_rad)


def draw_plans(tmap, heightmap, config: CheckConfig = CheckConfig(), run_config=None) -> pd.DataFrame:
    """Start/goal pairs and the path chosen on each one's Pareto front (module docstring).

    Returns
    -------
    pandas.DataFrame
        One row per plan: ``check_id, start_x_m, start_y_m, start_yaw_rad, goal_x_m, goal_y_m,
        front_size, front_index, target_probability, predicted, length_m, n_edges,
        n_turns, min_edge_probability``, plus ``poses`` ((M, 3) arrays) and
        ``edge_probabilities`` columns.
    """
    from ..sim import RunConfig

    run_config = run_config or RunConfig()
    rng = np.random.default_rng(config.seed)
    full = PlanningGraph.from_map(tmap)
    h, iy, ix = np.nonzero(full.node_ok)
    candidates = full.poses(full.node_index(h, iy, ix))
    rows = []
    attempts = 0
    while len(rows) < config.n_paths:
        attempts += 1
        if attempts > 200 * config.n_paths:
            raise TravlibError(f"found only {len(rows)} plans in {attempts} attempts on {heightmap.name!r}")
        batch = candidates[rng.integers(len(candidates), size=64)]
        ok = batch[_restable(heightmap, batch, run_config)]
        for start in ok:
            ahead = rng.uniform() < config.ahead_fraction
            spread = math.pi / 6 if ahead else math.pi
            angle = (start[2] if ahead else 0.0) + rng.uniform(-spread, spread)
            dist = rng.uniform(config.min_distance_m, config.max_distance_m)
            goal = (start[0] + dist * math.cos(angle), start[1] + dist * math.sin(angle))
            u = rng.uniform()
            m = config.crop_margin_m
            sub = crop_map(tmap, (min(start[0], goal[0]) - m, max(start[0], goal[0]) + m),
                           (min(start[1], goal[1]) - m, max(start[1], goal[1]) + m))
            try:
                g = PlanningGraph.from_map(sub)
                s_node = g.start_node(*start)
                search = GoalSearch(g, g.goal_nodes(*goal))
            except TravlibError:
                continue
            if not search.reachable_from(s_node):
                continue
            front = pareto_front(g, s_node, None, search)
            if not front.paths or not front.complete:
                continue
            probs = np.where(front.lengths_m() <= config.max_length_m, front.probabilities(), np.inf)
            if not np.isfinite(probs).any():
                continue
            k = int(np.argmin(np.abs(probs - u)))
            p = front.paths[k]
            turns = int(np.sum(np.all(np.isclose(p.poses[1:, :2], p.poses[:-1, :2]), axis=1)))
            lowest = float(p.edge_probabilities.min()) if len(p.poses) > 1 else 1.0
            rows.append({"check_id": len(rows), "start_x_m": p.poses[0, 0], "start_y_m": p.poses[0, 1],
                         "start_yaw_rad": p.poses[0, 2], "goal_x_m": goal[0], "goal_y_m": goal[1],
                         "front_size": len(front.paths), "front_index": k, "target_probability": u,
                         "predicted": p.probability, "length_m": p.length_m,
                         "n_edges": len(p.edge_probabilities), "n_turns": turns,
                         "min_edge_probability": lowest,
                         "poses": p.poses, "edge_probabilities": p.edge_probabilities})
            if len(rows) == config.n_paths:
                break
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ executing plans
def nominal_duration_s(poses: np.ndarray, config: CheckConfig, turn_time_s: float) -> float:
    """Time [s] a path takes at ``follow.speed_mps`` with one turn window per rotation."""
    poses = np.asarray(poses)
    steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    turns = int(np.sum(steps < 1e-9))
    return float(steps.sum() / config.follow.speed_mps + turns * turn_time_s)


def execute_plan(heightmap, poses: np.ndarray, config: CheckConfig, run_config=None, sim=None) -> dict:
    """Execute one planned path in simulation; returns its outcome and its down-sampled poses."""
    from ..sim import RunConfig, simulate_run, turn_window_s
    from ..sim.run_config import EXCLUDED_REASONS

    base = run_config or RunConfig()
    turn_time = turn_window_s(base)
    duration = config.time_factor * nominal_duration_s(poses, config, turn_time) + config.time_margin_s
    run_config = replace(base, max_duration_s=duration)
    spec = run_config.robot_spec
    follower = PathFollower(poses, config.follow, spec.track_width_m,
                            spec.max_wheel_speed_radps * spec.wheel_radius_m, turn_time,
                            run_config.sample_period_s)
    res = simulate_run(heightmap, tuple(float(v) for v in poses[0]), run_config, mode="follow", sim=sim,
                       controller=follower)
    outcome = follower.outcome or res.end_reason
    step = max(1, int(round(run_config.sample_rate_hz / config.trajectory_rate_hz)))
    traj = res.poses[list(TRAJECTORY_COLUMNS)].iloc[::step]
    if len(res.poses) and (len(res.poses) - 1) % step:
        traj = pd.concat([traj, res.poses[list(TRAJECTORY_COLUMNS)].iloc[[-1]]])
    return {"arrived": outcome == "arrived", "outcome": outcome, "end_reason": res.end_reason,
            "excluded": res.end_reason in EXCLUDED_REASONS, "edge_reached": int(follower.edge),
            "sim_time_s": float(res.sim_time_s), "wall_time_s": float(res.wall_time_s),
            "trajectory": traj.to_numpy(dtype=np.float64)}


_WORKER: dict = {}


def _init_worker(heightmap_source, config: CheckConfig) -> None:
    _WORKER.update(source=heightmap_source, config=config, heightmap=None)


def _worker_heightmap():
    if _WORKER["heightmap"] is None:
        src = _WORKER["source"]
        if isinstance(src, str):
            from ..maps import load_map

            src = load_map(src)
        _WORKER["heightmap"] = src
    return _WORKER["heightmap"]


def _task(items: list[tuple[int, np.ndarray]]) -> list[tuple[int, dict]]:
    hm = _worker_heightmap()
    return [(i, execute_plan(hm, poses, _WORKER["config"])) for i, poses in items]


def run_plans(heightmap, plans: pd.DataFrame, config: CheckConfig, workers: int = 1,
              heightmap_source=None, progress: bool = False) -> pd.DataFrame:
    """Execute every plan of :func:`draw_plans` (``workers`` processes, ``spawn``).

    ``heightmap_source`` (a registered map name) lets workers load the heightmap
    themselves instead of receiving a copy. The results do not depend on ``workers``.
    Returns ``plans`` with the columns of :func:`execute_plan` added.
    """
    from tqdm import tqdm  # not tqdm.auto: no widget in a notebook

    items = list(zip(plans["check_id"].astype(int), plans["poses"], strict=True))
    results: dict[int, dict] = {}
    bar = tqdm(total=len(items), desc=f"plan checks {heightmap.name}", unit="path",
               disable=not progress or None, file=sys.stderr)
    if workers <= 1:
        _init_worker(heightmap, config)
        for i, poses in items:
            results[i] = execute_plan(heightmap, poses, config)
            bar.update()
    else:
        from ..parallel import ProcessRunner
        from ..parallel import results as finished

        chunk = max(1, min(8, len(items) // (4 * workers)))
        with ProcessRunner(workers, _init_worker, (heightmap_source or heightmap, config)) as pool:
            futures = [pool.submit(_task, items[a:a + chunk]) for a in range(0, len(items), chunk)]
            for _, done in finished(futures):
                for i, res in done:
                    results[i] = res
                    bar.update()
    bar.close()
    out = plans.copy()
    for key in ("arrived", "outcome", "end_reason", "excluded", "edge_reached", "sim_time_s", "wall_time_s",
                "trajectory"):
        out[key] = [results[int(i)][key] for i in out["check_id"]]
    return out


# ------------------------------------------------------------------ calibration
def wilson_interval(k, n, z: float = 1.96) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a proportion ``k / n`` (arrays; NaN where ``n = 0``)."""
    k, n = np.asarray(k, dtype=np.float64), np.asarray(n, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        den = 1 + z**2 / n
        centre = (p + z**2 / (2 * n)) / den
        half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / den
        lo, hi = np.clip(centre - half, 0, 1), np.clip(centre + half, 0, 1)
        return np.fmin(lo, p), np.fmax(hi, p)              # p itself inside, whatever the rounding


def calibration_table(predicted, observed, bins: int = 10, min_count: int = 20,
                      tolerance: float = 0.1) -> pd.DataFrame:
    """Per probability bin: count, mean prediction, observed rate, 95 % Wilson interval.

    ``within`` is whether ``|observed rate - mean prediction| <= tolerance`` (None for bins
    with fewer than ``min_count`` items).
    """
    predicted = np.asarray(predicted, dtype=np.float64)
    observed = np.asarray(observed, dtype=bool)
    edges = np.linspace(0, 1, bins + 1)
    idx = np.clip(np.digitize(predicted, edges[1:-1]), 0, bins - 1)
    rows = []
    for b in range(bins):
        m = idx == b
        n, k = int(m.sum()), int(observed[m].sum())
        lo, hi = wilson_interval(k, n)
        mean = float(predicted[m].mean()) if n else math.nan
        rate = k / n if n else math.nan
        rows.append({"bin_low": edges[b], "bin_high": edges[b + 1], "paths": n, "arrived": k,
                     "mean_predicted": mean, "arrived_rate": rate, "ci_low": float(lo), "ci_high": float(hi),
                     "within": (abs(rate - mean) <= tolerance) if n >= min_count else None})
    return pd.DataFrame(rows)


def calibration_summary(table: pd.DataFrame) -> dict:
    """``bins_judged`` (bins with enough paths), ``bins_within`` (of those, within the tolerance)
    and ``largest_gap`` (their largest |observed - predicted|, NaN if none) of a calibration table."""
    judged = table[table["within"].notna()]
    gap = float(np.abs(judged["arrived_rate"] - judged["mean_predicted"]).max()) if len(judged) else math.nan
    return {"bins_judged": len(judged), "bins_within": int(judged["within"].sum()), "largest_gap": gap}


# ------------------------------------------------------------------ the whole check, cached
@dataclass(frozen=True, eq=False)
class PlanCheck:
    """The executed plans of :func:`check_plans` (one row per path in ``results``)."""

    results: pd.DataFrame
    meta: dict

    @property
    def valid(self) -> pd.DataFrame:
        """The results without excluded runs (physics failures)."""
        return self.results[~self.results["excluded"]]

    def calibration(self, predictor: str = "predicted", **kw) -> pd.DataFrame:
        """:func:`calibration_table` of ``predictor``: a column (e.g. ``min_edge_probability``), or
        ``"recalibrated"`` (:meth:`recalibrated_predictions`)."""
        v = self.valid
        p = (self.recalibrated_predictions().reindex(v["check_id"]).to_numpy() if predictor == "recalibrated"
             else v[predictor])
        return calibration_table(p, v["arrived"], **kw)

    def edge_outcomes(self) -> pd.DataFrame:
        """Every attempted edge: ``check_id, edge, kind ("move"/"turn"), probability, succeeded``.

        Edges before the one the robot was on when it failed succeeded, that one failed;
        all edges of an arrived path succeeded; later edges are not attempted.
        """
        rows = []
        for r in self.valid.itertuples():
            poses, probs = r.poses, r.edge_probabilities
            turn = np.all(np.isclose(poses[1:, :2], poses[:-1, :2]), axis=1)
            last = len(probs) - 1 if r.arrived else min(int(r.edge_reached), len(probs) - 1)
            for e in range(last + 1):
                rows.append((r.check_id, e, "turn" if turn[e] else "move", float(probs[e]),
                             bool(r.arrived or e < last)))
        return pd.DataFrame(rows, columns=["check_id", "edge", "kind", "probability", "succeeded"])

    def recalibrated_predictions(self, bins: int = 10) -> pd.Series:
        """Path probabilities recomputed with *observed* edge success rates (in-sample).

        Each edge's predicted probability is replaced by the success rate of the attempted
        edges of its kind (move, turn) in its probability bin (the bin's whole kind when
        the bin is empty), and a path's probability is again the product. If these paths
        are calibrated while the original ones are not, the edges' probabilities (the
        classifiers) were at fault, not the independence of the edges (the Markov
        assumption). Indexed by ``check_id``.
        """
        e = self.edge_outcomes()
        edges = np.linspace(0, 1, bins + 1)[1:-1]
        rate = {}
        for kind, grp in e.groupby("kind"):
            b = np.digitize(grp["probability"], edges)
            per_bin = grp.groupby(b)["succeeded"].mean()
            rate[kind] = np.array([per_bin.get(i, grp["succeeded"].mean()) for i in range(bins)])
        out = {}
        for r in self.valid.itertuples():
            turn = np.all(np.isclose(r.poses[1:, :2], r.poses[:-1, :2]), axis=1)
            b = np.digitize(r.edge_probabilities, edges)
            p = [rate.get("turn" if t else "move", np.ones(bins))[i] for t, i in zip(turn, b, strict=True)]
            out[r.check_id] = float(np.prod(p))
        return pd.Series(out, name="recalibrated")

    def edge_bias(self) -> pd.DataFrame:
        """Per kind of edge (index ``"move"``, ``"turn"``): ``edges`` attempted, their ``mean_predicted``
        probability, the ``observed`` success rate and ``observed - predicted``."""
        out = self.edge_outcomes().groupby("kind").agg(edges=("probability", "size"),
                                                       mean_predicted=("probability", "mean"),
                                                       observed=("succeeded", "mean"))
        out["observed - predicted"] = out["observed"] - out["mean_predicted"]
        return out

    def verdict(self, **calibration_kw) -> dict:
        """Whether the paths are calibrated and, if not, what is at fault (chapter 8's reading).

        ``scores``: :func:`calibration_summary` of three ways to score a path, the product of the
        predicted edge probabilities (the planner's), the product of the edges' observed rates
        (:meth:`recalibrated_predictions`) and the least probable edge alone; ``met``: every judged
        bin of the first within the tolerance; ``classifiers_at_fault``: observed edge rates put a
        larger share of bins within it (then the edges' probabilities are wrong, not their
        independence); ``worst_kind``: the kind of edge of :meth:`edge_bias` furthest off;
        ``text``: the verdict in words. ``calibration_kw`` go to :func:`calibration_table`.
        """
        ways = {"(a) product of predicted edges": "predicted",
                "(c) product of observed edge rates": "recalibrated",
                "(d) least probable edge": "min_edge_probability"}
        scores = {name: calibration_summary(self.calibration(col, **calibration_kw))
                  for name, col in ways.items()}
        a, c = scores["(a) product of predicted edges"], scores["(c) product of observed edge rates"]
        met = a["bins_judged"] > 0 and a["bins_within"] == a["bins_judged"]
        bias = self.edge_bias()
        worst = str(bias["observed - predicted"].abs().idxmax()) if len(bias) else None
        at_fault = c["bins_within"] / max(c["bins_judged"], 1) > a["bins_within"] / max(a["bins_judged"], 1)
        if met:
            text = f"Target met: all {a['bins_judged']} judged bins within the tolerance."
        else:
            off = a["bins_judged"] - a["bins_within"]
            text = (f"Target missed: {off} of {a['bins_judged']} judged bins off by more than the tolerance "
                    f"(largest gap {a['largest_gap']:.2f}). ")
            if at_fault:
                text += (f"With observed edge rates {c['bins_within']} of {c['bins_judged']} bins are "
                         f"within it (against {a['bins_within']} of {a['bins_judged']}): the classifiers' "
                         "edge probabilities are the main fault")
            else:
                text += ("Observed edge rates do not fix it: the Markov product itself (correlated edges) "
                         "is at fault")
            if worst is not None:
                text += (f"; the most biased edges are the {worst}s (observed - predicted "
                         f"{bias.loc[worst, 'observed - predicted']:+.3f} over {bias.loc[worst, 'edges']} "
                         "attempts).")
        return {"scores": scores, "met": met, "classifiers_at_fault": bool(at_fault), "worst_kind": worst,
                "text": text}

    def failed_edges(self) -> pd.DataFrame:
        """The edge each failed path failed on: ``check_id, edge, kind, probability, outcome``."""
        e = self.edge_outcomes()
        e = e[~e["succeeded"]].drop(columns="succeeded")
        outcome = self.valid.set_index("check_id")["outcome"]
        return e.assign(outcome=outcome.reindex(e["check_id"]).to_numpy()).reset_index(drop=True)


def map_digest(tmap) -> str:
    """A short hash of a map's arrays (what the planner reads)."""
    h = hashlib.sha256()
    for name in ("prob", "turn_prob", "x_m", "y_m", "turn_prob_oriented"):
        a = getattr(tmap, name)
        if a is not None:
            h.update(name.encode())
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class _CheckKey:
    heightmap: str
    map_digest: str
    check: CheckConfig
    run: object


def check_plans(heightmap_name: str, tmap, config: CheckConfig = CheckConfig(), workers: int | None = None,
                progress: bool = False, recording: bool = True) -> PlanCheck:
    """Draw, execute and record plans on a registered heightmap (cached; module docstring).

    Parameters
    ----------
    heightmap_name : str
        Registered map name (:func:`travlib.maps.load_map`) the map ``tmap`` was computed on.
    tmap : traversability map
    config : CheckConfig
    workers : int, optional
        Simulation processes (default: the profile's).
    recording : bool
        Also write ``recording.rrd`` (terrain, planned and executed paths) in the entry.

    Returns
    -------
    PlanCheck
        ``meta["folder"]`` is the cache entry (with ``recording.rrd``).
    """
    from ..cache import cached, load_meta
    from ..maps import load_map
    from ..profiles import current_profile
    from ..sim import RunConfig

    hm = load_map(heightmap_name)
    run_config = RunConfig()
    key = _CheckKey(heightmap_name, map_digest(tmap), config, run_config)
    workers = current_profile().workers if workers is None else workers

    def build(folder: Path) -> None:
        plans = draw_plans(tmap, hm, config, run_config)
        done = run_plans(hm, plans, config, workers=workers, heightmap_source=heightmap_name,
                         progress=progress)
        _save(folder, done)
        if recording:
            from ._rerun import log_checks

            log_checks(folder / "recording.rrd", hm, done, recording_id=f"plan-check-{heightmap_name}")

    folder = cached("plan_checks", key, build, heightmap=heightmap_name,
                    map_cards=tmap.cards)
    meta = load_meta(folder)
    meta["folder"] = str(folder)
    return PlanCheck(_load(folder), meta)


def _save(folder: Path, results: pd.DataFrame) -> None:
    from ..cache import atomic_path

    flat = results.drop(columns=["poses", "edge_probabilities", "trajectory"])
    with atomic_path(folder / "results.parquet") as tmp:
        flat.to_parquet(tmp)
    arrays = {}
    for r in results.itertuples():
        arrays[f"poses_{r.check_id}"] = r.poses
        arrays[f"edges_{r.check_id}"] = r.edge_probabilities
        arrays[f"trajectory_{r.check_id}"] = r.trajectory
    with atomic_path(folder / "paths.npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)


def _load(folder: Path) -> pd.DataFrame:
    results = pd.read_parquet(folder / "results.parquet")
    with np.load(folder / "paths.npz") as z:
        for col, prefix in (("poses", "poses"), ("edge_probabilities", "edges"),
                            ("trajectory", "trajectory")):
            results[col] = [z[f"{prefix}_{i}"] for i in results["check_id"]]
    return results
