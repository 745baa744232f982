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
``"turned"``
    Only with ``RunConfig.turn_exit`` (turn datasets set it): a turn run turned by
    ``turn_angle_rad`` in its direction, so its start pose is turnable; without it a turn
    run lasts the whole window.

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

import math
import time

import numpy as np
import pandas as pd

from ..errors import TravlibError
from ..heightmap import Heightmap
from .labels import forward_progress_m, is_turnable, turned_angle_rad
from .run_config import (
    END_REASONS,
    EXCLUDED_REASONS,
    FAILURE_REASONS,
    MIN_EDGE_MARGIN_M,
    MODES,
    POSE_COLUMNS,
    SPAWN_CLEARANCE_M,
    RunConfig,
    RunResult,
    StartPose,
    robot_from_arg,
    turn_window_s,
)
from .starts import Region, footprint_fit, footprint_points, sample_start_pose
from .world import Simulator, Terrain, get_simulator

# The names of a run's config, its start poses and its measures live in their own modules
# (run_config, starts, labels) and are re-exported: ``travlib.sim.run`` is where users find them.
__all__ = ["END_REASONS", "EXCLUDED_REASONS", "FAILURE_REASONS", "MIN_EDGE_MARGIN_M", "MODES", "POSE_COLUMNS",
           "SPAWN_CLEARANCE_M", "Region", "RunConfig", "RunResult", "StartPose", "footprint_fit",
           "forward_progress_m", "is_turnable", "robot_from_arg", "sample_start_pose", "simulate_run",
           "turn_window_s", "turned_angle_rad"]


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

    fx, fy = footprint_points(spec, start, heightmap.resolution_m)
    under = heightmap.height_at(fx, fy)
    if np.isnan(under).any():
        raise TravlibError(f"start pose ({start.x_m:.3f}, {start.y_m:.3f}) m: the robot's footprint is "
                           f"not all on known terrain of {heightmap.name!r}")

    sim.reset(physics)
    terrain = Terrain(sim, heightmap, physics)
    grid = terrain.grid
    reach = spec.footprint_radius_m
    terrain.cover(start.x_m, start.y_m, reach)
    if state is not None:
        robot = sim.add_robot(spec, state[1:4], start.yaw_rad, physics.wheel_shape)
        sim.set_state(robot, state[1:4], state[4:7], state[7:10], state[10:13])
    else:
        coarse = grid.height_at(fx, fy)                 # the surface pybullet has (maybe downsampled)
        z0 = float(max(under.max(), np.nanmax(coarse) if np.isfinite(coarse).any() else -np.inf))
        robot = sim.add_robot(spec, (start.x_m, start.y_m, z0 + spec.base_height_m + SPAWN_CLEARANCE_M),
                              start.yaw_rad, physics.wheel_shape)
        _settle(sim, robot, terrain, config)
    v = config.speed_mps
    if mode != "follow":
        sim.drive(robot, *{"straight": (v, v), "turn_ccw": (-v, v), "turn_cw": (v, -v)}[mode])

    turning = mode in ("turn_ccw", "turn_cw")
    n_max = int(round((turn_window_s(config) if turning else config.max_duration_s) * config.sample_rate_hz))
    checks = _EndChecks(config, Region(heightmap, config), float(grid.heights_m.max()) + 3.0,
                        stuck_exit=config.stuck_exit and mode == "straight",
                        turn_sign=({"turn_ccw": 1.0, "turn_cw": -1.0}[mode] if turning and config.turn_exit
                                   else 0.0))
    rows: list[tuple] = []
    reason, detail = "timeout", "turn window elapsed" if turning else "max_duration_s elapsed"
    steps = config.steps_per_sample
    for k in range(n_max + 1):
        if k:
            sim.step(steps)
        pos, rpy, lin, ang = sim.base_state(robot)
        row = (k / config.sample_rate_hz, *pos, *rpy, *lin, *ang)
        rows.append(row)
        end = checks.physics_failure(row, lin, ang)
        if end is None:
            terrain.cover(pos[0], pos[1], reach)                 # ground for the next sample
            end = checks.outcome(rows, float(grid.height_at(pos[0], pos[1])))
        if end is not None:
            reason, detail = end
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


def _settle(sim: Simulator, robot, terrain: Terrain, config: RunConfig) -> None:
    """Let a spawned robot rest, wheels braked, for ``settle_time_s`` (at the physics' finer
    settling step), covering the terrain under it as it slides."""
    physics = config.physics
    sim.drive(robot, 0.0, 0.0)
    dt_settle = physics.settle_step_s               # finer than the driving step: see PhysicsConfig
    sim.set_timestep(dt_settle)
    settle_steps = int(round(config.settle_time_s / dt_settle))
    chunk = max(1, int(round(config.sample_period_s / dt_settle)))
    for done in range(0, settle_steps, chunk):              # a robot may slide while it settles
        sim.step(min(chunk, settle_steps - done))
        pos = sim.base_position(robot)
        if np.all(np.isfinite(pos)):
            terrain.cover(pos[0], pos[1], robot.spec.footprint_radius_m)
    sim.set_timestep(physics.timestep_s)


class _EndChecks:
    """The ends of a run (module docstring), tested at every pose sample in this order: a physics
    failure (``blew_up``, before the terrain under the robot is covered), then ``fell_through``,
    ``flipped``, ``fell``, ``edge``, ``stuck`` and ``turned``. Each returns ``(reason, detail)``
    or ``None``."""

    def __init__(self, config: RunConfig, region: Region, z_ceiling_m: float, stuck_exit: bool,
                 turn_sign: float = 0.0):
        self.config = config
        self.region = region
        self.z_ceiling_m = z_ceiling_m
        self.stuck_exit = stuck_exit
        self.turn_sign = turn_sign                     # +1 / -1: end a turn once turned (turn_exit); 0: never
        self.n_stuck = int(round(config.stuck_time_s * config.sample_rate_hz))
        self.n_fall = max(1, int(round(config.fall_window_s * config.sample_rate_hz)))
        self._turned_rad = 0.0

    def physics_failure(self, row: tuple, lin, ang) -> tuple[str, str] | None:
        """``blew_up``: a non-finite state, a runaway speed or the base launched above the terrain."""
        c = self.config
        if (not np.all(np.isfinite(row)) or math.hypot(*lin) > c.max_speed_mps
                or math.hypot(*ang) > c.max_angular_speed_radps or row[3] > self.z_ceiling_m):
            return "blew_up", "non-finite state, runaway speed or launched"
        return None

    def outcome(self, rows: list[tuple], ground_m: float) -> tuple[str, str] | None:
        """The first end among fell through, flipped, fell, edge, stuck and turned at the last row (called
        once per row: ``turned`` adds up the rotation row by row)."""
        return (self.fell_through(rows[-1], ground_m) or self.flipped(rows[-1]) or self.fell(rows)
                or self.edge(rows[-1]) or self.stuck(rows) or self.turned(rows))

    def fell_through(self, row: tuple, ground_m: float) -> tuple[str, str] | None:
        """The base more than ``fall_depth_m`` below the terrain under it (or off the grid)."""
        z = row[3]
        if not math.isfinite(ground_m) or z < ground_m - self.config.fall_depth_m:
            return "fell_through", f"base {ground_m - z:.2f} m below the terrain"
        return None

    def flipped(self, row: tuple) -> tuple[str, str] | None:
        """``|roll|`` or ``|pitch|`` beyond ``flip_angle_rad``."""
        roll, pitch = row[4], row[5]
        limit = self.config.flip_angle_rad
        if abs(roll) > limit or abs(pitch) > limit:
            return "flipped", f"roll {math.degrees(roll):.0f} deg, pitch {math.degrees(pitch):.0f} deg"
        return None

    def fell(self, rows: list[tuple]) -> tuple[str, str] | None:
        """The base dropped more than ``fall_drop_m`` within ``fall_window_s``."""
        k = len(rows) - 1
        drop = rows[max(k - self.n_fall, 0)][3] - rows[k][3]
        if drop > self.config.fall_drop_m:
            return "fell", f"dropped {drop:.2f} m in {self.config.fall_window_s} s"
        return None

    def edge(self, row: tuple) -> tuple[str, str] | None:
        """The centre left the allowed :class:`~travlib.sim.starts.Region`."""
        why = self.region.why_outside(row[1], row[2])
        return ("edge", why) if why else None

    def turned(self, rows: list[tuple]) -> tuple[str, str] | None:
        """With a ``turn_sign``: a turn run that turned by ``turn_angle_rad`` in that direction (+1
        counter-clockwise) since its first pose (yaw unwrapped sample to sample)."""
        if not self.turn_sign or len(rows) < 2:
            return None
        step = (rows[-1][6] - rows[-2][6] + math.pi) % (2.0 * math.pi) - math.pi
        self._turned_rad += self.turn_sign * step
        if self._turned_rad >= self.config.turn_angle_rad:
            return "turned", f"turned {math.degrees(self._turned_rad):.0f} deg in {rows[-1][0]:.2f} s"
        return None

    def stuck(self, rows: list[tuple]) -> tuple[str, str] | None:
        """With ``stuck_exit``: moved less than ``stuck_distance_m`` over ``stuck_time_s``."""
        k = len(rows) - 1
        if not self.stuck_exit or k < self.n_stuck:
            return None
        (x, y), (x_old, y_old) = rows[k][1:3], rows[k - self.n_stuck][1:3]
        c = self.config
        if math.hypot(x - x_old, y - y_old) < c.stuck_distance_m:
            return "stuck", f"moved < {c.stuck_distance_m} m in {c.stuck_time_s} s"
        return None
