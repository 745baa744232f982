"""The graph searches of travlib.plan._search on small hand-made graphs with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from travlib.plan._search import INF, boa_star, dijkstra_lex, label_path, reverse_graph


def _random_graph(rng, n, deg=3, max_cost=5):
    succ = np.full((n, deg), -1, dtype=np.int64)
    for u in range(n):
        k = min(int(rng.integers(0, deg + 1)), n)
        succ[u, :k] = rng.choice(n, size=k, replace=False)
    c1 = rng.integers(0, max_cost, (n, deg)).astype(np.int64)
    c2 = rng.integers(0, max_cost, (n, deg)).astype(np.int64)
    return succ, c1, c2


def _path_costs(path, succ, c1, c2):
    a = b = 0
    for u, v in zip(path[:-1], path[1:], strict=True):
        j = list(succ[u]).index(v)
        a += int(c1[u, j])
        b += int(c2[u, j])
    return a, b


def _brute_front(succ, c1, c2, start, is_target):
    """Non-dominated (c1, c2) of all simple paths from start, each ending at its first target."""
    found = set()

    def walk(u, seen, a, b):
        if is_target[u]:
            found.add((a, b))
            return
        for j, v in enumerate(succ[u]):
            if v >= 0 and v not in seen:
                walk(int(v), seen | {int(v)}, a + int(c1[u, j]), b + int(c2[u, j]))

    walk(start, {start}, 0, 0)
    return sorted(p for p in found if not any(q != p and q[0] <= p[0] and q[1] <= p[1] for q in found))


def _front(succ, c1, c2, start, is_target, bucket_width=3, use_bound=True):
    pred, r1, r2 = reverse_graph(succ, c1, c2)
    goals = np.flatnonzero(is_target).astype(np.int64)
    h1, short2, _, _ = dijkstra_lex(pred, r1, r2, goals, is_target, False)
    h2, _, _, _ = dijkstra_lex(pred, r2, r1, goals, is_target, False)
    bound = short2[start] + 1 if use_bound and h1[start] < INF else INF
    sol, node, parent, status, _ = boa_star(succ, c1, c2, h1, h2, np.int64(start), is_target,
                                            np.int64(10**6), np.int64(bucket_width), np.int64(bound),
                                            np.full(len(succ), -1, np.int64))
    assert status == 0
    return [_path_costs(label_path(lab, node, parent), succ, c1, c2) for lab in sol]


@pytest.mark.parametrize("seed", range(4))
def test_pareto_front_equals_brute_force_enumeration(seed):
    rng = np.random.default_rng(seed)
    for _ in range(60):
        n = int(rng.integers(3, 10))
        succ, c1, c2 = _random_graph(rng, n)
        is_target = np.zeros(n, dtype=bool)
        is_target[rng.integers(0, n, 2)] = True
        expected = _brute_front(succ, c1, c2, 0, is_target)
        width = int(rng.integers(1, 7))
        assert _front(succ, c1, c2, 0, is_target, width) == expected
        assert _front(succ, c1, c2, 0, is_target, width, use_bound=False) == expected


def test_pareto_front_keeps_one_path_per_cost_pair_and_survives_zero_cost_cycles():
    # 0 -> 1 -> 3 and 0 -> 2 -> 3 cost the same; 1 <-> 2 is a zero-cost cycle
    succ = np.array([[1, 2, -1], [3, 2, -1], [3, 1, -1], [-1, -1, -1]], dtype=np.int64)
    c1 = np.array([[1, 1, 0], [1, 0, 0], [1, 0, 0], [0, 0, 0]], dtype=np.int64)
    c2 = np.array([[2, 2, 0], [2, 0, 0], [2, 0, 0], [0, 0, 0]], dtype=np.int64)
    is_target = np.array([False, False, False, True])
    assert _front(succ, c1, c2, 0, is_target) == [(2, 4)]


def test_pareto_front_of_a_classic_trade_off():
    # three routes 0 -> 4: short and costly, medium, long and cheap; one dominated route
    succ = np.array([[1, 2, 3], [4, -1, -1], [4, -1, -1], [4, 5, -1], [-1, -1, -1], [4, -1, -1]], np.int64)
    c1 = np.array([[1, 2, 3], [1, 0, 0], [2, 0, 0], [3, 1, 0], [0, 0, 0], [9, 0, 0]], np.int64)
    c2 = np.array([[9, 3, 1], [1, 0, 0], [2, 0, 0], [0, 5, 0], [0, 0, 0], [9, 0, 0]], np.int64)
    is_target = np.array([False, False, False, False, True, False])
    assert _front(succ, c1, c2, 0, is_target) == [(2, 10), (4, 5), (6, 1)]


def test_pareto_search_reports_a_label_budget():
    rng = np.random.default_rng(5)
    succ, c1, c2 = _random_graph(rng, 40, max_cost=50)
    is_target = np.zeros(40, dtype=bool)
    is_target[39] = True
    h = np.zeros(40, dtype=np.int64)
    _, node, _, status, _ = boa_star(succ, c1, c2, h, h, np.int64(0), is_target, np.int64(4), np.int64(1),
                                     np.int64(INF), np.full(40, -1, np.int64))
    assert status == 1 and len(node) <= 4


def test_dijkstra_lex_minimises_lexicographically():
    rng = np.random.default_rng(1)
    for _ in range(40):
        n = int(rng.integers(2, 9))
        succ, c1, c2 = _random_graph(rng, n)
        none = np.zeros(n, dtype=bool)
        d1, d2, parent, _ = dijkstra_lex(succ, c1, c2, np.array([0]), none, False)
        for t in range(n):
            found = _brute_front(succ, c1, c2, 0, np.arange(n) == t)
            if not found:
                assert d1[t] == INF
                continue
            assert (d1[t], d2[t]) == min(found)
            path = [t]
            while parent[path[-1]] >= 0:
                path.append(int(parent[path[-1]]))
            assert path[-1] == 0 and _path_costs(path[::-1], succ, c1, c2) == (d1[t], d2[t])


def test_dijkstra_stops_at_the_first_target_settled():
    succ = np.array([[1, -1], [2, -1], [-1, -1]], dtype=np.int64)
    c = np.ones((3, 2), dtype=np.int64)
    d1, _, _, reached = dijkstra_lex(succ, c, c, np.array([0]), np.array([False, True, True]), True)
    assert reached == 1 and d1[1] == 1 and d1[2] == INF


def test_reverse_graph_holds_every_edge_once():
    rng = np.random.default_rng(2)
    succ, c1, c2 = _random_graph(rng, 12)
    pred, r1, r2 = reverse_graph(succ, c1, c2)
    fwd = {(u, int(v), int(c1[u, j]), int(c2[u, j]))
           for u in range(12) for j, v in enumerate(succ[u]) if v >= 0}
    rev = {(int(u), v, int(r1[v, j]), int(r2[v, j]))
           for v in range(12) for j, u in enumerate(pred[v]) if u >= 0}
    assert fwd == rev and (pred >= 0).sum() == (succ >= 0).sum()
