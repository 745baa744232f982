"""Planning on probabilistic traversability maps (paper, Sec. IV-E).

The graph (:mod:`travlib.plan._graph`): poses on an 18 cm grid with 8 headings;
edges rotate in place by 45 degrees (turnability) or move to the next grid
position along the heading (traversability of the patch at the source pose).
A path's probability is the product of its edges' (Markov assumption).

Public API
----------
Maps and graph
    :func:`load_planning_map` (a ``travlib map`` file), :func:`slope_proxy_map`
    (a geometric stand-in), :class:`GraphConfig`, :class:`PlanningGraph`.
Searches (:mod:`travlib.plan._plan`)
    :func:`plan`, :func:`most_probable_path`, :func:`shortest_path`,
    :func:`pareto_front` (BOA*, the complete front), :func:`reachability`,
    :class:`GoalSearch`, :class:`PlannedPath`, :class:`ParetoFront`, :class:`PlanResult`.
Plots (:mod:`travlib.plan._plot`)
    :func:`plot_paths`, :func:`plot_tradeoff`, :func:`plot_reachability`,
    :func:`plot_calibration`.
"""

from ._graph import HEADINGS, GraphConfig, PlanningGraph
from ._maps import PlanMap, read_map, slope_proxy_map
from ._maps import load_map as load_planning_map
from ._plan import (
    GoalSearch,
    ParetoFront,
    PlannedPath,
    PlanResult,
    most_probable_path,
    pareto_front,
    plan,
    reachability,
    shortest_path,
)
from ._plot import plot_calibration, plot_paths, plot_reachability, plot_tradeoff

__all__ = ["HEADINGS", "GoalSearch", "GraphConfig", "ParetoFront", "PlanMap", "PlanResult", "PlannedPath",
           "PlanningGraph", "load_planning_map", "most_probable_path", "pareto_front", "plan",
           "plot_calibration", "plot_paths", "plot_reachability", "plot_tradeoff", "reachability",
           "read_map", "shortest_path", "slope_proxy_map"]
