"""Whether a robot can be simulated: :func:`check_robot`.

A robot file is written by a user from a datasheet, with their own URDF or a generated one; before
travlib spends hours simulating it, :func:`check_robot` drives it once on flat ground and refuses it
with one line (a :class:`~travlib.errors.TravlibError`) when:

* its URDF does not load (a missing file, broken XML, a link pybullet cannot read);
* a wheel joint the spec names is missing, or is not a revolute (or continuous) joint;
* on flat ground it falls through the ground, tips over or blows up while it settles and drives
  (a URDF without collision shapes, a centre of mass outside the wheels);
* it does not rest on its wheels (the base settles more than :data:`BASE_HEIGHT_TOLERANCE_M` away from
  the spec's ``base_height_m``: the URDF and the spec disagree);
* commanded forward at the nominal speed, it advances less than :data:`MIN_SPEED_FRACTION` of that
  speed or goes backwards (wheels that do not reach the ground, joint axes the wrong way, a torque
  too small to roll it).

The check is one :func:`~travlib.sim.run.simulate_run` of ``T`` (the label's horizon) plus a
second on level ground with the run's own physics; it takes well under a second. Registered robots
passed it when they were added (``tests/test_sim_robot_check.py``); ``--robot FILE`` runs it on every
robot file (:func:`robot_arg`, what the commands call).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..errors import TravlibError

__all__ = ["BASE_HEIGHT_TOLERANCE_M", "MIN_SPEED_FRACTION", "check_robot", "robot_arg"]

#: Largest distance [m] between the settled base height on flat ground and the spec's ``base_height_m``.
BASE_HEIGHT_TOLERANCE_M = 0.03

#: Least fraction of the nominal speed the robot must reach on flat ground (skid and acceleration
#: included: the P3-AT reaches about 0.95).
MIN_SPEED_FRACTION = 0.5

_FLAT_SIDE_M = 6.0
_FLAT_RES_M = 0.02


def check_robot(spec, physics: dict | None = None, config=None) -> dict:
    """Drive ``spec`` (a :class:`~travlib.robot_spec.RobotSpec`) on flat ground (module docstring).

    ``physics``: a robot file's ``[physics]`` options; ``config``: the :class:`~travlib.sim.RunConfig` to
    start from (default: the production one). Returns ``{"settled_height_m", "base_height_m",
    "speed_mps", "nominal_speed_mps", "seconds_simulated"}``.

    Raises
    ------
    TravlibError
        One line saying what is wrong with the robot.
    """
    from ..heightmap import Heightmap
    from .labels import LabelConfig
    from .run import simulate_run
    from .run_config import RunConfig

    config = config or RunConfig()
    run_config = replace(config.with_robot(spec), max_duration_s=LabelConfig.for_robot(spec).horizon_s + 1.0,
                         physics=replace(config.physics, **(physics or {})))
    n = int(round(_FLAT_SIDE_M / _FLAT_RES_M))
    flat = Heightmap(np.zeros((n, n), np.float32), _FLAT_RES_M, name="robot-check-flat")
    centre = _FLAT_SIDE_M / 2
    run = simulate_run(flat, (centre, centre, 0.0), run_config)
    name = f"robot {spec.name!r}"
    if run.end_reason in ("fell_through", "fell"):
        raise TravlibError(f"{name} falls through flat ground (does its URDF have collision shapes?)")
    if run.end_reason in ("flipped", "blew_up"):
        raise TravlibError(f"{name} {'tips over' if run.end_reason == 'flipped' else 'blows up'} on flat "
                           f"ground ({run.end_detail or run.end_reason}): check its masses and inertias")
    poses = run.poses
    if len(poses) < 2:
        raise TravlibError(f"{name}: its run on flat ground ended at once ({run.end_reason})")
    z0 = float(poses["z_m"].iloc[0])
    if not math.isfinite(z0) or abs(z0 - spec.base_height_m) > BASE_HEIGHT_TOLERANCE_M:
        raise TravlibError(f"{name} settles with its base {z0:.3f} m above flat ground, its spec says "
                           f"base_height_m = {spec.base_height_m:g} m: the URDF and the spec disagree")
    dt = float(poses["t_s"].iloc[-1] - poses["t_s"].iloc[0])
    dx = float(poses["x_m"].iloc[-1] - poses["x_m"].iloc[0])
    speed = dx / dt if dt > 0 else 0.0
    nominal = float(run_config.speed_mps)
    if speed < MIN_SPEED_FRACTION * nominal:
        why = ("it goes backwards: are its wheel joints' axes the wrong way?" if speed < -0.1 * nominal else
               "do its wheels reach the ground, and is max_wheel_torque_nm enough to roll it?")
        raise TravlibError(f"{name} drives {speed:.3f} m/s on flat ground when commanded {nominal:g} m/s: "
                           f"{why}")
    return {"settled_height_m": round(z0, 4), "base_height_m": float(spec.base_height_m),
            "speed_mps": round(speed, 4), "nominal_speed_mps": nominal, "seconds_simulated": round(dt, 3)}


def robot_arg(value) -> tuple:
    """``--robot NAME|FILE`` as the commands take it: :func:`travlib.sim.run_config.robot_from_arg`, and a
    robot file's robot driven once by :func:`check_robot` (a registered robot is not checked again).

    Raises
    ------
    TravlibError
        One line: ``robot file PATH: what is wrong``.
    """
    from .robot_files import is_robot_file
    from .run_config import robot_from_arg

    spec, physics = robot_from_arg(value)
    if value is not None and is_robot_file(value):
        try:
            check_robot(spec, physics)
        except TravlibError as err:
            raise TravlibError(f"robot file {value}: {err}") from None
    return spec, physics
