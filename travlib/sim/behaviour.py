"""What the simulated robot does on simple obstacles: the table chapter 2 shows.

Each case is a 6 m x 3 m strip at 2 cm/px, flat but for one obstacle across it at
``x = 3 m`` (a wall, a step, a ramp, a ridge, a ledge, a bar, a passage between two walls); the
robot starts at ``x = 1 m`` heading ``+x`` (or at an angle) and drives for :data:`DURATION_S`
(40 s: at 0.15 m/s the 20 s of a dataset run would not reach the top of the gentler ramps, so
they would all read "stalled"). A robot whose edge margin (its patch, :class:`RobotScale
<travlib.robot_spec.RobotScale>`) is wider than 0.85 m gets a strip wider and longer by twice
the difference, everything shifted by it (:func:`strip_shift_m`), so that it starts 2 m before the
obstacle with its patch on the map, as the P3-AT does. The outcome is one of

``crossed``
    its centre got past the obstacle (``x > 3.5 m`` for the walls, steps and ledges, past
    the top of a ramp, past a ridge or a bar);
``stalled``
    it was still short of that at the end of the run;
``flipped``, ``fell``
    the run ended in a flip or a fall (:data:`travlib.sim.run.FAILURE_REASONS`).

:func:`behaviour_table` runs every case for one or more wheel torque limits, e.g. the
Webots model's 20 N m against travlib's 2.5 N m (:mod:`travlib.sim.robots`). The tables'
runs are independent: with ``workers > 1`` they run on that many local processes
(:class:`travlib.parallel.ProcessRunner`), the same rows in the same order (a run's poses do not
depend on what its simulator ran before).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..heightmap import Heightmap
from .robots import get_robot
from .run import RunConfig, simulate_run

__all__ = ["BEHAVIOUR_CASES", "CROSSING_OFFSETS_M", "CROSSING_YAWS_DEG", "GLANCING_WALL_M", "SIZE_CASES",
           "BehaviourCase", "behaviour_strip", "behaviour_table", "crossing_trials", "glancing_wall",
           "hole_balance", "robot_behaviour", "robots_table", "steering_response", "strip_shift_m",
           "turn_behaviour", "yaw_rate_ratio"]

_RES_M = 0.02
_X_M = (np.arange(300) + 0.5) * _RES_M  # a 6 m strip


@dataclass(frozen=True)
class BehaviourCase:
    """One obstacle: its profile along x, where the robot counts as past it, and the start heading.

    Attributes
    ----------
    name : str
    kind : str
        ``wall``, ``step``, ``ramp``, ``ridge``, ``ledge``, ``bar`` or ``passage``.
    size_m : float
        Height of a wall, step, ridge or bar, depth of a ledge [m]; slope of a ramp [deg]; width of
        a passage [m] (between two 40 cm walls 1 m long, centred on the robot's line).
    yaw_deg : float
        Start heading [deg] (0: straight at the obstacle).
    """

    name: str
    kind: str
    size_m: float
    yaw_deg: float = 0.0

    def heights_m(self, x_m: np.ndarray, y_m: np.ndarray | None = None) -> np.ndarray:
        """The strip's heights [m] at ``x_m`` (and ``y_m`` [m] from the robot's line, for a passage)."""
        h = self.size_m
        if self.kind == "passage":
            y_m = np.zeros_like(x_m) if y_m is None else y_m
            return np.where((x_m > 3.0) & (x_m < 4.0) & (np.abs(y_m) > h / 2), 0.40, 0.0)
        if self.kind == "wall":
            return np.where((x_m > 3.0) & (x_m < 3.3), h, 0.0)
        if self.kind == "step":
            return np.where(x_m > 3.0, h, 0.0)
        if self.kind == "ledge":
            return np.where(x_m > 3.0, -h, 0.0)
        if self.kind == "ramp":  # h is the slope [deg]; 1 m of rise, then a plateau
            t = math.tan(math.radians(h))
            return np.clip(x_m - 2.0, 0.0, 1.0 / t) * t
        if self.kind == "ridge":  # a smooth ridge 40 cm across
            return h * np.exp(-(((x_m - 3.0) / 0.2) ** 2))
        if self.kind == "bar":  # the paper's bar: 6 cm deep
            return np.where((x_m > 3.0) & (x_m < 3.06), h, 0.0)
        raise ValueError(f"unknown behaviour case kind {self.kind!r}")

    @property
    def past_x_m(self) -> float:
        """x [m] the robot's centre must pass to have crossed."""
        if self.kind == "ramp":
            return 2.0 + 1.0 / math.tan(math.radians(self.size_m)) + 0.3
        if self.kind == "passage":
            return 4.5
        return 3.5


#: The cases of the table (chapter 2), in display order.
BEHAVIOUR_CASES: tuple[BehaviourCase, ...] = (
    BehaviourCase("40 cm wall, head-on", "wall", 0.40),
    BehaviourCase("40 cm wall, at 30 deg", "wall", 0.40, yaw_deg=30.0),
    BehaviourCase("3 cm step", "step", 0.03),
    BehaviourCase("5 cm step", "step", 0.05),
    BehaviourCase("10 cm step", "step", 0.10),
    BehaviourCase("6 cm x 6 cm bar (the paper's)", "bar", 0.06),
    BehaviourCase("20 deg ramp", "ramp", 20.0),
    BehaviourCase("25 deg ramp", "ramp", 25.0),
    BehaviourCase("30 deg ramp", "ramp", 30.0),
    BehaviourCase("35 deg ramp", "ramp", 35.0),
    BehaviourCase("25 cm smooth ridge", "ridge", 0.25),
    BehaviourCase("30 cm smooth ridge", "ridge", 0.30),
    BehaviourCase("20 cm ledge (down)", "ledge", 0.20),
    BehaviourCase("50 cm ledge (down)", "ledge", 0.50),
)

#: Cases that tell two robots apart (chapter 2's second table): a step above one's tyres, a
#: passage narrower than one's width.
SIZE_CASES: tuple[BehaviourCase, ...] = (
    BehaviourCase("10 cm step", "step", 0.10),
    BehaviourCase("15 cm step", "step", 0.15),
    BehaviourCase("60 cm passage", "passage", 0.60),
    BehaviourCase("80 cm passage", "passage", 0.80),
)

#: Edge margin [m] the 6 m x 3 m strip is laid out for (a robot with a wider one gets a larger strip).
_STRIP_MARGIN_M = 0.85


def strip_shift_m(robot=None) -> float:
    """How far [m] the strip of ``robot`` (a name or spec; default: the default robot) is shifted and
    widened on each side: the excess of its edge margin over the 0.85 m the strip was drawn for."""
    spec = get_robot(robot if robot is not None else RunConfig.robot)
    return round(max(0.0, spec.scaled.edge_margin_m - _STRIP_MARGIN_M), 6)


def behaviour_strip(case: BehaviourCase, robot=None) -> Heightmap:
    """The heightmap of ``case`` for ``robot`` (6 m x 3 m, or larger by :func:`strip_shift_m`)."""
    shift = strip_shift_m(robot)
    n = int(round(2 * shift / _RES_M))
    x = (np.arange(300 + n) + 0.5) * _RES_M - shift
    y = (np.arange(150 + n) + 0.5) * _RES_M - shift - 1.5
    xx, yy = np.meshgrid(x, y)
    return Heightmap(case.heights_m(xx, yy).astype(np.float32), _RES_M, name=case.name)


#: How long each case drives [s]: long enough to reach the far end of a strip at 0.15 m/s.
DURATION_S = 40.0


def robot_behaviour(case: BehaviourCase, config: RunConfig | None = None, offset_m: float = 0.0,
                    yaw_deg: float | None = None) -> dict:
    """Outcome, largest ``|pitch|`` [deg], mean forward speed [m/s] and end of one case's run
    (``config``, default ``RunConfig()``, driven for at least :data:`DURATION_S`), started ``offset_m``
    to the left of the strip's centre line, heading ``yaw_deg`` (default: the case's)."""
    config = config or RunConfig()
    config = replace(config, max_duration_s=max(config.max_duration_s, DURATION_S))
    shift = strip_shift_m(config.robot_spec)
    yaw = case.yaw_deg if yaw_deg is None else yaw_deg
    r = simulate_run(behaviour_strip(case, config.robot_spec), (1.0 + shift, 1.5 + shift + offset_m,
                                                                  math.radians(yaw)), config)
    p = r.poses
    x_max = float(p["x_m"].max()) - shift
    if r.end_reason in ("flipped", "fell"):
        outcome = r.end_reason
    else:
        outcome = "crossed" if x_max > case.past_x_m else "stalled"
    pitch_deg = math.degrees(float(np.abs(p["pitch_rad"]).max()))
    speed_mps = float((p["x_m"].iloc[-1] - p["x_m"].iloc[0]) / max(r.sim_time_s, 1e-9))
    return {"outcome": outcome, "max |pitch| [deg]": round(pitch_deg, 1), "speed [m/s]": round(speed_mps, 3),
            "end": r.end_reason}


def _behaviours(jobs: list[tuple], workers: int = 1) -> list[dict]:
    """:func:`robot_behaviour` of each ``(case, config, offset_m, yaw_deg)``, in order, on ``workers``
    local processes (1: in this one)."""
    workers = min(int(workers), len(jobs))
    if workers <= 1:
        return [robot_behaviour(*j) for j in jobs]
    from ..parallel import ProcessRunner, result

    with ProcessRunner(workers) as runner:
        futures = [runner.submit(robot_behaviour, *j) for j in jobs]
        return [result(f) for f in futures]


def behaviour_table(torques_nm=(20.0, 2.5), cases=BEHAVIOUR_CASES, config: RunConfig | None = None,
                    workers: int = 1):
    """One row per case, for each wheel torque limit [N m]: outcome, largest |pitch|, speed.

    Returns a :class:`pandas.DataFrame` with a column level per torque (``"20 N m"``, ...);
    ``workers`` local processes run the cases (module docstring).
    """
    import pandas as pd

    config = config or RunConfig()
    base = get_robot(config.robot)
    cfgs = {f"{t:g} N m": config.with_robot(replace(base, name=f"{base.name}@{t:g}Nm",
                                                     max_wheel_torque_nm=float(t))) for t in torques_nm}
    rows = iter(_behaviours([(c, cfg, 0.0, None) for cfg in cfgs.values() for c in cases], workers))
    names = [c.name for c in cases]
    parts = {label: pd.DataFrame([next(rows) for _ in cases], index=names) for label in cfgs}
    return pd.concat(parts, axis=1)


def turn_behaviour(config: RunConfig | None = None, trials: int = 4) -> dict:
    """Turning in place on flat ground (textured as the runs' ground): the angle [deg] turned within
    the turn window (:func:`travlib.sim.run.turn_window_s`) per direction, the mean of ``trials``
    headings, and whether each direction reached the label's 45 degrees every time."""
    from .labels import turned_angle_rad
    from .run_config import turn_window_s

    config = config or RunConfig()
    shift = strip_shift_m(config.robot_spec)
    flat = behaviour_strip(BehaviourCase("flat", "step", 0.0), config.robot_spec)
    out = {"turn window [s]": round(turn_window_s(config), 2)}
    for mode in ("turn_ccw", "turn_cw"):
        angles = []
        for k in range(trials):
            r = simulate_run(flat, (3.0 + shift, 1.5 + shift, 2 * math.pi * k / trials), config, mode=mode)
            sign = 1.0 if mode == "turn_ccw" else -1.0
            angles.append(sign * math.degrees(turned_angle_rad(r.poses, turn_window_s(config))))
        out[f"{mode} [deg]"] = round(float(np.mean(angles)), 0)
        reached = sum(a >= math.degrees(config.turn_angle_rad) for a in angles)
        out[f"{mode} >= 45 deg"] = f"{reached} of {trials}"
    return out


#: Start offsets from the centre line [m] and headings [deg] of :func:`crossing_trials`.
CROSSING_OFFSETS_M = (0.0, 0.15, 0.3)
CROSSING_YAWS_DEG = (0.0, 15.0)


def crossing_trials(case: BehaviourCase, robots, offsets_m=CROSSING_OFFSETS_M, yaws_deg=CROSSING_YAWS_DEG,
                    workers: int = 1):
    """How often each robot gets past ``case`` from several starts (offsets from the centre line [m]
    times headings [deg]): a :class:`pandas.DataFrame` of ``crossed`` (count), ``trials`` and the
    outcomes, one row per robot (names or specs); ``workers`` local processes run the trials."""
    import pandas as pd

    cfgs = [RunConfig(robot=get_robot(robot)) for robot in robots]
    starts = [(o, y) for o in offsets_m for y in yaws_deg]
    done = iter(_behaviours([(case, cfg, o, y) for cfg in cfgs for o, y in starts], workers))
    rows = {}
    for cfg in cfgs:
        out = [next(done)["outcome"] for _ in starts]
        rows[cfg.robot_spec.name] = {"crossed": out.count("crossed"), "trials": len(out),
                                     "outcomes": ", ".join(out)}
    return pd.DataFrame.from_dict(rows, orient="index")


def robots_table(robots, cases=BEHAVIOUR_CASES + SIZE_CASES[1:], config: RunConfig | None = None,
                 workers: int = 1):
    """One row per case, a column group per robot (names or specs): outcome, largest |pitch|, speed;
    then a row per turn direction (:func:`turn_behaviour`). ``workers`` local processes run the
    cases."""
    import pandas as pd

    config = config or RunConfig()
    cfgs = [config.with_robot(get_robot(robot)) for robot in robots]
    done = iter(_behaviours([(c, cfg, 0.0, None) for cfg in cfgs for c in cases], workers))
    parts = {}
    for cfg in cfgs:
        spec = cfg.robot_spec
        rows = {c.name: next(done) for c in cases}
        turn = turn_behaviour(cfg)
        for mode, label in (("turn_ccw", "turn in place, ccw"), ("turn_cw", "turn in place, cw")):
            rows[label] = {"outcome": f"{turn[f'{mode} >= 45 deg']} >= 45 deg",
                           "max |pitch| [deg]": None, "speed [m/s]": None,
                           "end": f"{turn[f'{mode} [deg]']:.0f} deg in {turn['turn window [s]']} s"}
        parts[spec.name] = pd.DataFrame.from_dict(rows, orient="index")
    return pd.concat(parts, axis=1)


#: Height of the wall of :func:`glancing_wall` [m] (the case of issue 16: a 40 cm wall).
GLANCING_WALL_M = 0.40


def glancing_wall(angles_deg=(5.0, 11.0, 20.0, 30.0), configs: dict | None = None,
                  duration_s: float = 20.0):
    """The robot driven at a shallow angle into a long wall beside it: what it does.

    A 10 m x 5 m flat map with a :data:`GLANCING_WALL_M` wall along ``x`` (its near face at
    ``y = 2.6 m``); the robot starts at ``(1.2, 2.1)`` m heading ``angle`` degrees towards the wall
    and drives for ``duration_s``. For each named config (default: production physics and the
    reference physics), per angle: how far it got along the wall [m], its final heading relative
    to the wall [deg] (0: parallel, 90: facing it) and the non-traversable share of its samples.
    """
    import pandas as pd

    from .labels import traversability_labels
    from .physics import PhysicsConfig

    res = _RES_M
    y = np.broadcast_to(((np.arange(250) + 0.5) * res)[:, None], (250, 500))
    z = np.where((y > 2.6) & (y < 3.0), GLANCING_WALL_M, 0.0).astype(np.float32)
    hm = Heightmap(z, res, name="glancing-wall")
    configs = configs or {"production": RunConfig(),
                          "reference physics": RunConfig(physics=PhysicsConfig.reference())}
    rows = []
    for name, cfg in configs.items():
        cfg = replace(cfg, max_duration_s=duration_s)
        for angle in angles_deg:
            p = simulate_run(hm, (1.2, 2.1, math.radians(angle)), cfg).poses
            _, label = traversability_labels(p)
            labelled = label[: max(len(p) - int(round(cfg.sample_rate_hz)), 0)]
            heading = round(math.degrees(float(p["yaw_rad"].iloc[-1])), 0)
            rows.append({"physics": name, "angle [deg]": angle,
                         "along the wall [m]": round(float(p["x_m"].iloc[-1] - p["x_m"].iloc[0]), 2),
                         "final heading to the wall [deg]": heading,
                         "non-traversable": round(float(1 - labelled.mean()), 3) if len(labelled) else None})
    return pd.DataFrame(rows).set_index(["physics", "angle [deg]"])


def hole_balance(configs: dict | None = None, duration_s: float = 16.0):
    """One wheel line driven over a hole 30 cm across and 20 cm deep (centred at ``(3, 1.5)`` m on a
    6 m x 3 m strip), the robot starting at ``x = 1.5 m`` with its left wheels on the hole's centre
    line: on a perfectly smooth heightfield pybullet can balance it on a diagonal pair of wheels,
    the ground texture tips it in. For each named config (default: the smooth heightfield and
    production physics): the largest roll [deg] and the least progress over one second [m].
    """
    import pandas as pd

    from .labels import forward_progress_m
    from .physics import PhysicsConfig

    xx, yy = np.meshgrid(_X_M, (np.arange(150) + 0.5) * _RES_M)
    hole = np.zeros((150, 300))
    hole[(np.abs(xx - 3.0) < 0.15) & (np.abs(yy - 1.5) < 0.15)] = -0.2
    hm = Heightmap(hole, _RES_M, name="hole")
    configs = configs or {"smooth heightfield": RunConfig(physics=PhysicsConfig(ground_roughness_m=0.0)),
                          "with the texture": RunConfig()}
    rows = {}
    for name, cfg in configs.items():
        cfg = replace(cfg, max_duration_s=duration_s)
        r = simulate_run(hm, (1.5, 1.5 - cfg.robot_spec.track_width_m / 2, 0.0), cfg)
        rows[name] = {"largest |roll| [deg]": round(np.degrees(r.poses.roll_rad.abs().max()), 1),
                      "slowest second [m]": round(np.nanmin(forward_progress_m(r.poses)), 3)}
    return pd.DataFrame(rows).T


def yaw_rate_ratio(config: RunConfig, start, speed_ratio: float, duration_s: float = 4.0,
                   ground: Heightmap | None = None) -> float:
    """The robot's yaw rate under tyre speeds ``(speed_ratio v, v)`` over the no-slip rate.

    ``v`` is ``config``'s robot's drive speed; the robot starts at ``start`` (``(x_m, y_m, yaw_rad)``)
    on ``ground`` (default: flat, 4 m x 4 m at 2 cm/px) and drives for ``duration_s`` [s]; the rate is
    the slope of its yaw after the first second, the no-slip rate ``(1 - speed_ratio) v /
    track_width`` (``speed_ratio = -1``: a turn in place). NaN if the run ended within 1.1 s.
    """
    ground = ground if ground is not None else _flat_ground()
    cfg = replace(config, max_duration_s=float(duration_s))
    v, b = cfg.robot_spec.scaled.drive_speed_mps, cfg.robot_spec.track_width_m
    res = simulate_run(ground, start, cfg, mode="follow", controller=lambda pose: (speed_ratio * v, v))
    t, yaw = res.poses["t_s"].to_numpy(), np.unwrap(res.poses["yaw_rad"].to_numpy())
    late = t > 1.0
    rate = float(np.polyfit(t[late], yaw[late], 1)[0]) if late.sum() > 2 else math.nan
    return rate / ((1.0 - speed_ratio) * v / b)


def _flat_ground() -> Heightmap:
    return Heightmap(np.zeros((200, 200), np.float32), _RES_M, name="flat-4m")


def steering_response(configs: dict, headings_deg=tuple(range(0, 90, 15)), speed_ratio: float = 0.33,
                      duration_s: float = 4.0):
    """How much the robot turns when its sides drive at different speeds, by world heading.

    On a flat 4 m x 4 m heightmap, from its centre heading each of ``headings_deg`` [deg]:
    :func:`yaw_rate_ratio` with each of ``configs`` (names to :class:`RunConfig`: their physics, e.g.
    the friction model, :class:`~travlib.sim.physics.PhysicsConfig` ``friction_cone``). A
    heading-independent contact gives one value for every heading; rows are headings, columns the
    configs.
    """
    import pandas as pd

    ground = _flat_ground()
    out = pd.DataFrame({float(h): {name: yaw_rate_ratio(cfg, (2.0, 2.0, math.radians(h)), speed_ratio,
                                                        duration_s, ground)
                                   for name, cfg in configs.items()}
                        for h in headings_deg}).T
    out.index.name = "world heading [deg]"
    return out
