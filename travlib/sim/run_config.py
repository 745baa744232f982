"""What a run is given and what it gives back: :class:`RunConfig`, :class:`StartPose`,
:class:`RunResult`, the end reasons and the turn window (the protocol itself is described in
:mod:`travlib.sim.run`, which simulates it).

This module imports the robots and the physics settings, never the simulator: start poses
(:mod:`travlib.sim.starts`), labels (:mod:`travlib.sim.labels`) and datasets read it without
loading pybullet's world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import pandas as pd

from ..config import OMIT_IF_NONE, from_plain_dict, to_dict
from ..errors import TravlibError, require_positive
from ..heightmap import PATCH_SIDE_M
from ..robot_spec import DEFAULT_ROBOT
from .physics import PhysicsConfig
from .robots import RobotSpec, get_robot, is_robot_file, load_robot_file

__all__ = ["END_REASONS", "EXCLUDED_REASONS", "FAILURE_REASONS", "MIN_EDGE_MARGIN_M", "MODES", "POSE_COLUMNS",
           "SPAWN_CLEARANCE_M", "RunConfig", "RunResult", "StartPose", "robot_from_arg", "turn_window_s"]

#: Columns of ``RunResult.poses``.
POSE_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad",
                "vx_mps", "vy_mps", "vz_mps", "wx_radps", "wy_radps", "wz_radps")

#: Values of ``RunResult.end_reason``.
END_REASONS = ("timeout", "edge", "stuck", "flipped", "fell", "fell_through", "blew_up", "done", "turned")

#: End reasons that are outcomes: the robot did not get through (labelled, see the module docstring).
FAILURE_REASONS = frozenset({"flipped", "fell"})

#: End reasons of physics failures, whose runs are excluded from datasets.
EXCLUDED_REASONS = frozenset({"fell_through", "blew_up"})

#: Run modes.
MODES = ("straight", "turn_ccw", "turn_cw", "follow")

#: Smallest edge margin that keeps the paper's 1.2 m patch of any orientation inside the map [m] (a
#: robot's own is its patch side over sqrt(2): ``RunConfig`` checks it).
MIN_EDGE_MARGIN_M = PATCH_SIDE_M / math.sqrt(2.0)

#: Gap between the robot's lowest point and the highest terrain under its
#: footprint when it is spawned [m].
SPAWN_CLEARANCE_M = 0.01


@dataclass(frozen=True)
class RunConfig:
    """Settings of a run (robot, driving, termination, sampling and physics).

    Parameters
    ----------
    speed_mps : float or None
        Commanded tyre surface speed [m/s]; ``None``: the robot's ``drive_speed_mps``
        (:attr:`RobotSpec.scaled <travlib.sim.robots.RobotSpec.scaled>`, 0.3 lengths per second:
        the paper's 15 cm/s for the P3-AT).
    max_duration_s : float
        Length of a straight run [s] of simulated time after settling (the paper's 20 s;
        shorter only at the edge margin, a flip, a fall or a physics failure).
    stuck_exit : bool
        End a straight run once it is stuck (off: the paper's protocol).
    stuck_time_s, stuck_distance_m : float
        With ``stuck_exit``, a straight run is stuck (and ends) once the robot moved less
        than ``stuck_distance_m`` [m] in the horizontal plane over ``stuck_time_s`` [s].
    sample_rate_hz : float
        Pose samples per second of simulated time.
    settle_time_s : float
        Simulated time [s] the robot rests, wheels braked, after being placed.
    edge_margin_m : float or None
        Closest distance [m] of the robot's centre to the map's border or to
        an unknown cell; at least the robot's patch side over ``sqrt(2)`` so that
        its patch is inside known terrain whatever its heading. ``None``: the robot's
        ``edge_margin_m``.
    flip_angle_rad : float
        ``|roll|`` or ``|pitch|`` beyond it is a flip [rad].
    fall_drop_m, fall_window_s : float
        The base dropping more than ``fall_drop_m`` [m] within ``fall_window_s`` [s] is a
        fall (driving off a ledge: free fall covers 0.25 m in 0.23 s, driving down a 40 degree
        slope at 0.15 m/s drops 0.05 m in 0.5 s).
    fall_depth_m : float
        Base this far below the terrain height at its position is a fall through the
        terrain (a physics failure) [m].
    start_max_spread_m, start_max_slope_rad : float
        Where a start pose may be drawn (:func:`sample_start_pose`): the terrain under the
        robot's footprint deviates from its best-fit plane by a spread (max minus min) of at
        most ``start_max_spread_m`` [m] (``None``: the robot's, 0.3 of its length: it may start
        on rocks, but not astride a wall, a ledge or a roof edge) and that plane is tilted by at most
        ``start_max_slope_rad`` (30 degrees, short of the 40 degrees where it tips over).
    max_speed_mps, max_angular_speed_radps : float
        Base speeds beyond which the physics is considered to have blown up.
    turn_angle_rad, turn_window_factor : float
        The turn-in-place rule (module docstring): at least ``turn_angle_rad`` within
        ``turn_window_factor`` times the no-slip turning time.
    turn_exit : bool or None
        End a turn run once the robot has turned by ``turn_angle_rad`` in the commanded
        direction (end reason ``"turned"``): its label is decided then, and a planner's turn
        edge is done there too. ``None`` (the default, left out of the config's hash) or
        ``False``: the turn runs the whole window. Turn datasets set it
        (:class:`~travlib.sim.dataset.DatasetSpec`): on the training terrains 72 % of the
        turns get there, in 2.1 s of the 4.1 s window on average.
    robot : str or RobotSpec
        Name in :data:`travlib.sim.robots.ROBOTS`, a :class:`RobotSpec` (a fitted robot, a
        variant such as :func:`travlib.sim.behaviour.behaviour_table`'s torque limits), or a
        robot file (read here: the config holds its values, not its path).
    physics : PhysicsConfig
        Physics settings (production defaults); a ``friction_cone`` left ``None`` is filled with the
        robot's own (:class:`~travlib.robot_spec.RobotSpec` ``friction_cone``) when it has one.

    The fields left ``None`` are filled from the robot when the config is made, so the config
    (and every hash of it) holds numbers; :meth:`with_robot` moves a config to another robot
    (``dataclasses.replace(config, robot=...)`` would keep the old robot's speed and margins).
    """

    speed_mps: float | None = None
    max_duration_s: float = 20.0
    stuck_exit: bool = False
    stuck_time_s: float = 3.0
    stuck_distance_m: float = 0.10
    sample_rate_hz: float = 20.0
    settle_time_s: float = 1.0
    edge_margin_m: float | None = None
    flip_angle_rad: float = math.radians(75.0)
    fall_drop_m: float = 0.25
    fall_window_s: float = 0.5
    fall_depth_m: float = 0.25
    start_max_spread_m: float | None = None
    start_max_slope_rad: float = math.radians(30.0)
    max_speed_mps: float = 10.0
    max_angular_speed_radps: float = 50.0
    turn_angle_rad: float = math.pi / 4
    turn_window_factor: float = 4.0
    turn_exit: bool | None = field(default=None, metadata={OMIT_IF_NONE: True})
    robot: str | RobotSpec = DEFAULT_ROBOT
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)

    def __post_init__(self) -> None:
        if isinstance(self.robot, dict) or is_robot_file(self.robot):
            object.__setattr__(self, "robot", get_robot(self.robot))   # a file's values, not its path
        spec = get_robot(self.robot)
        scale = spec.scaled
        for name, value in _robot_values(scale).items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        if isinstance(self.physics, dict):
            object.__setattr__(self, "physics", PhysicsConfig.from_dict(self.physics))
        if self.physics.friction_cone is None and spec.friction_cone is not None:   # the robot's own model
            object.__setattr__(self, "physics", replace(self.physics, friction_cone=spec.friction_cone))
        for name in ("speed_mps", "max_duration_s", "stuck_time_s", "sample_rate_hz", "flip_angle_rad",
                     "fall_drop_m", "fall_window_s", "fall_depth_m", "start_max_spread_m",
                     "start_max_slope_rad", "turn_angle_rad", "turn_window_factor"):
            require_positive(getattr(self, name), f"RunConfig.{name}")
        if self.settle_time_s < 0 or self.stuck_distance_m < 0:
            raise TravlibError("settle_time_s and stuck_distance_m must be >= 0")
        side = scale.patch_side_m
        if self.edge_margin_m < side / math.sqrt(2.0) - 1e-9:
            raise TravlibError(f"edge_margin_m = {self.edge_margin_m} m is below "
                               f"{side / math.sqrt(2.0):.3f} m: "
                               f"the robot's {side} m patch could leave the map")
        steps = self.steps_per_sample
        if abs(steps * self.physics.timestep_s * self.sample_rate_hz - 1.0) > 1e-6:
            raise TravlibError(f"the sampling period 1/{self.sample_rate_hz} s is not a whole number "
                               f"of physics steps of {self.physics.timestep_s} s")

    @property
    def sample_period_s(self) -> float:
        """Time between pose samples [s]."""
        return 1.0 / self.sample_rate_hz

    @property
    def steps_per_sample(self) -> int:
        """Physics steps per pose sample."""
        return max(1, int(round(self.sample_period_s / self.physics.timestep_s)))

    @property
    def robot_spec(self) -> RobotSpec:
        """The :class:`RobotSpec` named by ``robot``."""
        return get_robot(self.robot)

    def with_robot(self, robot) -> RunConfig:
        """This config for ``robot`` (a name, file or spec): a value that is the old robot's own (equal
        to what the old robot gives a field left ``None``) becomes the new robot's, others are kept."""
        robot = get_robot(robot) if isinstance(robot, dict) or is_robot_file(robot) else robot
        old = _robot_values(self.robot_spec.scaled)
        physics = self.physics
        if physics.friction_cone == self.robot_spec.friction_cone:          # the old robot's own model
            physics = replace(physics, friction_cone=None)
        return replace(self, robot=robot, physics=physics,
                       **{k: None for k, v in old.items() if getattr(self, k) == v})

    def to_dict(self) -> dict:
        """Plain JSON-able data, physics and robot nested (:func:`travlib.config.to_dict`, the one
        serialiser of configs); :meth:`from_dict` reads it back."""
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict) -> RunConfig:
        """Inverse of :meth:`to_dict`; unknown keys are an error."""
        return from_plain_dict(cls, data)


@dataclass(frozen=True)
class StartPose:
    """Where a run starts: the robot's centre ``(x_m, y_m)`` and heading ``yaw_rad``
    (counter-clockwise from ``+x``)."""

    x_m: float
    y_m: float
    yaw_rad: float

    @classmethod
    def of(cls, pose) -> StartPose:
        """A :class:`StartPose` from itself or an ``(x_m, y_m, yaw_rad)`` sequence."""
        if isinstance(pose, StartPose):
            return pose
        x, y, yaw = (float(v) for v in pose)
        return cls(x, y, yaw)


@dataclass(frozen=True, eq=False)
class RunResult:
    """What :func:`simulate_run` returns.

    Attributes
    ----------
    poses : pandas.DataFrame
        One row per sample, columns :data:`POSE_COLUMNS`.
    end_reason : str
        One of :data:`END_REASONS`; ``end_detail`` says more.
    excluded : bool
        ``end_reason`` is a physics failure (:data:`EXCLUDED_REASONS`: a fall through the terrain or
        a blow-up): do not label. A flip or a fall (:data:`FAILURE_REASONS`) is an outcome, labelled.
    start_pose : StartPose
    mode : str
    robot : str
    sim_time_s : float
        Simulated driving time [s] (the last sample's ``t_s``; settling excluded).
    wall_time_s, cpu_time_s : float
        Wall-clock and process CPU time [s] of the whole run (world building,
        settling and driving).
    config : RunConfig
    end_detail : str
    terrain_vertices : int
        Number of heightfield vertices given to pybullet (all of the map's, or
        those of the tiles the run needed).
    """

    poses: pd.DataFrame
    end_reason: str
    excluded: bool
    start_pose: StartPose
    mode: str
    robot: str
    sim_time_s: float
    wall_time_s: float
    cpu_time_s: float
    config: RunConfig
    end_detail: str = ""
    terrain_vertices: int = 0

    @property
    def physics(self) -> PhysicsConfig:
        """The physics settings of the run."""
        return self.config.physics


def _robot_values(scale) -> dict:
    """The :class:`RunConfig` fields a robot sets (from its :class:`~travlib.robot_spec.RobotScale`)."""
    return {"speed_mps": scale.drive_speed_mps, "edge_margin_m": scale.edge_margin_m,
            "start_max_spread_m": scale.start_max_spread_m}


def robot_from_arg(value) -> tuple[RobotSpec, dict]:
    """``--robot NAME|FILE`` as ``(spec, physics options)``: a registered robot has no physics
    options, a robot file may have a ``[physics]`` table (its keys checked against
    :class:`~travlib.sim.physics.PhysicsConfig`); ``None`` is the default robot. The commands take
    it through :func:`travlib.sim.robot_check.robot_arg`, which also drives a robot file's robot once."""
    if value is None:
        return get_robot(RunConfig.robot), {}
    if not is_robot_file(value):
        return get_robot(value), {}
    spec, physics = load_robot_file(value)
    known = {f.name for f in fields(PhysicsConfig)}
    bad = sorted(set(physics) - known)
    if bad:
        raise TravlibError(f"robot file {value}: unknown [physics] key{'s' if len(bad) > 1 else ''} "
                           f"{', '.join(bad)}")
    return spec, physics


def turn_window_s(config: RunConfig | None = None) -> float:
    """Time [s] within which a turnable pose turns by ``turn_angle_rad`` (the turn-in-place rule of
    :mod:`travlib.sim.run`)."""
    config = config or RunConfig()
    rate = config.robot_spec.nominal_turn_rate_radps(config.speed_mps)
    return config.turn_window_factor * config.turn_angle_rad / rate

