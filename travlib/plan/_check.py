"""Checking plans in simulation: execute planned paths in pybullet and compare with their probability.

The paper checked a few paths with the real robot; here many short plans are executed
on the *same heightmap* the traversability map was computed from:

1. :func:`draw_plans` draws start/goal pairs ``min_distance_m`` to ``max_distance_m``
   apart (start: a node whose footprint could rest on the terrain, the simulation's
   start rule; goal: a known grid position, for a fraction ``ahead_fraction`` of the
   pairs within 30 degrees of the start heading, so that some paths need no turn),
   computes the Pareto front of each pair on a crop of the map around it, and picks
   *one* path of each front no longer than ``max_length_m``: the one whose probability
   is nearest to a uniform draw in ``[0, 1]`` (``[min_target_probability, 1]``, skipping pairs
   with no path that probable, to draw easy pairs), so that the predicted probabilities
   spread over as much of the range as the map allows (the choice depends on the
   predictions only, never on outcomes, so it does not bias the comparison).
2. :func:`run_plans` executes each path from its start node with
   :class:`~travlib.plan._follow.PathFollower` in :func:`travlib.sim.simulate_run`
   (``mode="follow"``), on worker processes (``spawn``); the run may last
   ``time_factor`` times the path's nominal duration plus ``time_margin_s``.
3. :func:`~travlib.plan._analyse.arrival_calibration` bins the predicted path probabilities and compares each
   bin's mean with the observed arrival rate (95 % Wilson intervals).

An executed path *arrived* if the controller reached its end (outcome ``"arrived"``);
runs ended by a physics failure (``fell_through``, ``blew_up``) are excluded. For the
analysis every attempted edge gets an outcome: the edges before the one the robot
failed on succeeded, that one failed, the later ones were not attempted
(:meth:`PlanCheck.edge_outcomes`): if edges are calibrated but paths are not, the
Markov assumption (independent edges) is at fault rather than the classifier.

Drawing is :mod:`travlib.plan._draw`, executing :mod:`travlib.plan._execute`, the analysis
:mod:`travlib.plan._analyse`; this module holds the whole check, cached.

:func:`check_plans` caches the whole result (:mod:`travlib.cache`, kind ``plan_checks``)
keyed by the check config, the map's digest and the heightmap.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ._analyse import PlanCheck
from ._check_config import CheckConfig
from ._draw import draw_plans
from ._execute import run_plans

__all__ = ["check_plans", "map_digest"]


def map_digest(tmap) -> str:
    """A short hash of a map's arrays (what the planner reads: the move and turn probabilities by
    direction and the feasible poses too, so that a map whose planning semantics changed is checked
    again)."""
    h = hashlib.sha256()
    for name in ("prob", "turn_prob", "x_m", "y_m", "turn_prob_oriented", "move_prob", "turn_prob_ccw",
                 "turn_prob_cw", "pose_ok", "move_prob_rest"):
        a = getattr(tmap, name, None)
        if a is not None:
            h.update(name.encode())
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class _CheckKey:
    heightmap: str
    map_digest: str
    check: CheckConfig
    run: object


def _heightmap_key(heightmap) -> tuple[str, object]:
    """``(key, heightmap or name)``: a registered map's name, or a Heightmap's name and a hash of its
    heights."""
    if isinstance(heightmap, str):
        return heightmap, heightmap
    h = hashlib.sha256(np.ascontiguousarray(heightmap.heights_m).tobytes())
    h.update(repr(float(heightmap.resolution_m)).encode())
    return f"{heightmap.name or 'heightmap'}@{h.hexdigest()[:16]}", heightmap


def check_plans(heightmap_name, tmap, config: CheckConfig = CheckConfig(), workers: int | None = None,
                progress: bool = False, recording: bool = True) -> PlanCheck:
    """Draw, execute and record plans on a heightmap (cached; module docstring).

    Parameters
    ----------
    heightmap_name : str or Heightmap
        Registered map name (:func:`travlib.maps.load_map`) the map ``tmap`` was computed on, or the
        :class:`~travlib.heightmap.Heightmap` itself (a procedural terrain, say: keyed by its name and
        a hash of its heights; workers get a copy).
    tmap : traversability map
    config : CheckConfig
    workers : int, optional
        Simulation processes (default: the profile's).
    recording : bool
        Also write ``recording.rrd`` (terrain, planned and executed paths) in the entry.

    Returns
    -------
    PlanCheck
        ``meta["folder"]`` is the cache entry (with ``recording.rrd``).
    """
    from ..cache import cached, load_meta
    from ..maps import load_map
    from ..profiles import current_profile
    from ..sim import RunConfig

    name, source = _heightmap_key(heightmap_name)
    hm = load_map(source) if isinstance(source, str) else source
    run_config = RunConfig()
    key = _CheckKey(name, map_digest(tmap), config, run_config)
    workers = current_profile().workers if workers is None else workers

    def build(folder: Path) -> None:
        plans = draw_plans(tmap, hm, config, run_config)
        done = run_plans(hm, plans, config, workers=workers,
                         heightmap_source=source if isinstance(source, str) else None, progress=progress)
        _save(folder, done)
        if recording:
            from ._rerun import log_checks

            log_checks(folder / "recording.rrd", hm, done, recording_id=f"plan-check-{hm.name or name}")

    folder = cached("plan_checks", key, build, heightmap=name,
                    map_cards=tmap.cards)
    meta = load_meta(folder)
    meta["folder"] = str(folder)
    return PlanCheck(_load(folder), meta)


def _save(folder: Path, results: pd.DataFrame) -> None:
    from ..cache import atomic_path

    flat = results.drop(columns=["poses", "edge_probabilities", "trajectory"])
    with atomic_path(folder / "results.parquet") as tmp:
        flat.to_parquet(tmp)
    arrays = {}
    for r in results.itertuples():
        arrays[f"poses_{r.check_id}"] = r.poses
        arrays[f"edges_{r.check_id}"] = r.edge_probabilities
        arrays[f"trajectory_{r.check_id}"] = r.trajectory
    with atomic_path(folder / "paths.npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)


def _load(folder: Path) -> pd.DataFrame:
    results = pd.read_parquet(folder / "results.parquet")
    with np.load(folder / "paths.npz") as z:
        for col, prefix in (("poses", "poses"), ("edge_probabilities", "edges"),
                            ("trajectory", "trajectory")):
            results[col] = [z[f"{prefix}_{i}"] for i in results["check_id"]]
    return results
