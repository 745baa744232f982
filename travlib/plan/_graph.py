"""The planning graph of the paper (Sec. IV-E): poses on a grid, rotations and moves.

Nodes
-----
A regular grid of poses: positions every ``spacing_m`` (18 cm) starting at the
map's first cell centre ``(x_m[0], y_m[0])``, and :data:`HEADINGS` = 8 headings
``yaw = h * pi / 4`` (counter-clockwise from ``+x``, frame of
:mod:`travlib.heightmap`). Node ``(h, iy, ix)`` has index
``(iy * nx + ix) * 8 + h`` (the headings of a position are neighbours in memory)
and sits at ``x = x0 + ix * spacing_m``, ``y = y0 + iy * spacing_m``. Every node reads
the map at its *nearest map cell*; heading ``h`` uses the map's heading ``k = h * K / 8``
(``yaw_rad[k] = h * pi / 4``).
A node exists when the map's probability there is known (not NaN) and, if the map says, the pose
is feasible (below).

Driving and at rest
-------------------
When the map has ``move_prob_rest`` (the move probability of a robot that starts the move at rest,
:mod:`travlib.classify._planning`), every pose has two nodes: *driving* (reached by a move: the robot
is moving when it starts the next one) and *at rest* (reached by a rotation in place, or the start).
Node ``(h, iy, ix)`` in state ``r`` (0 driving, 1 at rest) has index
``((iy * nx + ix) * 2 + r) * 8 + h`` (a pose's two nodes are neighbours in memory); moves out of
either lead to driving nodes, rotations out of either to at-rest nodes; the start is at rest and a
goal is reached in either state. A map without it gives one layer (``layers = 1``): every node
driving, as the paper's graph.

Edges (at most three out of each node)
--------------------------------------
``move``
    to the spatial neighbour along the heading, same heading: ``(ix + dx_h, iy + dy_h)``
    with ``(dx_h, dy_h)`` the heading's unit step on the grid (diagonals for odd ``h``);
    length ``spacing_m`` or ``spacing_m * sqrt(2)``; probability of the patch centred at the
    *source* pose, oriented along the edge: the map's ``move_prob[k_h]`` (planning semantics:
    the robot arrives driving, :mod:`travlib.classify._planning`; ``move_prob_rest[k_h]`` out of
    an at-rest node) when the map has it, else the paper's per-patch ``prob[k_h]``.
``turn_ccw``, ``turn_cw``
    rotation in place by +45 or -45 degrees; length 0; probability of the turnability
    classifier (the robot turns by at least 45 degrees in that direction) for the patch
    centred at the pose and oriented along its heading: ``turn_prob_ccw[h * Kt / 8]`` and
    ``turn_prob_cw[h * Kt / 8]`` when the map has them, else ``turn_prob_oriented`` for both
    directions, else the heading-averaged ``turn_prob`` of the cell.

Feasible poses
--------------
When the map has ``pose_ok`` (:func:`travlib.mapping.feasible_poses`: the robot's footprint at
that pose rests on its wheels, no terrain above its belly, no wheel on a wall), a node whose
nearest cell and heading is not feasible does not exist, whatever its patch ahead says.

An edge exists when both of its nodes exist and its probability is known and
positive (``p = 0`` would cost ``-log p = inf``). Probabilities are clipped to 1.

Costs
-----
The two costs are integers so that sums are exact and equal paths tie exactly:
length in ticks of :data:`LENGTH_TICK_M` (1 nm) and ``-log p`` in ticks of
:data:`COST_TICK` (1e-9 nats; the rounding changes a probability by at most
5e-10 relatively per edge). A path's probability is the product of its edges'
probabilities (the paper's Markov assumption: the edges succeed independently).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import TravlibError, require_positive
from ._search import INF, reverse_graph

#: Headings of the planning graph (45 degrees apart).
HEADINGS = 8

#: Grid step of heading ``h``: ``(dx, dy)`` in nodes.
STEP_X = np.array([1, 1, 0, -1, -1, -1, 0, 1], dtype=np.int64)
STEP_Y = np.array([0, 1, 1, 1, 0, -1, -1, -1], dtype=np.int64)

#: Successor slots of a node.
MOVE, TURN_CCW, TURN_CW = 0, 1, 2

#: Length of one length tick [m] and of one ``-log p`` tick [nats].
LENGTH_TICK_M = 1e-9
COST_TICK = 1e-9


@dataclass(frozen=True)
class GraphConfig:
    """Shape of the planning graph.

    Attributes
    ----------
    spacing_m : float or None
        Distance between neighbouring grid positions [m]; ``None``: the map's robot's
        ``plan_spacing_m`` (:data:`travlib.robot_spec.SCALE_RULES`: 1.5 times the label's ``d``,
        the paper's 18 cm for the P3-AT), or the default robot's for a map that names none.
    """

    spacing_m: float | None = None  # [m]

    def __post_init__(self) -> None:
        if self.spacing_m is not None:
            require_positive(self.spacing_m, "graph spacing", unit="m")

    def spacing_for(self, tmap=None) -> float:
        """The spacing [m] for ``tmap``: ``spacing_m``, else its robot's (module docstring)."""
        if self.spacing_m is not None:
            return float(self.spacing_m)
        from ..robot_spec import map_robot_spec

        return float(map_robot_spec(tmap).scaled.plan_spacing_m)


def cost_ticks(prob: np.ndarray) -> np.ndarray:
    """``-log p`` in integer ticks (:data:`COST_TICK`); ``-1`` where ``p`` is NaN or 0."""
    p = np.clip(np.asarray(prob, dtype=np.float64), 0.0, 1.0)
    ok = np.isfinite(p) & (p > 0)
    out = np.full(p.shape, -1, dtype=np.int64)
    with np.errstate(divide="ignore"):
        out[ok] = np.rint(-np.log(p[ok]) / COST_TICK).astype(np.int64)
    return out


def _regular_axis(name: str, axis: np.ndarray) -> tuple[float, float]:
    axis = np.asarray(axis, dtype=np.float64)
    if axis.ndim != 1 or len(axis) < 2 or not np.all(np.isfinite(axis)):
        raise TravlibError(f"map {name} must be a finite 1-D axis of at least 2 cell centres")
    d = np.diff(axis)
    if not (d[0] > 0 and np.allclose(d, d[0], rtol=1e-4, atol=1e-9)):
        raise TravlibError(f"map {name} is not a regular increasing axis")
    return float(axis[0]), float(d[0])


@dataclass(frozen=True, eq=False)
class PlanningGraph:
    """The pose graph of a traversability map (module docstring), with integer edge costs.

    Build it with :meth:`from_map`. ``succ, c1, c2`` are ``(N, 3)`` int64 arrays (slots
    :data:`MOVE`, :data:`TURN_CCW`, :data:`TURN_CW`; ``-1`` = no edge), ``c1`` the length
    ticks, ``c2`` the ``-log p`` ticks; ``edge_prob`` ``(N, 3)`` the probabilities (NaN = no edge).
    """

    x0_m: float
    y0_m: float
    spacing_m: float
    ny: int
    nx: int
    node_ok: np.ndarray          # (8, ny, nx) bool
    succ: np.ndarray             # (N, 3) int64
    c1: np.ndarray               # (N, 3) int64 length ticks
    c2: np.ndarray               # (N, 3) int64 -log p ticks
    edge_prob: np.ndarray        # (N, 3) float64
    map_extent_m: tuple[float, float, float, float]
    layers: int = 1
    _reverse: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------ building
    @classmethod
    def from_map(cls, tmap, config: GraphConfig = GraphConfig()) -> PlanningGraph:
        """The graph of a traversability map (``prob (K, R, C)``, ``yaw_rad``, ``x_m``, ``y_m``,
        ``turn_prob (R, C)``), e.g. a :class:`travlib.mapping.TraversabilityMap`."""
        prob = np.asarray(tmap.prob)
        turn = np.asarray(tmap.turn_prob)
        yaw = np.asarray(tmap.yaw_rad, dtype=np.float64)
        if prob.ndim != 3 or turn.shape != prob.shape[1:] or yaw.shape != prob.shape[:1]:
            raise TravlibError(f"map arrays disagree: prob {prob.shape}, turn_prob {turn.shape}, "
                               f"yaw_rad {yaw.shape}")
        k_all = prob.shape[0]
        if k_all % HEADINGS:
            raise TravlibError(f"the map has {k_all} headings; the planner needs a multiple of {HEADINGS}")
        want = 2 * np.pi * np.arange(k_all) / k_all
        if not np.allclose(np.angle(np.exp(1j * (yaw - want))), 0, atol=1e-4):
            raise TravlibError("map yaw_rad must be 2*pi*k/K, k = 0..K-1")
        xa, ya = np.asarray(tmap.x_m, dtype=np.float64), np.asarray(tmap.y_m, dtype=np.float64)
        if xa.shape != (prob.shape[2],) or ya.shape != (prob.shape[1],):
            raise TravlibError(f"map x_m {xa.shape} / y_m {ya.shape} do not match prob {prob.shape}")
        x0, dx = _regular_axis("x_m", xa)
        y0, dy = _regular_axis("y_m", ya)
        s = config.spacing_for(tmap)
        nx = int(math.floor((xa[-1] - x0) / s + 1e-9)) + 1
        ny = int(math.floor((ya[-1] - y0) / s + 1e-9)) + 1
        col = np.clip(np.rint(np.arange(nx) * s / dx).astype(np.int64), 0, len(xa) - 1)
        row = np.clip(np.rint(np.arange(ny) * s / dy).astype(np.int64), 0, len(ya) - 1)
        ks = np.arange(HEADINGS) * (k_all // HEADINGS)
        planning = getattr(tmap, "move_prob", None)
        source = prob if planning is None else np.asarray(planning)
        move_p = source[np.ix_(ks, row, col)].astype(np.float64)            # (8, ny, nx)
        rest = getattr(tmap, "move_prob_rest", None) if planning is not None else None
        rest_p = None if rest is None else np.asarray(rest)[np.ix_(ks, row, col)].astype(np.float64)

        def per_heading(a):
            """``a (Kt, R, C)`` at the 8 headings and the nodes' cells, or None."""
            if a is None or np.ndim(a) != 3 or len(a) % HEADINGS or np.shape(a)[1:] != turn.shape:
                return None
            kt = np.arange(HEADINGS) * (len(a) // HEADINGS)
            return np.asarray(a)[np.ix_(kt, row, col)]

        ccw = per_heading(getattr(tmap, "turn_prob_ccw", None))
        cw = per_heading(getattr(tmap, "turn_prob_cw", None))
        if ccw is None or cw is None:
            ccw = per_heading(tmap.turn_prob_oriented)
            cw = None
        turn_p = turn[np.ix_(row, col)] if ccw is None else ccw
        feasible = per_heading(getattr(tmap, "pose_ok", None))
        if feasible is not None:
            move_p = np.where(feasible.astype(bool), move_p, np.nan)
        extent = (x0 - dx / 2, float(xa[-1]) + dx / 2, y0 - dy / 2, float(ya[-1]) + dy / 2)
        return cls.from_probabilities(move_p, turn_p.astype(np.float64), x0, y0, s, extent,
                                      turn_prob_cw=None if cw is None else cw.astype(np.float64),
                                      move_prob_rest=rest_p)

    @classmethod
    def from_probabilities(cls, move_prob: np.ndarray, turn_prob: np.ndarray, x0_m: float = 0.0,
                           y0_m: float = 0.0, spacing_m: float = 0.18,
                           map_extent_m: tuple[float, float, float, float] | None = None, *,
                           turn_prob_cw: np.ndarray | None = None,
                           move_prob_rest: np.ndarray | None = None) -> PlanningGraph:
        """The graph from per-node probabilities: ``move_prob (8, ny, nx)`` (heading ``h`` at node
        ``(iy, ix)``; NaN = the node does not exist) and ``turn_prob``, ``(ny, nx)`` or per
        heading ``(8, ny, nx)`` (the rotations out of node ``(h, iy, ix)``): both directions, or
        the counter-clockwise one when ``turn_prob_cw`` (same shapes) gives the clockwise one.
        ``move_prob_rest (8, ny, nx)``: the moves out of at-rest nodes (a graph of two layers,
        module docstring); NaN there where ``move_prob`` is known means no such move."""
        move_p = np.asarray(move_prob, dtype=np.float64)
        if move_prob_rest is not None and np.shape(move_prob_rest) != move_p.shape:
            raise TravlibError(f"move_prob_rest {np.shape(move_prob_rest)} does not match move_prob "
                               f"{move_p.shape}")
        turn_p = np.asarray(turn_prob, dtype=np.float64)
        turn_cw = turn_p if turn_prob_cw is None else np.asarray(turn_prob_cw, dtype=np.float64)
        if move_p.ndim != 3 or move_p.shape[0] != HEADINGS or turn_p.shape[-2:] != move_p.shape[1:] \
                or turn_cw.shape[-2:] != move_p.shape[1:]:
            raise TravlibError(f"need move_prob (8, ny, nx) and turn_prob (ny, nx) or (8, ny, nx), got "
                               f"{move_p.shape} and {turn_p.shape} / {turn_cw.shape}")
        turn_p = np.broadcast_to(turn_p, move_p.shape)
        turn_cw = np.broadcast_to(turn_cw, move_p.shape)
        _, ny, nx = move_p.shape
        ok = np.isfinite(move_p)
        h, iy, ix = np.meshgrid(np.arange(HEADINGS), np.arange(ny), np.arange(nx), indexing="ij")
        n0 = HEADINGS * ny * nx
        layers = 1 if move_prob_rest is None else 2
        rest_layer = layers - 1                 # where rotations lead: the at-rest layer (or the only one)

        def node(y, x, layer, hh):
            return ((y * nx + x) * layers + layer) * HEADINGS + hh

        succ = np.full((layers * n0, 3), -1, dtype=np.int64)
        c1 = np.zeros((layers * n0, 3), dtype=np.int64)
        c2 = np.zeros((layers * n0, 3), dtype=np.int64)
        eprob = np.full((layers * n0, 3), np.nan)
        s_ticks = int(round(spacing_m / LENGTH_TICK_M))
        d_ticks = int(round(spacing_m * math.sqrt(2.0) / LENGTH_TICK_M))

        ty, tx = iy + STEP_Y[h], ix + STEP_X[h]
        inside = (ty >= 0) & (ty < ny) & (tx >= 0) & (tx < nx)
        t_ok = np.zeros_like(ok)
        t_ok[inside] = ok[h[inside], ty[inside], tx[inside]]
        sources = [move_p] if move_prob_rest is None else [move_p, np.asarray(move_prob_rest, np.float64)]
        for layer, mp in enumerate(sources):
            ticks = cost_ticks(mp)
            m = ok & t_ok & (ticks >= 0)
            src = node(iy[m], ix[m], layer, h[m])
            succ[src, MOVE] = node(ty[m], tx[m], 0, h[m])          # a move leads to a driving node
            c1[src, MOVE] = np.where(h[m] % 2 == 1, d_ticks, s_ticks)
            c2[src, MOVE] = ticks[m]
            eprob[src, MOVE] = np.minimum(mp[m], 1.0)

        for slot, dh, tp in ((TURN_CCW, 1, turn_p), (TURN_CW, -1, turn_cw)):
            tt = cost_ticks(tp)
            h2 = (h + dh) % HEADINGS
            m = ok & ok[h2, iy, ix] & (tt >= 0)
            for layer in range(layers):
                src = node(iy[m], ix[m], layer, h[m])
                succ[src, slot] = node(iy[m], ix[m], rest_layer, h2[m])
                c2[src, slot] = tt[m]
                eprob[src, slot] = np.minimum(tp[m], 1.0)
        if map_extent_m is None:
            map_extent_m = (x0_m - spacing_m / 2, x0_m + (nx - 0.5) * spacing_m,
                            y0_m - spacing_m / 2, y0_m + (ny - 0.5) * spacing_m)
        return cls(float(x0_m), float(y0_m), float(spacing_m), int(ny), int(nx), ok, succ, c1, c2, eprob,
                   tuple(float(v) for v in map_extent_m), layers)

    # ------------------------------------------------------------ geometry
    @property
    def n_nodes(self) -> int:
        """Number of node slots (``layers * 8 * ny * nx``, existing or not)."""
        return self.layers * HEADINGS * self.ny * self.nx

    @property
    def n_poses(self) -> int:
        """Number of pose slots (``8 * ny * nx``): a pose has ``layers`` nodes."""
        return HEADINGS * self.ny * self.nx

    @property
    def n_existing(self) -> int:
        """Number of nodes that exist (known map probability), over the layers."""
        return self.layers * int(self.node_ok.sum())

    @property
    def n_edges(self) -> int:
        return int((self.succ >= 0).sum())

    @property
    def bucket_width(self) -> int:
        """Width of the length buckets of the Pareto search's open list [length ticks]
        (1/64 of a grid step: a speed setting, not a result-changing one)."""
        return max(1, int(round(self.spacing_m / LENGTH_TICK_M / 64)))

    def node_index(self, h, iy, ix, at_rest=False) -> np.ndarray:
        """Index of node ``(h, iy, ix)``: the driving one, or with ``at_rest`` the at-rest one (the same
        node in a graph of one layer)."""
        rest = (self.layers - 1) * np.asarray(at_rest, dtype=np.int64)
        return ((np.asarray(iy) * self.nx + np.asarray(ix)) * self.layers + rest) * HEADINGS + np.asarray(h)

    def at_rest(self, n) -> np.ndarray:
        """Whether nodes ``n`` are at-rest nodes (module docstring; all False in a graph of one layer)."""
        return (np.asarray(n, dtype=np.int64) // HEADINGS) % self.layers == 1 if self.layers > 1 else \
            np.zeros(np.shape(n), dtype=bool)

    def node_hyx(self, n) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(h, iy, ix)`` of node indices ``n`` (either layer)."""
        n = np.asarray(n, dtype=np.int64)
        cell = n // (HEADINGS * self.layers)
        return n % HEADINGS, cell // self.nx, cell % self.nx

    def poses(self, nodes) -> np.ndarray:
        """``(len(nodes), 3)`` array of ``(x_m, y_m, yaw_rad)``; yaw in ``[0, 2 pi)``."""
        h, iy, ix = self.node_hyx(nodes)
        return np.stack([self.x0_m + ix * self.spacing_m, self.y0_m + iy * self.spacing_m,
                         h * (2 * np.pi / HEADINGS)], axis=-1).astype(np.float64)

    def cell_xy(self) -> tuple[np.ndarray, np.ndarray]:
        """x of the node columns (nx,) and y of the node rows (ny,) [m]."""
        s = self.spacing_m
        return self.x0_m + np.arange(self.nx) * s, self.y0_m + np.arange(self.ny) * s

    def _nearest_cell(self, x_m: float, y_m: float, what: str) -> tuple[int, int]:
        x_lo, x_hi, y_lo, y_hi = self.map_extent_m
        if not (math.isfinite(x_m) and math.isfinite(y_m) and x_lo <= x_m <= x_hi and y_lo <= y_m <= y_hi):
            raise TravlibError(f"{what} ({x_m:g}, {y_m:g}) m is off the map "
                               f"[{x_lo:g}, {x_hi:g}] x [{y_lo:g}, {y_hi:g}] m")
        ix = int(np.clip(round((x_m - self.x0_m) / self.spacing_m), 0, self.nx - 1))
        iy = int(np.clip(round((y_m - self.y0_m) / self.spacing_m), 0, self.ny - 1))
        return iy, ix

    def start_node(self, x_m: float, y_m: float, yaw_rad: float) -> int:
        """The node nearest to a pose (nearest grid position, nearest of the 8 headings), at rest.

        Raises
        ------
        TravlibError
            Off the map, or the node is unknown.
        """
        iy, ix = self._nearest_cell(x_m, y_m, "start")
        if not math.isfinite(yaw_rad):
            raise TravlibError(f"start yaw {yaw_rad} is not a number")
        h = int(round(yaw_rad / (2 * math.pi / HEADINGS))) % HEADINGS
        if not self.node_ok[h, iy, ix]:
            raise TravlibError(f"start ({x_m:g}, {y_m:g}) m, yaw {yaw_rad:g} rad is on an unknown cell "
                               f"of the traversability map")
        return int(self.node_index(h, iy, ix, at_rest=True))

    def goal_nodes(self, x_m: float, y_m: float) -> np.ndarray:
        """The existing nodes (any heading, either layer) of the grid position nearest to ``(x_m, y_m)``.

        Raises
        ------
        TravlibError
            Off the map, or no heading is known there.
        """
        iy, ix = self._nearest_cell(x_m, y_m, "goal")
        hs = np.flatnonzero(self.node_ok[:, iy, ix])
        if len(hs) == 0:
            raise TravlibError(f"goal ({x_m:g}, {y_m:g}) m is on an unknown cell of the traversability map")
        return np.concatenate([self.node_index(hs, iy, ix, at_rest=r)
                               for r in range(self.layers)]).astype(np.int64)

    def target_mask(self, nodes) -> np.ndarray:
        mask = np.zeros(self.n_nodes, dtype=bool)
        mask[np.asarray(nodes, dtype=np.int64)] = True
        return mask

    # ------------------------------------------------------------ edges of a path
    def edge_slots(self, nodes) -> np.ndarray:
        """Successor slot of each step of a node path (``len(nodes) - 1``)."""
        nodes = np.asarray(nodes, dtype=np.int64)
        if len(nodes) < 2:
            return np.zeros(0, dtype=np.int64)
        match = self.succ[nodes[:-1]] == nodes[1:, None]
        if not match.any(axis=1).all():
            raise TravlibError("not a path of the graph")
        return match.argmax(axis=1)

    def path_edge_probabilities(self, nodes) -> np.ndarray:
        """Probability of each edge of a node path."""
        nodes = np.asarray(nodes, dtype=np.int64)
        return self.edge_prob[nodes[:-1], self.edge_slots(nodes)] if len(nodes) > 1 else np.zeros(0)

    def path_length_m(self, nodes) -> float:
        nodes = np.asarray(nodes, dtype=np.int64)
        if len(nodes) < 2:
            return 0.0
        return float(self.c1[nodes[:-1], self.edge_slots(nodes)].sum() * LENGTH_TICK_M)

    def dominating_twin(self) -> np.ndarray:
        """``(N,)`` for each at-rest node, its driving node where that one dominates it (the same edges,
        the move no less probable: every path on from the at-rest node is matched by one from the
        driving node at no larger cost), else ``-1``; all ``-1`` in a graph of one layer. The Pareto
        search prunes with it (:func:`travlib.plan._search.boa_star`); computed once."""
        if "twin" not in self._reverse:
            twin = np.full(self.n_nodes, -1, dtype=np.int64)
            if self.layers > 1:
                rest = np.flatnonzero(self.at_rest(np.arange(self.n_nodes)))
                drive = rest - HEADINGS
                same = np.all(self.succ[drive] == self.succ[rest], axis=1) & \
                    np.all(self.c1[drive] == self.c1[rest], axis=1) & \
                    np.all(self.c2[drive] <= self.c2[rest], axis=1)
                twin[rest[same]] = drive[same]
            self._reverse["twin"] = twin
        return self._reverse["twin"]

    # ------------------------------------------------------------ reversed graph
    def reversed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(pred, r1, r2)``: the reversed graph (computed once)."""
        if "g" not in self._reverse:
            self._reverse["g"] = reverse_graph(self.succ, self.c1, self.c2)
        return self._reverse["g"]


__all__ = ["COST_TICK", "GraphConfig", "HEADINGS", "INF", "LENGTH_TICK_M", "PlanningGraph", "cost_ticks"]


def is_turn(poses) -> np.ndarray:
    """Whether each edge of a path of poses ``(M, 3)`` (``x_m, y_m, yaw_rad``) is a rotation in place
    (its two poses at the same position): ``(M - 1,)`` bool."""
    poses = np.asarray(poses)
    return np.all(np.isclose(poses[1:, :2], poses[:-1, :2]), axis=1)
