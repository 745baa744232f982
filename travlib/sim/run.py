"""Simulated runs of a robot on a heightmap (paper, Sec. III-A-2).

A run places the robot at a start pose, resting on the terrain, lets it
settle, then drives it without steering: straight ahead at
``RunConfig.speed_mps`` (``mode="straight"``), or turning in place with the two
sides' tyres driven at opposite speeds (``"turn_ccw"``, ``"turn_cw"``). The
robot's pose is sampled at ``sample_rate_hz`` of *simulated* time into a
:class:`pandas.DataFrame` (columns :data:`POSE_COLUMNS`; positions and
velocities in the world frame of :mod:`travlib.heightmap`, angles in radians,
``yaw`` counter-clockwise from ``+x``; ``t_s = 0`` is the end of settling).

The run protocol (the paper's public simulation)
------------------------------------------------
A straight run lasts a fixed ``max_duration_s`` (20 s) of simulated time: a robot
that stops keeps pushing, and every second it spends stopped is non-traversable
data. It ends early only at the map's edge margin, on a flip, a fall or a physics
failure. Ending a run once the robot is stuck (the ``"stuck"`` reason) is an
option (``stuck_exit``), off by default.

End of a run (``RunResult.end_reason``)
---------------------------------------
``"timeout"``
    ``max_duration_s`` elapsed (turn runs: the turn window, see below).
``"edge"``
    The robot's centre left the region where its 1.2 m patch stays inside
    known terrain: closer than ``edge_margin_m`` to the map's border or to an
    unknown cell (``end_detail`` says which).
``"stuck"``
    Only with ``stuck_exit``: it moved less than ``stuck_distance_m`` over the
    last ``stuck_time_s``.
``"flipped"``, ``"fell"``
    Outcomes (:data:`FAILURE_REASONS`): ``|roll|`` or ``|pitch|`` beyond
    ``flip_angle_rad``; the base dropped more than ``fall_drop_m`` within
    ``fall_window_s`` (it drove off a ledge or into a hole). The robot did not get
    through: such runs are kept and labelled, the poses within ``T`` before the
    event being non-traversable (:mod:`travlib.sim.labels`).
``"fell_through"``, ``"blew_up"``
    Physics failures (:data:`EXCLUDED_REASONS`): the base more than
    ``fall_depth_m`` *below* the terrain surface under it (it went through the
    heightfield); a non-finite state or a speed beyond ``max_speed_mps`` /
    ``max_angular_speed_radps``. These runs are ``excluded``: their poses are
    kept for inspection but are not labelled.
``"done"``
    ``mode="follow"``: the controller said the run is over.

Following a controller
----------------------
``mode="follow"`` hands the wheels to a ``controller(pose_row)`` called at every
pose sample with the current row of :data:`POSE_COLUMNS` (a 1-D array); it
returns the tyre speeds ``(left_mps, right_mps)`` to apply until the next sample,
or ``None`` to end the run (``"done"``). Path following (:mod:`travlib.plan`)
uses it; the run still ends at ``max_duration_s``, the edge margin, a flip, a
fall or a physics failure.

Turning in place
----------------
A start pose is *turnable* in a direction if the robot, with tyre speeds
``+-speed_mps``, turns by at least ``turn_angle_rad`` (45 degrees) within
:func:`turn_window_s`: ``turn_window_factor`` (4) times the time the turn would
take without wheel slip, ``turn_angle_rad / (2 speed_mps / track_width_m)``.
For the P3-AT at 0.15 m/s that is 4 x 1.03 s = 4.1 s. Skid steering on
flat ground reaches about half the no-slip rate (the model turns 80-110
degrees in those 4.1 s), so the factor leaves a margin of about two for
rough terrain. See :func:`turned_angle_rad` and :func:`is_turnable`.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import asdict, dataclass, field, fields

import numpy as np
import pandas as pd

from ..config import from_plain_dict
from ..errors import TravlibError
from ..heightmap import PATCH_SIDE_M, Heightmap
from .robots import RobotSpec, get_robot, is_robot_file
from .world import PhysicsConfig, Simulator, Terrain, get_simulator

#: Columns of ``RunResult.poses``.
POSE_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad",
                "vx_mps", "vy_mps", "vz_mps", "wx_radps", "wy_radps", "wz_radps")

#: Values of ``RunResult.end_reason``.
END_REASONS = ("timeout", "edge", "stuck", "flipped", "fell", "fell_through", "blew_up", "done")

#: End reasons that are outcomes: the robot did not get through (labelled, see the module docstring).
FAILURE_REASONS = frozenset({"flipped", "fell"})

#: End reasons of physics failures, whose runs are excluded from datasets.
EXCLUDED_REASONS = frozenset({"fell_through", "blew_up"})

#: Run modes.
MODES = ("straight", "turn_ccw", "turn_cw", "follow")

#: Smallest edge margin that keeps a 1.2 m patch of any orientation inside the map [m].
MIN_EDGE_MARGIN_M = PATCH_SIDE_M / math.sqrt(2.0)

#: Gap between the robot's lowest point and the highest terrain under its
#: footprint when it is spawned [m].
SPAWN_CLEARANCE_M = 0.01


@dataclass(frozen=True)
class RunConfig:
    """Settings of a run (robot, driving, termination, sampling and physics).

    Parameters
    ----------
    speed_mps : float
        Commanded tyre surface speed [m/s] (the paper's 15 cm/s).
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
    edge_margin_m : float
        Closest distance [m] of the robot's centre to the map's border or to
        an unknown cell; at least ``PATCH_SIDE_M / sqrt(2)`` (0.85 m) so that
        the robot's 1.2 m patch is inside known terrain whatever its heading.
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
        most ``start_max_spread_m`` [m] (15 cm: the robot may start on rocks, but not astride
        a wall, a ledge or a roof edge) and that plane is tilted by at most
        ``start_max_slope_rad`` (30 degrees, short of the 40 degrees where it tips over).
    max_speed_mps, max_angular_speed_radps : float
        Base speeds beyond which the physics is considered to have blown up.
    turn_angle_rad, turn_window_factor : float
        The turn-in-place rule (module docstring): at least ``turn_angle_rad`` within
        ``turn_window_factor`` times the no-slip turning time.
    robot : str or RobotSpec
        Name in :data:`travlib.sim.robots.ROBOTS`, a :class:`RobotSpec` (a fitted robot, a
        variant such as :func:`travlib.sim.behaviour.behaviour_table`'s torque limits), or a
        robot file (read here: the config holds its values, not its path).
    physics : PhysicsConfig
        Physics settings (production defaults).
    """

    speed_mps: float = 0.15
    max_duration_s: float = 20.0
    stuck_exit: bool = False
    stuck_time_s: float = 3.0
    stuck_distance_m: float = 0.10
    sample_rate_hz: float = 20.0
    settle_time_s: float = 1.0
    edge_margin_m: float = 0.85
    flip_angle_rad: float = math.radians(75.0)
    fall_drop_m: float = 0.25
    fall_window_s: float = 0.5
    fall_depth_m: float = 0.25
    start_max_spread_m: float = 0.15
    start_max_slope_rad: float = math.radians(30.0)
    max_speed_mps: float = 10.0
    max_angular_speed_radps: float = 50.0
    turn_angle_rad: float = math.pi / 4
    turn_window_factor: float = 4.0
    robot: str | RobotSpec = "p3at"
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)

    def __post_init__(self) -> None:
        if isinstance(self.robot, dict) or is_robot_file(self.robot):
            object.__setattr__(self, "robot", get_robot(self.robot))   # a file's values, not its path
        get_robot(self.robot)
        if isinstance(self.physics, dict):
            object.__setattr__(self, "physics", PhysicsConfig.from_dict(self.physics))
        for name in ("speed_mps", "max_duration_s", "stuck_time_s", "sample_rate_hz", "flip_angle_rad",
                     "fall_drop_m", "fall_window_s", "fall_depth_m", "start_max_spread_m",
                     "start_max_slope_rad", "turn_angle_rad", "turn_window_factor"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise TravlibError(f"RunConfig.{name} must be positive, got {value}")
        if self.settle_time_s < 0 or self.stuck_distance_m < 0:
            raise TravlibError("settle_time_s and stuck_distance_m must be >= 0")
        if self.edge_margin_m < MIN_EDGE_MARGIN_M - 1e-9:
            raise TravlibError(f"edge_margin_m = {self.edge_margin_m} m is below {MIN_EDGE_MARGIN_M:.3f} m: "
                               f"a {PATCH_SIDE_M} m patch could leave the map")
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

    def to_dict(self) -> dict:
        """Plain dict (JSON/YAML-serialisable), physics nested."""
        return asdict(self)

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
        ``end_reason`` is a flip, a fall through the terrain or a blow-up: do not label.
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


def robot_from_arg(value) -> tuple[RobotSpec, dict]:
    """``--robot NAME|FILE`` as ``(spec, physics options)``: a registered robot has no physics
    options, a robot file may have a ``[physics]`` table (its keys checked against
    :class:`~travlib.sim.world.PhysicsConfig`); ``None`` is the default robot."""
    from .robots import load_robot_file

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


# ----------------------------------------------------------------- start poses
@functools.lru_cache(maxsize=16)  # heightmaps are immutable and hash by identity
def _known_window_mask(heightmap: Heightmap, half_side_m: float) -> np.ndarray:
    """Cells whose square neighbourhood of half-side ``half_side_m`` is inside the
    map and fully known (an integral image of the unknown cells)."""
    res = heightmap.resolution_m
    h = int(math.ceil(half_side_m / res - 1e-9))
    unknown = np.pad(~heightmap.known, h, constant_values=True).astype(np.int64)
    s = np.pad(unknown.cumsum(0).cumsum(1), ((1, 0), (1, 0)))
    w = 2 * h + 1
    count = s[w:, w:] - s[:-w, w:] - s[w:, :-w] + s[:-w, :-w]
    mask = count == 0
    mask.setflags(write=False)
    return mask


def footprint_fit(heightmap: Heightmap, x_m, y_m, yaw_rad, spec: RobotSpec,
                  points_per_side: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """How the terrain under the robot's footprint departs from a plane, at poses ``(x, y, yaw)``.

    The heights at a ``points_per_side`` x ``points_per_side`` lattice over the footprint
    (``length_m`` x ``width_m``, bilinear) are fitted by a least-squares plane.

    Returns
    -------
    spread_m : numpy.ndarray
        Max minus min of the residuals from the plane [m] (about ``h`` astride a step of
        height ``h``); NaN where a point is unknown or off the map.
    slope_rad : numpy.ndarray
        Tilt of the plane [rad].
    """
    x, y, yaw = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (x_m, y_m, yaw_rad))
    u, v = np.meshgrid(np.linspace(-spec.length_m / 2, spec.length_m / 2, points_per_side),
                       np.linspace(-spec.width_m / 2, spec.width_m / 2, points_per_side))
    u, v = u.ravel(), v.ravel()
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    z = heightmap.height_at(x[:, None] + c * u - s * v, y[:, None] + s * u + c * v)   # (n, points)
    design = np.stack([u, v, np.ones_like(u)], axis=1)                              # robot frame
    coef = np.nan_to_num(z) @ np.linalg.pinv(design).T                               # (n, 3)
    resid = z - coef @ design.T
    spread = resid.max(axis=1) - resid.min(axis=1)                                   # NaN if any NaN
    slope = np.arctan(np.hypot(coef[:, 0], coef[:, 1]))
    return spread, np.where(np.isnan(spread), np.nan, slope)


def sample_start_pose(heightmap: Heightmap, config: RunConfig | None = None,
                      rng: int | np.random.Generator | None = None,
                      valid_mask: np.ndarray | None = None) -> StartPose:
    """Draw a random start pose where the robot could stand: ``x``, ``y`` and ``yaw`` uniform,
    kept only where the footprint could rest.

    Candidates ``(x, y, yaw)`` are drawn independently and uniformly (``(x, y)`` over the
    region where the robot's patch is inside the map and known, ``edge_margin_m`` from the
    border and from unknown cells, and where ``valid_mask`` is true at the cell under it;
    ``yaw`` in ``[-pi, pi)``); the first candidate whose footprint could rest on the terrain
    is returned. *Could rest* (:func:`footprint_fit`): the heights under the footprint depart
    from their best-fit plane by a spread of at most ``start_max_spread_m`` (0.15 m: rocks
    are allowed, but the robot does not straddle a wall, a ledge or a roof edge) and the
    plane is tilted by at most ``start_max_slope_rad`` (30 degrees). On smooth terrain every
    candidate passes, so ``x``, ``y`` and ``yaw`` stay independent and uniform.

    Parameters
    ----------
    heightmap : Heightmap
    config : RunConfig, optional
        For ``edge_margin_m``, the start rule and the robot; defaults to ``RunConfig()``.
    rng : int, numpy.random.Generator or None
        Seed or generator.
    valid_mask : numpy.ndarray of bool, optional
        ``[ny, nx]`` mask of allowed cells (same shape as the heightmap).

    Raises
    ------
    TravlibError
        If ``valid_mask`` has the wrong shape or no allowed pose is found.
    """
    config = config or RunConfig()
    rng = np.random.default_rng(rng)
    allowed = _known_window_mask(heightmap, config.edge_margin_m)
    if valid_mask is not None:
        valid_mask = np.asarray(valid_mask, dtype=bool)
        if valid_mask.shape != heightmap.shape:
            raise TravlibError(f"valid_mask has shape {valid_mask.shape}, the heightmap {heightmap.shape}")
        allowed = allowed & valid_mask
    m = config.edge_margin_m
    lo_x, hi_x, lo_y, hi_y = m, heightmap.width_m - m, m, heightmap.height_m - m
    if not allowed.any() or hi_x <= lo_x or hi_y <= lo_y:
        raise TravlibError(f"heightmap {heightmap.name!r} has no valid start position "
                           f"(edge margin {m} m, known cells and mask)")
    res = heightmap.resolution_m
    ny, nx = heightmap.shape
    for _ in range(1000):
        x = rng.uniform(lo_x, hi_x, 256)
        y = rng.uniform(lo_y, hi_y, 256)
        yaw = rng.uniform(-math.pi, math.pi, 256)
        ix = np.clip((x / res).astype(np.int64), 0, nx - 1)
        iy = np.clip((y / res).astype(np.int64), 0, ny - 1)
        ok = np.flatnonzero(allowed[iy, ix])
        if len(ok):
            spread, slope = footprint_fit(heightmap, x[ok], y[ok], yaw[ok], config.robot_spec)
            with np.errstate(invalid="ignore"):
                rest = ok[(spread <= config.start_max_spread_m) & (slope <= config.start_max_slope_rad)]
            if len(rest):
                i = rest[0]
                return StartPose(float(x[i]), float(y[i]), float(yaw[i]))
    raise TravlibError(f"heightmap {heightmap.name!r}: no start pose where the robot could stand found in "
                       f"256000 draws (edge margin, known cells, mask, footprint spread <= "
                       f"{config.start_max_spread_m} m and slope <= "
                       f"{math.degrees(config.start_max_slope_rad):.0f} deg)")


# ------------------------------------------------------------------------ runs
def turn_window_s(config: RunConfig | None = None) -> float:
    """Time [s] within which a turnable pose turns by ``turn_angle_rad`` (module docstring)."""
    config = config or RunConfig()
    rate = config.robot_spec.nominal_turn_rate_radps(config.speed_mps)
    return config.turn_window_factor * config.turn_angle_rad / rate


def _footprint_points(spec: RobotSpec, start: StartPose, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """World ``(x, y)`` of a lattice covering the robot's footprint at ``start``."""
    nx = max(2, int(math.ceil(spec.length_m / spacing_m)) + 1)
    ny = max(2, int(math.ceil(spec.width_m / spacing_m)) + 1)
    u, v = np.meshgrid(np.linspace(-spec.length_m / 2, spec.length_m / 2, nx),
                       np.linspace(-spec.width_m / 2, spec.width_m / 2, ny))
    c, s = math.cos(start.yaw_rad), math.sin(start.yaw_rad)
    return start.x_m + c * u - s * v, start.y_m + s * u + c * v


class _Region:
    """Where the robot's centre may be: inside the edge margin of the map and away
    from unknown cells."""

    def __init__(self, heightmap: Heightmap, config: RunConfig):
        m = config.edge_margin_m
        self.map_box = (m, heightmap.width_m - m, m, heightmap.height_m - m)
        self.unknown = None if heightmap.known.all() else ~heightmap.known
        self.res = heightmap.resolution_m
        self.half = int(math.ceil(m / self.res - 1e-9))

    @staticmethod
    def _inside(box, x: float, y: float) -> bool:
        return box[0] <= x <= box[1] and box[2] <= y <= box[3]

    def why_outside(self, x: float, y: float) -> str:
        """Empty string if ``(x, y)`` is allowed, else the reason."""
        if not self._inside(self.map_box, x, y):
            return "reached the map's edge margin"
        if self.unknown is not None:
            ix, iy, h = int(x / self.res), int(y / self.res), self.half
            if self.unknown[max(iy - h, 0):iy + h + 1, max(ix - h, 0):ix + h + 1].any():
                return "unknown terrain within the edge margin"
        return ""


def simulate_run(heightmap: Heightmap, start_pose, config: RunConfig | None = None,
                 mode: str = "straight", sim: Simulator | None = None, controller=None,
                 state=None) -> RunResult:
    """Simulate one run of the robot from ``start_pose`` on ``heightmap``.

    Parameters
    ----------
    heightmap : Heightmap
    start_pose : StartPose or (x_m, y_m, yaw_rad) or None
        The robot's centre and heading; its footprint must lie on known terrain.
        ``None`` when ``state`` is given.
    config : RunConfig, optional
        Defaults to ``RunConfig()`` (production physics, the paper's 20 s protocol).
    mode : {"straight", "turn_ccw", "turn_cw", "follow"}
        Drive straight ahead, turn in place counter-clockwise / clockwise, or follow
        ``controller`` (module docstring).
    sim : Simulator, optional
        The simulator to use; defaults to this process's :func:`get_simulator`.
    controller : callable, optional
        With ``mode="follow"``: ``controller(pose_row) -> (left_mps, right_mps)`` or ``None``
        (end the run), called at every pose sample with the row of :data:`POSE_COLUMNS`.
    state : sequence of float, optional
        A row of :data:`POSE_COLUMNS` (``t_s`` ignored), for example a sample of an
        earlier run: the robot starts in that state (pose and base velocities, each
        wheel turning at the rate of the base's forward speed, or for a turn of its
        yaw rate) instead of resting at ``start_pose``: no spawning, no settling, and
        ``t_s = 0`` is that state. What the robot does in the next second from a
        recorded state is that state's label under other physics
        (``benchmarks/sim_speed.py`` compares settings this way).

    Returns
    -------
    RunResult
        The same inputs give bit-identical poses, whatever ``sim`` ran before.

    Raises
    ------
    TravlibError
        Unknown mode, a controller missing or given without ``mode="follow"``, a start
        pose whose footprint is not on known terrain, both or neither of ``start_pose``
        and ``state``, or a ``state`` that is not a finite row of :data:`POSE_COLUMNS`.
    """
    wall0, cpu0 = time.perf_counter(), time.process_time()
    config = config or RunConfig()
    if mode not in MODES:
        raise TravlibError(f"unknown run mode {mode!r}; known: {', '.join(MODES)}")
    if (mode == "follow") != (controller is not None):
        raise TravlibError("mode='follow' needs a controller, and a controller needs mode='follow'")
    if (start_pose is None) == (state is None):
        raise TravlibError("give either a start pose or a state to start from")
    if state is not None:
        state = np.asarray(state, dtype=np.float64)
        if state.shape != (len(POSE_COLUMNS),) or not np.all(np.isfinite(state)):
            raise TravlibError(f"a state is a finite row of the {len(POSE_COLUMNS)} pose columns "
                               f"{', '.join(POSE_COLUMNS)}; got shape {state.shape}")
        start = StartPose(float(state[1]), float(state[2]), float(state[6]))
    else:
        start = StartPose.of(start_pose)
    spec, physics = config.robot_spec, config.physics
    sim = sim or get_simulator()

    fx, fy = _footprint_points(spec, start, heightmap.resolution_m)
    under = heightmap.height_at(fx, fy)
    if np.isnan(under).any():
        raise TravlibError(f"start pose ({start.x_m:.3f}, {start.y_m:.3f}) m: the robot's footprint is "
                           f"not all on known terrain of {heightmap.name!r}")

    sim.reset(physics)
    terrain = Terrain(sim, heightmap, physics)
    grid = terrain.grid
    reach = spec.footprint_radius_m
    terrain.cover(start.x_m, start.y_m, reach)
    c = sim.client
    steps = config.steps_per_sample
    if state is not None:
        robot = sim.add_robot(spec, state[1:4], start.yaw_rad, physics.wheel_shape)
        sim.set_state(robot, state[1:4], state[4:7], state[7:10], state[10:13])
    else:
        coarse = grid.height_at(fx, fy)                 # the surface pybullet has (maybe downsampled)
        z0 = float(max(under.max(), np.nanmax(coarse) if np.isfinite(coarse).any() else -np.inf))
        robot = sim.add_robot(spec, (start.x_m, start.y_m, z0 + spec.base_height_m + SPAWN_CLEARANCE_M),
                              start.yaw_rad, physics.wheel_shape)
        sim.drive(robot, 0.0, 0.0)
        dt_settle = physics.settle_step_s               # finer than the driving step: see PhysicsConfig
        sim.set_timestep(dt_settle)
        settle_steps = int(round(config.settle_time_s / dt_settle))
        chunk = max(1, int(round(config.sample_period_s / dt_settle)))
        for done in range(0, settle_steps, chunk):              # a robot may slide while it settles
            sim.step(min(chunk, settle_steps - done))
            pos = c.getBasePositionAndOrientation(robot.body)[0]
            if np.all(np.isfinite(pos)):
                terrain.cover(pos[0], pos[1], reach)
        sim.set_timestep(physics.timestep_s)
    v = config.speed_mps
    if mode != "follow":
        sim.drive(robot, *{"straight": (v, v), "turn_ccw": (-v, v), "turn_cw": (v, -v)}[mode])

    duration = turn_window_s(config) if mode in ("turn_ccw", "turn_cw") else config.max_duration_s
    n_max = int(round(duration * config.sample_rate_hz))
    n_stuck = int(round(config.stuck_time_s * config.sample_rate_hz))
    n_fall = max(1, int(round(config.fall_window_s * config.sample_rate_hz)))
    stuck_exit = config.stuck_exit and mode == "straight"
    region = _Region(heightmap, config)
    z_ceiling = float(grid.heights_m.max()) + 3.0
    rows: list[tuple] = []
    turning = mode in ("turn_ccw", "turn_cw")
    reason, detail = "timeout", "turn window elapsed" if turning else "max_duration_s elapsed"
    for k in range(n_max + 1):
        if k:
            sim.step(steps)
        pos, orn = c.getBasePositionAndOrientation(robot.body)
        lin, ang = c.getBaseVelocity(robot.body)
        roll, pitch, yaw = c.getEulerFromQuaternion(orn)
        row = (k / config.sample_rate_hz, *pos, roll, pitch, yaw, *lin, *ang)
        rows.append(row)
        x, y, z = pos
        if (not np.all(np.isfinite(row)) or math.hypot(*lin) > config.max_speed_mps
                or math.hypot(*ang) > config.max_angular_speed_radps or z > z_ceiling):
            reason, detail = "blew_up", "non-finite state, runaway speed or launched"
            break
        terrain.cover(x, y, reach)                               # ground for the next sample
        ground = float(grid.height_at(x, y))
        if not math.isfinite(ground) or z < ground - config.fall_depth_m:
            reason, detail = "fell_through", f"base {ground - z:.2f} m below the terrain"
            break
        if abs(roll) > config.flip_angle_rad or abs(pitch) > config.flip_angle_rad:
            reason = "flipped"
            detail = f"roll {math.degrees(roll):.0f} deg, pitch {math.degrees(pitch):.0f} deg"
            break
        drop = rows[max(k - n_fall, 0)][3] - z
        if drop > config.fall_drop_m:
            reason, detail = "fell", f"dropped {drop:.2f} m in {config.fall_window_s} s"
            break
        why = region.why_outside(x, y)
        if why:
            reason, detail = "edge", why
            break
        if stuck_exit and k >= n_stuck:
            x_old, y_old = rows[k - n_stuck][1:3]
            if math.hypot(x - x_old, y - y_old) < config.stuck_distance_m:
                reason, detail = "stuck", f"moved < {config.stuck_distance_m} m in {config.stuck_time_s} s"
                break
        if mode == "follow" and k < n_max:
            command = controller(np.asarray(row, dtype=np.float64))
            if command is None:
                reason, detail = "done", "the controller ended the run"
                break
            sim.drive(robot, float(command[0]), float(command[1]))

    poses = pd.DataFrame(np.asarray(rows, dtype=np.float64), columns=list(POSE_COLUMNS))
    return RunResult(
        poses=poses, end_reason=reason, excluded=reason in EXCLUDED_REASONS, start_pose=start,
        mode=mode, robot=spec.name, sim_time_s=float(poses["t_s"].iloc[-1]),
        wall_time_s=time.perf_counter() - wall0, cpu_time_s=time.process_time() - cpu0,
        config=config, end_detail=detail, terrain_vertices=terrain.vertices)


# ---------------------------------------------------------- pose-derived measures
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
