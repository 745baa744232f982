"""What a dataset is made of: :class:`DatasetSpec`, the named datasets, their terrains and cache key.

Owns the spec (validated, frozen), :func:`dataset_spec` (the named datasets at a profile's
scale), :func:`spec_terrains` (the terrains runs index), :func:`terrains_digest` (which shows a
changed map or generator) and :func:`cache_key` (the spec plus the bytes of its file sources).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ...errors import TravlibError, require_positive
from ...heightmap import Heightmap
from ...patches import PatchConfig
from ...robot_spec import DEFAULT_ROBOT
from ..labels import LabelConfig
from ..robots import RobotSpec, get_robot
from ..run_config import MODES as RUN_MODES
from ..run_config import RunConfig

#: Version of the folder layout and of the labelling rules: :func:`load_dataset` refuses another
#: one and the cache key (:func:`~travlib.sim.dataset.cache_key`) holds it, so raise it with any change
#: to the files or to how runs are labelled. 3: flips and falls labelled, stop sites, balanced targets.
#: 4: planned starts (replays), imported recorded runs, ``source_run`` in runs.parquet.
FORMAT_VERSION = 4

#: Terrain set names (procedural) and real-map groups a spec's ``source`` may name.
TERRAIN_SETS = ("training", "evaluation")
MAP_GROUPS = {"gravelpit": ("gravelpit1", "gravelpit5")}

#: Samples of the paper's real evaluation datasets (Table I); ``dataset_spec`` scales them so
#: that the largest equals the profile's ``real_samples``.
PAPER_REAL_SAMPLES = {"quarry": 100_000, "sullens": 100_000, "gravelpit": 60_000, "eth_asl": 30_000,
                      "slope": 40_000, "bars": 20_000}

#: The named datasets of :func:`dataset_spec` and their fixed seeds.
DATASET_SEEDS = {"training": 1, "evaluation": 2, "quarry": 3, "sullens": 4, "gravelpit": 5, "eth_asl": 6,
                 "slope": 7, "bars": 8}
DATASET_KINDS = tuple(DATASET_SEEDS) + tuple(f"{k}_turn" for k in DATASET_SEEDS)

#: Modes of a dataset: straight runs (traversability) or turns in place (turnability).
MODES = ("straight", "turn")


@dataclass(frozen=True)
class StartSpec:
    """A planned run of a :class:`DatasetSpec` (``starts``): where and how it starts and how long it lasts.

    Attributes
    ----------
    terrain_index : int
        Index of the terrain among the spec's terrains.
    x_m, y_m, yaw_rad : float
        Start pose (frame of :mod:`travlib.heightmap`).
    mode : str
        ``straight``, ``turn_ccw`` or ``turn_cw``.
    duration_s : float
        Length of a straight run [s] (a turn run lasts its turn window).
    source_run : str
        The recorded run it replays (empty if none).
    """

    terrain_index: int
    x_m: float
    y_m: float
    yaw_rad: float
    mode: str = "straight"
    duration_s: float = 20.0
    source_run: str = ""

    def __post_init__(self) -> None:
        if self.mode not in RUN_MODES or self.mode == "follow":
            raise TravlibError(f"a planned start's mode is straight, turn_ccw or turn_cw, not {self.mode!r}")
        require_positive(self.duration_s, "StartSpec.duration_s", unit="s")


@dataclass(frozen=True)
class DatasetSpec:
    """Everything that determines a dataset.

    Attributes
    ----------
    name : str
        A label (in file metadata and plots).
    source : str or tuple of str
        ``"training"`` or ``"evaluation"`` (a procedural terrain set), a registered real
        map name (``quarry``, ``sullens``, ``eth_asl``, ``slope``, ``bars``, ``gravelpit1``,
        ...), the group ``"gravelpit"`` (= gravelpit1 + gravelpit5), a heightmap file
        (GeoTIFF, or PNG/.npy with ``resolution_m``/``height_range_m``), or a tuple of them.
    n_runs : int, optional
        Number of runs; exactly one of ``n_runs`` and ``target_samples`` is given.
    target_samples : int, optional
        Keep simulating (in run order) until the class-balanced view
        (:meth:`~travlib.sim.dataset.Dataset.balanced_indices`: twice the minority class) has
        this many samples; the natural view has more.
    seed : int
        Seed of the runs: run ``i`` uses ``numpy.random.default_rng([seed, i])``.
    mode : {"straight", "turn"}
        Straight runs labelled by traversability, or turns in place (direction drawn per
        run) labelled by turnability.
    robot : str or RobotSpec
        A registered robot name (:data:`travlib.sim.robots.ROBOTS`), a robot file or a
        :class:`~travlib.sim.robots.RobotSpec`; it overrides ``run.robot``, which holds the
        resolved spec (so the spec's hash covers the robot's values), and ``robot`` keeps
        the name.
    run, labels, patch : RunConfig, LabelConfig, PatchConfig, optional
        Simulation, labelling and patch settings; ``None`` (default): the robot's
        (:meth:`LabelConfig.for_robot`, :meth:`PatchConfig.for_robot`, scaled to its size by
        :data:`travlib.robot_spec.SCALE_RULES`). Given ones made for another robot (``run.robot``)
        are moved to this one: their values that were that robot's own become this robot's
        (:meth:`RunConfig.with_robot`, :meth:`LabelConfig.with_robot`).
    n_terrains : int, optional
        Use only the first ``n_terrains`` terrains of a terrain set (profiles' scale).
    terrain_seed : int, optional
        ``seed`` argument of :func:`travlib.terrain.terrain_set` (``None``: the book's set).
    resolution_m, height_range_m : float, optional
        Scale of PNG / .npy sources [m/px, m].
    max_runs : int, optional
        With ``target_samples``: give up after this many runs (default ``target / 10 + 100``: a
        run gives 300 to 400 samples, a few of them in a map's minority class).
    starts : tuple of StartSpec, optional
        Planned runs instead of drawn ones: run ``i`` starts as ``starts[i]`` says (terrain,
        pose, mode, duration), e.g. a replay of recorded runs (:mod:`travlib.recorded`);
        ``n_runs`` is its length.
    recorded : str, optional
        The digest of the recorded runs a dataset was imported from (:func:`travlib.recorded.import_runs`):
        such a dataset is made from logs, not simulated.
    height_scale : float
        Factor on the heights of the source terrains (a fitted height, ``import-runs --fit-height``).
    """

    name: str
    source: str | tuple[str, ...]
    n_runs: int | None = None
    target_samples: int | None = None
    seed: int = 0
    mode: str = "straight"
    robot: str | RobotSpec = DEFAULT_ROBOT
    run: RunConfig | None = None
    labels: LabelConfig | None = None
    patch: PatchConfig | None = None
    n_terrains: int | None = None
    terrain_seed: int | None = None
    resolution_m: float | None = None
    height_range_m: float | None = None
    max_runs: int | None = None
    starts: tuple | None = None
    recorded: str | None = None
    height_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.starts is not None:
            starts = tuple(s if isinstance(s, StartSpec) else StartSpec(*s) for s in self.starts)
            object.__setattr__(self, "starts", starts)
            if self.n_runs is None and self.target_samples is None:
                object.__setattr__(self, "n_runs", len(starts))
            if self.n_runs != len(starts) or self.target_samples is not None:
                raise TravlibError(f"a spec with {len(starts)} planned starts has n_runs = {len(starts)}")
        if (self.n_runs is None) == (self.target_samples is None):
            raise TravlibError("give exactly one of n_runs and target_samples")
        for f in ("n_runs", "target_samples", "max_runs", "n_terrains"):
            v = getattr(self, f)
            if v is not None:
                require_positive(v, f"DatasetSpec.{f}", integer=True)
        if self.mode not in MODES:
            raise TravlibError(f"unknown dataset mode {self.mode!r}; choose {' or '.join(MODES)}")
        if isinstance(self.source, list):
            object.__setattr__(self, "source", tuple(self.source))
        robot = get_robot(self.robot)
        object.__setattr__(self, "robot", robot.name)
        run = RunConfig(robot=robot) if self.run is None else self.run
        old = run.robot_spec
        labels = LabelConfig.for_robot(robot) if self.labels is None else self.labels
        patch = PatchConfig.for_robot(robot) if self.patch is None else self.patch
        if run.robot is not robot:
            run = run.with_robot(robot)
            if self.labels is not None:
                labels = labels.with_robot(old, robot)
            if self.patch is not None and patch == PatchConfig.for_robot(old):
                patch = PatchConfig.for_robot(robot)
        if self.mode == "turn" and self.starts is None and self.recorded is None and run.turn_exit is None:
            run = replace(run, turn_exit=True)   # drawn turns end once turned (replays keep the window)
        object.__setattr__(self, "run", run)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "patch", patch)
        require_positive(self.height_scale, "DatasetSpec.height_scale")

    @property
    def robot_spec(self) -> RobotSpec:
        """The robot's :class:`~travlib.sim.robots.RobotSpec` (``run.robot``)."""
        return self.run.robot_spec

    @property
    def sources(self) -> tuple[str, ...]:
        """The source names with groups expanded (``gravelpit`` -> gravelpit1, gravelpit5)."""
        items = (self.source,) if isinstance(self.source, str) else tuple(self.source)
        out: list[str] = []
        for s in items:
            out.extend(MAP_GROUPS.get(str(s), (str(s),)))
        return tuple(out)

    @property
    def label_kind(self) -> str:
        """``"traversable"`` for straight datasets, ``"turnable"`` for turn datasets."""
        return "traversable" if self.mode == "straight" else "turnable"

    @property
    def run_limit(self) -> int:
        """The largest number of runs this spec may simulate."""
        if self.n_runs is not None:
            return int(self.n_runs)
        return int(self.max_runs or (10 * self.target_samples // 100 + 100))


def dataset_spec(kind: str, profile=None, **changes) -> DatasetSpec:
    """The named dataset ``kind`` at the scale of ``profile`` (default: the current one).

    Parameters
    ----------
    kind : str
        ``training``, ``evaluation``, a real dataset (``quarry``, ``sullens``, ``gravelpit``,
        ``eth_asl``, ``slope``, ``bars``), or one of these with ``_turn`` (turn in place,
        ``profile.turn_runs`` runs for ``training_turn``, ``profile.turn_eval_runs`` for the others).
    profile : travlib.profiles.Profile, optional
        Sizes: ``training_samples`` / ``training_terrains``, ``evaluation_samples`` /
        ``evaluation_terrains``, ``real_samples`` (the largest real dataset; the others in
        the paper's proportions, Table I), ``turn_runs``.
    **changes
        Fields of :class:`DatasetSpec` to override.
    """
    from ...profiles import current_profile

    p = profile or current_profile()
    base = kind[:-5] if kind.endswith("_turn") else kind
    if base not in DATASET_SEEDS:
        raise TravlibError(f"unknown dataset {kind!r}; choose one of {', '.join(DATASET_KINDS)}")
    seed = DATASET_SEEDS[base] + (100 if kind.endswith("_turn") else 0)
    kw: dict = dict(name=kind, source=base, seed=seed)
    if base == "training":
        kw.update(n_terrains=p.training_terrains, target_samples=p.training_samples)
    elif base == "evaluation":
        kw.update(n_terrains=p.evaluation_terrains, target_samples=p.evaluation_samples)
    else:
        kw.update(target_samples=max(1, round(p.real_samples * PAPER_REAL_SAMPLES[base] / 100_000)))
    if kind.endswith("_turn"):
        kw.update(mode="turn", n_runs=p.turn_runs if base == "training" else p.turn_eval_runs,
                  target_samples=None)
    kw.update(changes)
    if "n_runs" in changes and "target_samples" not in changes:
        kw["target_samples"] = None
    if "target_samples" in changes and "n_runs" not in changes:
        kw["n_runs"] = None
    return DatasetSpec(**kw)


def spec_terrains(spec: DatasetSpec) -> list[Heightmap]:
    """The terrains of a spec's source, in the order runs index them.

    Memoised per spec (and, for file sources, per file size and modification time): the
    cache key and the generation both need them.
    """
    stamps = tuple((src, Path(src).stat().st_size, Path(src).stat().st_mtime_ns) for src in spec.sources
                   if src not in TERRAIN_SETS and Path(src).is_file())
    return list(_spec_terrains(spec, stamps))


@functools.lru_cache(maxsize=8)
def _spec_terrains(spec: DatasetSpec, file_stamps: tuple) -> tuple[Heightmap, ...]:
    terrains: list[Heightmap] = []
    for src in spec.sources:
        if src in TERRAIN_SETS:
            from ...terrain import generate_terrain, terrain_set

            configs = terrain_set(src, seed=spec.terrain_seed)
            terrains.extend(generate_terrain(c) for c in configs[:spec.n_terrains])
        else:
            from ...sources import read_heightmap

            terrains.append(read_heightmap(src, resolution_m=spec.resolution_m,
                                           height_range_m=spec.height_range_m))
    if spec.height_scale != 1.0:
        terrains = [hm.with_heights(hm.heights_m * np.float32(spec.height_scale),
                                    meta={**hm.meta, "height_scale": spec.height_scale}) for hm in terrains]
    names = [hm.name for hm in terrains]
    if len(set(names)) != len(names):
        raise TravlibError(f"terrains of dataset {spec.name!r} must have distinct names, got {names}")
    return tuple(terrains)


def terrains_digest(terrains: list[Heightmap]) -> str:
    """sha256 of the terrains' names, resolutions and heights: a changed map file or generator shows."""
    import hashlib

    h = hashlib.sha256()
    for hm in terrains:
        h.update(f"{hm.name}|{hm.resolution_m!r}|{hm.shape}|".encode())
        h.update(np.ascontiguousarray(hm.heights_m).tobytes())
    return h.hexdigest()[:16]


def cache_key(spec: DatasetSpec) -> dict:
    """What the cache entry of ``spec`` is keyed by: the spec, the digest of its terrains and the
    dataset format.

    The spec names its sources but not their contents: a changed terrain generator, an edited
    map file or heightmap file changes the digest (:func:`terrains_digest`), so the cache gives a
    new entry, never a stale dataset. The format (:data:`~travlib.sim.dataset.FORMAT_VERSION`)
    is raised whenever the files or the labelling rules change.
    """
    return {"spec": spec, "terrains_sha256": terrains_digest(spec_terrains(spec)), "format": FORMAT_VERSION}
