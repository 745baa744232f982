"""Probe scenes for the planner's probabilities: flat ground, a robot with its rear against a wall, a
gap in a wall (issue 18's cases, chapter 8 and ``benchmarks/planning_probes.py``).

:func:`probe_scenes` builds the heightmaps; :func:`planning_probes` maps them with the given (default:
shipped) models, plans on them and, with ``execute``, drives the flat path and the moves away from the
wall in simulation (the robot's own arrival and start are the reference). The figures it returns:

``flat``
    A 7 m straight path on flat ground: its probability (``path_probability``; the product of its
    ``moves`` edges), the smallest move probability on the map (``min_move_prob``; driving or from
    rest), the paper's per-patch P there (``prob``), and the simulated arrival (``arrived``).
``rear_wall``
    The robot facing away from a 40 cm wall with its rear ``offset_m`` from it (0, 0.1, 0.3 m):
    ``move_prob`` (driving), ``move_prob_rest`` (starting at rest, as a robot that has just turned
    away from the wall does; ``None`` for a map without it) and ``prob`` of the cell's pose facing
    away, and whether the pose is feasible; with ``execute``, ``drove_off``: the simulated robot, started
    at rest there, advanced more than ``d`` within ``T`` (the label of a run's first pose,
    :func:`travlib.sim.labels.start_label`).
``gap``
    A 40 cm wall with a 1.6 m gap, start and goal on either side: the most probable path's
    probability, its poses and how many of them put the body into the wall
    (:func:`travlib.mapping.body_intrusion_m` above the feasibility tolerance), with and without
    the map's feasible poses; ``nodes``: the graph's nodes with the patch rule alone, with the
    feasible poses, and how many of the former the body test removes (poses that overlap the wall).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..heightmap import Heightmap

__all__ = ["WALL_HEIGHT_M", "planning_probes", "probe_scenes"]

#: Height of the probe walls [m].
WALL_HEIGHT_M = 0.40

_RES_M = 0.02


def probe_scenes() -> dict[str, Heightmap]:
    """``{"flat", "wall", "gap"}`` heightmaps (0.02 m):

    ``flat`` 11 x 5 m of level ground; ``wall`` 8 x 5 m with a wall 1.2 m thick at ``x`` in
    [1.0, 2.2] m (thicker than the half patch: a robot with its rear against it sees nothing but
    wall behind); ``gap`` 12 x 10 m with a wall 0.1 m thick along ``y`` in [5.0, 5.1] m, open for
    ``x`` in [5.2, 6.8] m.
    """
    flat = np.zeros((250, 550), np.float32)
    wall = np.zeros((250, 400), np.float32)
    wall[:, 50:110] = WALL_HEIGHT_M
    gap = np.zeros((500, 600), np.float32)
    gap[250:255, :] = WALL_HEIGHT_M
    gap[250:255, 260:340] = 0.0
    return {"flat": Heightmap(flat, _RES_M, name="probe-flat"),
            "wall": Heightmap(wall, _RES_M, name="probe-wall"),
            "gap": Heightmap(gap, _RES_M, name="probe-gap")}


def _path(tmap, start, goal):
    from ._graph import PlanningGraph
    from ._plan import most_probable_path

    g = PlanningGraph.from_map(tmap)
    return g, most_probable_path(g, g.start_node(*start), g.goal_nodes(*goal))


def _drives_off(hm: Heightmap, x_m: float, y_m: float, yaw_rad: float, robot) -> bool:
    """Whether the simulated ``robot`` started at rest at the pose advances more than ``d`` within ``T`` (its
    label config's), driven for ``T`` plus a second."""
    from ..sim import RunConfig, simulate_run
    from ..sim.labels import LabelConfig, start_label
    from ..sim.robots import get_robot
    from ..sim.run_config import StartPose

    spec = get_robot(robot)
    labels = LabelConfig.for_robot(spec)
    run = simulate_run(hm, StartPose(x_m, y_m, yaw_rad),
                       replace(RunConfig(robot=spec), max_duration_s=labels.horizon_s + 1.0))
    return start_label(run, labels)[1]


def planning_probes(model=None, turn_model=None, *, execute: bool = True, orientations: int = 32) -> dict:
    """Map the probe scenes and plan on them (module docstring); returns the figures as a dict."""
    from ..mapping import body_intrusion_m, dense_map
    from ..mapping._feasible import FeasibilityConfig

    scenes = probe_scenes()
    maps = {k: dense_map(hm, model, turn_model, orientations, 0.1) for k, hm in scenes.items()}
    out: dict = {}

    # flat: a 7 m straight drive along +x
    tmap = maps["flat"]
    g, path = _path(tmap, (2.0, 2.5, 0.0), (9.0, 2.5))
    known = np.isfinite(tmap.planning_prob)
    lowest = min(float(np.min(a[known])) for a in (tmap.planning_prob, tmap.move_prob_rest) if a is not None)
    flat = {"path_probability": float(path.probability), "length_m": float(path.length_m),
            "moves": int(len(path.edge_probabilities)), "min_move_prob": lowest,
            "prob": float(np.median(tmap.prob[np.isfinite(tmap.prob)]))}
    if execute:
        from ._check_config import CheckConfig
        from ._execute import execute_plan

        run = execute_plan(scenes["flat"], path.poses, CheckConfig())
        flat.update(arrived=bool(run["arrived"]), outcome=str(run["outcome"]))
    out["flat"] = flat

    # rear against the wall, facing away (+x): the wall's face is at x = 2.2 m
    tmap = maps["wall"]
    from ..sim import RunConfig
    from ..sim.robots import get_robot

    robot = (tmap.cards.get("model") or {}).get("robot") or RunConfig.robot
    half = get_robot(robot).length_m / 2
    rows = []
    for offset in (0.0, 0.1, 0.3):
        x = 2.2 + half + offset
        k = tmap.heading_index(0.0)
        r, c, _ = tmap.cell_index(x, 2.5)
        rest = None if tmap.move_prob_rest is None else float(tmap.move_prob_rest[k, r, c])
        rows.append({"offset_m": offset, "x_m": round(x, 3), "move_prob": float(tmap.planning_prob[k, r, c]),
                     "move_prob_rest": rest, "prob": float(tmap.prob[k, r, c]),
                     "pose_ok": None if tmap.pose_ok is None else bool(tmap.pose_ok[0, r, c])})
        if execute:
            rows[-1]["drove_off"] = _drives_off(scenes["wall"], x, 2.5, 0.0, robot)
    out["rear_wall"] = rows

    # through the gap: from below the wall to above it, the gap off to one side
    tmap = maps["gap"]
    cfg = FeasibilityConfig()
    gap, graphs = {}, {}
    for name, m in (("feasible poses", tmap), ("patch only", replace(tmap, pose_ok=None))):
        graphs[name], p = _path(m, (3.0, 3.0, 0.0), (9.0, 7.5))
        poses = p.poses
        intr = np.array([body_intrusion_m(scenes["gap"], np.array([x]), np.array([y]), yaw)[0]
                         for x, y, yaw in poses]) if len(poses) else np.zeros(0)
        gap[name] = {"path_probability": float(p.probability), "length_m": float(p.length_m),
                     "poses": int(len(poses)), "poses_in_wall": int(np.sum(intr > cfg.tolerance_m)),
                     "worst_intrusion_m": float(np.max(intr)) if len(intr) else math.nan}
    g_patch, g_feas = graphs["patch only"], graphs["feasible poses"]
    gap["nodes"] = {"patch only": g_patch.n_existing, "feasible poses": g_feas.n_existing,
                    "removed": int(np.sum(g_patch.node_ok & ~g_feas.node_ok))}
    out["gap"] = gap
    return out
