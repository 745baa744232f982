"""The pybullet world: physics settings, the terrain heightfield and the simulator.

What this module owns
---------------------
* :class:`PhysicsConfig`: the physics settings of a run; its defaults are the
  fast *production* settings, :meth:`PhysicsConfig.reference` the
  high-fidelity ones they are checked against (``benchmarks/sim_speed.py``).
* :func:`terrain_grid`: the part of a :class:`~travlib.heightmap.Heightmap`
  that enters pybullet, as a :class:`TerrainGrid` of vertices.
* :class:`Simulator`: one pybullet client (``DIRECT``, passed explicitly,
  never pybullet's implicit default client), reused across runs with
  ``resetSimulation``; :func:`get_simulator` keeps one per process and thread.

Terrain in pybullet
-------------------
The heightfield's vertices are the heightmap's cell centres, so the pybullet
surface passes through ``(x_m, y_m, heights_m)`` in travlib's frame (x right,
y up, z height; cell ``(iy, ix)`` centred at ``((ix + 0.5) r, (iy + 0.5) r)``).
Between vertices it is two triangles per cell, which matches
:meth:`Heightmap.height_at`'s bilinear interpolation to well under a millimetre on
smooth terrain. pybullet's ``GEOM_HEIGHTFIELD`` takes the data with x varying
fastest (``numHeightfieldRows`` is the number of vertices along x) and centres
the shape on its origin in x, y and at ``(min + max) / 2`` in z; the body is
placed to undo that centring.

Unknown cells (NaN) never become ground: their vertices are put
:data:`UNKNOWN_DEPTH_M` below the lowest known height of the whole map, so a
robot driving there falls in; :class:`TerrainGrid` keeps the mask of known
vertices, and the runs stop before a robot's patch would reach unknown cells.
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import threading
from dataclasses import asdict, dataclass

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from ..config import from_plain_dict
from ..errors import TravlibError
from ..heightmap import Heightmap, bilinear
from ._quiet import quiet_c_output
from .robots import WHEEL_SHAPES, RobotSpec
from .urdf import urdf_path

#: Unknown cells are filled this far below the map's lowest known height [m].
UNKNOWN_DEPTH_M = 1.0

#: Friction coefficient of the ground (pybullet multiplies it with the tyres').
GROUND_FRICTION = 1.0

GRAVITY_MPS2 = 9.81


@dataclass(frozen=True)
class PhysicsConfig:
    """Physics settings of a run; the defaults are travlib's production settings.

    Production: 20 Hz steps (one per pose sample) with 50 solver iterations,
    cylinder wheels, the heightfield at full resolution, built lazily as tiles;
    a spawned robot settles at 40 Hz (``settle_timestep_s``). :meth:`reference`:
    240 Hz, 50 iterations, the whole map at full resolution. Measured with
    ``benchmarks/sim_speed.py`` (60 straight runs of 20 s and 60 turn runs on the
    training terrains, 2 cores; ``benchmarks/results/sim_speed.json``): production
    runs at about 25 x real time per core (CPU time, beside a dataset build; 28 x
    on a quiet machine) against 2.7 x for the reference. Restarted from 1,853
    states of the reference's runs for one second (T), it gives the reference's
    label on 99.7 % of its clear traversable states, 99.1 % of its clear
    non-traversable ones and 96.2 % of all non-traversable ones, with the
    reference's class mix. The previous production setting, every second vertex
    at 40 Hz (``PhysicsConfig(timestep_s=1 / 40, heightfield_downsample=2)``),
    runs at about 39 x but gives 93.6 % on the clear non-traversable states and is
    more permissive: the half resolution turns vertical steps and narrow bars into
    short ramps. Over whole 20 s runs labels agree less for every setting: built
    in tiles, a change that only perturbs round-off, the reference agrees with
    itself on only 96-97 % of the clear samples, because whether the robot gets
    over an obstacle is chaotic and a run that goes the other way changes all its
    later samples.

    Parameters
    ----------
    timestep_s : float
        Physics step [s]. The sampling period (``1 / RunConfig.sample_rate_hz``)
        must be a whole number of steps.
    solver_iterations : int
        Constraint solver iterations per step.
    heightfield_downsample : int
        Keep every k-th heightmap vertex along x and y (1 = full resolution).
        The kept vertices are aligned on the whole map's grid, so cropping does
        not change the surface.
    wheel_shape : str
        Wheel collision shape, one of :data:`~travlib.sim.robots.WHEEL_SHAPES`:
        ``"cylinder"`` (the tyre) or ``"sphere_ring"`` (a ring of 16 spheres
        with the tyre's radius and width: two to four times cheaper, but it
        agrees less with the reference, see ``benchmarks/sim_speed.py``).
    crop : bool
        Give pybullet only the terrain around the robot instead of the whole
        map: square tiles of ``crop_tile_cells`` cells, each created the first
        time it comes within ``crop_margin_m`` of the robot's footprint (checked
        at every pose sample). Building a 512 x 512 heightfield takes pybullet
        about a second of CPU, more than the whole rest of a production run; the
        tiles cost in proportion to the ground the robot covers, and a run is
        independent of terrain it never approaches. Tiles share their border
        vertices, so the surface is the same as the whole map's.
    crop_margin_m : float
        Terrain kept around the footprint's bounding circle [m]; it must exceed
        the distance the robot can move between two samples.
    crop_tile_cells : int
        Side of a tile, in (downsampled) cells.
    contact_breaking_threshold_m : float
        Bullet's contact breaking threshold [m]; a process-wide global in Bullet,
        so it is set again before every run.
    settle_timestep_s : float
        Physics step while a spawned robot settles onto the terrain before it
        drives [s] (the finer of this and ``timestep_s`` is used). Dropped onto the
        ground at 20 Hz, the robot lands less cleanly than at 40 Hz and its first
        second of driving lags the reference's (over the first 10 samples of the 60
        runs of ``benchmarks/sim_speed.py``, another label than the reference's on
        14 % when it settled at 20 Hz, 10 % at 40 Hz). A run restarted from a
        recorded state does not settle.
    ground_roughness_m : float
        Standard deviation [m] of a fixed random roughness added to every heightfield
        vertex (the ground's texture below the map's resolution; the patches the
        classifiers see do not have it). A rigid four-wheeled robot whose wheel comes
        over a hole rests on the two wheels of a diagonal with its centre of mass right
        above the line between them: on a perfectly smooth heightfield it stays balanced
        there and drives over holes that a real robot (and the authors' Gazebo robot,
        chapter 4) drops a wheel into. A few millimetres of texture are enough to tip it
        (3 mm by default: at 4 mm the robot crossed the 6 cm bar head-on more often).
        The texture of a map is drawn from a generator seeded by the digest of its
        heights, so a map always has the same one (0: none).
    ground_texture_length_m : float
        Correlation length of that texture [m] (a Gaussian smoothing of white noise): at
        4 cm it tips the robot into holes as white noise does but costs less speed on
        flat ground (0.146 m/s of progress at 4 mm, against 0.149 without texture and
        0.141 with white noise of 4 mm).
    ground_texture_seed : int
        Mixed into the texture's seed: another value draws another texture of the same
        statistics (how much an outcome owes to the texture, chapter 4).
    """

    timestep_s: float = 1.0 / 20.0
    solver_iterations: int = 50
    heightfield_downsample: int = 1
    wheel_shape: str = "cylinder"
    crop: bool = True
    crop_margin_m: float = 0.3
    crop_tile_cells: int = 32
    contact_breaking_threshold_m: float = 0.02
    settle_timestep_s: float = 1.0 / 40.0
    ground_roughness_m: float = 0.003
    ground_texture_length_m: float = 0.04
    ground_texture_seed: int = 0

    def __post_init__(self) -> None:
        if not (self.timestep_s > 0 and math.isfinite(self.timestep_s)):
            raise TravlibError(f"timestep_s must be positive, got {self.timestep_s}")
        if int(self.solver_iterations) < 1:
            raise TravlibError(f"solver_iterations must be >= 1, got {self.solver_iterations}")
        k = self.heightfield_downsample
        if int(k) < 1 or k != int(k):
            raise TravlibError(f"heightfield_downsample must be a positive integer, "
                               f"got {self.heightfield_downsample}")
        if self.wheel_shape not in WHEEL_SHAPES:
            raise TravlibError(f"unknown wheel_shape {self.wheel_shape!r}; "
                               f"known: {', '.join(WHEEL_SHAPES)}")
        if self.crop_margin_m < 0:
            raise TravlibError(f"crop_margin_m must be >= 0, got {self.crop_margin_m}")
        if int(self.crop_tile_cells) < 1 or self.crop_tile_cells != int(self.crop_tile_cells):
            raise TravlibError(f"crop_tile_cells must be a positive integer, got {self.crop_tile_cells}")
        if self.contact_breaking_threshold_m <= 0:
            raise TravlibError("contact_breaking_threshold_m must be positive")
        if not (self.settle_timestep_s > 0 and math.isfinite(self.settle_timestep_s)):
            raise TravlibError(f"settle_timestep_s must be positive, got {self.settle_timestep_s}")
        if not (self.ground_roughness_m >= 0 and math.isfinite(self.ground_roughness_m)):
            raise TravlibError(f"ground_roughness_m must be >= 0, got {self.ground_roughness_m}")
        if not (self.ground_texture_length_m >= 0 and math.isfinite(self.ground_texture_length_m)):
            raise TravlibError(f"ground_texture_length_m must be >= 0, got {self.ground_texture_length_m}")

    @property
    def settle_step_s(self) -> float:
        """Physics step while a spawned robot settles [s]: the finer of ``settle_timestep_s``
        and ``timestep_s``."""
        return min(self.settle_timestep_s, self.timestep_s)

    @classmethod
    def reference(cls) -> PhysicsConfig:
        """High-fidelity settings: 240 Hz, 50 solver iterations (pybullet's defaults),
        cylinder wheels, the full-resolution heightfield of the whole map."""
        return cls(timestep_s=1.0 / 240.0, solver_iterations=50, heightfield_downsample=1,
                   wheel_shape="cylinder", crop=False)

    def to_dict(self) -> dict:
        """Plain dict (JSON/YAML-serialisable)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> PhysicsConfig:
        """Inverse of :meth:`to_dict`; unknown keys are an error."""
        return from_plain_dict(cls, data)


@dataclass(frozen=True, eq=False)
class TerrainGrid:
    """The vertex grid given to pybullet (a crop of a heightmap, maybe downsampled).

    ``heights_m[j, i]`` is the height of the vertex at
    ``(x0_m + i * spacing_m, y0_m + j * spacing_m)``, in travlib's frame;
    unknown vertices hold ``fill_height_m`` and are ``False`` in ``known``.
    """

    heights_m: np.ndarray
    known: np.ndarray
    x0_m: float
    y0_m: float
    spacing_m: float
    fill_height_m: float

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)`` vertices."""
        return self.heights_m.shape

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the vertices [m]."""
        ny, nx = self.shape
        return (self.x0_m, self.x0_m + (nx - 1) * self.spacing_m,
                self.y0_m, self.y0_m + (ny - 1) * self.spacing_m)

    def height_at(self, x_m, y_m) -> np.ndarray:
        """Bilinear height of the grid (unknown cells filled) at ``(x_m, y_m)``; NaN outside."""
        return bilinear(self.heights_m, (np.asarray(x_m) - self.x0_m) / self.spacing_m,
                        (np.asarray(y_m) - self.y0_m) / self.spacing_m)


def unknown_fill_height(heightmap: Heightmap) -> float:
    """Height given to unknown cells: :data:`UNKNOWN_DEPTH_M` below the lowest known one."""
    return float(np.nanmin(heightmap.heights_m)) - UNKNOWN_DEPTH_M


@functools.lru_cache(maxsize=8)  # heightmaps are immutable and hash by identity
def ground_texture_m(heightmap: Heightmap, roughness_m: float, length_m: float, seed: int = 0) -> np.ndarray:
    """The fixed sub-resolution texture of ``heightmap`` (``PhysicsConfig.ground_roughness_m``) [m].

    Normal noise per cell from a generator seeded by the digest of the map's heights (the
    same map always has the same texture; ``seed`` draws another), smoothed by a Gaussian of
    ``length_m`` [m] and scaled to a standard deviation of ``roughness_m``; float32, read-only.
    """
    from scipy.ndimage import gaussian_filter

    digest = int.from_bytes(hashlib.sha256(np.ascontiguousarray(heightmap.heights_m).tobytes()).digest()[:8],
                            "little")
    noise = np.random.default_rng([digest, int(seed)]).standard_normal(heightmap.shape)
    sigma_px = length_m / heightmap.resolution_m
    if sigma_px > 0.25:
        noise = gaussian_filter(noise, sigma_px, mode="wrap")
    noise *= roughness_m / max(float(noise.std()), 1e-12)
    noise = noise.astype(np.float32)
    noise.setflags(write=False)
    return noise


def terrain_grid(heightmap: Heightmap, box_m: tuple[float, float, float, float] | None = None,
                 downsample: int = 1, roughness_m: float = 0.0,
                 texture_length_m: float = 0.04, texture_seed: int = 0) -> TerrainGrid:
    """The vertices of ``heightmap`` covering ``box_m``, ready for pybullet.

    Parameters
    ----------
    heightmap : Heightmap
        The terrain.
    box_m : (x_min, x_max, y_min, y_max), optional
        Region to cover [m]; clipped to the map. ``None``: the whole map.
    downsample : int
        Keep vertices whose column and row indices are multiples of it (on the
        whole map's grid, so the surface does not depend on the box).
    roughness_m, texture_length_m : float
        Add the map's ground texture of this standard deviation and correlation length [m]
        (:func:`ground_texture_m`) to the known vertices.

    Returns
    -------
    TerrainGrid
        At least 2 x 2 vertices covering the box (as far as the map goes).
    """
    k = int(downsample)
    res = heightmap.resolution_m
    ny, nx = heightmap.shape

    def index_range(lo_m: float, hi_m: float, n: int) -> np.ndarray:
        last = (n - 1) // k * k                     # last vertex index on the k-grid
        lo = int(math.floor(lo_m / res - 0.5)) // k * k
        hi = -(-int(math.ceil(hi_m / res - 0.5)) // k) * k
        lo, hi = min(max(lo, 0), last), min(max(hi, 0), last)
        if hi - lo < k:                             # keep at least two vertices
            lo, hi = (max(hi - k, 0), hi) if hi >= k else (lo, min(lo + k, last))
        return np.arange(lo, hi + 1, k)

    if box_m is None:
        box_m = (0.0, heightmap.width_m, 0.0, heightmap.height_m)
    ix = index_range(box_m[0], box_m[1], nx)
    iy = index_range(box_m[2], box_m[3], ny)
    if len(ix) < 2 or len(iy) < 2:
        raise TravlibError(f"heightmap {heightmap.name!r} is too small to downsample by {k}")
    z = heightmap.heights_m[np.ix_(iy, ix)]
    if roughness_m > 0:
        texture = ground_texture_m(heightmap, float(roughness_m), float(texture_length_m), int(texture_seed))
        z = z + texture[np.ix_(iy, ix)]
    known = ~np.isnan(z)
    fill = unknown_fill_height(heightmap)
    z = np.where(known, z, np.float32(fill)).astype(np.float32)
    return TerrainGrid(heights_m=z, known=known, x0_m=(ix[0] + 0.5) * res, y0_m=(iy[0] + 0.5) * res,
                       spacing_m=k * res, fill_height_m=fill)


class Terrain:
    """A heightmap inside a :class:`Simulator`: one heightfield of the whole map,
    or (``physics.crop``) tiles created on demand by :meth:`cover`.

    Attributes
    ----------
    grid : TerrainGrid
        All the (downsampled) vertices of the map; pybullet holds all or part of them.
    vertices : int
        Number of heightfield vertices given to pybullet so far.
    """

    def __init__(self, sim: Simulator, heightmap: Heightmap, physics: PhysicsConfig):
        self.sim = sim
        self.grid = terrain_grid(heightmap, None, physics.heightfield_downsample, physics.ground_roughness_m,
                                 physics.ground_texture_length_m, physics.ground_texture_seed)
        self.tiled = bool(physics.crop)
        self.tile = int(physics.crop_tile_cells)
        self.margin_m = float(physics.crop_margin_m)
        self._tiles: set[tuple[int, int]] = set()
        self.vertices = 0
        if not self.tiled:
            self.sim.add_terrain(self.grid)
            self.vertices = self.grid.heights_m.size

    @property
    def tiles(self) -> int:
        """Number of tiles created (0 for a whole-map heightfield)."""
        return len(self._tiles)

    def cover(self, x_m: float, y_m: float, radius_m: float) -> None:
        """Make sure pybullet has the terrain within ``radius_m + crop_margin_m`` of
        ``(x_m, y_m)`` (a square); a no-op for a whole-map heightfield."""
        if not self.tiled:
            return
        g, t = self.grid, self.tile
        ny, nx = g.shape
        r = radius_m + self.margin_m

        def tile_range(lo_m: float, hi_m: float, origin: float, n: int) -> range:
            n_tiles = max(1, -(-(n - 1) // t))
            lo = int(math.floor((lo_m - origin) / g.spacing_m)) // t
            hi = max(int(math.ceil((hi_m - origin) / g.spacing_m)) - 1, 0) // t
            return range(min(max(lo, 0), n_tiles - 1), min(max(hi, 0), n_tiles - 1) + 1)

        for b in tile_range(y_m - r, y_m + r, g.y0_m, ny):
            for a in tile_range(x_m - r, x_m + r, g.x0_m, nx):
                if (a, b) in self._tiles:
                    continue
                self._tiles.add((a, b))
                i0, j0 = a * t, b * t
                sub = TerrainGrid(
                    heights_m=g.heights_m[j0:j0 + t + 1, i0:i0 + t + 1],
                    known=g.known[j0:j0 + t + 1, i0:i0 + t + 1],
                    x0_m=g.x0_m + i0 * g.spacing_m, y0_m=g.y0_m + j0 * g.spacing_m,
                    spacing_m=g.spacing_m, fill_height_m=g.fill_height_m)
                self.sim.add_terrain(sub)
                self.vertices += sub.heights_m.size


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
                body = c.loadURDF(path, basePosition=[float(v) for v in position_m], baseOrientation=orn,
                                  flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
            except pybullet.error:
                raise TravlibError(f"robot {spec.name!r}: pybullet cannot load its URDF {path}") from None
        names = {c.getJointInfo(body, j)[1].decode(): j for j in range(c.getNumJoints(body))}
        try:
            left = tuple(names[n] for n in spec.left_wheel_joints)
            right = tuple(names[n] for n in spec.right_wheel_joints)
        except KeyError as err:
            raise TravlibError(f"robot {spec.name!r}: URDF has no joint {err}") from None
        c.changeDynamics(body, -1, lateralFriction=spec.chassis_friction,
                         activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING)
        contact = {}
        if spec.wheel_contact_stiffness_npm is not None:
            contact = {"contactStiffness": spec.wheel_contact_stiffness_npm,
                       "contactDamping": spec.wheel_contact_damping_nspm}
        for j in left + right:                           # wheel frame: y is the axle
            c.changeDynamics(body, j, lateralFriction=spec.wheel_friction,
                             anisotropicFriction=[1.0, spec.wheel_lateral_friction_ratio, 1.0], **contact)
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
        if max(abs(wl), abs(wr)) > limit:
            raise TravlibError(f"wheel speed {max(abs(wl), abs(wr)):.3g} rad/s is above robot "
                               f"{robot.spec.name!r}'s limit of {limit} rad/s")
        joints = list(robot.left_joints + robot.right_joints)
        speeds = [wl] * len(robot.left_joints) + [wr] * len(robot.right_joints)
        self.client.setJointMotorControlArray(
            robot.body, joints, pybullet.VELOCITY_CONTROL, targetVelocities=speeds,
            forces=[robot.spec.max_wheel_torque_nm] * len(joints))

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
