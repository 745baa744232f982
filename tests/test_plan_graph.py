"""The planning graph (paper, Sec. IV-E): nodes, edges, lengths, probabilities, snapping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from travlib.errors import TravlibError
from travlib.plan import GraphConfig, PlanMap, PlanningGraph
from travlib.plan._graph import COST_TICK, LENGTH_TICK_M, MOVE, TURN_CCW, TURN_CW, cost_ticks


def grid_map(move, turn, stride_m=0.18, orientations=8) -> PlanMap:
    """A map whose cells are the graph's nodes (stride = spacing); ``move`` (8, R, C) per heading."""
    move = np.asarray(move, dtype=np.float32)
    prob = np.repeat(move, orientations // 8, axis=0)
    r, c = move.shape[1:]
    return PlanMap(prob, 2 * np.pi * np.arange(orientations) / orientations, (np.arange(c) + 0.5) * stride_m,
                   (np.arange(r) + 0.5) * stride_m, np.asarray(turn, dtype=np.float32))


def test_edges_lengths_and_probabilities():
    move = np.full((8, 3, 4), 0.5)
    move[0, 1, 1] = 0.8
    move[1, 1, 1] = 0.7
    turn = np.full((3, 4), 0.9)
    g = PlanningGraph.from_map(grid_map(move, turn))
    assert (g.ny, g.nx, g.n_nodes) == (3, 4, 96)
    n = int(g.node_index(0, 1, 1))
    assert g.succ[n, MOVE] == g.node_index(0, 1, 2)                 # heading 0 moves along +x
    assert g.edge_prob[n, MOVE] == pytest.approx(0.8)
    assert g.c1[n, MOVE] * LENGTH_TICK_M == pytest.approx(0.18)
    d = int(g.node_index(1, 1, 1))
    assert g.succ[d, MOVE] == g.node_index(1, 2, 2)                 # heading 1 (45 deg) is diagonal
    assert g.c1[d, MOVE] * LENGTH_TICK_M == pytest.approx(0.18 * math.sqrt(2))
    assert g.c2[d, MOVE] * COST_TICK == pytest.approx(-math.log(0.7), abs=1e-6)
    assert g.succ[n, TURN_CCW] == g.node_index(1, 1, 1) and g.succ[n, TURN_CW] == g.node_index(7, 1, 1)
    assert g.c1[n, TURN_CCW] == 0 and g.edge_prob[n, TURN_CW] == pytest.approx(0.9)
    assert g.succ[int(g.node_index(0, 1, 3)), MOVE] == -1           # off the grid: no edge
    assert np.allclose(g.poses([n, d]), [[0.09 + 0.18, 0.27, 0], [0.27, 0.27, np.pi / 4]])


def test_unknown_and_impossible_edges_are_absent():
    move = np.full((8, 2, 3), 0.5)
    move[:, 0, 2] = np.nan          # unknown cell: no node, no edge into it
    move[0, 1, 0] = 0.0             # p = 0: no edge (-log p = inf)
    turn = np.full((2, 3), 0.5)
    turn[1, 1] = np.nan
    g = PlanningGraph.from_map(grid_map(move, turn))
    assert not g.node_ok[:, 0, 2].any()
    assert g.succ[int(g.node_index(0, 0, 1)), MOVE] == -1
    assert g.succ[int(g.node_index(0, 1, 0)), MOVE] == -1
    assert (g.succ[int(g.node_index(3, 1, 1)), [TURN_CCW, TURN_CW]] == -1).all()
    assert g.n_existing == 8 * 5 and (g.c2[g.succ >= 0] >= 0).all()


def test_cost_ticks():
    t = cost_ticks(np.array([1.0, 0.5, 0.0, np.nan, 1.2]))
    assert t[0] == 0 and t[1] == round(math.log(2) / COST_TICK) and (t[2:4] == -1).all() and t[4] == 0


def test_map_headings_are_every_kth_and_turns_may_be_oriented():
    k = 32
    prob = np.zeros((k, 2, 2), dtype=np.float32)
    prob[::4] = (np.arange(8) / 10 + 0.05)[:, None, None]           # the planner's 8 headings
    prob[1::4] = 0.99                                                # others must be ignored
    m = PlanMap(prob, 2 * np.pi * np.arange(k) / k, np.array([0.09, 0.27]), np.array([0.09, 0.27]),
                np.full((2, 2), 0.5, np.float32))
    g = PlanningGraph.from_map(m)
    for h in range(8):
        n = int(g.node_index(h, 0, 0))
        assert g.edge_prob[n, TURN_CCW] == pytest.approx(0.5)
        if g.succ[n, MOVE] >= 0:
            assert g.edge_prob[n, MOVE] == pytest.approx(h / 10 + 0.05)

    class Oriented:
        prob, yaw_rad, x_m, y_m, turn_prob = m.prob, m.yaw_rad, m.x_m, m.y_m, m.turn_prob
        turn_prob_oriented = np.broadcast_to((np.arange(8) / 10 + 0.1)[:, None, None], (8, 2, 2))

    g = PlanningGraph.from_map(Oriented)
    assert g.edge_prob[int(g.node_index(3, 1, 1)), TURN_CW] == pytest.approx(0.4)


def test_nearest_map_cell_on_a_finer_map():
    stride = 0.1
    prob = np.zeros((8, 10, 10), dtype=np.float32) + ((np.arange(10) + 1) / 20)[None, None, :]
    axis = (np.arange(10) + 0.5) * stride
    m = PlanMap(prob, 2 * np.pi * np.arange(8) / 8, axis, axis, np.ones((10, 10), np.float32))
    g = PlanningGraph.from_map(m, GraphConfig(spacing_m=0.18))
    assert g.nx == 6                                                 # 0.05 .. 0.95 m every 0.18 m
    for ix in range(5):
        col = round(ix * 0.18 / stride)                              # nearest cell column
        assert g.edge_prob[int(g.node_index(0, 0, ix)), MOVE] == pytest.approx((col + 1) / 20)


def test_bad_maps_are_refused():
    m = grid_map(np.full((8, 3, 3), 0.5), np.full((3, 3), 0.5))
    with pytest.raises(TravlibError, match="multiple of 8"):
        PlanningGraph.from_map(PlanMap(m.prob[:6], 2 * np.pi * np.arange(6) / 6, m.x_m, m.y_m, m.turn_prob))
    with pytest.raises(TravlibError, match="yaw_rad"):
        PlanningGraph.from_map(PlanMap(m.prob, m.yaw_rad + 0.3, m.x_m, m.y_m, m.turn_prob))
    with pytest.raises(TravlibError, match="disagree"):
        PlanningGraph.from_map(PlanMap(m.prob, m.yaw_rad, m.x_m, m.y_m, m.turn_prob[:2]))
    with pytest.raises(TravlibError):
        GraphConfig(spacing_m=0)


def test_start_and_goal_snapping_and_errors():
    move = np.full((8, 4, 4), 0.5)
    move[:, 3, 3] = np.nan
    move[2, 0, 0] = np.nan
    g = PlanningGraph.from_map(grid_map(move, np.full((4, 4), 0.5)))
    n = g.start_node(0.15, 0.1, 0.3)                                 # nearest node (0, 0), heading 0
    assert g.node_hyx(n) == (0, 0, 0)
    assert g.node_hyx(g.start_node(0.1, 0.1, -0.5))[0] == 7           # -0.5 rad is nearest to 315 deg
    assert len(g.goal_nodes(0.1, 0.1)) == 7                           # any known heading
    with pytest.raises(TravlibError, match="unknown"):
        g.start_node(0.1, 0.1, math.pi / 2)                           # heading 2 unknown there
    with pytest.raises(TravlibError, match="unknown"):
        g.goal_nodes(0.63, 0.63)
    with pytest.raises(TravlibError, match="off the map"):
        g.start_node(-0.5, 0.1, 0.0)
    with pytest.raises(TravlibError, match="off the map"):
        g.goal_nodes(0.1, 9.0)


def test_planning_semantics_directions_and_feasible_poses_of_the_map():
    """The graph multiplies ``move_prob`` when the map has it, takes each rotation's probability from
    its own direction, and drops the poses the map marks infeasible."""
    from dataclasses import replace

    move = np.full((8, 3, 4), 0.5)
    base = grid_map(move, np.full((3, 4), 0.9))
    ccw = np.full((8, 3, 4), 0.8, np.float32)
    cw = np.full((8, 3, 4), 0.6, np.float32)
    ok = np.ones((8, 3, 4), bool)
    ok[2, 1, 1] = False                                           # facing +y at (1, 1): the body does not fit
    tmap = replace(base, move_prob=np.full(base.prob.shape, 0.95, np.float32), turn_prob_ccw=ccw,
                   turn_prob_cw=cw, pose_ok=ok)
    g = PlanningGraph.from_map(tmap)
    n = int(g.node_index(0, 1, 1))
    assert g.edge_prob[n, MOVE] == pytest.approx(0.95)
    assert g.edge_prob[n, TURN_CCW] == pytest.approx(0.8) and g.edge_prob[n, TURN_CW] == pytest.approx(0.6)
    assert not g.node_ok[2, 1, 1] and g.node_ok[0, 1, 1]
    assert g.succ[int(g.node_index(1, 1, 1)), TURN_CCW] == -1    # no rotation into the infeasible pose
    assert g.succ[int(g.node_index(2, 0, 1)), MOVE] == -1         # nor a move
    old = PlanningGraph.from_map(base)                            # without them: prob and one turn array
    assert old.edge_prob[n, MOVE] == pytest.approx(0.5) and old.edge_prob[n, TURN_CW] == pytest.approx(0.9)


def test_a_map_of_moves_from_rest_gives_driving_and_at_rest_nodes():
    """With ``move_prob_rest`` every pose has a driving and an at-rest node: the start is at rest,
    a move leads to a driving node and a rotation to an at-rest one, and each kind of node moves with
    its own probability."""
    from dataclasses import replace

    from travlib.plan import most_probable_path, reachability

    base = grid_map(np.full((8, 3, 5), 0.5), np.full((3, 5), 0.9))
    tmap = replace(base, move_prob=np.full(base.prob.shape, 0.99, np.float32),
                   move_prob_rest=np.full(base.prob.shape, 0.9, np.float32))
    g = PlanningGraph.from_map(tmap)
    assert g.layers == 2 and g.n_nodes == 2 * 8 * 3 * 5 and g.n_poses == 8 * 3 * 5
    s = g.start_node(0.09, 0.27, 0.0)
    assert g.at_rest(s) and s == int(g.node_index(0, 1, 0, at_rest=True))
    t = int(g.succ[s, MOVE])
    assert not g.at_rest(t) and g.edge_prob[s, MOVE] == pytest.approx(0.9)
    assert g.edge_prob[t, MOVE] == pytest.approx(0.99)
    r = int(g.succ[t, TURN_CCW])
    assert g.at_rest(r) and g.edge_prob[r, MOVE] == pytest.approx(0.9)
    assert tuple(int(v) for v in g.node_hyx(r)) == (1, 1, 1)
    assert np.allclose(g.poses([t]), g.poses([int(g.node_index(0, 1, 1))]))
    assert len(g.goal_nodes(0.81, 0.27)) == 16                    # 8 headings x 2 states
    path = most_probable_path(g, s, (0.81, 0.27))
    assert path.probability == pytest.approx(0.9 * 0.99 ** 3)     # one start from rest, three driving
    assert reachability(g, s).shape == (3, 5)
    one = PlanningGraph.from_map(replace(tmap, move_prob_rest=None))
    assert one.layers == 1 and not one.at_rest(one.start_node(0.09, 0.27, 0.0))
    assert most_probable_path(one, one.start_node(0.09, 0.27, 0.0), (0.81, 0.27)).probability == \
        pytest.approx(0.99 ** 4)
