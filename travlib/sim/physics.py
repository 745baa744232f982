"""Physics settings of a run: :class:`PhysicsConfig` (production defaults,
:meth:`PhysicsConfig.reference` for the high-fidelity ones they are checked against).

Plain values only (no pybullet): run configs, dataset specs and robot files hold it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..config import OMIT_IF_NONE, from_plain_dict, to_dict
from ..errors import TravlibError, require_positive
from ..robot_spec import WHEEL_SHAPES

__all__ = ["PhysicsConfig"]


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
    friction_cone : bool or None
        Bullet's friction model of a contact (pybullet's ``enableConeFriction``): ``None`` or
        ``True`` its default, the friction cone; ``False`` the two-direction friction pyramid.
        With the cone, the P3-AT's tyres (anisotropic friction) steer according to the robot's
        heading in the *world*: on smooth flat ground, with its sides' tyre speeds 0.33 : 1, it
        turns at 0.93 of the no-slip rate heading 15 degrees and at 0.17 heading 75 (a 90-degree
        period: the friction directions are the world's axes; bullet3 issue 2590), where the
        pyramid gives 0.63 to 0.79 (``benchmarks/steering_candidates.py``, chapter 4). ``None``
        keeps the hashes of the configs made before the field existed; a
        :class:`~travlib.sim.run_config.RunConfig` fills it with its robot's own model
        (:class:`~travlib.robot_spec.RobotSpec` ``friction_cone``: the Husky's is the pyramid).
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
    friction_cone: bool | None = field(default=None, metadata={OMIT_IF_NONE: True})

    def __post_init__(self) -> None:
        for name in ("timestep_s", "settle_timestep_s", "contact_breaking_threshold_m"):
            require_positive(getattr(self, name), f"PhysicsConfig.{name}")
        for name in ("crop_margin_m", "ground_roughness_m", "ground_texture_length_m"):
            require_positive(getattr(self, name), f"PhysicsConfig.{name}", allow_zero=True)
        for name in ("heightfield_downsample", "crop_tile_cells"):
            require_positive(getattr(self, name), f"PhysicsConfig.{name}", integer=True)
        if int(self.solver_iterations) < 1:
            raise TravlibError(f"solver_iterations must be >= 1, got {self.solver_iterations}")
        if self.wheel_shape not in WHEEL_SHAPES:
            raise TravlibError(f"unknown wheel_shape {self.wheel_shape!r}; "
                               f"known: {', '.join(WHEEL_SHAPES)}")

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
        """Plain JSON-able data (:func:`travlib.config.to_dict`, the one serialiser of configs);
        :meth:`from_dict` reads it back."""
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict) -> PhysicsConfig:
        """Inverse of :meth:`to_dict`; unknown keys are an error."""
        return from_plain_dict(cls, data)
