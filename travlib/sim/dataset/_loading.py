"""A dataset folder's layout (file names, float16 patches, the run and pose columns) and reading it
back: :class:`Dataset` and :func:`load_dataset`, which refuse a folder that does not match its
spec or :data:`~travlib.sim.dataset.FORMAT_VERSION`; :func:`dataset_checks`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...config import config_hash
from ...errors import TravlibError
from ...heightmap import Heightmap
from ._spec import FORMAT_VERSION, DatasetSpec

#: The files of a dataset folder (layout in :mod:`travlib.sim.dataset`) and the patches' dtype.
TRAJECTORIES = "trajectories.parquet"
RUNS = "runs.parquet"
SAMPLES = "samples.parquet"
PATCHES = "patches.npy"
RECORDING = "recording.rrd"
SPEC = "spec.json"
META = "meta.json"
PATCH_DTYPE = np.float16


#: Run columns in front of the pose columns in chunk files and ``trajectories.parquet``.
RUN_COLUMNS = ("run_id", "terrain", "seed", "robot", "mode", "end_reason", "excluded")

SAMPLE_POSE_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")


# ==================================================================== loading
@dataclass(frozen=True, eq=False)
class Dataset:
    """A generated dataset, loaded from its folder.

    Attributes
    ----------
    folder : Path
        Where it lives.
    meta : dict
        ``meta.json``: the spec (``meta["config"]``), counts, robot, patch size, T, d, version.
    samples : pandas.DataFrame
        One row per sample (``run_id, terrain, t_s, x_m, y_m, yaw_rad, label, ...``), in patch order.
    patches : numpy.ndarray or None
        ``(N, size_px, size_px)`` float16 read-only memmap, frame of :mod:`travlib.patches`
        (``None`` for a dataset written without patches).
    """

    folder: Path
    meta: dict
    samples: object
    patches: np.ndarray

    @property
    def labels(self) -> np.ndarray:
        """Boolean labels (traversable or turnable), one per sample."""
        return self.samples["label"].to_numpy(dtype=bool)

    @property
    def mirrored(self) -> np.ndarray:
        """Whether each sample's patch is read mirrored (:meth:`model_patches`): the clockwise turns."""
        if "mode" not in self.samples:
            return np.zeros(len(self.samples), dtype=bool)
        return self.samples["mode"].to_numpy() == "turn_cw"

    def model_patches(self, idx) -> np.ndarray:
        """float32 patches ``(len(idx), m, m)`` of samples ``idx`` in the frame of their label: as stored,
        except that a clockwise turn's patch is mirrored across the robot's heading (rows flipped), so
        that every turn sample reads as a counter-clockwise turn. The robot is left-right symmetric
        (``benchmarks/turn_mirror.py``: a clockwise turn on the mirrored terrain gives the
        counter-clockwise label as often as a redraw of the ground texture does), so a clockwise turn
        is a counter-clockwise turn on the mirrored terrain; turn models learn the counter-clockwise
        turn and read a clockwise one from the mirrored patch."""
        idx = np.asarray(idx, dtype=np.int64)
        out = np.asarray(self.patches[idx], dtype=np.float32)
        flip = self.mirrored[idx]
        if flip.any():
            out[flip] = out[flip, ::-1, :]
        return out

    def balanced_indices(self, seed: int | np.random.Generator | None = None) -> np.ndarray:
        """Sample indices of the class-balanced view: every sample of the minority class and as
        many of the majority class, drawn without replacement; sorted (patch order).

        ``seed`` (default: the dataset's own seed) fixes which majority samples are kept: the same
        seed gives the same view. A dataset with a single class gives an empty view.
        """
        rng = np.random.default_rng(self.meta.get("seed") if seed is None else seed)
        labels = self.labels
        pos, neg = np.flatnonzero(labels), np.flatnonzero(~labels)
        small, large = (pos, neg) if len(pos) <= len(neg) else (neg, pos)
        keep = rng.choice(large, size=len(small), replace=False) if len(small) else large[:0]
        return np.sort(np.concatenate([small, keep]))

    def indices(self, balanced: bool = False, seed: int | np.random.Generator | None = None) -> np.ndarray:
        """Indices of the natural view (every sample) or, with ``balanced``, of :meth:`balanced_indices`."""
        return self.balanced_indices(seed) if balanced else np.arange(len(self))

    @property
    def spec_hash(self) -> str:
        return self.meta["config_hash"]

    def __len__(self) -> int:
        return len(self.samples)

    def trajectories(self):
        """All poses of the dataset's runs (pandas DataFrame)."""
        import pandas as pd

        return pd.read_parquet(self.folder / TRAJECTORIES)

    def runs(self):
        """One row per run: terrain, start pose, end reason, counts (pandas DataFrame)."""
        import pandas as pd

        return pd.read_parquet(self.folder / RUNS)

    def terrains(self) -> dict[str, Heightmap]:
        """The terrains the dataset was made on, by name (read from its GeoTIFF copies)."""
        from ...io import load_geotiff

        return {t["name"]: load_geotiff(self.folder / t["file"]) for t in self.meta["terrains"]}

    def stop_site_table(self):
        """One row per stop site: ``stop_site, run_id, terrain``, the mean position ``x_m, y_m`` of its
        samples, their count ``samples`` and the time ``seconds`` the robot spent there (pandas
        DataFrame, in site order)."""
        import pandas as pd

        neg = self.samples[self.samples["stop_site"] >= 0]
        if neg.empty:
            columns = ["stop_site", "run_id", "terrain", "x_m", "y_m", "samples", "seconds"]
            return pd.DataFrame(columns=columns)
        rate = float(self.meta["config"]["run"]["sample_rate_hz"])
        out = neg.groupby("stop_site").agg(run_id=("run_id", "first"), terrain=("terrain", "first"),
                                          x_m=("x_m", "mean"), y_m=("y_m", "mean"), samples=("x_m", "size"))
        return out.assign(seconds=out["samples"] / rate).reset_index()

    def summary(self) -> dict:
        """One row of figures for tables: label kind, runs, flips and falls, excluded runs (physics
        failures), samples (natural and balanced view), positive fraction, distinct stop sites,
        simulated time [min] and simulated seconds per second of run time (per core)."""
        c = self.meta["counts"]
        frac = c["positive_fraction"]
        fails = c["failures_by_reason"]
        return {"label": self.meta["label_kind"], "runs": c["runs"], "flipped": fails.get("flipped", 0),
                "fell": fails.get("fell", 0), "excluded runs": c["excluded_runs"],
                "samples": c["samples"], "balanced samples": c["balanced_samples"],
                "positive fraction": None if frac is None else round(frac, 3), "stop sites": c["stop_sites"],
                "simulated time [min]": round(c["simulated_seconds"] / 60, 1),
                "x real time per core": round(c["simulated_seconds"] / max(c["run_wall_seconds"], 1e-9), 1)}

    def __repr__(self) -> str:
        c = self.meta["counts"]
        return (f"Dataset({self.meta['name']!r}, {c['samples']} samples from {c['runs']} runs, "
                f"{self.meta['label_kind']} {c['positive_fraction'] or 0:.0%}, folder={str(self.folder)!r})")


def load_dataset(folder, spec: DatasetSpec | None = None) -> Dataset:
    """Load a dataset folder written by :func:`generate_dataset`.

    Raises
    ------
    TravlibError
        If the folder is not a complete dataset (interrupted: run the generation again to
        resume), has another format version, was made from another ``spec`` than the one
        given, or its files disagree with each other.
    """
    import pandas as pd

    folder = Path(folder).expanduser()
    if not (folder / META).exists():
        if (folder / SPEC).exists():
            raise TravlibError(f"{folder} is an incomplete dataset (its generation was interrupted); "
                               "run the same generation again to resume it")
        raise TravlibError(f"{folder} is not a travlib dataset (no {META})")
    meta = json.loads((folder / META).read_text())
    if meta.get("kind") != "dataset" or meta.get("format") != FORMAT_VERSION:
        raise TravlibError(f"{folder} is not a travlib dataset of format {FORMAT_VERSION} "
                           f"(kind {meta.get('kind')!r}, format {meta.get('format')!r})")
    if spec is not None and meta.get("config_hash") != config_hash(spec):
        raise TravlibError(f"{folder} holds dataset {meta.get('name')!r} made from spec "
                           f"{meta.get('config_hash')}, "
                           f"not the requested {config_hash(spec)}")
    for f in meta["files"]:
        if not (folder / f).exists():
            raise TravlibError(f"{folder} is missing {f}; delete the folder and generate it again")
    samples = pd.read_parquet(folder / SAMPLES)
    if PATCHES not in meta["files"]:
        return Dataset(folder=folder, meta=meta, samples=samples, patches=None)
    patches = np.load(folder / PATCHES, mmap_mode="r")
    m = meta["patch"]["size_px"]
    if patches.shape != (len(samples), m, m) or len(samples) != meta["counts"]["samples"]:
        raise TravlibError(f"{folder}: {PATCHES} has shape {patches.shape} but {SAMPLES} has {len(samples)} "
                           f"rows of {m} x {m} px patches; the folder is corrupt, generate it again")
    return Dataset(folder=folder, meta=meta, samples=samples, patches=patches)


#: What the default profile's datasets are built to reach (``(low, high)``, None: no bound).
DATASET_TARGETS = {"non_traversable_fraction": (0.35, 0.65), "training_stop_sites": (1000, None),
                   "evaluation_stop_sites": (300, None), "excluded_run_fraction": (None, 0.01),
                   "turnable_fraction": (0.3, 0.8)}


def dataset_checks(datasets: dict[str, Dataset]):
    """The :data:`DATASET_TARGETS` of the datasets given (by name, as :func:`dataset_spec` names
    them): one row per check with the measured value, the target and whether it holds."""
    import pandas as pd

    rows = []

    def check(what: str, value, target) -> None:
        lo, hi = target
        holds = value is not None and (lo is None or value >= lo) and (hi is None or value <= hi)
        rows.append({"check": what, "measured": None if value is None else round(float(value), 4),
                     "target": f"{'' if lo is None else lo} .. {'' if hi is None else hi}", "holds": holds})

    for name, ds in datasets.items():
        c = ds.meta["counts"]
        if name in ("training", "evaluation"):
            check(f"{name}: non-traversable fraction", c["negative_fraction"],
                  DATASET_TARGETS["non_traversable_fraction"])
            check(f"{name}: stop sites", c["stop_sites"], DATASET_TARGETS[f"{name}_stop_sites"])
        if name in ("training_turn", "evaluation_turn"):
            check(f"{name}: turnable fraction", c["positive_fraction"], DATASET_TARGETS["turnable_fraction"])
        check(f"{name}: physics failures per run", c["excluded_runs"] / max(c["runs"], 1),
              DATASET_TARGETS["excluded_run_fraction"])
        target = ds.meta["config"].get("target_samples")
        if target:
            check(f"{name}: balanced samples", c["balanced_samples"], (target, None))
    return pd.DataFrame(rows).set_index("check")
