"""Drawing the plans a check executes (step 1 of :mod:`travlib.plan._check`): start/goal pairs where the
robot could rest, and one path of each pair's Pareto front, chosen by its predicted probability only."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..errors import TravlibError
from ._check_config import CheckConfig
from ._graph import PlanningGraph, is_turn
from ._plan import GoalSearch, pareto_front

__all__ = ["draw_plans"]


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
            lo = config.min_target_probability
            u = rng.uniform() if lo == 0.0 else rng.uniform(lo, 1.0)
            m = config.crop_margin_m
            sub = tmap.crop((min(start[0], goal[0]) - m, max(start[0], goal[0]) + m),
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
            if not np.isfinite(probs).any() or (lo > 0.0 and probs[np.isfinite(probs)].max() < lo):
                continue
            k = int(np.argmin(np.abs(probs - u)))
            p = front.paths[k]
            turns = int(np.sum(is_turn(p.poses)))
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
