"""The ``travlib plan`` command: paths on a traversability map.

::

    travlib plan MAP.npz --start X,Y,YAW --goal X,Y [--pareto] [--reach FILE.png]
                 --out FILE.json [--png FILE] [--robot NAME|FILE] [--json]

``MAP.npz`` is a ``travlib map`` file; ``YAW`` is in radians (as the map's ``yaw_rad``,
counter-clockwise from ``+x``). The output file holds ``{"start": [x, y, yaw],
"goal": [x, y], "paths": [{"length_m", "probability", "poses": [[x, y, yaw], ...],
...}, ...]}``: without ``--pareto`` the most probable and the shortest path (in
that order), with it the whole Pareto front sorted by length. An unreachable goal
gives paths of probability 0 (``length_m`` null, no poses). Each path also has its
``kind`` and ``edge_probabilities``; ``"complete": false`` says that the Pareto search
stopped at its label budget (2**25 labels). ``--reach`` draws the
reachability map from the start, ``--png`` the paths on the map. ``--json`` prints
one line: ``paths, lengths_m, probabilities, nodes, seconds, out`` (``nodes``: the graph's,
driving and at-rest states counted apart). ``--robot`` refuses a map made with a model of another
robot (one line, exit 2). ``--ros-frame`` reads the start and goal in the ROS frame of a map made
from a bag (its heightmap's ``frame_id`` and ``origin_m``, :mod:`travlib.ros`) and writes the poses
in it; the file says which frame its coordinates are in (``"frame"``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from ..errors import TravlibError


def _save_figure(fig, path) -> None:
    from ..cache import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")


def _cmd_plan(args: argparse.Namespace) -> int:
    from ..cache import atomic_write
    from ..errors import comma_floats
    from . import PlanningGraph, load_planning_map, plan, reachability

    start = comma_floats(args.start, "--start X,Y,YAW", 3)
    goal = comma_floats(args.goal, "--goal X,Y", 2)
    t0 = time.perf_counter()
    tmap = load_planning_map(args.map)
    where = tmap.meta.get("heightmap", {}) or {}
    ox, oy = (0.0, 0.0)
    if args.ros_frame:
        if where.get("origin_m") is None:
            raise TravlibError(f"{args.map} was not made from a bag: it has no ROS frame; drop --ros-frame")
        ox, oy = (float(v) for v in where["origin_m"])
        start, goal = (start[0] - ox, start[1] - oy, start[2]), (goal[0] - ox, goal[1] - oy)
    if args.robot is not None:   # the map must be this robot's
        from ..robot_spec import map_robot, require_same_robot
        from ..sim.run_config import robot_from_arg

        want, _ = robot_from_arg(args.robot)
        have = map_robot(tmap)
        if have is None:
            raise TravlibError(f"{args.map} does not say which robot it is for (no model card); drop --robot")
        require_same_robot(have, want, f"map {args.map}")
    graph = PlanningGraph.from_map(tmap)
    result = plan(graph, start, goal, pareto=args.pareto)
    reach = reachability(graph, graph.start_node(*start)) if args.reach else None
    seconds = time.perf_counter() - t0
    if args.png or args.reach:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from . import plot_paths, plot_reachability
    if args.png:
        fig, ax = plt.subplots(figsize=(8, 7))
        plot_paths(tmap, result.paths, ax=ax, start=start, goal=goal)
        ax.set_title(f"{len(result.paths)} path(s)")
        _save_figure(fig, args.png)
        plt.close(fig)
    if args.reach:
        fig, ax = plt.subplots(figsize=(8, 7))
        plot_reachability(graph, reach, ax=ax, start=start)
        _save_figure(fig, args.reach)
        plt.close(fig)
    doc = result.to_dict()
    if args.ros_frame:   # back into the bag's frame
        doc["start"][:2] = [round(doc["start"][0] + ox, 6), round(doc["start"][1] + oy, 6)]
        doc["goal"] = [round(doc["goal"][0] + ox, 6), round(doc["goal"][1] + oy, 6)]
        for path in doc["paths"]:
            path["poses"] = [[round(x + ox, 6), round(y + oy, 6), yaw] for x, y, yaw in path["poses"]]
    doc["frame"] = ({"frame_id": where.get("frame_id"), "origin_m": [ox, oy]} if args.ros_frame else
                    {"frame_id": None, "origin_m": [0.0, 0.0],
                     "note": "the map's own frame (its heightmap's lower-left corner at 0, 0)"})
    with atomic_write(args.out, "w") as fh:       # compact: a front may hold thousands of poses
        json.dump(doc, fh, separators=(",", ":"))
    summary = {"paths": len(result.paths), "lengths_m": [p.to_dict()["length_m"] for p in result.paths],
               "probabilities": [p.probability for p in result.paths], "complete": result.complete,
               "nodes": graph.n_existing, "seconds": round(seconds, 3), "out": str(args.out)}
    if args.json:
        print(json.dumps(summary))
    else:
        for p in result.paths:
            length = "-" if not p.reachable else f"{p.length_m:.2f} m"
            print(f"{p.kind:14s} {length:>10s}  p = {p.probability:.4g}")
        print(f"wrote {args.out} ({len(result.paths)} paths, {graph.n_existing} nodes, {seconds:.2f} s)",
              file=sys.stderr)
        if not result.complete:
            print("note: the Pareto search reached its label budget; the front is incomplete "
                  '("complete": false in the file)', file=sys.stderr)
    return 0


def register(subparsers) -> None:
    """Add the ``plan`` command."""
    p = subparsers.add_parser(
        "plan", help="plan paths on a traversability map (most probable, shortest, Pareto front)",
        description="Plan on the pose graph of a traversability map (18 cm grid, 8 headings): the most "
                    "probable and the shortest path from a start pose to a goal position, or the whole "
                    "Pareto front of length vs probability (--pareto).")
    p.add_argument("map", metavar="MAP.npz", help="a traversability map written by `travlib map`")
    p.add_argument("--start", required=True, metavar="X,Y,YAW", help="start pose [m, m, rad]")
    p.add_argument("--goal", required=True, metavar="X,Y", help="goal position [m, m] (any heading)")
    p.add_argument("--pareto", action="store_true", help="the whole Pareto front, sorted by length")
    p.add_argument("--reach", metavar="FILE.png", default=None,
                   help="draw the reachability map from the start")
    p.add_argument("--out", required=True, metavar="FILE.json", help="the paths")
    p.add_argument("--png", metavar="FILE", default=None, help="draw the paths on the map")
    p.add_argument("--robot", metavar="NAME|FILE", default=None,
                   help="refuse a map made for another robot (a registered name or a robot file)")
    p.add_argument("--ros-frame", action="store_true",
                   help="start, goal and poses in the ROS frame of a map made from a bag (its frame_id, "
                        "shifted by its origin)")
    p.add_argument("--json", action="store_true", help="print one line of JSON")
    p.set_defaults(func=_cmd_plan)
