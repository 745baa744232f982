"""What travels between the stages of a dataset's generation: typed records instead of dicts.

:class:`RunPlan`
    Run ``run_id``'s terrain, start pose and mode (:func:`~travlib.sim.dataset.run_plan`).
:class:`RunRecord`
    A run that was simulated (or recorded, :mod:`travlib.recorded`): its plan, how it ended and
    its poses. Its :meth:`~RunRecord.summary` is what a chunk file stores beside the poses.
:class:`RunLabels`
    The labels of one run's poses (:func:`~travlib.sim.dataset.label_run`).

The records read like the dicts they replace (``plan["x0_m"]``, ``record.get("source_run")``),
so code written against those keeps working; travlib itself uses the attributes.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import pandas as pd

__all__ = ["RunLabels", "RunPlan", "RunRecord"]


class _ReadsLikeADict:
    """``record[key]`` and ``record.get(key, default)`` for the fields that are set (not None)."""

    def __getitem__(self, key: str):
        value = getattr(self, key, None) if key in self._names() else None
        if value is None:
            raise KeyError(key)
        return value

    def get(self, key: str, default=None):
        try:
            return self[key]
        except KeyError:
            return default

    def __contains__(self, key: str) -> bool:
        return self.get(key) is not None

    @classmethod
    def _names(cls) -> frozenset[str]:
        return frozenset(f.name for f in fields(cls))


@dataclass(frozen=True)
class RunPlan(_ReadsLikeADict):
    """Where and how run ``run_id`` starts (frame of :mod:`travlib.heightmap`).

    ``duration_s`` and ``source_run`` are set for a planned start
    (:class:`~travlib.sim.dataset.StartSpec`), None for a drawn one.
    """

    run_id: int
    terrain_index: int
    terrain: str
    mode: str
    x0_m: float
    y0_m: float
    yaw0_rad: float
    duration_s: float | None = None
    source_run: str | None = None


@dataclass(frozen=True, eq=False, kw_only=True)
class RunRecord(RunPlan):
    """A finished run: its plan (the fields of :class:`RunPlan`), its end, its times and its poses.

    Attributes
    ----------
    end_reason : str
        :data:`travlib.sim.END_REASONS` (a recorded run: ``"timeout"`` or ``"flipped"``).
    excluded : bool
        A physics failure: kept, never labelled.
    sim_time_s, wall_time_s : float
        Simulated (or recorded) and wall-clock time of the run [s].
    poses : pandas.DataFrame
        The pose samples (:data:`travlib.sim.POSE_COLUMNS`, or fewer for a recorded run).
    turn_window_s, label_every_s : float or None
        A recorded turn run's own turn window, and the spacing of its labelled poses
        (:func:`travlib.sim.labels.turnability_labels`); None for simulated runs.
    """

    end_reason: str
    excluded: bool
    sim_time_s: float
    wall_time_s: float
    poses: pd.DataFrame
    turn_window_s: float | None = None
    label_every_s: float | None = None

    @classmethod
    def of(cls, value) -> RunRecord:
        """A record from itself or from a dict of its fields (the keys of the former dicts)."""
        if isinstance(value, RunRecord):
            return value
        names = cls._names()
        unknown = sorted(set(value) - names)
        if unknown:
            from ...errors import TravlibError

            raise TravlibError(f"a run's result has unknown field(s) {', '.join(unknown)}")
        return cls(**value)

    @classmethod
    def from_plan(cls, plan: RunPlan, poses: pd.DataFrame, **outcome) -> RunRecord:
        """The record of a simulated run of ``plan``; ``outcome`` gives the fields beyond the plan's."""
        return cls(**{f.name: getattr(plan, f.name) for f in fields(RunPlan)}, poses=poses, **outcome)

    def summary(self) -> dict:
        """Every field but the poses, unset ones left out: what a chunk file stores (JSON)."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name != "poses" and getattr(self, f.name) is not None}

    @classmethod
    def from_summary(cls, summary: dict, poses: pd.DataFrame) -> RunRecord:
        """Inverse of :meth:`summary`, with the poses read beside it."""
        return cls.of({**summary, "poses": poses})


@dataclass(frozen=True, eq=False)
class RunLabels(_ReadsLikeADict):
    """The labels of one run's poses (one entry per pose, in time order).

    Attributes
    ----------
    keep : numpy.ndarray of bool
        The pose is a sample: labelled and its patch is inside known terrain.
    value : numpy.ndarray of float
        The labelled quantity (progress [m] or turned angle [rad]; NaN where unlabelled).
    label : numpy.ndarray of bool
        Traversable (turnable); False where unlabelled.
    labelled, valid : numpy.ndarray of bool
        The pose has a label; its patch is valid.
    site : numpy.ndarray of int
        Run-local stop site of each kept negative sample, -1 elsewhere.
    """

    keep: np.ndarray
    value: np.ndarray
    label: np.ndarray
    labelled: np.ndarray
    valid: np.ndarray
    site: np.ndarray

    @classmethod
    def none(cls, n: int) -> RunLabels:
        """No label for any of ``n`` poses (an excluded or empty run)."""
        no = np.zeros(n, dtype=bool)
        return cls(keep=no, value=np.full(n, np.nan), label=no, labelled=no, valid=no,
                   site=np.full(n, -1, dtype=np.int64))

    @property
    def positives(self) -> int:
        """Kept traversable (turnable) samples."""
        return int((self.keep & self.label).sum())

    @property
    def negatives(self) -> int:
        """Kept non-traversable samples."""
        return int((self.keep & ~self.label).sum())

    @property
    def stop_sites(self) -> int:
        """Stop sites of the run."""
        return int(self.site.max() + 1) if len(self.site) else 0
