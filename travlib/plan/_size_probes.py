"""Probe scenes where robots of different size part ways (issue 19): a 10 cm step and a 60 cm passage.

:func:`size_scenes` builds them; :func:`size_probes` maps each with each robot's (default: shipped)
models and reads, per robot and scene, what a planner would see:

``line_min``
    The smallest move probability (driving, the planner's ``planning_prob``) along the straight line
    that crosses the obstacle head-on, with the pose infeasible (body in the wall) counting as 0: the
    map's verdict on driving straight across.
``path_probability``, ``length_m``
    The most probable path from one side to the other (start and goal 2.5 m before and after the
    obstacle): the planner's verdict, detours included (there are none: the step spans the scene and
    the passage is the only opening).
``traversable``
    ``path_probability > 0.5``.

The scenes are 0.02 m heightmaps wide enough for the larger robot's patch: ``step`` 10 x 6 m, level
for ``x < 5`` and 10 cm higher beyond; ``passage`` 10 x 7 m with a 40 cm wall 1 m thick at ``x`` in
[4.5, 5.5] m, open over the 0.6 m centred on ``y = 3.5`` m.
"""

from __future__ import annotations

import numpy as np

from ..heightmap import Heightmap

__all__ = ["SIZE_PROBES", "size_probes", "size_scenes"]

_RES_M = 0.02

#: The scenes' obstacles: (scene, what, size [m]).
SIZE_PROBES = (("step", "step height", 0.10), ("passage", "passage width", 0.60))


def size_scenes() -> dict[str, Heightmap]:
    """``{"step", "passage"}`` heightmaps (module docstring)."""
    x = (np.arange(500) + 0.5) * _RES_M
    step = np.tile(np.where(x > 5.0, SIZE_PROBES[0][2], 0.0), (300, 1)).astype(np.float32)
    y = (np.arange(350) + 0.5) * _RES_M
    xx, yy = np.meshgrid(x, y)
    wall = (xx > 4.5) & (xx < 5.5) & (np.abs(yy - 3.5) > SIZE_PROBES[1][2] / 2)
    passage = np.where(wall, 0.40, 0.0).astype(np.float32)
    return {"step": Heightmap(step, _RES_M, name="probe-step"),
            "passage": Heightmap(passage, _RES_M, name="probe-passage")}


def _line_min(tmap, y_m: float, x0_m: float, x1_m: float) -> float:
    xs = np.arange(x0_m, x1_m + 1e-9, float(tmap.stride_m))
    p = tmap.planning_prob_at(xs, np.full_like(xs, y_m), np.zeros_like(xs))
    if tmap.pose_ok is not None:
        r, c, _ = tmap.cell_index(xs, np.full_like(xs, y_m))
        p = np.where(tmap.pose_ok[0, r, c], p, 0.0)
    return float(np.nanmin(p)) if np.isfinite(p).any() else float("nan")


def size_probes(robots=None, models: dict | None = None, orientations: int = 32,
                stride_m: float = 0.1) -> tuple[dict, dict]:
    """Map and plan the size scenes for each robot (module docstring; default: every registered robot).

    ``models``: ``{robot: (model, turn_model)}`` (default: each registered robot's shipped models).
    Returns ``(figures, maps)``: ``figures[robot][scene]`` the dict of the module docstring,
    ``maps[robot][scene]`` the :class:`~travlib.mapping.TraversabilityMap`.
    """
    from ..mapping import dense_map
    from ..mapping._dense import resolve_model
    from ..robot_spec import ROBOTS
    from ._graph import PlanningGraph
    from ._plan import most_probable_path

    robots = tuple(ROBOTS) if robots is None else tuple(robots)
    scenes = size_scenes()
    figures: dict = {}
    maps: dict = {}
    for robot in robots:
        model, turn = (models or {}).get(robot, (None, None))
        model, turn = resolve_model(model, "cnn", robot), resolve_model(turn, "turn-cnn", robot)
        figures[robot], maps[robot] = {}, {}
        for name, hm in scenes.items():
            tmap = dense_map(hm, model, turn, orientations, stride_m)
            yc = hm.height_m / 2
            g = PlanningGraph.from_map(tmap)
            path = most_probable_path(g, g.start_node(2.5, yc, 0.0), g.goal_nodes(7.5, yc))
            figures[robot][name] = {"line_min": _line_min(tmap, yc, 3.0, 7.0),
                                    "path_probability": float(path.probability),
                                    "length_m": float(path.length_m),
                                    "traversable": bool(path.probability > 0.5)}
            maps[robot][name] = tmap
    return figures, maps
