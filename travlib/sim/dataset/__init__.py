"""Datasets of labelled patches from simulated runs (paper, Sec. III-B "Dataset Generation").

A dataset is described by a frozen :class:`DatasetSpec` (its source terrains,
size, seed, robot and the run, label and patch configs) and lives in a folder
that describes itself::

    <folder>/
      spec.json              the spec (written first: a resumed generation must match it)
      terrains/<name>.tif    every terrain of the source, float32 GeoTIFF (travlib.io)
      runs/runs-AAAAAA-BBBBBB.parquet
                             poses of runs AAAAAA..BBBBBB, written atomically as they finish
      trajectories.parquet   poses of the dataset's runs (one row per pose, 20 Hz)
      runs.parquet           one row per run: terrain, start pose, end reason, counts
      samples.parquet        one row per labelled sample, in patch order
      patches.npy            (N, 60, 60) float16 patches, row i = samples.parquet row i
      recording.rrd          a Rerun recording of terrains and labelled trajectories
      meta.json              written last: spec, counts, versions (its presence = complete)

Determinism
    Run ``i`` draws its terrain, start pose and (turn datasets) direction from
    ``numpy.random.default_rng([seed, i])`` only, and the final files are assembled
    from the runs in ``run_id`` order; so the same spec gives byte-identical
    ``trajectories.parquet``, ``runs.parquet``, ``samples.parquet`` and
    ``patches.npy`` whatever the number of workers or the scheduler. A spec with
    ``target_samples`` keeps runs ``0 .. K-1`` for the smallest ``K`` whose samples
    reach the target (whole runs: the count may overshoot by less than one run).

Resuming
    The chunk files under ``runs/`` are kept; a generation started again on the same
    folder with the same spec simulates only the missing runs (a run is never written
    twice; leftover temporary files of a killed write are removed). A different spec,
    or terrains that changed since (``terrains_sha256`` in ``spec.json``), is refused.

Workers
    ``workers=N`` runs tasks of a few consecutive runs on ``N`` local processes (started
    with ``spawn``: a *script* must guard its entry point with
    ``if __name__ == "__main__":``); ``scheduler="tcp://..."`` runs the same tasks on a
    Dask distributed cluster (travlib installed on its workers). Each process or thread
    keeps one pybullet simulator across its runs.

Samples
    Every pose of a kept run is a candidate; it becomes a sample when it has a label
    (not in the last ``T`` of its run, unless the run ended in a flip or a fall: see
    :mod:`travlib.sim.labels`) and its patch is valid (all pixels on known terrain, see
    :mod:`travlib.patches`). Runs that flipped or fell are outcomes and are kept; only
    physics failures (fell through the terrain, blew up) are excluded, counted per reason.
    ``samples.parquet`` has a ``stop_site`` column: a dataset-wide id of the place where
    the robot was stopped for every negative sample (-1 for positive ones), so that the
    repeated copies of one stopped pose can be counted (``counts["stop_sites"]``).

Views
    ``target_samples`` is the size of the class-balanced view
    (:meth:`Dataset.balanced_indices`, a seeded subsample of the majority class, 50/50);
    :meth:`Dataset.indices` gives either view.

Patches are stored as float16: 450k samples x 3600 pixels take 3.2 GB instead of
6.5 GB, and heights relative to the robot (below a few metres) keep a precision
of 0.5 mm below 1 m and 2 mm below 4 m, far under the maps' own accuracy.
:attr:`Dataset.patches` is a read-only memmap; convert batches with
``numpy.asarray(..., dtype=numpy.float32)``.
"""

# The modules behind this package: _spec (DatasetSpec, the named datasets, terrains, cache key),
# _records (the typed records of a run's plan, result and labels),
# _runs (simulating and labelling runs, worker tasks), _storage (writing the folder's files),
# _loading (its layout, Dataset, load_dataset) and _generate (generate_dataset, cached_dataset).
# Every name below was importable from travlib.sim.dataset before it became a package, and still is.
from ...config import config_hash  # noqa: F401  (tests use travlib.sim.dataset.config_hash)
from ._generate import cached_dataset, generate_dataset, write_dataset
from ._loading import (  # noqa: F401
    DATASET_TARGETS,
    META,
    PATCH_DTYPE,
    PATCHES,
    RECORDING,
    RUN_COLUMNS,
    RUNS,
    SAMPLE_POSE_COLUMNS,
    SAMPLES,
    SPEC,
    TRAJECTORIES,
    Dataset,
    dataset_checks,
    load_dataset,
)
from ._records import RunLabels, RunPlan, RunRecord
from ._runs import label_run, run_plan, simulate_runs  # noqa: F401
from ._spec import (  # noqa: F401
    DATASET_KINDS,
    DATASET_SEEDS,
    FORMAT_VERSION,
    MAP_GROUPS,
    MODES,
    PAPER_REAL_SAMPLES,
    TERRAIN_SETS,
    DatasetSpec,
    StartSpec,
    cache_key,
    dataset_spec,
    spec_terrains,
    terrains_digest,
)

__all__ = ["DATASET_KINDS", "DATASET_TARGETS", "Dataset", "DatasetSpec", "RunLabels", "RunPlan", "RunRecord",
           "StartSpec", "cached_dataset",
           "dataset_checks", "write_dataset",
           "dataset_spec", "generate_dataset", "load_dataset", "spec_terrains"]
