"""Starts from rest on the held-out terrains: more of the moves a planner makes after a turn in place.

Why
    The ``from_rest`` and ``clear_ahead`` maps of a card's ``planning`` entry
    (:mod:`travlib.classify._planning`) rate a move that starts at rest: the path's first move and
    every move after a rotation in place. The held-out runs give one such pose each, their first
    (188 that are not smooth nor clear ahead at the paper profile, for the P3-AT), and a planner's
    at-rest poses are not a run's random spawn: a turn next to an obstacle leaves the robot with the
    obstacle right behind it. With so few starts the isotonic map has three blocks, and its top one
    (0.806 for the P3-AT's card of training procedure 8) held starts that drove off 90 % (random
    spawns) and 99 % (backed against an obstacle) of the time on the evaluation terrains
    (``benchmarks/backed_starts.py``).

The population (:func:`rest_starts_spec`)
    On each held-out terrain of the training dataset, ``n_per_terrain`` starts, half of them random
    (:func:`travlib.sim.sample_start_pose`, the rule of every dataset's runs) and half *backed*
    (:func:`travlib.sim.starts.backed_start_pose`: moved back against the heading until something
    rises or drops under the rear, the pose a turn in place next to an obstacle leaves; a try that
    finds no obstacle is dropped). Each is a planned straight run of ``T + 1 s`` (the dataset's label
    horizon plus a margin), simulated, labelled and stored like any dataset
    (:func:`travlib.sim.dataset.cached_dataset`, under the hash of its spec); only its first pose, the
    robot at rest, is used (:func:`rest_start_rows`). The same robot, physics, label, patch and
    terrains as the training dataset, and never the evaluation terrains: the maps stay fitted on held-out
    training terrains only.

Measured (P3-AT, paper profile, 100 per terrain: 590 starts, 82 % drove off; not shipped)
    The ``from_rest`` map went from 3 blocks (top 0.806) to 7 (top 0.927), ``clear_ahead`` from 81
    starts to 327. On random and backed spawns of the evaluation terrains the from-rest maps' ECE fell
    (0.069 -> 0.050, 0.083 -> 0.043); on executed plans the moves from rest became optimistic (0.9853
    predicted, 0.9752 observed over 1,452 edges, where the shipped card has 0.9804 / 0.9788) and the
    arrival-rate ECE rose from 0.051 to 0.063. A spawn is not a robot that has just turned in place;
    a population of turns followed by a move is the next thing to try.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import ModelError

__all__ = ["REST_STARTS_PER_TERRAIN", "held_out_terrains", "rest_start_rows", "rest_starts_spec"]

#: Starts from rest drawn on each held-out terrain by default (half random, half backed): with the 5 or 6
#: held-out terrains of a training dataset, about 600 starts, a few minutes of two cores.
REST_STARTS_PER_TERRAIN = 100

#: Seed of the population's poses (terrain ``k`` draws from ``default_rng([REST_STARTS_SEED, k])``).
REST_STARTS_SEED = 11


def held_out_terrains(spec, groups) -> list[int]:
    """Indices (among :func:`travlib.sim.dataset.spec_terrains` of ``spec``) of the held-out terrains named by
    a split's ``val_groups`` (``"<dataset>/<terrain>"``) for the dataset of ``spec``."""
    from ..sim.dataset import spec_terrains

    names = [t.name for t in spec_terrains(spec)]
    prefix = f"{spec.name}/"
    held = [g[len(prefix):] for g in groups if g.startswith(prefix)]
    missing = [h for h in held if h not in names]
    if missing:
        raise ModelError(f"held-out groups {missing} are not terrains of dataset {spec.name!r} "
                         "(a split held out by run has no held-out terrains)")
    return sorted(names.index(h) for h in held)


def rest_starts_spec(spec, groups, n_per_terrain: int = REST_STARTS_PER_TERRAIN,
                     seed: int = REST_STARTS_SEED):
    """The :class:`~travlib.sim.dataset.DatasetSpec` of the starts from rest on the held-out terrains
    ``groups`` of the straight-run training dataset ``spec`` (module docstring): planned runs of ``T + 1``
    s, half random, half backed, from ``default_rng([seed, k])`` on terrain ``k``."""
    from ..sim.dataset import StartSpec, spec_terrains
    from ..sim.starts import start_pose_of_kind

    if spec.mode != "straight" or spec.starts is not None or spec.recorded is not None:
        raise ModelError(f"starts from rest are drawn for a drawn straight-run dataset, not {spec.name!r}")
    if n_per_terrain < 2:
        raise ModelError(f"n_per_terrain must be at least 2 (half random, half backed), got {n_per_terrain}")
    terrains = spec_terrains(spec)
    duration_s = float(spec.labels.horizon_s) + 1.0
    starts = []
    for k in held_out_terrains(spec, groups):
        rng = np.random.default_rng([int(seed), int(k)])
        for i in range(n_per_terrain):
            pose = start_pose_of_kind(terrains[k], "backed" if i % 2 else "random", spec.run, rng)
            if pose is None:
                continue
            starts.append(StartSpec(k, float(pose.x_m), float(pose.y_m), float(pose.yaw_rad), "straight",
                                    duration_s))
    if not starts:
        raise ModelError(f"no held-out terrain of {spec.name!r} among {list(groups)}")
    return replace(spec, name=f"{spec.name}_rest_starts", starts=tuple(starts), n_runs=len(starts),
                   target_samples=None, max_runs=None, seed=int(seed))


def rest_start_rows(ds) -> np.ndarray:
    """Rows of a starts dataset's samples that are a run's first pose (the robot at rest) with a patch."""
    pose = ds.samples["pose_index"].to_numpy(np.int64)
    return np.flatnonzero(pose == 0)
