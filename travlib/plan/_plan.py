"""Paths on the planning graph: most probable, shortest, the Pareto front, reachability.

All searches minimise integer costs on :class:`~travlib.plan._graph.PlanningGraph`:
length ``c1`` and ``-log p`` ``c2`` (a path's probability is the product of its
edges'). A start is one pose (node); a goal is a grid position, reached in any heading.

* :func:`most_probable_path`: smallest ``-log p``, ties broken by length;
* :func:`shortest_path`: smallest length, ties broken by probability;
* :func:`pareto_front`: every Pareto-optimal ``(length, probability)`` pair, one path
  each, by increasing length (BOA*, exact; the two paths above are its ends);
* :func:`reachability`: per grid position, the highest probability of any path from
  the start (Dijkstra on ``-log p`` over the whole graph).

An unreachable goal (no path of positive probability) gives a :class:`PlannedPath`
with ``probability = 0``, ``length_m = nan`` and no poses, never an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import TravlibError
from ._graph import COST_TICK, HEADINGS, PlanningGraph, is_turn
from ._search import INF, boa_star, dijkstra_lex, label_path, parent_path

#: Kinds of :class:`PlannedPath`.
PATH_KINDS = ("most_probable", "shortest", "pareto")

#: Default cap on the labels a Pareto search may generate (8 bytes each, plus the open list's
#: 32 per waiting label): beyond it the front is returned incomplete (``complete = False``).
MAX_LABELS = 2**25


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """A path of the planning graph.

    Attributes
    ----------
    kind : str
        ``most_probable``, ``shortest`` or ``pareto``.
    nodes : (M,) int64
        Graph nodes, start first (empty if the goal is unreachable).
    poses : (M, 3) float64
        ``(x_m, y_m, yaw_rad)`` of each node; a rotation in place repeats ``(x, y)``.
    edge_probabilities : (M - 1,) float64
        Probability of each edge (move or rotation).
    length_m : float
        Travelled distance [m] (rotations count 0); NaN if unreachable.
    probability : float
        Product of ``edge_probabilities`` (1 for an empty path, 0 if unreachable).
    """

    kind: str
    nodes: np.ndarray
    poses: np.ndarray
    edge_probabilities: np.ndarray
    length_m: float
    probability: float

    @property
    def reachable(self) -> bool:
        return len(self.nodes) > 0

    @property
    def neg_log_probability(self) -> float:
        """``-log`` of the probability (inf if 0)."""
        return -math.log(self.probability) if self.probability > 0 else math.inf

    def to_dict(self) -> dict:
        """JSON-able dict: ``kind, length_m, probability, poses, edge_probabilities``."""
        length = None if math.isnan(self.length_m) else round(self.length_m, 6)
        return {"kind": self.kind, "length_m": length, "probability": float(self.probability),
                "poses": [[round(float(v), 6) for v in pose] for pose in self.poses],
                "edge_probabilities": [float(p) for p in self.edge_probabilities]}


def _path(graph: PlanningGraph, nodes: np.ndarray, kind: str) -> PlannedPath:
    if len(nodes) == 0:
        return PlannedPath(kind, np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0), math.nan, 0.0)
    ep = graph.path_edge_probabilities(nodes)
    return PlannedPath(kind, nodes, graph.poses(nodes), ep, graph.path_length_m(nodes), float(np.prod(ep)))


def unreachable_path(kind: str) -> PlannedPath:
    """The path reported for a goal no path of positive probability reaches."""
    return PlannedPath(kind, np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0), math.nan, 0.0)


@dataclass(eq=False)
class GoalSearch:
    """Exact single-objective distances to a goal, shared by the searches toward it.

    ``to_goal_length`` minimises ``(length, -log p)`` and ``to_goal_cost`` minimises
    ``(-log p, length)`` lexicographically, both from every node to the goal set
    (Dijkstra on the reversed graph); their parents lead each node to the goal.
    """

    graph: PlanningGraph
    goal_nodes: np.ndarray
    is_target: np.ndarray = field(init=False)
    h_length: np.ndarray = field(init=False)      # (N,) length ticks to the goal
    h_cost: np.ndarray = field(init=False)        # (N,) -log p ticks to the goal
    shortest_cost: np.ndarray = field(init=False)  # (N,) -log p ticks of the shortest path
    next_length: np.ndarray = field(init=False)   # (N,) next node on the shortest path
    next_cost: np.ndarray = field(init=False)     # (N,) next node on the most probable path

    def __post_init__(self) -> None:
        g = self.graph
        pred, r1, r2 = g.reversed()
        self.is_target = g.target_mask(self.goal_nodes)
        src = np.asarray(self.goal_nodes, dtype=np.int64)
        t = self.is_target
        self.h_length, self.shortest_cost, self.next_length, _ = dijkstra_lex(pred, r1, r2, src, t, False)
        self.h_cost, _, self.next_cost, _ = dijkstra_lex(pred, r2, r1, src, t, False)

    def reachable_from(self, start: int) -> bool:
        return bool(self.h_cost[start] < INF)

    def follow(self, start: int, nxt: np.ndarray) -> np.ndarray:
        """Nodes from ``start`` along the parent tree ``nxt`` to the goal."""
        if self.h_cost[start] >= INF:
            return np.zeros(0, np.int64)
        return parent_path(start, nxt)[::-1].copy()


def _goal_search(graph: PlanningGraph, goal, search: GoalSearch | None) -> GoalSearch:
    if search is not None:
        return search
    nodes = graph.goal_nodes(*goal) if not isinstance(goal, np.ndarray) else goal
    return GoalSearch(graph, np.asarray(nodes, dtype=np.int64))


def most_probable_path(graph: PlanningGraph, start: int, goal,
                       search: GoalSearch | None = None) -> PlannedPath:
    """The path of highest probability from node ``start`` to ``goal`` (``(x_m, y_m)`` or node
    array); the shortest among equally probable ones."""
    s = _goal_search(graph, goal, search)
    return _path(graph, s.follow(start, s.next_cost), "most_probable")


def shortest_path(graph: PlanningGraph, start: int, goal, search: GoalSearch | None = None) -> PlannedPath:
    """The shortest path (with positive probability) from ``start`` to ``goal``; the most
    probable among equally short ones."""
    s = _goal_search(graph, goal, search)
    return _path(graph, s.follow(start, s.next_length), "shortest")


@dataclass(frozen=True, eq=False)
class ParetoFront:
    """The Pareto front between a start and a goal.

    Attributes
    ----------
    paths : list of PlannedPath
        One path per non-dominated ``(length, probability)`` pair, by increasing length
        (so by increasing probability); empty if the goal is unreachable.
    complete : bool
        False if the search stopped at its label budget (the front is then partial).
    labels, expanded : int
        Labels generated and expanded by BOA*.
    """

    paths: list
    complete: bool
    labels: int
    expanded: int

    def lengths_m(self) -> np.ndarray:
        return np.array([p.length_m for p in self.paths])

    def probabilities(self) -> np.ndarray:
        return np.array([p.probability for p in self.paths])


def pareto_front(graph: PlanningGraph, start: int, goal, search: GoalSearch | None = None,
                 max_labels: int = MAX_LABELS, min_probability: float = 0.0) -> ParetoFront:
    """All Pareto-optimal paths of (length, -log probability) from ``start`` to ``goal`` (BOA*).

    The heuristics are the exact single-objective distances of :class:`GoalSearch`.
    ``min_probability > 0`` gives, exactly, the part of the front with at least that
    probability (the search prunes every label that cannot reach it), which is much
    cheaper when the shortest paths are astronomically improbable; the default 0 is the
    complete front.
    """
    s = _goal_search(graph, goal, search)
    bound2 = s.shortest_cost[start] + 1 if s.h_length[start] < INF else INF
    if min_probability > 0:
        bound2 = min(bound2, int(math.floor(-math.log(min_probability) / COST_TICK)) + 1)
    sol, node, parent, status, expanded = boa_star(
        graph.succ, graph.c1, graph.c2, s.h_length, s.h_cost, np.int64(start), s.is_target,
        np.int64(max_labels), np.int64(graph.bucket_width), np.int64(bound2), graph.dominating_twin())
    paths = [_path(graph, label_path(int(lab), node, parent), "pareto") for lab in sol]
    return ParetoFront(paths, complete=status == 0, labels=len(node), expanded=int(expanded))


def reachability(graph: PlanningGraph, start: int) -> np.ndarray:
    """``(ny, nx)`` highest probability of a path from node ``start`` to each grid position
    (any heading; 0 where unreachable, NaN where no node exists)."""
    zeros = np.zeros_like(graph.c2)
    d, _, _, _ = dijkstra_lex(graph.succ, graph.c2, zeros, np.array([start], np.int64),
                              np.zeros(graph.n_nodes, dtype=bool), False)
    d = d.reshape(graph.ny, graph.nx, graph.layers * HEADINGS).min(axis=2)
    prob = np.where(d < INF, np.exp(-d.astype(np.float64) * COST_TICK), 0.0)
    return np.where(graph.node_ok.any(axis=0), prob, np.nan)


@dataclass(frozen=True, eq=False)
class PlanResult:
    """The answer of :func:`plan`: the paths between a start pose and a goal position."""

    start: tuple[float, float, float]
    goal: tuple[float, float]
    paths: list
    pareto: bool
    complete: bool = True

    def to_dict(self) -> dict:
        """The ``travlib plan`` file: ``{"start", "goal", "paths": [...]}`` (+ ``pareto``, ``complete``)."""
        return {"start": [float(v) for v in self.start], "goal": [float(v) for v in self.goal],
                "pareto": self.pareto, "complete": self.complete,
                "paths": [p.to_dict() for p in self.paths]}


def plan(graph: PlanningGraph, start, goal, pareto: bool = False, max_labels: int = MAX_LABELS) -> PlanResult:
    """Paths from a start pose ``(x_m, y_m, yaw_rad)`` to a goal position ``(x_m, y_m)``.

    Without ``pareto``: the most probable and the shortest path (in that order); with it,
    the whole Pareto front by increasing length. An unreachable goal gives paths of
    probability 0 (one per kind asked for).

    Raises
    ------
    TravlibError
        A start or goal off the map or on an unknown cell.
    """
    start = tuple(float(v) for v in start)
    goal = tuple(float(v) for v in goal)
    if len(start) != 3 or len(goal) != 2:
        raise TravlibError("start is (x_m, y_m, yaw_rad) and goal (x_m, y_m)")
    s_node = graph.start_node(*start)
    search = GoalSearch(graph, graph.goal_nodes(*goal))
    if not pareto:
        paths = [most_probable_path(graph, s_node, None, search), shortest_path(graph, s_node, None, search)]
        return PlanResult(start, goal, paths, pareto=False)
    if not search.reachable_from(s_node):
        return PlanResult(start, goal, [unreachable_path("pareto")], pareto=True)
    front = pareto_front(graph, s_node, None, search, max_labels=max_labels)
    return PlanResult(start, goal, front.paths, pareto=True, complete=front.complete)


def select_paths(paths: list, n: int = 5) -> list[int]:
    """Indices of up to ``n`` paths spread evenly along a front (its two ends included)."""
    if not paths:
        return []
    return sorted(set(np.round(np.linspace(0, len(paths) - 1, min(n, len(paths)))).astype(int).tolist()))


def paths_table(paths: list, indices=None, labels=None):
    """A :class:`pandas.DataFrame` of paths: ``path, length_m, probability, edges, turns``."""
    import pandas as pd

    indices = range(len(paths)) if indices is None else indices
    rows = []
    for j, i in enumerate(indices):
        p = paths[i]
        turns = int(np.sum(is_turn(p.poses)))
        rows.append({"path": labels[j] if labels is not None else i,
                     "length_m": round(p.length_m, 2) if p.reachable else None,
                     "probability": float(p.probability), "edges": len(p.edge_probabilities), "turns": turns})
    return pd.DataFrame(rows).set_index("path")
