"""Executing plans in simulation (step 2 of :mod:`travlib.plan._check`): each path followed by
:class:`~travlib.plan._follow.PathFollower` in :func:`travlib.sim.simulate_run`, on local worker
processes (:class:`travlib.parallel.ProcessRunner`)."""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np
import pandas as pd

from ._check_config import CheckConfig
from ._follow import PathFollower
from ._graph import is_turn

__all__ = ["TRAJECTORY_COLUMNS", "execute_plan", "nominal_duration_s", "run_plans"]

#: The pose columns kept from each executed run (down-sampled).
TRAJECTORY_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")


def nominal_duration_s(poses: np.ndarray, config: CheckConfig, turn_time_s: float, robot=None) -> float:
    """Time [s] a path takes at ``follow.speed_mps`` (``robot``'s where the config leaves it to the robot,
    default: the default robot) with one turn window per rotation."""
    from ..robot_spec import DEFAULT_ROBOT, ROBOTS

    poses = np.asarray(poses)
    steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    turns = int(np.sum(is_turn(poses)))
    follow = config.follow.for_robot(robot or ROBOTS[DEFAULT_ROBOT])
    return float(steps.sum() / follow.speed_mps + turns * turn_time_s)


def execute_plan(heightmap, poses: np.ndarray, config: CheckConfig, run_config=None, sim=None) -> dict:
    """Execute one planned path in simulation; returns its outcome and its down-sampled poses."""
    from ..sim import RunConfig, simulate_run, turn_window_s
    from ..sim.run_config import EXCLUDED_REASONS

    base = run_config or RunConfig()
    turn_time = turn_window_s(base)
    spec = base.robot_spec
    duration = (config.time_factor * nominal_duration_s(poses, config, turn_time, spec)
                + config.time_margin_s)
    run_config = replace(base, max_duration_s=duration)
    follower = PathFollower(poses, config.follow.for_robot(spec), spec.track_width_m,
                            spec.max_wheel_speed_radps * spec.wheel_radius_m, turn_time,
                            run_config.sample_period_s, turn_angle_rad=run_config.turn_angle_rad)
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
