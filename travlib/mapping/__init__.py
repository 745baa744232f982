"""Dense oriented traversability maps over heightmaps (paper, Sec. IV-B, IV-C).

Public API
----------
:func:`dense_map` (heightmap, model -> :class:`TraversabilityMap`),
:func:`load_traversability_map`, :func:`cell_poses` (the pose rule),
:func:`plot_traversability` (overlay on hill shading), :class:`MappingError`;
:func:`real_map` (cached maps of the registered real heightmaps),
:func:`dataset_agreement` (a map against the simulated outcomes on its heightmap),
:func:`directional_slope`, :func:`roughness`, :func:`local_step_m`, :func:`slope_deg`, :func:`binned_mean`,
:func:`turn_prob_at`; :func:`compare_maps` (two robots' maps of one heightmap, by terrain feature);
what each stage costs on this machine (chapter 7): :func:`time_inference`, :func:`time_simulation`,
:func:`time_terrains`, :func:`time_training_steps`, :func:`dataset_costs`, :func:`training_cost`,
:func:`simulate_m2_seconds`, :data:`PAPER_COSTS`; :func:`oriented_maps` (the probabilities alone).
Command: ``travlib map`` (:mod:`travlib.mapping.cli`).

What a map holds
----------------
For every cell ``(r, c)`` of side ``stride_m`` and every heading
``yaw_k = 2 pi k / K``, ``prob[k, r, c]`` is the model's P(traversable) for the
robot at the cell's pose facing ``yaw_k``: the patch of
:func:`travlib.patches.extract_patches` at that pose, at the model's 0.02 m per
pixel whatever the map's resolution. A patch touching an unknown height (or
leaving the map) makes the entry NaN (unknown). The cell's pose is the point of a
0.02 m lattice aligned with the heading nearest to the cell centre, at most
1.41 cm away (:mod:`travlib.mapping._poses` has the exact rule); on that lattice
neighbouring patches share their pixels, so the convolutions run once per tile
and heading (:mod:`travlib.mapping._engine`), with the same result as evaluating
each patch (tested within 1e-4). A CNN that is not offset invariant, or a model
without a network, is evaluated patch by patch at the same poses (slower).

Planning semantics: ``move_prob[k, r, c]`` is the same model's output mapped by its card's
``planning`` entry: P that a planned move succeeds, for a robot that arrives at the pose driving
or at rest after a turn (:mod:`travlib.classify._planning`); the planner multiplies it. Cells
whose relief (:func:`relief_map`: the terrain's RMS deviation from its plane over the patch's
inscribed disc) marks them smooth use the card's smooth map.

Turnability: ``turn_prob_ccw[k]`` and ``turn_prob_cw[k]`` are the turnability model's P(turning
in place by 45 degrees counter-clockwise / clockwise succeeds) for the robot at the cell's pose
facing ``turn_yaw_rad[k]`` (the planner's 8 headings; the paper applies the classifier to the
patch oriented along the graph node). A model in the counter-clockwise frame (card
``turn_frame``) gives the clockwise one from the mirrored terrain (:func:`mirrored_turn_map`);
``turn_prob_oriented`` is their mean and ``turn_prob`` its mean over the headings (NaN if any is
unknown).

Feasible poses: ``pose_ok[k]`` says whether the robot's body fits the terrain at the cell's
centre facing ``turn_yaw_rad[k]`` (:func:`feasible_poses`: a wall or a step under the footprint,
a wheel on a wall); the planner keeps only feasible poses.

Map file
--------
The map type and its file are :mod:`travlib.travmap`'s (one type for the mapping stage that
writes it and the planner that reads it): :meth:`TraversabilityMap.save` writes it,
:func:`load_traversability_map` reads it.

Imports: :mod:`travlib.classify` (the models it applies), :mod:`travlib.travmap` (the map it
writes), :mod:`travlib.sim` and :mod:`travlib.terrain` (the cost measurements' datasets and
terrains), :mod:`travlib.parallel` and the modules below the stages; never plan or recorded.
"""

from ..travmap import TraversabilityMap, cell_poses
from ._cost import (
    PAPER_COSTS,
    dataset_costs,
    simulate_m2_seconds,
    time_inference,
    time_simulation,
    time_terrains,
    time_training_steps,
    training_cost,
)
from ._dense import MappingError
from ._feasible import FeasibilityConfig, body_intrusion_m, feasible_poses
from ._map import dense_map, load_traversability_map, mirrored_turn_map, oriented_maps
from ._plot import plot_traversability
from ._real import (
    binned_mean,
    compare_maps,
    dataset_agreement,
    directional_slope,
    local_step_m,
    real_map,
    roughness,
    slope_deg,
    turn_prob_at,
)
from ._relief import ahead_relief_map, relief_map

__all__ = ["ahead_relief_map", "binned_mean", "body_intrusion_m", "cell_poses", "compare_maps",
           "dataset_agreement", "dataset_costs", "dense_map", "directional_slope", "FeasibilityConfig",
           "feasible_poses", "load_traversability_map", "local_step_m", "MappingError", "mirrored_turn_map",
           "oriented_maps", "PAPER_COSTS", "plot_traversability", "real_map", "relief_map", "roughness",
           "simulate_m2_seconds", "slope_deg", "time_inference", "time_simulation", "time_terrains",
           "time_training_steps", "training_cost", "TraversabilityMap", "turn_prob_at"]
