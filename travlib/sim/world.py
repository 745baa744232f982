"""The pybullet world: :class:`Simulator`, one pybullet client reused across runs.

What this module owns
---------------------
* :class:`Simulator`: one pybullet client (``DIRECT``, passed explicitly,
  never pybullet's implicit default client), reused across runs with
  ``resetSimulation``; :func:`get_simulator` keeps one per process and thread.
  Runs (:mod:`travlib.sim.run`) reach pybullet only through its methods.
* The physics settings live in :mod:`travlib.sim.physics` (:class:`PhysicsConfig`) and the
  terrain as pybullet gets it in :mod:`travlib.sim.ground` (:func:`terrain_grid`,
  :class:`Terrain`); both are re-exported here.

Terrain in pybullet
-------------------
pybullet's ``GEOM_HEIGHTFIELD`` takes the data with x varying
fastest (``numHeightfieldRows`` is the number of vertices along x) and centres
the shape on its origin in x, y and at ``(min + max) / 2`` in z; the body is
placed (:meth:`Simulator.add_terrain`) to undo that centring, so the surface passes
through the grid's vertices in travlib's frame.
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from ..errors import TravlibError
from ..robot_spec import RobotSpec
from ._quiet import quiet_c_output
from .ground import UNKNOWN_DEPTH_M, Terrain, TerrainGrid, ground_texture_m, terrain_grid, unknown_fill_height
from .physics import PhysicsConfig
from .urdf import CASTER_LINK, urdf_path

__all__ = ["GRAVITY_MPS2", "GROUND_FRICTION", "UNKNOWN_DEPTH_M", "PhysicsConfig", "RobotHandle", "Simulator",
           "Terrain", "TerrainGrid", "get_simulator", "ground_texture_m", "terrain_grid",
           "unknown_fill_height"]

#: Friction coefficient of the ground (pybullet multiplies it with the tyres').
GROUND_FRICTION = 1.0

GRAVITY_MPS2 = 9.81


@dataclass(frozen=True)
class RobotHandle:
    """A robot loaded in a :class:`Simulator`: its body id and wheel joint indices."""

    body: int
    spec: RobotSpec
    left_joints: tuple[int, ...]
    right_joints: tuple[int, ...]


class Simulator:
    """One pybullet physics client (``DIRECT``), reused across runs.

    Every run starts with :meth:`reset`, which empties the world and sets all
    physics parameters, so a run does not depend on what the simulator did
    before. Use :func:`get_simulator` for a per-process instance, or create
    one (it is a context manager) and pass it to
    :func:`~travlib.sim.run.simulate_run`.
    """

    def __init__(self) -> None:
        with quiet_c_output():  # pybullet prints argv[0]= on connect
            self.client = BulletClient(connection_mode=pybullet.DIRECT)
        self._closed = False

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closed

    def close(self) -> None:
        """Disconnect the pybullet client."""
        if not self._closed:
            self.client.disconnect()
            self._closed = True

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def reset(self, physics: PhysicsConfig) -> None:
        """Empty the world and apply ``physics`` (all parameters, every time)."""
        if self._closed:
            raise TravlibError("the simulator is closed")
        c = self.client
        c.resetSimulation()
        c.setGravity(0.0, 0.0, -GRAVITY_MPS2)
        c.setPhysicsEngineParameter(
            fixedTimeStep=physics.timestep_s,
            numSubSteps=0,
            numSolverIterations=int(physics.solver_iterations),
            deterministicOverlappingPairs=1,
            contactBreakingThreshold=physics.contact_breaking_threshold_m,
            enableConeFriction=0 if physics.friction_cone is False else 1,   # 1: pybullet's default
        )

    def add_terrain(self, grid: TerrainGrid) -> int:
        """Add ``grid`` as a static ``GEOM_HEIGHTFIELD`` body; returns its body id.

        World ``(x, y, z)`` of the surface equal the grid's vertex coordinates.
        """
        c = self.client
        ny, nx = grid.shape
        z = grid.heights_m
        z_min, z_max = float(z.min()), float(z.max())
        s = grid.spacing_m
        shape = c.createCollisionShape(
            pybullet.GEOM_HEIGHTFIELD, meshScale=[s, s, 1.0],
            heightfieldData=z.ravel().tolist(),           # x fastest: row j is y = y0 + j s
            numHeightfieldRows=nx, numHeightfieldColumns=ny)
        body = c.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=shape,
            basePosition=[grid.x0_m + 0.5 * (nx - 1) * s, grid.y0_m + 0.5 * (ny - 1) * s,
                          0.5 * (z_min + z_max)])
        c.changeDynamics(body, -1, lateralFriction=GROUND_FRICTION)
        return body

    def add_robot(self, spec: RobotSpec, position_m, yaw_rad: float,
                  wheel_shape: str = "cylinder") -> RobotHandle:
        """Load ``spec``'s URDF with its base at ``position_m``, level, heading ``yaw_rad``, and apply
        its tyre friction (anisotropic), chassis friction and tyre contact model."""
        c = self.client
        orn = c.getQuaternionFromEuler([0.0, 0.0, float(yaw_rad)])
        with urdf_path(spec, wheel_shape) as path:
            try:
                with quiet_c_output():   # pybullet prints its parser's complaints past Python
                    body = c.loadURDF(path, basePosition=[float(v) for v in position_m], baseOrientation=orn,
                                      flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
            except pybullet.error:
                raise TravlibError(f"robot {spec.name!r}: pybullet cannot load its URDF {path}") from None
        info = {c.getJointInfo(body, j)[1].decode(): c.getJointInfo(body, j)
                for j in range(c.getNumJoints(body))}
        for n in spec.left_wheel_joints + spec.right_wheel_joints:
            if n not in info:
                raise TravlibError(f"robot {spec.name!r}: its URDF has no joint {n!r} (joints: "
                                   f"{', '.join(info) or 'none'})")
            if info[n][2] != pybullet.JOINT_REVOLUTE:
                raise TravlibError(f"robot {spec.name!r}: wheel joint {n!r} is not revolute or continuous")
        left = tuple(info[n][0] for n in spec.left_wheel_joints)
        right = tuple(info[n][0] for n in spec.right_wheel_joints)
        c.changeDynamics(body, -1, lateralFriction=spec.chassis_friction,
                         activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING)
        contact = {}
        if spec.wheel_contact_stiffness_npm is not None:
            contact = {"contactStiffness": spec.wheel_contact_stiffness_npm,
                       "contactDamping": spec.wheel_contact_damping_nspm}
        for j in left + right:                           # wheel frame: y is the axle
            c.changeDynamics(body, j, lateralFriction=spec.wheel_friction,
                             anisotropicFriction=[1.0, spec.wheel_lateral_friction_ratio, 1.0], **contact)
        for j in range(c.getNumJoints(body)):          # a ball caster rolls: no friction
            if c.getJointInfo(body, j)[12].decode() == CASTER_LINK:
                c.changeDynamics(body, j, lateralFriction=0.0, rollingFriction=0.0, spinningFriction=0.0)
        return RobotHandle(body=body, spec=spec, left_joints=left, right_joints=right)

    def set_state(self, robot: RobotHandle, position_m, rpy_rad, velocity_mps,
                  angular_velocity_radps) -> None:
        """Put ``robot``'s base at ``position_m`` with orientation ``rpy_rad`` (roll, pitch,
        yaw) and world-frame velocities; each wheel turns at the rate its contact patch
        would have if the base rolled without slip (forward speed and yaw rate)."""
        c = self.client
        orn = c.getQuaternionFromEuler([float(v) for v in rpy_rad])
        c.resetBasePositionAndOrientation(robot.body, [float(v) for v in position_m], orn)
        c.resetBaseVelocity(robot.body, [float(v) for v in velocity_mps],
                            [float(v) for v in angular_velocity_radps])
        yaw = float(rpy_rad[2])
        forward = float(velocity_mps[0]) * math.cos(yaw) + float(velocity_mps[1]) * math.sin(yaw)
        spin = 0.5 * robot.spec.track_width_m * float(angular_velocity_radps[2])
        r = robot.spec.wheel_radius_m
        for joints, side in ((robot.left_joints, forward - spin), (robot.right_joints, forward + spin)):
            for j in joints:
                c.resetJointState(robot.body, j, 0.0, targetVelocity=side / r)

    def drive(self, robot: RobotHandle, left_mps: float, right_mps: float) -> None:
        """Command the tyre surface speeds [m/s] of each side (velocity control at the
        spec's torque limit)."""
        r = robot.spec.wheel_radius_m
        wl, wr = left_mps / r, right_mps / r
        limit = robot.spec.max_wheel_speed_radps
        if max(abs(wl), abs(wr)) > limit * (1.0 + 1e-9):  # a command at the limit may round above it
            raise TravlibError(f"wheel speed {max(abs(wl), abs(wr)):.3g} rad/s is above robot "
                               f"{robot.spec.name!r}'s limit of {limit} rad/s")
        wl, wr = (min(max(w, -limit), limit) for w in (wl, wr))
        joints = list(robot.left_joints + robot.right_joints)
        speeds = [wl] * len(robot.left_joints) + [wr] * len(robot.right_joints)
        self.client.setJointMotorControlArray(
            robot.body, joints, pybullet.VELOCITY_CONTROL, targetVelocities=speeds,
            forces=[robot.spec.max_wheel_torque_nm] * len(joints))

    def base_state(self, robot: RobotHandle) -> tuple[tuple, tuple, tuple, tuple]:
        """``robot``'s base: position [m], ``(roll, pitch, yaw)`` [rad], linear [m/s] and angular
        [rad/s] velocity, in the world frame (pybullet's Euler angles of its quaternion)."""
        c = self.client
        pos, orn = c.getBasePositionAndOrientation(robot.body)
        lin, ang = c.getBaseVelocity(robot.body)
        return pos, c.getEulerFromQuaternion(orn), lin, ang

    def base_position(self, robot: RobotHandle) -> tuple[float, float, float]:
        """``robot``'s base position [m]."""
        return self.client.getBasePositionAndOrientation(robot.body)[0]

    def set_timestep(self, timestep_s: float) -> None:
        """Change the physics step [s] (the other parameters of :meth:`reset` stay)."""
        self.client.setPhysicsEngineParameter(fixedTimeStep=float(timestep_s))

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps."""
        step = self.client.stepSimulation
        for _ in range(n):
            step()

    def ray_heights(self, x_m, y_m, z_top_m: float, z_bottom_m: float) -> np.ndarray:
        """Height of the first surface hit by vertical rays at ``(x_m, y_m)``
        (NaN where a ray hits nothing); uses ``rayTestBatch``."""
        x = np.atleast_1d(np.asarray(x_m, dtype=float)).ravel()
        y = np.atleast_1d(np.asarray(y_m, dtype=float)).ravel()
        out = np.full(x.shape, np.nan)
        batch = pybullet.MAX_RAY_INTERSECTION_BATCH_SIZE
        for s in range(0, len(x), batch):
            xs, ys = x[s:s + batch], y[s:s + batch]
            hits = self.client.rayTestBatch(
                [[a, b, z_top_m] for a, b in zip(xs, ys, strict=True)],
                [[a, b, z_bottom_m] for a, b in zip(xs, ys, strict=True)])
            for i, hit in enumerate(hits):
                if hit[0] >= 0:
                    out[s + i] = hit[3][2]
        return out


_SIMULATORS: dict[tuple[int, int], Simulator] = {}


def get_simulator() -> Simulator:
    """This process's and thread's :class:`Simulator`, reused across runs (created on first use).

    One pybullet client per process *and thread*: a forked worker gets its own, and so does
    each thread of a Dask worker (a client must not be shared between threads).
    """
    key = (os.getpid(), threading.get_ident())
    sim = _SIMULATORS.get(key)
    if sim is None or sim.closed:
        sim = _SIMULATORS[key] = Simulator()
    return sim
