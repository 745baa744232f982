"""Feasible poses: where the robot's body can be, whatever the patch ahead says.

A traversability patch is centred on the robot and asks whether it can drive on; a planner also
puts the robot at poses no training run reached that way (after a turn in place, on a diagonal
past a wall's corner), and its body is more than the patch ahead. :func:`feasible_poses` tests the
footprint itself, from the heightmap and the robot's dimensions (:class:`~travlib.sim.RobotSpec`):

wheels
    Each wheel is a circle of radius ``r`` (seen from the side) resting on the terrain under its
    tyre: its contact height is the largest ``z(u) - (r - sqrt(r^2 - u^2))`` over the points ``u``
    along the heading within ``0.8 r`` of the axle and across the tyre's width (sampled every
    ``sample_m`` at most): terrain that touches the tyre's front or back (a wall it pushes
    against) is contact, terrain under it lifts it.
support
    A rigid four-wheeled body rests on three of its wheels with the fourth on or above the
    ground: the candidate support planes are the planes through three wheel contacts that leave
    the fourth at or below them (within ``tolerance_m``). The pose is feasible when one
    candidate passes both tests below.
tilt
    The plane's slope must be below ``max_tilt_rad`` (default 45 degrees: the flip angle of the
    simulation is 75, its start rule 30; a plane steeper than 45 through three tyres is a wheel on
    a wall, not a slope the robot stands on).
belly
    No terrain under the chassis between the tyres (``length_m`` by ``body_width_m``, less
    ``edge_m`` on every side: terrain touching the body's faces, a wall against its rear, is
    contact, not intrusion) may rise above the plane by more than ``ground_clearance_m`` plus
    ``tolerance_m`` (the terrain would be inside the body).

A pose whose footprint touches unknown terrain or leaves the map is not feasible. What it is not:
a prediction that the robot can move from there (that is the map), nor an occupancy test of a
pose the robot reached by driving (a robot straddling a hole is feasible and may be stuck). Checked
on the poses the simulated robot actually occupied (chapter 8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import TravlibError, require_positive
from ..heightmap import Heightmap, bilinear

__all__ = ["FeasibilityConfig", "body_intrusion_m", "feasible_poses"]


@dataclass(frozen=True)
class FeasibilityConfig:
    """Thresholds of :func:`feasible_poses` (module docstring).

    Attributes
    ----------
    max_tilt_rad : float
        Steepest support plane [rad].
    tolerance_m : float
        Terrain may rise this far above the ground clearance under the belly [m]. Chosen on the
        poses the simulated robot occupied in the paper-profile training runs (1 in 20 of their
        525k samples): the terrain rises into the body by more than 2 cm at 4.7 % of them, 5 cm at
        1.6 %, 8 cm at 0.4 % (a robot high-centred on a step or a rail rests on its belly; the
        physics' heightfield is a triangulation, this test's a bilinear surface). With 8 cm, 0.23 %
        of the synthetic evaluation runs' poses are judged infeasible; a 40 cm wall under the
        footprint is always caught.
    wheel_tolerance_m : float
        A support plane through three wheels may leave the fourth this far above it [m].
    sample_m : float
        Largest spacing of the terrain samples under a tyre and the belly [m].
    edge_m : float
        The belly's rectangle is this much smaller than the chassis on every side [m].
    """

    max_tilt_rad: float = math.radians(45.0)
    tolerance_m: float = 0.08
    wheel_tolerance_m: float = 0.02
    sample_m: float = 0.04
    edge_m: float = 0.03

    def __post_init__(self) -> None:
        require_positive(self.max_tilt_rad, "max_tilt_rad", unit="rad")
        require_positive(self.sample_m, "sample_m", unit="m")
        for name in ("tolerance_m", "wheel_tolerance_m", "edge_m"):
            if not (getattr(self, name) >= 0 and math.isfinite(getattr(self, name))):
                raise TravlibError(f"FeasibilityConfig.{name} must be finite and >= 0, "
                                   f"got {getattr(self, name)}")


def _grid(length_m: float, width_m: float, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame offsets ``(u, v)`` of a ``length x width`` rectangle centred on 0, edges included."""
    nu = max(2, int(math.ceil(length_m / step_m)) + 1)
    nv = max(2, int(math.ceil(width_m / step_m)) + 1)
    u, v = np.meshgrid(np.linspace(-length_m / 2, length_m / 2, nu),
                       np.linspace(-width_m / 2, width_m / 2, nv))
    return u.ravel(), v.ravel()


def _heights(hm: Heightmap, x_m, y_m, yaw_rad: float, u, v) -> np.ndarray:
    """Terrain heights ``(N, S)`` at body-frame offsets ``(u, v) (S,)`` of poses ``(x, y) (N,)``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    wx = x_m[:, None] + c * u[None, :] - s * v[None, :]
    wy = y_m[:, None] + s * u[None, :] + c * v[None, :]
    res = hm.resolution_m
    return bilinear(hm.heights_m, wx / res - 0.5, wy / res - 0.5)


def body_intrusion_m(hm: Heightmap, x_m, y_m, yaw_rad, robot=None,
                     config: FeasibilityConfig = FeasibilityConfig(), *, chunk: int = 20_000) -> np.ndarray:
    """How far the terrain rises into the robot's body at each pose [m] (module docstring).

    The smallest, over the support planes through three wheels that leave the fourth at or below
    them and are no steeper than ``config.max_tilt_rad``, of the highest terrain under the belly
    above the plane less the ground clearance: negative when the body clears the ground, ``inf``
    when no such plane exists (a wheel on a wall) or the footprint touches unknown terrain.
    ``x_m``, ``y_m`` of any (common) shape, ``yaw_rad`` one heading [rad].
    """
    from ..sim import RunConfig
    from ..sim.robots import get_robot

    robot = robot if hasattr(robot, "wheelbase_m") else get_robot(robot or RunConfig.robot)
    x = np.asarray(x_m, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    shape = np.broadcast(x, y).shape
    x, y = (np.broadcast_to(a, shape).ravel() for a in (x, y))
    r = float(robot.wheel_radius_m)
    tu, tv = _grid(1.6 * r, float(robot.wheel_width_m), config.sample_m)       # one tyre, edges excluded
    lift = r - np.sqrt(np.maximum(r * r - tu * tu, 0.0))                        # the tyre's profile
    edge = 2 * config.edge_m
    bu, bv = _grid(max(float(robot.length_m) - edge, config.sample_m),
                   max(float(robot.body_width_m) - edge, config.sample_m), config.sample_m)  # the belly
    wheel_u = np.array([1, 1, -1, -1]) * robot.wheelbase_m / 2
    wheel_v = np.array([1, -1, 1, -1]) * robot.track_width_m / 2
    design = np.stack([np.ones(4), wheel_u, wheel_v], axis=1)                   # z = a + b u + c v
    triples = [np.delete(np.arange(4), j) for j in range(4)]
    solves = [np.linalg.inv(design[t]) for t in triples]                        # (3, 3) each
    belly_design = np.stack([np.ones_like(bu), bu, bv], axis=1)                 # (B, 3)
    out = np.full(len(x), np.inf)
    yaw = float(yaw_rad)
    for a in range(0, len(x), chunk):
        xs, ys = x[a:a + chunk], y[a:a + chunk]
        wheels = np.stack([(_heights(hm, xs, ys, yaw, tu + wu, tv + wv) - lift).max(axis=1)
                           for wu, wv in zip(wheel_u, wheel_v, strict=True)], axis=1)  # (n, 4); NaN: unknown
        belly = _heights(hm, xs, ys, yaw, bu, bv)                                # (n, B)
        best = np.full(len(xs), np.inf)
        with np.errstate(invalid="ignore"):
            for j, (t, solve) in enumerate(zip(triples, solves, strict=True)):
                coef = wheels[:, t] @ solve.T                                    # (n, 3)
                rests = wheels[:, j] <= coef @ design[j] + config.wheel_tolerance_m  # the fourth not above
                flat_enough = np.arctan(np.hypot(coef[:, 1], coef[:, 2])) <= config.max_tilt_rad
                rise = (belly - coef @ belly_design.T).max(axis=1) - robot.ground_clearance_m
                best = np.where(rests & flat_enough & (rise < best), rise, best)
        known = np.isfinite(wheels).all(axis=1) & np.isfinite(belly).all(axis=1)
        out[a:a + chunk] = np.where(known, best, np.inf)
    return out.reshape(shape)


def feasible_poses(hm: Heightmap, x_m, y_m, yaw_rad, robot=None,
                   config: FeasibilityConfig = FeasibilityConfig(), *, chunk: int = 20_000) -> np.ndarray:
    """Whether the robot can stand at each pose ``(x_m, y_m)`` (any shape) heading ``yaw_rad`` (one value):
    :func:`body_intrusion_m` at most ``config.tolerance_m``.

    ``robot``: a :class:`~travlib.sim.RobotSpec` or a registered robot's name (default: the simulation's).
    Returns a bool array of the poses' shape (module docstring).
    """
    return body_intrusion_m(hm, x_m, y_m, yaw_rad, robot, config, chunk=chunk) <= config.tolerance_m
