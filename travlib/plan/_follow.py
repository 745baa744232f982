"""A path-following controller for a skid-steer robot: planned poses in, tyre speeds out.

A planned path (:class:`~travlib.plan.PlannedPath`) alternates rotations in place by
45 degrees and straight runs of moves along one heading. :class:`PathFollower`
executes it segment by segment, called at every pose sample of
:func:`travlib.sim.simulate_run` (``mode="follow"``) with the robot's pose row:

rotation
    tyre speeds ``-/+ turn_speed_mps`` (the turnability data's command) until the robot
    has turned by the label's 45 degrees since the rotation began (``turn_rule="label"``;
    or until the yaw is within ``turn_tolerance_rad`` of the target, ``"tolerance"``); it
    fails if that takes longer than :func:`travlib.sim.turn_window_s` (the turnability
    label's rule: 45 degrees within the window, 4.1 s for the P3-AT).
straight run
    pure pursuit of a point ``lookahead_m`` ahead on the segment: forward tyre speed
    ``speed_mps`` (the robot's drive speed), plus a speed difference proportional to the heading error
    towards that point (turning in place first when the error exceeds 45 degrees); the
    segment is done once the robot's projection on it reaches its end. It fails when the
    progress along the segment over the last ``stall_time_s`` is below ``stall_progress_m``
    (the robot is stuck), or when it is more than ``max_offtrack_m`` off the segment.

After the last segment the robot must be within ``goal_tolerance_m`` of the path's
end: then the controller returns ``None`` (the run ends, ``"done"``) with
``outcome = "arrived"``. On a failure it returns ``None`` with ``outcome`` set to
``"stuck"``, ``"turn_failed"``, ``"off_track"`` or ``"missed_goal"``; if the run ends
for another reason (timeout, flip, fall, edge) the outcome stays ``None``.
``edge`` is the index of the path edge the robot was on (for the analysis of failures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import TravlibError, require_positive

#: Outcomes a controller may report.
OUTCOMES = ("arrived", "stuck", "turn_failed", "off_track", "missed_goal")


@dataclass(frozen=True)
class FollowConfig:
    """Gains and limits of :class:`PathFollower` (module docstring).

    Attributes
    ----------
    speed_mps : float or None
        Forward tyre speed on straight runs [m/s]; ``None``: the robot's ``drive_speed_mps``
        (:meth:`for_robot`).
    turn_speed_mps : float or None
        Tyre speed of a rotation in place [m/s] (opposite on the two sides); ``None``: the same.
    lookahead_m : float or None
        Distance of the pursued point ahead of the robot's projection [m]; ``None``: 0.6 of the
        robot's length.
    heading_gain : float
        Commanded yaw rate per radian of heading error [1/s] (skid steering reaches
        about half of it).
    turn_tolerance_rad : float
        With ``turn_rule="tolerance"``: a rotation is done within this of its target yaw [rad].
    turn_rule : {"label", "tolerance"}
        When a rotation succeeds. ``"label"`` (default): once the robot has turned by the
        turnability label's angle (``RunConfig.turn_angle_rad``, 45 degrees) in the commanded
        direction since the rotation began, the label's own rule, so that executed turns are
        judged as the turn probabilities were trained; ``"tolerance"``: within
        ``turn_tolerance_rad`` of the target yaw (39 degrees of a 45-degree turn suffice: looser
        than the label; the plan checks before issue 18 used it, and their turn edges succeeded
        about 3 points more often than predicted).
    goal_tolerance_m : float or None
        Largest distance from the path's end to count as arrived [m]; ``None``: 0.4 of the robot's
        length.
    stall_time_s, stall_progress_m : float
        Stuck: less than ``stall_progress_m`` [m] of progress along a segment within
        ``stall_time_s`` [s] (the simulation's stuck rule: 0.10 m in 3 s).
    max_offtrack_m : float or None
        Largest distance from the current segment before the run is abandoned [m]; ``None``: 1.2
        of the robot's length.

    The ``None`` values follow the robot the plan is executed with (:meth:`for_robot`; for the P3-AT
    0.15 m/s, 0.30 m, 0.20 m and 0.60 m); the stall rule is the simulation's own.
    """

    speed_mps: float | None = None
    turn_speed_mps: float | None = None
    lookahead_m: float | None = None
    heading_gain: float = 2.0
    turn_tolerance_rad: float = math.radians(6.0)
    goal_tolerance_m: float | None = None
    stall_time_s: float = 3.0
    stall_progress_m: float = 0.10
    max_offtrack_m: float | None = None
    turn_rule: str = "label"

    def __post_init__(self) -> None:
        if self.turn_rule not in ("label", "tolerance"):
            raise TravlibError(f"FollowConfig.turn_rule is 'label' or 'tolerance', not {self.turn_rule!r}")
        for name in ("speed_mps", "turn_speed_mps", "lookahead_m", "heading_gain", "turn_tolerance_rad",
                     "goal_tolerance_m", "stall_time_s", "stall_progress_m", "max_offtrack_m"):
            if getattr(self, name) is not None:
                require_positive(getattr(self, name), f"FollowConfig.{name}")

    def for_robot(self, robot) -> FollowConfig:
        """This config with its ``None`` values from ``robot`` (a :class:`~travlib.sim.robots.RobotSpec`):
        its drive speed, and lengths in proportion to its size (class docstring)."""
        speed = robot.scaled.drive_speed_mps
        length = robot.length_m
        derived = dict(speed_mps=speed, turn_speed_mps=self.speed_mps or speed,
                       lookahead_m=round(0.6 * length, 4), goal_tolerance_m=round(0.4 * length, 4),
                       max_offtrack_m=round(1.2 * length, 4))
        return replace(self, **{k: v for k, v in derived.items() if getattr(self, k) is None})


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def path_segments(poses: np.ndarray) -> list[tuple]:
    """Segments of a planned path: ``("turn", edge, yaw_target)`` per rotation and
    ``("move", first_edge, last_edge, (x0, y0), (x1, y1))`` per straight run of moves."""
    poses = np.asarray(poses, dtype=np.float64)
    segs: list[tuple] = []
    for e in range(len(poses) - 1):
        a, b = poses[e], poses[e + 1]
        if abs(a[0] - b[0]) < 1e-9 and abs(a[1] - b[1]) < 1e-9:
            segs.append(("turn", e, float(b[2])))
        elif segs and segs[-1][0] == "move" and segs[-1][2] == e - 1:
            _, first, _, p0, _ = segs[-1]
            segs[-1] = ("move", first, e, p0, (float(b[0]), float(b[1])))
        else:
            segs.append(("move", e, e, (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))))
    return segs


class PathFollower:
    """Follow planned poses (module docstring); call it with each pose row of a run.

    Parameters
    ----------
    poses : (M, 3) array
        ``(x_m, y_m, yaw_rad)`` of the planned path, start first.
    config : FollowConfig
        Its ``None`` values are the default robot's unless resolved (:meth:`FollowConfig.for_robot`).
    track_width_m : float
        Distance between the left and right wheels [m] (to turn a yaw rate into tyre speeds).
    max_tyre_speed_mps : float
        Tyre speed limit [m/s] (``RobotSpec.max_wheel_speed_radps * wheel_radius_m``).
    turn_time_s : float
        Longest time a 45-degree rotation may take (:func:`travlib.sim.turn_window_s`).
    sample_period_s : float
        Time between calls [s].
    turn_angle_rad : float
        The turnability label's angle (``RunConfig.turn_angle_rad``), for ``turn_rule="label"``.
    """

    def __init__(self, poses, config: FollowConfig, track_width_m: float, max_tyre_speed_mps: float,
                 turn_time_s: float, sample_period_s: float = 0.05, turn_angle_rad: float = math.pi / 4):
        self.poses = np.asarray(poses, dtype=np.float64)
        if self.poses.ndim != 2 or self.poses.shape[1] != 3 or len(self.poses) < 1:
            raise TravlibError("a path to follow needs (M, 3) poses")
        if None in (config.speed_mps, config.turn_speed_mps, config.lookahead_m, config.goal_tolerance_m,
                    config.max_offtrack_m):
            from ..robot_spec import DEFAULT_ROBOT, ROBOTS

            config = config.for_robot(ROBOTS[DEFAULT_ROBOT])
        self.config = config
        self.half_track = track_width_m / 2
        self.vmax = float(max_tyre_speed_mps)
        self.turn_time_s = float(turn_time_s)
        self.turn_angle_rad = float(turn_angle_rad)
        self.turn_from: tuple[float, float] | None = None   # (yaw at the rotation's start, direction)
        self.segments = path_segments(self.poses)
        self.seg = 0
        self.seg_t0 = None
        self.history: list[tuple[float, float]] = []        # (t, progress along the segment)
        self.stall_n = max(1, int(round(config.stall_time_s / sample_period_s)))
        self.outcome: str | None = None
        self.edge = 0

    # ------------------------------------------------------------------ commands
    def _tyres(self, forward: float, yaw_rate: float) -> tuple[float, float]:
        d = yaw_rate * self.half_track
        left, right = forward - d, forward + d
        scale = max(1.0, abs(left) / self.vmax, abs(right) / self.vmax)
        return left / scale, right / scale

    def _finish(self, outcome: str):
        self.outcome = outcome
        return None

    def _next_segment(self, t: float) -> None:
        self.seg += 1
        self.seg_t0 = t
        self.history = []
        self.turn_from = None

    def __call__(self, row):
        t, x, y, yaw = float(row[0]), float(row[1]), float(row[2]), float(row[6])
        if self.seg_t0 is None:
            self.seg_t0 = t
        cfg = self.config
        while self.seg < len(self.segments):
            seg = self.segments[self.seg]
            if seg[0] == "turn":
                _, edge, target = seg
                self.edge = edge
                err = _wrap(target - yaw)
                if self.turn_from is None:
                    self.turn_from = (yaw, math.copysign(1.0, err))
                if cfg.turn_rule == "label":
                    yaw0, sign = self.turn_from
                    done = sign * _wrap(yaw - yaw0) >= self.turn_angle_rad
                    err = sign * abs(err) if not done else err   # keep turning the commanded way
                else:
                    done = abs(err) <= cfg.turn_tolerance_rad
                if done:
                    self._next_segment(t)
                    continue
                if t - self.seg_t0 > self.turn_time_s:
                    return self._finish("turn_failed")
                v = cfg.turn_speed_mps * math.copysign(1.0, err)
                return -v, v
            _, first, last, (x0, y0), (x1, y1) = seg
            dx, dy = x1 - x0, y1 - y0
            length = math.hypot(dx, dy)
            ux, uy = dx / length, dy / length
            along = (x - x0) * ux + (y - y0) * uy
            across = -(x - x0) * uy + (y - y0) * ux
            n_edges = last - first + 1
            self.edge = first + min(n_edges - 1, max(0, int(along / (length / n_edges))))
            if along >= length - 0.02:
                self._next_segment(t)
                continue
            if abs(across) > cfg.max_offtrack_m:
                return self._finish("off_track")
            self.history.append((t, along))
            if len(self.history) > self.stall_n:
                if along - self.history[-1 - self.stall_n][1] < cfg.stall_progress_m:
                    return self._finish("stuck")
                del self.history[0]
            s = min(max(along, 0.0) + cfg.lookahead_m, length)
            tx, ty = x0 + s * ux, y0 + s * uy
            err = _wrap(math.atan2(ty - y, tx - x) - yaw)
            forward = cfg.speed_mps if abs(err) < math.pi / 4 else 0.0
            return self._tyres(forward, cfg.heading_gain * err)
        end = self.poses[-1]
        if math.hypot(x - end[0], y - end[1]) <= cfg.goal_tolerance_m:
            return self._finish("arrived")
        return self._finish("missed_goal")
