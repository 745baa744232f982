"""Planning on probabilistic traversability maps (paper, Sec. IV-E), and checking plans in simulation.

The graph (:mod:`travlib.plan._graph`): poses on an 18 cm grid with 8 headings;
edges rotate in place by 45 degrees (turnability) or move to the next grid
position along the heading (traversability of the patch at the source pose).
A path's probability is the product of its edges' (Markov assumption).

Public API
----------
Maps and graph
    :func:`load_planning_map` (a ``travlib map`` file), :func:`planning_map` (the book's
    cached maps of registered heightmaps), :func:`slope_proxy_map` (a geometric
    stand-in), :class:`GraphConfig`, :class:`PlanningGraph`.
Searches (:mod:`travlib.plan._plan`)
    :func:`plan`, :func:`most_probable_path`, :func:`shortest_path`,
    :func:`pareto_front` (BOA*, the complete front), :func:`reachability`,
    :class:`GoalSearch`, :class:`PlannedPath`, :class:`ParetoFront`, :class:`PlanResult`,
    :func:`select_paths`, :func:`paths_table`.
Checking plans in simulation (:mod:`travlib.plan._check`: drawing ``_draw``, executing ``_execute``,
analysis ``_analyse``; path following ``_follow``)
    :class:`CheckConfig`, :func:`check_plans` (cached), :func:`draw_plans`,
    :func:`run_plans`, :class:`PlanCheck`, :func:`arrival_calibration`, :func:`calibration_summary`,
    :func:`wilson_interval` (of :mod:`travlib.metrics`), :class:`FollowConfig`, :class:`PathFollower`,
    :func:`log_checks` (Rerun recording), :func:`is_turn`.
Plots (:mod:`travlib.plan._plot`)
    :func:`plot_paths`, :func:`plot_tradeoff`, :func:`plot_reachability`,
    :func:`plot_calibration`, :func:`plot_edge_calibration`, :func:`plot_graph_window`.

Imports: :mod:`travlib.travmap` (the maps it reads), :mod:`travlib.mapping` and
:mod:`travlib.classify` (the book's cached maps), :mod:`travlib.sim` (executing plans),
:mod:`travlib.metrics`, :mod:`travlib.parallel` and the modules below the stages; nothing in
travlib imports it.
"""

import importlib

# Names are imported on first use (PEP 562): ``travlib --help`` (which imports
# ``travlib.plan.cli``) needs none of them, nor numba, pandas or pybullet.
_EXPORTS = {
    "_analyse": ("PlanCheck", "arrival_calibration", "calibration_summary"),
    "_check": ("check_plans",),
    "_check_config": ("CheckConfig",),
    "_draw": ("draw_plans",),
    "_execute": ("run_plans",),
    "_follow": ("FollowConfig", "PathFollower"),
    "_graph": ("HEADINGS", "GraphConfig", "PlanningGraph", "is_turn"),
    "_maps": ("PlanMap", "planning_map", "read_map", "slope_proxy_map", "load_planning_map"),
    "_plan": ("GoalSearch", "ParetoFront", "PlannedPath", "PlanResult", "most_probable_path", "pareto_front",
              "paths_table", "plan", "reachability", "select_paths", "shortest_path"),
    "_plot": ("plot_calibration", "plot_edge_calibration", "plot_graph_window", "plot_paths",
              "plot_reachability", "plot_tradeoff"),
    "_rerun": ("log_checks",),
    "..metrics": ("wilson_interval",),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'travlib.plan' has no attribute {name!r}")
    target = module if module.startswith("..") else f".{module}"
    value = getattr(importlib.import_module(target, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
