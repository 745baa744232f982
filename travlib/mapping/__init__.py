"""Dense oriented traversability maps over heightmaps (paper, Sec. IV-B, IV-C).

Public API
----------
:func:`dense_map` (heightmap, model -> :class:`TraversabilityMap`),
:func:`load_traversability_map`, :func:`cell_poses` (the pose rule),
:func:`plot_traversability` (overlay on hill shading), :class:`MappingError`;
:func:`real_map` (cached maps of the registered real heightmaps),
:func:`dataset_agreement` (a map against the simulated outcomes on its heightmap),
:func:`directional_slope`, :func:`roughness`, :func:`binned_mean`, :func:`turn_prob_at`.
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

Turnability: ``turn_prob_oriented[k]`` is the turnability model's P(turning in
place by 45 degrees succeeds) for the robot at the cell's pose facing
``turn_yaw_rad[k]`` (the planner's 8 headings; the paper applies the classifier
to the patch oriented along the graph node), and ``turn_prob`` its mean over
those headings (NaN if any is unknown).

Map file (``.npz``, read with ``allow_pickle=False``; format version 1)
-----------------------------------------------------------------------
===================== ============== ===============================================
key                   shape / type   meaning
===================== ============== ===============================================
prob                  (K, R, C) f4   P(traversable) heading ``yaw_rad[k]``; NaN unknown
yaw_rad               (K,) f8        ``2 pi k / K`` [rad, CCW from +x]
x_m, y_m              (C,), (R,) f8  cell centres [m], ``(c + 0.5) * stride_m``
turn_prob             (R, C) f4      mean of ``turn_prob_oriented`` over its headings
cards                 JSON string    ``{"model": card, "turn_model": card or null}``
lattice_yaw_rad       (K,) f8        lattice angle ``beta_k = yaw_k mod 90 deg`` (pose rule)
pixel_m               () f8          lattice spacing = the model's patch pixel [m]
turn_prob_oriented    (Kt, R, C) f4  P(turnable) facing ``turn_yaw_rad[k]``
turn_yaw_rad          (Kt,) f8       ``2 pi k / Kt`` (Kt = 8)
turn_lattice_yaw_rad  (Kt,) f8       lattice angles of the turn headings
meta                  JSON string    format, heightmap, stride, method, seconds, versions
===================== ============== ===============================================

The poses are not stored: ``cell_poses(x_m, y_m, lattice_yaw_rad[k], pixel_m)``
recomputes those of heading ``k`` (``TraversabilityMap.poses(k)``).
"""

from ._dense import MappingError
from ._map import TraversabilityMap, dense_map, load_traversability_map
from ._plot import plot_traversability
from ._poses import cell_poses
from ._real import binned_mean, dataset_agreement, directional_slope, real_map, roughness, turn_prob_at

__all__ = ["MappingError", "TraversabilityMap", "binned_mean", "cell_poses", "dataset_agreement", "dense_map",
           "directional_slope", "load_traversability_map", "plot_traversability", "real_map", "roughness",
           "turn_prob_at"]
