"""Paths on the planning graph: most probable, shortest, the Pareto front, reachability."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_plan_graph import grid_map

from travlib.plan import PlanningGraph, most_probable_path, pareto_front, plan, reachability, shortest_path
from travlib.plan._graph import LENGTH_TICK_M


def _all_paths_front(g: PlanningGraph, start: int, goals) -> list[tuple[float, float]]:
    """Brute force: (length_m, probability) of every simple path start -> goal cell, non-dominated."""
    goals = set(int(n) for n in goals)
    found = {}

    def walk(u, seen, ticks, prob):
        if u in goals:
            key = (ticks, round(prob, 12))
            found[key] = (ticks * LENGTH_TICK_M, prob)
            return
        for j, v in enumerate(g.succ[u]):
            if v >= 0 and int(v) not in seen:
                walk(int(v), seen | {int(v)}, ticks + int(g.c1[u, j]), prob * g.edge_prob[u, j])

    walk(start, {start}, 0, 1.0)
    pts = list(found.values())
    keep = [p for p in pts if not any(q[0] <= p[0] + 1e-12 and q[1] >= p[1] - 1e-12 and
                                      (q[0] < p[0] - 1e-12 or q[1] > p[1] + 1e-12) for q in pts)]
    return sorted(set((round(a, 9), round(b, 9)) for a, b in keep))


@pytest.mark.parametrize("seed", range(3))
def test_pareto_front_on_a_grid_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    move = rng.choice([0.3, 0.6, 0.9, 0.99, 1.0], size=(8, 2, 3))
    move[rng.random((8, 2, 3)) < 0.15] = np.nan
    move[:, 0, 0] = 0.9
    move[:, 1, 2] = 0.9
    turn = rng.choice([0.5, 0.8, 1.0], size=(2, 3))
    g = PlanningGraph.from_map(grid_map(move, turn))
    start = g.start_node(0.09, 0.09, 0.0)
    goals = g.goal_nodes(0.45, 0.27)
    front = pareto_front(g, start, goals)
    got = [(round(p.length_m, 9), round(p.probability, 9)) for p in front.paths]
    assert front.complete and got == _all_paths_front(g, start, goals)
    assert np.all(np.diff(front.lengths_m()) > 0) and np.all(np.diff(front.probabilities()) > 0)
    assert front.paths[0].length_m == pytest.approx(shortest_path(g, start, goals).length_m)
    assert front.paths[-1].probability == pytest.approx(most_probable_path(g, start, goals).probability)


@pytest.mark.parametrize("seed", range(3))
def test_pareto_front_of_a_driving_and_at_rest_graph_equals_brute_force(seed):
    """Two layers (moves from rest on their own probability, mostly below the driving one, sometimes
    above): the front, pruned with the dominating twins, is still every non-dominated path."""
    from dataclasses import replace

    rng = np.random.default_rng(10 + seed)
    move = rng.choice([0.3, 0.6, 0.9, 0.99], size=(8, 2, 3))
    move[rng.random((8, 2, 3)) < 0.1] = np.nan
    move[:, 0, 0] = move[:, 1, 2] = 0.9
    rest = np.where(rng.random(move.shape) < 0.8, move * rng.choice([0.5, 0.9, 1.0], size=move.shape),
                    np.minimum(1.0, move * 1.05))
    base = grid_map(move, rng.choice([0.5, 0.8, 1.0], size=(2, 3)))
    g = PlanningGraph.from_map(replace(base, move_prob=base.prob, move_prob_rest=rest.astype(np.float32)))
    twin, rest_nodes = g.dominating_twin(), g.at_rest(np.arange(g.n_nodes))
    assert g.layers == 2 and (twin >= 0).any() and (twin[rest_nodes] < 0).any()
    assert (twin[~rest_nodes] < 0).all()
    start = g.start_node(0.09, 0.09, 0.0)
    goals = g.goal_nodes(0.45, 0.27)
    front = pareto_front(g, start, goals)
    got = [(round(p.length_m, 9), round(p.probability, 9)) for p in front.paths]
    assert front.complete and got == _all_paths_front(g, start, goals)


def _uniform(ny, nx, p=0.9, turn=1.0):
    return np.full((8, ny, nx), p), np.full((ny, nx), turn)


def test_shortest_and_most_probable_paths():
    move, turn = _uniform(5, 7, 0.99)
    move[0, 2, 1:5] = 0.2                      # the straight row along +x is risky
    g = PlanningGraph.from_map(grid_map(move, turn))
    start, goal = (0.09 + 0.18, 0.09 + 2 * 0.18, 0.0), (0.09 + 6 * 0.18, 0.09 + 2 * 0.18)
    result = plan(g, start, goal)
    best, short = result.paths
    assert (best.kind, short.kind) == ("most_probable", "shortest")
    assert short.length_m == pytest.approx(5 * 0.18) and short.probability == pytest.approx(0.2**4 * 0.99)
    assert np.allclose(short.poses[:, 1], start[1]) and np.allclose(short.poses[:, 2], 0)
    # best: leave the row diagonally, go straight, come back diagonally: 5 moves, 3 turns
    assert best.probability == pytest.approx(0.99**5)
    assert best.length_m == pytest.approx(3 * 0.18 + 2 * 0.18 * math.sqrt(2))
    assert len(best.poses) == 1 + 5 + 3
    assert best.probability == pytest.approx(np.prod(best.edge_probabilities))
    d = result.to_dict()
    assert d["start"] == list(start) and d["goal"] == list(goal) and len(d["paths"]) == 2
    assert set(d["paths"][0]) >= {"length_m", "probability", "poses"}


def test_rotations_cost_turnability_and_no_length():
    move, turn = _uniform(3, 3, 1.0, 0.5)
    g = PlanningGraph.from_map(grid_map(move, turn))
    best = most_probable_path(g, g.start_node(0.27, 0.27, 0.0), g.goal_nodes(0.27, 0.45))  # one cell up
    # heading 0 -> 2 (two turns of 0.5) then one move, or any route needs turns: p = 0.25
    assert best.probability == pytest.approx(0.25) and best.length_m == pytest.approx(0.18)
    assert np.allclose(best.poses[-1], [0.27, 0.45, np.pi / 2])


def test_a_wall_with_one_gap_routes_through_the_gap():
    move, turn = _uniform(9, 9, 0.95)
    move[:, :, 4] = np.nan                   # a wall at column 4 ...
    move[:, 6, 4] = 0.95                     # ... with a gap at row 6
    g = PlanningGraph.from_map(grid_map(move, turn))
    s = 0.18
    start, goal = (0.09 + s, 0.09 + s, 0.0), (0.09 + 7 * s, 0.09 + s)
    for path in plan(g, start, goal).paths + plan(g, start, goal, pareto=True).paths:
        on_wall = np.isclose(path.poses[:, 0], 0.09 + 4 * s)
        assert on_wall.any() and np.allclose(path.poses[on_wall, 1], 0.09 + 6 * s)


def test_an_unreachable_goal_is_a_path_of_probability_zero():
    move, turn = _uniform(5, 7, 0.9)
    move[:, :, 3] = np.nan
    g = PlanningGraph.from_map(grid_map(move, turn))
    start, goal = (0.09, 0.09, 0.0), (0.09 + 6 * 0.18, 0.09)
    for pareto, n in ((False, 2), (True, 1)):
        d = plan(g, start, goal, pareto=pareto).to_dict()
        assert len(d["paths"]) == n
        assert all(p["probability"] == 0 and p["poses"] == [] and p["length_m"] is None for p in d["paths"])


def test_goal_at_the_start_is_an_empty_move():
    move, turn = _uniform(3, 3)
    g = PlanningGraph.from_map(grid_map(move, turn))
    for p in plan(g, (0.27, 0.27, 0.0), (0.27, 0.27), pareto=True).paths:
        assert p.length_m == 0 and p.probability == 1 and len(p.poses) == 1


def test_reachability_equals_single_source_search_on_neg_log_probability():
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    rng = np.random.default_rng(4)
    move = rng.uniform(0.05, 1.0, (8, 6, 7))
    move[rng.random(move.shape) < 0.1] = np.nan
    move[:, 2, 2] = 0.9
    turn = rng.uniform(0.2, 1.0, (6, 7))
    g = PlanningGraph.from_map(grid_map(move, turn))
    start = g.start_node(0.09 + 2 * 0.18, 0.09 + 2 * 0.18, 0.0)
    reach = reachability(g, start)
    u, j = np.nonzero(g.succ >= 0)
    w = -np.log(g.edge_prob[u, j]) + 1e-300                       # csgraph drops explicit zeros
    adj = csr_matrix((w, (u, g.succ[u, j])), shape=(g.n_nodes, g.n_nodes))
    d = dijkstra(adj, indices=start).reshape(g.ny, g.nx, 8).min(axis=2)
    expected = np.where(g.node_ok.any(axis=0), np.exp(-d), np.nan)
    assert np.allclose(reach, expected, rtol=1e-6, equal_nan=True)
    assert reach[2, 2] == 1.0 and np.nanmin(reach) >= 0


def test_a_probability_floor_keeps_exactly_the_part_of_the_front_above_it():
    rng = np.random.default_rng(8)
    move = rng.choice([0.2, 0.5, 0.9, 0.999], size=(8, 12, 12))
    g = PlanningGraph.from_map(grid_map(move, rng.uniform(0.7, 1.0, (12, 12))))
    start, goals = g.start_node(0.09, 0.09, 0.0), g.goal_nodes(0.09 + 11 * 0.18, 0.09 + 9 * 0.18)
    full = pareto_front(g, start, goals)
    floor = float(np.median(full.probabilities()))
    part = pareto_front(g, start, goals, min_probability=floor)
    kept = [(p.length_m, p.probability) for p in full.paths if p.probability >= floor]
    assert len(full.paths) >= 3 and len(full.paths) > len(part.paths) > 0
    assert np.allclose([(p.length_m, p.probability) for p in part.paths], kept)
