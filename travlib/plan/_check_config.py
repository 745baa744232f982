"""How plans are drawn and executed in simulation: :class:`CheckConfig` (see :mod:`travlib.plan._check`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import TravlibError, require_positive
from ._follow import FollowConfig

__all__ = ["CheckConfig"]


@dataclass(frozen=True)
class CheckConfig:
    """How plans are drawn and executed (module docstring).

    Attributes
    ----------
    n_paths : int
        Planned paths to execute.
    seed : int
        Seed of the start/goal pairs and of the choice of path on each front.
    min_distance_m, max_distance_m : float
        Straight-line distance between start and goal [m].
    ahead_fraction : float
        Fraction of the pairs whose goal lies within 30 degrees of the start heading.
    max_length_m : float
        Longest path executed [m] (longer paths of a front are not chosen).
    min_target_probability : float
        The chosen path is the one nearest to a uniform draw in ``[min_target_probability, 1]``,
        and pairs whose most probable path (within ``max_length_m``) is below it are skipped: above
        0, the check is drawn among *easy* pairs (chosen on the predictions only, never on outcomes).
    crop_margin_m : float
        Margin around the pair's bounding box of the map crop the front is computed on [m].
    time_factor, time_margin_s : float
        A run may last ``time_factor * nominal + time_margin_s`` [s] (nominal: length at
        ``follow.speed_mps`` plus one turn window per rotation).
    trajectory_rate_hz : float
        Rate at which executed poses are kept [Hz].
    follow : FollowConfig
    physics_timestep_s : float or None
        Override of the simulation's physics step (None: production physics).
    """

    n_paths: int = 240
    seed: int = 7
    min_distance_m: float = 1.0
    max_distance_m: float = 3.5
    ahead_fraction: float = 0.5
    max_length_m: float = 6.0
    min_target_probability: float = 0.0
    crop_margin_m: float = 2.5
    time_factor: float = 2.0
    time_margin_s: float = 10.0
    trajectory_rate_hz: float = 5.0
    follow: FollowConfig = field(default_factory=FollowConfig)

    def __post_init__(self) -> None:
        require_positive(self.n_paths, "CheckConfig.n_paths", integer=True)
        if not 0 < self.min_distance_m <= self.max_distance_m:
            raise TravlibError("need 0 < min_distance_m <= max_distance_m")
        if not 0.0 <= self.min_target_probability < 1.0:
            raise TravlibError(f"min_target_probability must be in [0, 1), got {self.min_target_probability}")
