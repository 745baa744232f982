"""Speed of the planner on the Quarry map: the complete Pareto front and the reachability map.

Targets (issue 9): on Quarry (30.4 m x 30.4 m, about 200k existing nodes of the 18 cm,
8-heading graph) the full Pareto front between a start and a goal in at most 1 s, and
the reachability map from a start in at most 0.5 s, on one core (the numba kernels are
single-threaded).

Measured for the two start/goal pairs of chapter 8 and for ``--pairs`` random pairs
(start and goal on known nodes, ``--min-distance`` to ``--max-distance`` apart):

* ``heuristics_s``: the two single-objective backward searches (exact length and
  ``-log p`` to the goal, which also give the shortest and the most probable path);
* ``pareto_s``: BOA* itself; ``front_s = heuristics_s + pareto_s`` is what the target
  is about; ``front_size``, ``labels`` (generated) and ``expanded``;
* ``reach_s``: the reachability map from the start (Dijkstra over the whole graph).

Each timing is the best of ``--repeat`` runs (process CPU time and wall time), after a
warm-up that loads the compiled kernels. The maps are :func:`travlib.plan.planning_map`
of Quarry: ``shipped`` (the shipped CNNs) and ``proxy`` (the geometric stand-in
:func:`travlib.plan.slope_proxy_map`, whose many intermediate probabilities give much
larger fronts); ``--maps`` chooses.

Usage::

    python benchmarks/planning.py                       # both maps, 2 chapter pairs + 20 random pairs
    python benchmarks/planning.py --maps shipped --pairs 50 --json benchmarks/results/planning.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import numpy as np

#: The chapter's Quarry pairs: start (x, y, yaw) and goal (x, y) [m, rad].
CHAPTER_PAIRS = (((4.0, 10.0, 0.0), (16.0, 22.0)), ((6.0, 3.0, 0.0), (26.0, 16.0)))


def _best(fn, repeat: int):
    best_cpu = best_wall = math.inf
    out = None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        best_wall = min(best_wall, time.perf_counter() - w)
        best_cpu = min(best_cpu, time.process_time() - c)
    return out, best_cpu, best_wall


def measure_pair(graph, start, goal, repeat: int) -> dict:
    from travlib.plan import GoalSearch, pareto_front, reachability

    s_node = graph.start_node(*start)
    goals = graph.goal_nodes(*goal)
    search, h_cpu, h_wall = _best(lambda: GoalSearch(graph, goals), repeat)
    if not search.reachable_from(s_node):
        return {"start": list(start), "goal": list(goal), "reachable": False}
    front, p_cpu, p_wall = _best(lambda: pareto_front(graph, s_node, None, search), repeat)
    _, r_cpu, r_wall = _best(lambda: reachability(graph, s_node), repeat)
    probs = front.probabilities()
    return {"start": [round(v, 4) for v in start], "goal": [round(v, 4) for v in goal], "reachable": True,
            "front_size": len(front.paths), "complete": front.complete, "labels": front.labels,
            "expanded": front.expanded, "shortest_m": round(float(front.lengths_m()[0]), 3),
            "shortest_probability": float(probs[0]),
            "most_probable_m": round(float(front.lengths_m()[-1]), 3),
            "most_probable_probability": float(probs[-1]),
            "heuristics_s": round(h_cpu, 4), "pareto_s": round(p_cpu, 4), "front_s": round(h_cpu + p_cpu, 4),
            "front_wall_s": round(h_wall + p_wall, 4), "reach_s": round(r_cpu, 4),
            "reach_wall_s": round(r_wall, 4)}


def random_pairs(graph, n: int, rng, min_m: float, max_m: float):
    h, iy, ix = np.nonzero(graph.node_ok)
    poses = graph.poses(graph.node_index(h, iy, ix))
    known = graph.node_ok.any(axis=0)
    pairs = []
    while len(pairs) < n:
        s = poses[rng.integers(len(poses))]
        a, d = rng.uniform(-math.pi, math.pi), rng.uniform(min_m, max_m)
        gx, gy = s[0] + d * math.cos(a), s[1] + d * math.sin(a)
        jx = int(round((gx - graph.x0_m) / graph.spacing_m))
        jy = int(round((gy - graph.y0_m) / graph.spacing_m))
        if 0 <= jx < graph.nx and 0 <= jy < graph.ny and known[jy, jx]:
            pairs.append(((float(s[0]), float(s[1]), float(s[2])), (gx, gy)))
    return pairs


def summarise(rows: list[dict], front_target_s: float, reach_target_s: float) -> dict:
    ok = [r for r in rows if r["reachable"]]
    front = np.array([r["front_s"] for r in ok])
    reach = np.array([r["reach_s"] for r in ok])
    size = np.array([r["front_size"] for r in ok])
    return {"pairs": len(rows), "reachable_pairs": len(ok),
            "front_s_median": round(float(np.median(front)), 4),
            "front_s_p90": round(float(np.percentile(front, 90)), 4),
            "front_s_max": round(float(front.max()), 4),
            "front_within_target": int((front <= front_target_s).sum()),
            "front_size_median": float(np.median(size)), "front_size_max": int(size.max()),
            "incomplete_fronts": int(sum(not r["complete"] for r in ok)),
            "reach_s_median": round(float(np.median(reach)), 4), "reach_s_max": round(float(reach.max()), 4),
            "reach_within_target": int((reach <= reach_target_s).sum())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=20, help="random pairs besides the chapter's two")
    parser.add_argument("--min-distance", type=float, default=5.0)
    parser.add_argument("--max-distance", type=float, default=25.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--maps", nargs="+", choices=["shipped", "proxy"], default=["shipped", "proxy"],
                        help="the shipped CNNs' map and/or the geometric stand-in")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)

    from travlib.plan import PlanningGraph, planning_map

    out = {"args": vars(args), "targets": {"front_s": 1.0, "reach_s": 0.5}, "maps": {},
           "machine": {"cpu_count": os.cpu_count(), "platform": platform.platform(),
                       "python": platform.python_version(), "load_avg_start": list(os.getloadavg())}}
    for source in args.maps:
        tmap, _ = planning_map("quarry", progress=True, source=source)
        graph, g_cpu, _ = _best(lambda: PlanningGraph.from_map(tmap), 1)  # noqa: B023 (called at once)
        graph.reversed()
        measure_pair(graph, *CHAPTER_PAIRS[0], repeat=1)                         # load the compiled kernels
        rows = [dict(measure_pair(graph, s, g, args.repeat), kind="chapter") for s, g in CHAPTER_PAIRS]
        rng = np.random.default_rng(args.seed)
        for s, g in random_pairs(graph, args.pairs, rng, args.min_distance, args.max_distance):
            rows.append(dict(measure_pair(graph, s, g, args.repeat), kind="random"))
            r = rows[-1]
            if r["reachable"]:
                print(f"{source:8s} front {r['front_size']:5d} paths in {r['front_s']:.3f} s "
                      f"({r['labels']} labels)  reach {r['reach_s']:.3f} s  "
                      f"p* = {r['most_probable_probability']:.3g}")
        card = (tmap.cards or {}).get("model") or {}
        out["maps"][source] = {
            "model": {k: card.get(k) for k in ("kind", "provisional")},
            "map_shape": list(np.shape(tmap.prob)),
            "graph": {"nodes": graph.n_nodes, "existing_nodes": graph.n_existing, "edges": graph.n_edges,
                      "build_s": round(g_cpu, 4)},
            "summary": summarise(rows, 1.0, 0.5), "chapter_pairs": rows[:2], "pairs": rows[2:]}
        print(source, json.dumps(out["maps"][source]["summary"], indent=1))
    out["machine"]["load_avg_end"] = list(os.getloadavg())
    if args.json:
        from travlib.cache import write_json

        write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
