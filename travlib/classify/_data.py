"""Training data for the classifiers: datasets by name, class balance and an honest validation split.

Owns :class:`SplitConfig` (how the training samples are balanced and which are held out),
:func:`make_split` (a :class:`TrainingSplit` of one or more datasets) and
:func:`resolve_dataset` (a dataset folder or a named dataset of the profile).

Class balance (``SplitConfig.balance``)
    ``"view"`` (default, as the paper's balanced datasets): each dataset's class-balanced
    view, :meth:`~travlib.sim.dataset.Dataset.balanced_indices` with the split's seed
    (every minority sample and as many majority samples); ``"weights"``: every sample,
    with per-class weights ``N / (2 N_class)`` in the loss (and in the random forest /
    logistic regression); ``"none"``: every sample, unweighted (the baseline's default:
    "the most frequent class of the training set").

Validation split (``SplitConfig.val_by``)
    Samples of one run are consecutive poses 0.05 s apart, nearly identical patches; a
    random split would put copies of each training pose in the validation set. So whole
    groups are held out: ``"terrain"`` (default: every sample of the held-out terrains)
    or ``"run"``. Groups are drawn in a seeded order until ``val_fraction`` of the
    samples is reached. With fewer than :data:`MIN_TERRAIN_GROUPS` terrains (a single real
    map), ``"terrain"`` falls back to ``"run"``; the card says which was used.

Natural-mix validation (``TrainingSplit.val_natural``)
    Every sample of the held-out groups, unweighted: the class mix the robot meets on those
    terrains (or runs). ``val`` is its balanced (or class-weighted) counterpart, used for early
    stopping and for Table-I-like validation scores; calibration for the natural prior
    (:mod:`travlib.classify._calibration`) is fitted on ``val_natural``. With ``balance="view"``
    ``val`` is a subset of ``val_natural``; otherwise both hold the same samples.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import ModelError

BALANCES = ("view", "weights", "none")
VAL_BY = ("terrain", "run")

#: Fewest terrains for a split by terrain.
MIN_TERRAIN_GROUPS = 4


@dataclass(frozen=True)
class SplitConfig:
    """Class balance and validation split of a training run (module docstring).

    Attributes
    ----------
    balance : {"view", "weights", "none"}
    val_by : {"terrain", "run"}
    val_fraction : float
        Target fraction of the (balanced) samples held out for validation.
    seed : int
        Seed of the balanced view and of the held-out groups.
    """

    balance: str = "view"
    val_by: str = "terrain"
    val_fraction: float = 0.15
    seed: int = 0

    def __post_init__(self) -> None:
        if self.balance not in BALANCES:
            raise ModelError(f"unknown balance {self.balance!r}; choose one of {', '.join(BALANCES)}")
        if self.val_by not in VAL_BY:
            raise ModelError(f"unknown validation split {self.val_by!r}; choose {' or '.join(VAL_BY)}")
        if not 0.0 <= self.val_fraction < 0.9:
            raise ModelError(f"val_fraction must be in [0, 0.9), got {self.val_fraction}")


class PatchSet:
    """Some samples of some datasets: where their patches are, their labels, groups and weights.

    ``patches(sel)`` gathers float32 patches in batches from the datasets' float16 memmaps, in the frame of
    their label (:meth:`~travlib.sim.dataset.Dataset.model_patches`: clockwise turns mirrored).
    """

    def __init__(self, datasets, ds_index: np.ndarray, rows: np.ndarray, weights: np.ndarray | None = None):
        self.datasets = list(datasets)
        self.ds_index = np.asarray(ds_index, dtype=np.int64)
        self.rows = np.asarray(rows, dtype=np.int64)
        self.labels = np.zeros(len(self.rows), dtype=bool)
        for i, ds in enumerate(self.datasets):
            m = self.ds_index == i
            self.labels[m] = ds.labels[self.rows[m]]
        self.weights = np.ones(len(self.rows)) if weights is None else np.asarray(weights, dtype=np.float64)

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def positive_fraction(self) -> float | None:
        return float(self.labels.mean()) if len(self) else None

    def run_keys(self) -> np.ndarray:
        """One string per sample naming its dataset and run (the bootstrap's resampling unit)."""
        out = np.empty(len(self), dtype=object)
        for i, ds in enumerate(self.datasets):
            m = self.ds_index == i
            out[m] = [f"{ds.meta['name']}/{r}" for r in ds.samples["run_id"].to_numpy()[self.rows[m]]]
        return out

    def keys(self) -> np.ndarray:
        """One int64 per sample identifying (dataset, row), for :meth:`locate`."""
        return self.ds_index * (1 << 40) + self.rows

    def locate(self, other: PatchSet) -> np.ndarray:
        """Positions in ``other`` of this set's samples (each must be in ``other``)."""
        ko, k = other.keys(), self.keys()
        order = np.argsort(ko, kind="stable")
        pos = np.searchsorted(ko, k, sorter=order)
        pos = order[np.minimum(pos, len(order) - 1)] if len(order) else pos
        if len(k) and not np.array_equal(ko[pos], k):
            raise ModelError("internal: a sample of this set is missing from the other")
        return pos

    def subset(self, n: int | None, rng=None) -> PatchSet:
        """At most ``n`` samples drawn without replacement (seeded), in their original order; all if
        ``n`` is ``None`` or not smaller than the set."""
        if n is None or len(self) <= n:
            return self
        keep = np.sort(np.random.default_rng(rng).choice(len(self), int(n), replace=False))
        return PatchSet(self.datasets, self.ds_index[keep], self.rows[keep], self.weights[keep])

    def patches(self, sel=None) -> np.ndarray:
        """float32 patches ``(len(sel), m, m)`` of the samples ``sel`` (default: all), in ``sel`` order."""
        sel = np.arange(len(self)) if sel is None else np.asarray(sel)
        m = self.datasets[0].patches.shape[1] if self.datasets else 0
        out = np.empty((len(sel), m, m), dtype=np.float32)
        dsi, rows = self.ds_index[sel], self.rows[sel]
        for i, ds in enumerate(self.datasets):
            where = np.flatnonzero(dsi == i)
            if len(where):
                order = np.argsort(rows[where], kind="stable")  # ascending rows: sequential memmap reads
                out[where[order]] = ds.model_patches(rows[where][order])
        return out


def prior_weights(y: np.ndarray, positive_fraction: float | None) -> np.ndarray:
    """Per-sample weights giving labels ``y`` the positive fraction ``positive_fraction`` (ones when either
    is degenerate)."""
    y = np.asarray(y, dtype=bool)
    have = y.mean() if len(y) else 0.0
    if positive_fraction is None or not (0 < have < 1 and 0 < positive_fraction < 1):
        return np.ones(len(y))
    return np.where(y, positive_fraction / have, (1 - positive_fraction) / (1 - have))


def balancing_weights(labels: np.ndarray) -> np.ndarray:
    """Per-sample weights ``N / (2 N_class)``: both classes weigh the same (ones for a single class)."""
    return prior_weights(labels, 0.5)


class TrainingSplit:
    """Training and validation :class:`PatchSet` of some datasets; :meth:`describe` is for the card.

    ``val`` is the validation set in the training view (balanced, class-weighted or natural, as
    ``config.balance``), ``val_natural`` every sample of the held-out groups (module docstring).
    """

    def __init__(self, datasets, train: PatchSet, val: PatchSet, config: SplitConfig, val_by_used: str,
                 val_groups: list[str], val_natural: PatchSet | None = None):
        self.datasets = list(datasets)
        self.train, self.val = train, val
        self.val_natural = val if val_natural is None else val_natural
        labels = np.concatenate([ds.labels for ds in self.datasets]) if self.datasets else np.zeros(0, bool)
        #: Positive fraction of every sample of the datasets (their natural class mix).
        self.natural_positive_fraction = float(labels.mean()) if len(labels) else None
        self.config = config
        self.val_by_used = val_by_used
        self.val_groups = val_groups
        meta = self.datasets[0].meta
        self.label_kind = meta["label_kind"]
        self.robot = meta["robot"]
        self.patch = meta["patch"]
        #: The robot the data was simulated with, as its spec (a robot file's robot is not registered).
        self.robot_spec = robot_spec_of(meta)

    def data_hash(self) -> str:
        """Hash of the datasets' spec hashes (in order) and the split: the key of a trained model."""
        h = hashlib.sha256()
        for ds in self.datasets:
            h.update(f"{ds.meta['config_hash']}|{ds.meta.get('terrains_sha256')}|{len(ds)};".encode())
        h.update(repr(self.config).encode())
        return h.hexdigest()[:16]

    def describe(self) -> dict:
        return {"datasets": [{"name": ds.meta["name"], "config_hash": ds.meta["config_hash"],
                              "terrains_sha256": ds.meta.get("terrains_sha256"), "samples": len(ds),
                              "positive_fraction": ds.meta["counts"]["positive_fraction"],
                              "label_kind": ds.meta["label_kind"], "spec": ds.meta.get("config")}
                             for ds in self.datasets],
                "data_hash": self.data_hash(), "balance": self.config.balance,
                "val_by": self.val_by_used, "val_fraction": self.config.val_fraction,
                "val_groups": self.val_groups, "split_seed": self.config.seed,
                "n_train": len(self.train), "n_val": len(self.val),
                "train_positive_fraction": self.train.positive_fraction,
                "val_positive_fraction": self.val.positive_fraction,
                "natural_positive_fraction": self.natural_positive_fraction,
                "n_val_natural": len(self.val_natural),
                "val_natural_positive_fraction": self.val_natural.positive_fraction}

    @cached_property
    def val_in_natural(self) -> np.ndarray:
        """Positions in ``val_natural`` of ``val``'s samples (:meth:`PatchSet.locate`)."""
        return self.val.locate(self.val_natural)

    def val_balanced_weights(self) -> np.ndarray:
        """Weights of ``val`` that make its classes weigh the same (its own weights unless the training
        view is the natural mix)."""
        return self.val.weights if self.config.balance != "none" else balancing_weights(self.val.labels)


def check_same_kind(datasets) -> None:
    """Refuse to mix datasets of different label kinds, robots or patch geometries."""
    if not datasets:
        raise ModelError("no training dataset given")
    ref = datasets[0].meta
    for ds in datasets[1:]:
        for key in ("label_kind", "robot"):
            if ds.meta.get(key) != ref.get(key):
                raise ModelError(f"datasets {ref['name']!r} and {ds.meta['name']!r} differ in {key} "
                                 f"({ref.get(key)!r} vs {ds.meta.get(key)!r}); train on one kind")
        a, b = ref["patch"], ds.meta["patch"]
        if (a["size_px"], round(a["side_m"], 9)) != (b["size_px"], round(b["side_m"], 9)):
            raise ModelError(f"datasets {ref['name']!r} and {ds.meta['name']!r} have different patches")


def make_split(datasets, config: SplitConfig = SplitConfig()) -> TrainingSplit:
    """Balance each dataset (``config.balance``) and hold out whole terrains or runs for validation."""
    datasets = list(datasets)
    check_same_kind(datasets)
    rng = np.random.default_rng(config.seed)
    ds_index, rows, keys_t, keys_r = [], [], [], []
    for i, ds in enumerate(datasets):
        idx = ds.indices(balanced=config.balance == "view", seed=config.seed)
        ds_index.append(np.full(len(idx), i))
        rows.append(idx)
        name = ds.meta["name"]
        keys_t.append(np.array([f"{name}/{t}" for t in ds.samples["terrain"].to_numpy()[idx]], dtype=object))
        keys_r.append(np.array([f"{name}/{r}" for r in ds.samples["run_id"].to_numpy()[idx]], dtype=object))
    ds_index, rows = np.concatenate(ds_index), np.concatenate(rows)
    if len(rows) == 0:
        raise ModelError("no training samples (a dataset with a single class has an empty balanced view; "
                         "train with balance='weights' or 'none')")
    val_by = config.val_by
    keys_t = np.concatenate(keys_t)
    if val_by == "terrain" and len(np.unique(keys_t)) < MIN_TERRAIN_GROUPS:
        val_by = "run"
    keys = keys_t if val_by == "terrain" else np.concatenate(keys_r)
    groups, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    order = rng.permutation(len(groups))
    target = config.val_fraction * len(rows)
    taken, held = 0, []
    for g in order:
        if taken >= target or len(held) >= len(groups) - 1:
            break
        held.append(g)
        taken += counts[g]
    is_val = np.isin(inverse, held)
    parts = []
    for mask in (~is_val, is_val):
        s = PatchSet(datasets, ds_index[mask], rows[mask])
        if config.balance == "weights" and len(s):
            s.weights = balancing_weights(s.labels)
        parts.append(s)
    held_names = sorted(str(groups[g]) for g in held)
    if config.balance == "view":
        natural = _natural_samples(datasets, held_names, val_by)
    else:  # the same samples as the validation set, with unit weights
        natural = PatchSet(datasets, parts[1].ds_index, parts[1].rows)
    return TrainingSplit(datasets, parts[0], parts[1], config, val_by, held_names, natural)


def _natural_samples(datasets, held: list[str], val_by: str) -> PatchSet:
    """Every sample (natural view) of the held-out groups ``held`` (``"<dataset>/<terrain or run>"``)."""
    column = "terrain" if val_by == "terrain" else "run_id"
    ds_index, rows = [], []
    for i, ds in enumerate(datasets):
        prefix = f"{ds.meta['name']}/"
        names = {h[len(prefix):] for h in held if h.startswith(prefix)}
        col = ds.samples[column].to_numpy()
        values = np.unique(col)
        chosen = [v for v in values if str(v) in names]
        r = np.flatnonzero(np.isin(col, chosen)) if chosen else np.zeros(0, dtype=np.int64)
        ds_index.append(np.full(len(r), i))
        rows.append(r)
    return PatchSet(datasets, np.concatenate(ds_index), np.concatenate(rows))


def robot_spec_of(meta: dict):
    """The :class:`~travlib.robot_spec.RobotSpec` a dataset was simulated with: the one its config
    records (``meta["config"]["run"]["robot"]``, the values of a robot file included), else the
    registered robot of its ``robot`` name."""
    from ..robot_spec import recorded_robot
    from ..sim.robots import get_robot

    return recorded_robot(meta.get("config")) or get_robot(meta.get("robot"))


def resolve_dataset(name_or_path, progress: bool = False, profile=None, robot=None):
    """A :class:`~travlib.sim.dataset.Dataset` from a folder written by ``travlib simulate``, or a named
    dataset of the profile (``training``, ``evaluation``, ``quarry``, ..., ``*_turn``) of ``robot`` (a
    name, robot file or spec; default: the default robot), made if missing."""
    from ..errors import TravlibError
    from ..sim.dataset import DATASET_KINDS, cached_dataset, dataset_spec, load_dataset

    if not isinstance(name_or_path, (str, Path)):
        return name_or_path  # already a Dataset
    path = Path(name_or_path).expanduser()
    if path.is_dir():
        return load_dataset(path)
    if str(name_or_path) in DATASET_KINDS:
        extra = {} if robot is None else {"robot": robot}
        return cached_dataset(dataset_spec(str(name_or_path), profile, **extra), progress=progress)
    raise TravlibError(f"no such dataset folder or named dataset: {str(name_or_path)!r} "
                       f"(named: {', '.join(DATASET_KINDS)})")
