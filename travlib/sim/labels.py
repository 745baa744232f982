"""Labels from simulated runs: traversability and turnability (paper, Sec. III-A-2 and V-D).

Traversability (straight runs)
    The pose at time ``t`` is *traversable* iff the displacement from ``t`` to
    ``t + T``, projected on the robot's heading at ``t``, exceeds ``d``::

        progress(t) = (p(t + T) - p(t)) . (cos yaw(t), sin yaw(t)) > d

    with ``T = horizon_s`` and ``d = threshold_m`` from the robot
    (:data:`travlib.robot_spec.SCALE_RULES`: ``T`` the time to drive 0.3 of its length,
    ``d`` 0.8 of what it covers in ``T``; for the P3-AT the paper's 1 s and 0.12 m: at 0.15 m/s
    a free robot covers 0.15 m in 1 s). Moving backwards or
    sideways is not progress. The last ``T`` of a run has no pose at ``t + T``:
    those poses get no label and are dropped. ``progress`` is
    :func:`forward_progress_m`, the simulator's own measure.

    A run that ends in a flip or a fall (``failed``, see
    :data:`travlib.sim.run.FAILURE_REASONS`) did not get through: its poses within
    ``T`` of the event are *non-traversable* (moving forward while falling is not
    progress), with ``progress`` measured up to the event.

Stop sites
    A non-traversable sample belongs to a *stop site*, one place where the robot was
    stopped: :func:`stop_sites` groups, in time order, the non-traversable samples of
    a run that lie within ``stop_site_radius_m`` of the first sample of the current
    site, so that the many copies of one stopped pose (20 per second) count once.

Turnability (turn-in-place runs)
    A turn run starts at rest at its start pose and commands a rotation in one
    direction (``turn_ccw`` or ``turn_cw``). Its *start pose* (``t = 0``, the first
    pose) is *turnable* iff the robot turns by at least ``RunConfig.turn_angle_rad``
    (45 degrees, the paper's rule) in the commanded direction within
    :func:`travlib.sim.run.turn_window_s` (4 x the no-slip turning time: 4.1 s for
    the P3-AT at 0.15 m/s), measured by :func:`turned_angle_rad`
    (the rule of :func:`is_turnable`); a turn that ends in a flip or a
    fall before reaching the angle is not turnable. One sample per run: the later
    poses of a turn run are mid-turn, not at rest, and have no label.

Both functions return one value per pose: the measured quantity (NaN where
unlabelled) and a boolean label (False where unlabelled).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import TravlibError, require_positive
from ..robot_spec import DEFAULT_ROBOT, ROBOTS, RobotSpec
from .run_config import RunConfig, RunResult, turn_window_s

__all__ = ["LabelConfig", "forward_progress_m", "is_turnable", "start_label", "stop_sites",
           "traversability_labels", "turnability_labels", "turned_angle_rad"]


@dataclass(frozen=True)
class LabelConfig:
    """How straight-run poses are labelled (the turn rule lives in :class:`RunConfig`).

    Attributes
    ----------
    horizon_s : float
        ``T``: the look-ahead of the traversability label [s].
    threshold_m : float
        ``d``: progress along the heading needed within ``T`` [m].
    stop_site_radius_m : float
        Non-traversable samples of a run this close to the first sample of a stop site
        belong to it [m] (half the robot's length).

    A value left ``None`` is the default robot's (:meth:`for_robot` gives another robot's).
    """

    horizon_s: float | None = None  # [s]
    threshold_m: float | None = None  # [m]
    stop_site_radius_m: float | None = None  # [m]

    @classmethod
    def for_robot(cls, robot: RobotSpec, **given) -> LabelConfig:
        """The label of ``robot`` (its :attr:`~travlib.robot_spec.RobotSpec.scaled` ``horizon_s``,
        ``threshold_m`` and ``stop_site_radius_m``), with the ``given`` values instead where set."""
        s = robot.scaled
        values = dict(horizon_s=s.horizon_s, threshold_m=s.threshold_m,
                      stop_site_radius_m=s.stop_site_radius_m)
        values.update({k: v for k, v in given.items() if v is not None})
        return cls(**values)

    def with_robot(self, old: RobotSpec, new: RobotSpec) -> LabelConfig:
        """This label moved from robot ``old`` to ``new``: a value that is ``old``'s own becomes
        ``new``'s, others are kept (as :meth:`travlib.sim.run_config.RunConfig.with_robot`)."""
        mine = LabelConfig.for_robot(old)
        return LabelConfig.for_robot(new, **{k: getattr(self, k) for k in ("horizon_s", "threshold_m",
                                                                            "stop_site_radius_m")
                                             if getattr(self, k) != getattr(mine, k)})

    def __post_init__(self) -> None:
        if None in (self.horizon_s, self.threshold_m, self.stop_site_radius_m):
            s = ROBOTS[DEFAULT_ROBOT].scaled
            for name, value in (("horizon_s", s.horizon_s), ("threshold_m", s.threshold_m),
                                ("stop_site_radius_m", s.stop_site_radius_m)):
                if getattr(self, name) is None:
                    object.__setattr__(self, name, value)
        require_positive(self.horizon_s, "LabelConfig.horizon_s")
        if not np.isfinite(self.threshold_m):
            raise TravlibError(f"LabelConfig.threshold_m must be finite, got {self.threshold_m}")


def _check_times(poses) -> None:
    try:
        t = np.asarray(poses["t_s"], dtype=np.float64)
    except KeyError:
        raise TravlibError("poses table has no column 't_s'") from None
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        raise TravlibError("poses must have strictly increasing times t_s")


def traversability_labels(poses, config: LabelConfig = LabelConfig(),
                          failed: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Traversability of every pose of one straight run.

    Parameters
    ----------
    poses : pandas.DataFrame
        One run at a regular rate: columns ``t_s, x_m, y_m, yaw_rad``.
    config : LabelConfig
        ``horizon_s`` (T) and ``threshold_m`` (d).
    failed : bool
        The run ended in a flip or a fall: the poses of its last ``T`` are non-traversable.

    Returns
    -------
    progress_m : numpy.ndarray
        Displacement from ``t`` to ``t + T`` along the heading at ``t`` [m]; for the last
        ``T``, NaN (no pose at ``t + T``) or, for a failed run, the displacement to the last
        pose.
    label : numpy.ndarray
        ``progress_m > threshold_m`` (bool), False where unlabelled and for the last ``T`` of
        a failed run.

    Examples
    --------
    >>> import pandas as pd
    >>> t = np.arange(60) / 20.0
    >>> run = pd.DataFrame({"t_s": t, "x_m": 0.15 * t, "y_m": 0 * t, "yaw_rad": 0 * t})
    >>> progress, label = traversability_labels(run)
    >>> round(float(progress[0]), 3), bool(label[0]), int(np.isnan(progress).sum())
    (0.15, True, 20)
    """
    _check_times(poses)
    if len(poses) == 0:
        return np.zeros(0), np.zeros(0, dtype=bool)
    progress = forward_progress_m(poses, config.horizon_s)
    with np.errstate(invalid="ignore"):
        label = (progress > config.threshold_m) & ~np.isnan(progress)
    if failed:
        tail = np.isnan(progress)
        x, y, yaw = (np.asarray(poses[c], dtype=np.float64) for c in ("x_m", "y_m", "yaw_rad"))
        progress[tail] = (x[-1] - x[tail]) * np.cos(yaw[tail]) + (y[-1] - y[tail]) * np.sin(yaw[tail])
    return progress, label


def start_label(result: RunResult, config: LabelConfig | None = None) -> tuple[float, bool]:
    """``(progress_m, traversable)`` of a straight run's first pose, the robot at rest: the
    :func:`traversability_labels` of its start (a flip or a fall,
    :data:`travlib.sim.run_config.FAILURE_REASONS`, counts as failed); ``(nan, False)`` for an excluded
    run or one without poses. ``config``: default the run's robot's (:meth:`LabelConfig.for_robot`)."""
    from .run_config import FAILURE_REASONS

    if result.excluded or len(result.poses) == 0:
        return float("nan"), False
    config = config or LabelConfig.for_robot(result.config.robot_spec)
    progress, label = traversability_labels(result.poses, config, failed=result.end_reason in FAILURE_REASONS)
    return float(progress[0]), bool(label[0])


def stop_sites(x_m, y_m, negative, radius_m: float = LabelConfig().stop_site_radius_m) -> np.ndarray:
    """Stop-site index of each sample of one run (module docstring); -1 for positive samples.

    Parameters
    ----------
    x_m, y_m : array_like
        Positions of the run's samples, in time order [m].
    negative : array_like of bool
        Which samples are non-traversable (or not turnable).
    radius_m : float
        A negative sample within this distance of the current site's first sample joins it.

    Returns
    -------
    numpy.ndarray
        int64 site indices ``0, 1, ...`` in order of appearance, -1 where ``negative`` is False.

    Examples
    --------
    >>> stop_sites([0.0, 0.01, 0.5, 1.0, 1.02], [0, 0, 0, 0, 0], [True, True, False, True, True]).tolist()
    [0, 0, -1, 1, 1]
    """
    x, y = np.asarray(x_m, dtype=np.float64), np.asarray(y_m, dtype=np.float64)
    neg = np.asarray(negative, dtype=bool)
    out = np.full(len(neg), -1, dtype=np.int64)
    site, anchor = -1, (np.inf, np.inf)
    for i in np.flatnonzero(neg):
        if (x[i] - anchor[0]) ** 2 + (y[i] - anchor[1]) ** 2 > radius_m ** 2:
            site, anchor = site + 1, (x[i], y[i])
        out[i] = site
    return out


def turnability_labels(poses, mode: str, config: RunConfig | None = None,
                       failed: bool = False, window_s: float | None = None,
                       every_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Turnability of the start pose of one turn-in-place run (and of later poses, with ``every_s``).

    Parameters
    ----------
    poses : pandas.DataFrame
        The run's poses (``t_s, yaw_rad``), first pose = start pose at rest.
    mode : {"turn_ccw", "turn_cw"}
        The commanded direction.
    config : RunConfig, optional
        ``turn_angle_rad`` and the window (:func:`travlib.sim.run.turn_window_s`); default
        ``RunConfig()``.
    failed : bool
        The run ended in a flip or a fall: unless it had already turned far enough, its start
        pose is not turnable.
    window_s : float, optional
        The turn window [s] (default: :func:`travlib.sim.run.turn_window_s` of ``config``); a
        recorded run commanded at another rate has its own (:mod:`travlib.recorded`).
    every_s : float, optional
        Also label the poses ``every_s`` seconds apart after the first (each by the same rule,
        from that pose on): a recorded run that kept turning gives one label per window.

    Returns
    -------
    turned_rad : numpy.ndarray
        For each labelled pose, the rotation in the commanded direction reached at the end of
        the window [rad] (negative: turned the other way); NaN for the other poses and for a
        pose whose window the run did not reach the end of.
    label : numpy.ndarray
        ``turned_rad >= turn_angle_rad`` (bool), False where unlabelled.
    """
    if mode not in ("turn_ccw", "turn_cw"):
        raise TravlibError(f"turnability needs a turn run (turn_ccw or turn_cw), got mode {mode!r}")
    _check_times(poses)
    config = config or RunConfig()
    n = len(poses)
    turned = np.full(n, np.nan)
    label = np.zeros(n, dtype=bool)
    if n == 0:
        return turned, label
    window = turn_window_s(config) if window_s is None else float(window_s)
    t = np.asarray(poses["t_s"], dtype=np.float64)
    sign = 1.0 if mode == "turn_ccw" else -1.0
    starts = [0]
    if every_s is not None and every_s > 0:
        starts = list(np.unique(np.searchsorted(t, np.arange(t[0], t[-1], every_s) - 1e-9)))
    yaw = np.unwrap(np.asarray(poses["yaw_rad"], dtype=np.float64))
    for i in starts:
        last = int(np.searchsorted(t, t[i] + window + 1e-9, side="right")) - 1
        angle = sign * float(yaw[last] - yaw[i])
        complete = t[-1] - t[i] >= window - 1.0 / config.sample_rate_hz
        # a run cut short (left the map's margin) is labelled only if it got there already
        if complete or angle >= config.turn_angle_rad or (failed and i == 0):
            turned[i] = angle
            label[i] = angle >= config.turn_angle_rad
    return turned, label


# ------------------------------------------- measures of the poses (the labels' quantities)
def _samples_per(poses: pd.DataFrame, seconds: float) -> int:
    t = poses["t_s"].to_numpy()
    if len(t) < 2:
        return max(1, int(round(seconds * 20.0)))
    return max(1, int(round(seconds / float(np.median(np.diff(t))))))


def forward_progress_m(poses: pd.DataFrame, horizon_s: float = 1.0) -> np.ndarray:
    """Displacement [m] from each sample to the one ``horizon_s`` later, projected on
    the heading at the first (the paper's progress measure; NaN for the last
    ``horizon_s``, which has no future sample).

    The paper's label is ``forward_progress_m(poses, 1.0) > 0.12``.
    """
    n = _samples_per(poses, horizon_s)
    x, y, yaw = (poses[c].to_numpy() for c in ("x_m", "y_m", "yaw_rad"))
    out = np.full(len(x), np.nan)
    if len(x) > n:
        dx, dy = x[n:] - x[:-n], y[n:] - y[:-n]
        out[:-n] = dx * np.cos(yaw[:-n]) + dy * np.sin(yaw[:-n])
    return out


def turned_angle_rad(poses: pd.DataFrame, within_s: float) -> float:
    """Signed rotation [rad] about the vertical (counter-clockwise positive) from
    the first sample to the last one with ``t_s <= within_s`` (yaw unwrapped)."""
    t = poses["t_s"].to_numpy()
    yaw = np.unwrap(poses["yaw_rad"].to_numpy())
    last = int(np.searchsorted(t, t[0] + within_s + 1e-9, side="right")) - 1
    return float(yaw[last] - yaw[0])


def is_turnable(result: RunResult) -> bool:
    """Whether a turn run turned by ``turn_angle_rad`` in its direction within
    :func:`turn_window_s` (excluded runs are not turnable)."""
    if result.mode not in ("turn_ccw", "turn_cw"):
        raise TravlibError(f"is_turnable needs a turn run, got mode {result.mode!r}")
    if result.excluded:
        return False
    angle = turned_angle_rad(result.poses, turn_window_s(result.config))
    sign = 1.0 if result.mode == "turn_ccw" else -1.0
    return sign * angle >= result.config.turn_angle_rad
