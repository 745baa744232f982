"""Simulating and labelling runs: one run's plan, a task of runs, and the worker side of tasks.

Owns :func:`run_plan` (run ``i`` draws from ``default_rng([seed, i])`` only),
:func:`simulate_runs` (one task, on this process's and thread's simulator), :func:`label_run`
(records in :mod:`travlib.sim.dataset._records`), :func:`simulate_task`,
and the task functions local worker processes (``spawn``) and Dask workers import from here
(:func:`make_runner` sets them up with :mod:`travlib.parallel`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...heightmap import Heightmap
from ...patches import extract_patches
from ..labels import stop_sites, traversability_labels, turnability_labels
from ._records import RunLabels, RunPlan, RunRecord
from ._spec import DatasetSpec


# ================================================================ simulation
def run_plan(spec: DatasetSpec, run_id: int, terrains: list[Heightmap]) -> RunPlan:
    """Terrain, start pose and mode of run ``run_id``: drawn from ``default_rng([seed, run_id])`` only
    (or, for a spec with planned ``starts``, taken from them with their durations).

    The terrain is uniform among the source's terrains, the pose uniform over the cells
    allowed by :func:`travlib.sim.starts.sample_start_pose` (patch inside known terrain, so
    ``eth_asl`` and ``slope`` spawn only on known cells), a turn's direction a coin flip.
    """
    from ..starts import sample_start_pose

    if spec.starts is not None:
        st = spec.starts[run_id]
        return RunPlan(run_id=int(run_id), terrain_index=int(st.terrain_index),
                       terrain=terrains[st.terrain_index].name, mode=st.mode, x0_m=float(st.x_m),
                       y0_m=float(st.y_m), yaw0_rad=float(st.yaw_rad), duration_s=float(st.duration_s),
                       source_run=st.source_run)
    rng = np.random.default_rng([int(spec.seed), int(run_id)])
    k = int(rng.integers(len(terrains)))
    mode = ("turn_ccw" if rng.random() < 0.5 else "turn_cw") if spec.mode == "turn" else "straight"
    start = sample_start_pose(terrains[k], spec.run, rng)
    return RunPlan(run_id=int(run_id), terrain_index=k, terrain=terrains[k].name, mode=mode,
                   x0_m=float(start.x_m), y0_m=float(start.y_m), yaw0_rad=float(start.yaw_rad))


def simulate_runs(spec: DatasetSpec, run_ids, terrains: list[Heightmap]) -> list[RunRecord]:
    """Simulate runs ``run_ids`` (one task): a :class:`RunRecord` each (plan, outcome, poses)."""
    from dataclasses import replace

    import pandas as pd

    from ..run import simulate_run
    from ..world import get_simulator

    sim = get_simulator()
    out = []
    for rid in run_ids:
        plan = run_plan(spec, rid, terrains)
        cfg = spec.run
        if plan.duration_s is not None:
            rate = cfg.sample_rate_hz
            cfg = replace(cfg, max_duration_s=round(plan.duration_s * rate) / rate)
        res = simulate_run(terrains[plan.terrain_index], (plan.x0_m, plan.y0_m, plan.yaw0_rad),
                           cfg, mode=plan.mode, sim=sim)
        poses = pd.DataFrame({str(c): np.asarray(res.poses[c], dtype=np.float64) for c in res.poses.columns})
        out.append(RunRecord.from_plan(plan, poses, end_reason=str(res.end_reason),
                                       excluded=bool(res.excluded), sim_time_s=float(res.sim_time_s),
                                       wall_time_s=float(res.wall_time_s)))
    return out


# ================================================================= labelling
def label_run(result: RunRecord, terrain: Heightmap, spec: DatasetSpec) -> RunLabels:
    """Labelled samples of one run: label, valid patch, the kept rows of its poses and the
    run-local stop site of each kept negative sample (-1 elsewhere).

    Runs that ended in a flip or a fall are labelled (their last ``T`` non-traversable, see
    :mod:`travlib.sim.labels`); only physics failures (``excluded``) give no sample.
    """
    from ..run_config import FAILURE_REASONS

    result = RunRecord.of(result)
    poses = result.poses
    n = len(poses)
    if result.excluded or n == 0:
        return RunLabels.none(n)
    failed = result.end_reason in FAILURE_REASONS
    if spec.mode == "straight":
        value, label = traversability_labels(poses, spec.labels, failed=failed)
    else:
        value, label = turnability_labels(poses, result.mode, spec.run, failed=failed,
                                          window_s=result.turn_window_s, every_s=result.label_every_s)
    labelled = ~np.isnan(value)
    valid = np.zeros(n, dtype=bool)
    idx = np.nonzero(labelled)[0]
    if len(idx):
        p = poses.iloc[idx]
        valid[idx] = extract_patches(terrain, p["x_m"].to_numpy(), p["y_m"].to_numpy(),
                                     p["yaw_rad"].to_numpy(), spec.patch)[1]
    keep = labelled & valid
    kept = np.nonzero(keep)[0]
    site = np.full(n, -1, dtype=np.int64)
    site[kept] = stop_sites(poses["x_m"].to_numpy()[kept], poses["y_m"].to_numpy()[kept], ~label[kept],
                            spec.labels.stop_site_radius_m)
    return RunLabels(keep=keep, value=value, label=label, labelled=labelled, valid=valid, site=site)


# ================================================================== workers
def simulate_task(spec: DatasetSpec, run_ids, terrains: list[Heightmap]) -> list[RunRecord]:
    """:func:`simulate_runs` as ``travlib.sim.dataset`` exports it, looked up when a task runs.

    Every task (in this process or on a worker) goes through the package's name, so
    patching ``travlib.sim.dataset.simulate_runs`` (the tests' spy) reaches it.
    """
    from . import simulate_runs as exported

    return exported(spec, run_ids, terrains)


_WORKER: dict = {}


def _init_worker(spec: DatasetSpec, folder: str, names: list[str]) -> None:
    """Local worker: remember the spec and where the dataset's terrain copies are (read on first use).

    The terrains are read from the folder's GeoTIFFs (bit-identical to the generated ones)
    rather than pickled to every process: a large pickle through the start pipe could block.
    """
    _WORKER.update(spec=spec, folder=folder, names=names, terrains=None)


def _pool_task(run_ids) -> list[RunRecord]:
    if _WORKER["terrains"] is None:
        from ...io import load_geotiff

        _WORKER["terrains"] = [load_geotiff(Path(_WORKER["folder"]) / "terrains" / f"{n}.tif")
                               for n in _WORKER["names"]]
    return simulate_task(_WORKER["spec"], run_ids, _WORKER["terrains"])


def _dask_task(payload, run_ids) -> list[RunRecord]:
    spec, terrains = payload
    return simulate_task(spec, run_ids, terrains)


class Tasks:
    """Submits tasks of run ids to a :class:`travlib.parallel.Runner` with the right task function."""

    def __init__(self, runner, fn) -> None:
        self.runner, self.fn = runner, fn

    def submit(self, ids):
        return self.runner.submit(self.fn, ids)

    def close(self) -> None:
        self.runner.close()


def make_runner(spec: DatasetSpec, folder, terrains: list[Heightmap], workers: int, scheduler=None) -> Tasks:
    """Where the tasks of a generation run: a Dask cluster (``scheduler``) or ``workers`` local processes."""
    from ...parallel import DaskRunner, ProcessRunner

    if scheduler is not None:
        return Tasks(DaskRunner(scheduler, (spec, terrains)), _dask_task)
    return Tasks(ProcessRunner(workers, _init_worker, (spec, str(folder), [hm.name for hm in terrains])),
                  _pool_task)
