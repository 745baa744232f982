"""Generating a dataset: resume or start a folder, simulate the missing runs, write the final files.

Owns :func:`generate_dataset` (folder checks, the run schedule for ``n_runs`` or
``target_samples``, local or Dask workers, the progress bar) and :func:`cached_dataset`
(the same, in the cache entry keyed by :func:`~travlib.sim.dataset.cache_key`).
"""

from __future__ import annotations

import json
import sys
import time
from concurrent.futures import FIRST_COMPLETED, wait
from pathlib import Path

import numpy as np

from ...cache import describe, entry_path, mark_used, write_json
from ...config import config_hash
from ...errors import TravlibError
from ...parallel import result
from ._loading import META, SPEC, Dataset, load_dataset
from ._records import RunLabels, RunRecord
from ._runs import label_run, make_runner, simulate_task
from ._spec import DatasetSpec, cache_key, spec_terrains, terrains_digest
from ._storage import FinalFiles, read_chunks, write_chunk, write_final_files, write_terrains


def _check_folder(folder: Path, spec: DatasetSpec) -> dict | None:
    """The folder's ``spec.json`` if it holds a started generation of ``spec``; refuse any other content."""
    spec_file = folder / SPEC
    if folder.exists() and not folder.is_dir():
        raise TravlibError(f"{folder} is a file, not a dataset folder; choose another --out")
    if spec_file.exists():
        old = json.loads(spec_file.read_text())
        if old.get("config_hash") != config_hash(spec):
            raise TravlibError(f"{folder} holds dataset {old.get('config', {}).get('name')!r} made from "
                               f"another spec ({old.get('config_hash')}, not {config_hash(spec)}); "
                               "choose another folder or delete it")
        return old
    if folder.exists() and any(p for p in folder.iterdir() if not p.name.startswith(".")):
        raise TravlibError(f"{folder} is not empty and is not a travlib dataset; choose another folder")
    return None


def _task_size(n_left: int, workers: int) -> int:
    return int(np.clip(np.ceil(n_left / max(1, 4 * workers)), 1, 8))


def generate_dataset(spec: DatasetSpec, out_dir, workers: int | None = None, scheduler=None,
                     progress: bool = True, recording: bool = True, extra_meta: dict | None = None,
                     reference=None, patches: bool = True) -> Dataset:
    """Simulate, label and write the dataset of ``spec`` into ``out_dir`` (resuming if started).

    Parameters
    ----------
    spec : DatasetSpec
        What to generate.
    out_dir : str or Path
        The dataset folder (created; an interrupted generation there is resumed).
    workers : int, optional
        Local worker processes (default: the profile's ``workers``); 1 runs in this process.
    scheduler : str or distributed.Client, optional
        Address of a Dask distributed scheduler (or a client): run the tasks there instead.
    progress : bool
        Show a progress bar on stderr (only when it is a terminal).
    recording : bool
        Write ``recording.rrd``.
    extra_meta : dict, optional
        More keys for ``meta.json`` (a replay's provenance).
    reference : pandas.DataFrame, optional
        Poses of runs with the same run ids to draw beside the simulated ones in the recording
        (a replay's recorded runs).
    patches : bool
        Write ``patches.npy`` (a replay judged on its trajectories alone needs none).

    Returns
    -------
    Dataset
        The loaded dataset.
    """
    from ...profiles import current_profile

    t_start = time.perf_counter()
    if spec.recorded is not None:
        raise TravlibError(f"dataset {spec.name!r} is made of recorded runs (travlib import-runs), "
                           "it cannot be "
                           "simulated")
    folder = Path(out_dir).expanduser()
    if (folder / META).exists():
        mark_used(folder)
        return load_dataset(folder, spec)
    started = _check_folder(folder, spec)
    terrains = spec_terrains(spec)
    digest = terrains_digest(terrains)
    if started is not None and started.get("terrains_sha256") not in (None, digest):
        raise TravlibError(f"the terrains of {spec.name!r} changed since the generation in {folder} started "
                           "(edited map file or terrain generator); delete the folder to start again")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        write_json(folder / SPEC, describe(spec, kind="dataset-spec", terrains_sha256=digest))
    except OSError as exc:
        raise TravlibError(f"cannot write the dataset to {folder}: {exc.strerror or exc}") from None
    write_terrains(folder, terrains)
    gen = _Generation(spec, folder, terrains, int(workers or current_profile().workers), scheduler)
    gen.resume()
    bar = _progress_bar(spec, progress)
    gen.bar = bar
    gen.advance()
    try:
        if gen.n_needed() is None:
            gen.simulate_missing()
    finally:
        bar.close()
    k = gen.n_needed()
    if k is None:  # pragma: no cover - the loop above ends only when done
        raise TravlibError("simulation ended before the dataset was complete")
    return write_final_files(folder, spec, terrains, gen.done, gen.labels, k, time.perf_counter() - t_start,
                             FinalFiles(recording=recording, extra_meta=extra_meta, reference=reference,
                                        patches=patches))


def _balanced(labels) -> int:
    """Size of the balanced view of the labelled runs ``labels`` (an iterable of :class:`RunLabels`)."""
    pos = neg = 0
    for lb in labels:
        pos, neg = pos + lb.positives, neg + lb.negatives
    return 2 * min(pos, neg)


def _progress_bar(spec: DatasetSpec, progress: bool):
    from tqdm import tqdm

    total = spec.n_runs if spec.n_runs is not None else spec.target_samples
    unit = "run" if spec.n_runs is not None else "balanced sample"
    return tqdm(total=total, unit=unit, desc=f"simulate {spec.name}", file=sys.stderr,
                disable=(None if progress else True), dynamic_ncols=True)


class _Generation:
    """One generation of a dataset folder: the runs done so far, their labels, and the schedule of
    the missing ones (in tasks of a few consecutive runs, locally or on Dask).

    Attributes
    ----------
    done : dict[int, RunRecord]
    labels : dict[int, RunLabels]
    bar : tqdm or None
        Advanced as runs come in.
    """

    def __init__(self, spec: DatasetSpec, folder: Path, terrains: list, workers: int, scheduler=None) -> None:
        self.spec, self.folder, self.terrains = spec, folder, terrains
        self.by_name = {hm.name: hm for hm in terrains}
        self.workers, self.scheduler = workers, scheduler
        self.done: dict[int, RunRecord] = {}
        self.labels: dict[int, RunLabels] = {}
        self.bar = None
        self.next_id = 0

    def resume(self) -> None:
        """Read and label the runs of the folder's chunk files."""
        self.done = read_chunks(self.folder, self.spec)
        self.labels = {rid: label_run(r, self.by_name[r.terrain], self.spec) for rid, r in self.done.items()}

    def advance(self) -> None:
        """Set the bar to the runs done (``n_runs``) or the balanced samples so far (``target_samples``)."""
        if self.bar is None:
            return
        spec = self.spec
        if spec.n_runs is not None:
            value = sum(1 for i in self.done if i < spec.n_runs)
        else:
            value = min(spec.target_samples, _balanced(self.labels.values()))
        self.bar.n = value
        self.bar.refresh()

    def n_needed(self) -> int | None:
        """Runs 0..K-1 make the dataset, once known (None: not yet)."""
        spec, done, labels = self.spec, self.done, self.labels
        if spec.n_runs is not None:
            return spec.n_runs if all(i in done for i in range(spec.n_runs)) else None
        pos = neg = 0
        for i in range(spec.run_limit):
            if i not in done:
                return None
            pos, neg = pos + labels[i].positives, neg + labels[i].negatives
            if 2 * min(pos, neg) >= spec.target_samples:
                return i + 1
        raise TravlibError(f"dataset {spec.name!r}: {spec.run_limit} runs gave a balanced view of only "
                           f"{2 * min(pos, neg)} of the {spec.target_samples} samples wanted "
                           f"({pos} positive, {neg} negative); raise max_runs or lower the target")

    def planned_enough(self) -> bool:
        """Whether runs 0..next_id-1 should reach the target: the measured balanced view of the runs
        done, plus each planned run's expected share (the mean per run so far, or a guess)."""
        spec, labels, next_id = self.spec, self.labels, self.next_id
        if spec.n_runs is not None:
            return next_id >= spec.run_limit
        per_run = max(1.0, _balanced(labels.values()) / len(labels)) if labels else 150.0
        have = _balanced(labels[i] for i in range(next_id) if i in labels)
        have += per_run * sum(1 for i in range(next_id) if i not in labels)
        return next_id >= spec.run_limit or have >= spec.target_samples

    def next_task(self) -> list[int]:
        """The next few run ids to simulate, in run-id order."""
        limit = self.spec.run_limit
        ids: list[int] = []
        size = _task_size(limit - len(self.done), self.workers)
        while self.next_id < limit and len(ids) < size and (not ids or not self.planned_enough()):
            if self.next_id not in self.done:
                ids.append(self.next_id)
            self.next_id += 1
        return ids

    def collect(self, results: list[RunRecord]) -> None:
        """Write a finished task's chunk file, then label its runs."""
        write_chunk(self.folder, results, self.spec)
        for r in results:
            self.done[r.run_id] = r
            self.labels[r.run_id] = label_run(r, self.by_name[r.terrain], self.spec)
        self.advance()

    def simulate_missing(self) -> None:
        """Run the missing runs in tasks of a few consecutive runs, writing each task's chunk file.

        Runs are planned in ``run_id`` order. With ``target_samples``, runs are planned while the
        samples of runs ``0 .. next_id-1`` (measured, or estimated for runs still running) fall
        short of the target; the exact cut is made afterwards from the measured counts.
        """
        if self.workers <= 1 and self.scheduler is None:
            while self.n_needed() is None:
                ids = self.next_task()
                if not ids:
                    break
                self.collect(simulate_task(self.spec, ids, self.terrains))
            return
        in_flight: dict = {}  # future -> run ids
        runner = make_runner(self.spec, self.folder, self.terrains, self.workers, self.scheduler)
        try:
            while self.n_needed() is None:
                while len(in_flight) < 2 * self.workers and not self.planned_enough():
                    ids = self.next_task()
                    if ids:
                        in_flight[runner.submit(ids)] = ids
                if not in_flight:
                    break
                finished, _ = wait(list(in_flight), return_when=FIRST_COMPLETED)
                for fut in sorted(finished, key=lambda f: in_flight[f][0]):
                    in_flight.pop(fut)
                    self.collect(result(fut))
            for fut in in_flight:
                fut.cancel()
        finally:
            runner.close()


def write_dataset(spec: DatasetSpec, folder, results: list, *, recording: bool = True,
                  extra_meta: dict | None = None, wall_s: float = 0.0) -> Dataset:
    """Label runs that were not simulated here (recorded runs, :mod:`travlib.recorded`) and write
    them as a dataset folder like :func:`generate_dataset`'s, into the empty folder ``folder``.

    ``results`` are the runs, in run-id order: :class:`~travlib.sim.dataset.RunRecord` as
    :func:`~travlib.sim.dataset.simulate_runs` returns them, or dicts of their fields.
    """
    folder = Path(folder)
    terrains = spec_terrains(spec)
    by_name = {hm.name: hm for hm in terrains}
    write_json(folder / SPEC, describe(spec, kind="dataset-spec", terrains_sha256=terrains_digest(terrains)))
    write_terrains(folder, terrains)
    done = {int(r.run_id): r for r in map(RunRecord.of, results)}
    labels = {i: label_run(r, by_name[r.terrain], spec) for i, r in done.items()}
    chunk = 64
    ids = sorted(done)
    for a in range(0, len(ids), chunk):
        write_chunk(folder, [done[i] for i in ids[a:a + chunk]], spec)
    return write_final_files(folder, spec, terrains, done, labels, len(done), wall_s,
                             FinalFiles(recording=recording, extra_meta=extra_meta))


def cached_dataset(spec: DatasetSpec, workers: int | None = None, scheduler=None,
                   progress: bool = True) -> Dataset:
    """The dataset of ``spec`` from the cache, generated (or its interrupted generation resumed) if missing.

    The entry is ``$TRAVLIB_CACHE/dataset/<hash>`` with the hash of :func:`cache_key`.
    """
    return generate_dataset(spec, entry_path("dataset", cache_key(spec)), workers=workers,
                            scheduler=scheduler, progress=progress)
