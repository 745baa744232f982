"""What a robot is: :class:`RobotSpec` (geometry, drive, tyres, URDF), :class:`RobotScale` (what
travlib asks of it, scaled to its size) and the registry :data:`ROBOTS`: the Pioneer 3-AT as the
paper's authors simulated it, and a Clearpath Husky, a larger skid-steer.

Robot frame: ``x`` forward, ``y`` to the left, ``z`` up; the base link's origin
(which is also its centre of mass) is the chassis centre, midway between the axles.
A robot with yaw 0 in the world faces the world's ``+x`` (see :mod:`travlib.heightmap`
for the world frame). Robot files are :mod:`travlib.sim.robot_files`; names and files are
resolved by :func:`travlib.sim.robots.get_robot`; a robot's patch is
:meth:`travlib.patches.PatchConfig.for_robot`.

This module is part of the ground (it imports only :mod:`travlib.config` and
:mod:`travlib.errors`), so that every default that belongs to a robot (the patch, the smallest
map, a drawn robot's size) is the default robot's, read from here; ``travlib.robot_spec``
names the same objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from .config import OMIT_IF_NONE, from_plain_dict, to_dict
from .errors import TravlibError

__all__ = ["DEFAULT_ROBOT", "DESCRIPTIVE_FIELDS", "DRIVES", "HUSKY", "P3AT", "ROBOTS", "SCALE_RULES",
           "TYRE_CANDIDATES", "WHEEL_SHAPES", "RobotScale", "RobotSpec", "map_robot", "map_robot_spec",
           "recorded_robot", "require_same_robot", "robot_of_card"]

#: Fields that name or describe a robot rather than make it behave: :meth:`RobotSpec.differences` leaves
#: them out (its own URDF is compared by ``urdf_sha256``, not by where the file lies).
DESCRIPTIVE_FIELDS = ("name", "description", "sources", "urdf_file")

#: Wheel collision shapes a generated URDF may use (:mod:`travlib.sim.urdf`).
WHEEL_SHAPES = ("cylinder", "sphere_ring")

#: Drives a generated URDF may have: ``skid_steer`` (four wheels on two axles, the default) or
#: ``differential`` (two drive wheels on one axle and a ball caster, :mod:`travlib.sim.urdf`).
DRIVES = ("skid_steer", "differential")

_SKID_JOINTS = (("front_left_wheel_joint", "rear_left_wheel_joint"),
                ("front_right_wheel_joint", "rear_right_wheel_joint"))


#: How :class:`RobotScale`'s values follow from a robot's size when its file does not set them (one line
#: each; :meth:`RobotSpec.scaled` applies them). ``L`` is ``length_m``. The paper chose its numbers for a
#: 0.5 m robot (the P3-AT): a 1.2 m patch, 0.15 m/s, ``d = 0.12 m`` within ``T = 1 s``, starts on
#: ground whose spread is at most 0.15 m and an 18 cm planning grid; the rules keep those proportions,
#: so that a robot twice as long sees twice the terrain, drives twice as fast and is judged over the
#: same fraction of its own length in the same time.
SCALE_RULES = {
    "patch_px": "60 (the paper's CNN input)",
    "patch_side_m": "2.4 L, rounded to whole millimetre pixels",
    "drive_speed_mps": "0.3 L per second",
    "horizon_s": "the time to drive 0.3 L at drive_speed_mps",
    "threshold_m": "0.8 of what drive_speed_mps covers in horizon_s",
    "edge_margin_m": "patch_side_m / sqrt(2), rounded up to the centimetre",
    "start_max_spread_m": "0.3 L",
    "stop_site_radius_m": "0.5 L",
    "plan_spacing_m": "1.5 threshold_m",
}


@dataclass(frozen=True)
class RobotScale:
    """What travlib asks of a robot, at the robot's size: its patch, its drive, its label, where its
    runs may start and its planning grid. A ``None`` value follows from the robot's dimensions by
    :data:`SCALE_RULES` (:meth:`RobotSpec.scaled` gives every value); a robot file sets any of them in
    its ``[scale]`` table.

    Parameters
    ----------
    patch_px : int
        Pixels on a side of the robot-centred patch (the classifier's input).
    patch_side_m : float
        Side of the patch [m] (:class:`travlib.patches.PatchConfig`).
    drive_speed_mps : float
        Commanded tyre speed of straight runs and of turns in place [m/s] (``RunConfig.speed_mps``).
    horizon_s, threshold_m : float
        The label's ``T`` [s] and ``d`` [m] (:class:`travlib.sim.labels.LabelConfig`).
    edge_margin_m : float
        Closest a run's centre comes to the map's border or unknown terrain [m]
        (``RunConfig.edge_margin_m``; at least ``patch_side_m / sqrt(2)``).
    start_max_spread_m : float
        Largest spread of the terrain under the footprint at a start pose [m]
        (``RunConfig.start_max_spread_m``).
    stop_site_radius_m : float
        Radius of a stop site [m] (``LabelConfig.stop_site_radius_m``).
    plan_spacing_m : float
        Spacing of the planning graph's positions [m] (:class:`travlib.plan.GraphConfig`).
    """

    patch_px: int | None = None
    patch_side_m: float | None = None
    drive_speed_mps: float | None = None
    horizon_s: float | None = None
    threshold_m: float | None = None
    edge_margin_m: float | None = None
    start_max_spread_m: float | None = None
    stop_site_radius_m: float | None = None
    plan_spacing_m: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                                  or not (v > 0 and math.isfinite(v))):
                raise TravlibError(f"robot scale {f.name} must be a positive number, got {v!r}")
        if self.patch_px is not None and (int(self.patch_px) != self.patch_px or self.patch_px < 2):
            raise TravlibError(f"robot scale patch_px must be an integer >= 2, got {self.patch_px!r}")

    def given(self) -> dict:
        """The values set (not ``None``)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None}


def _scaled(spec: RobotSpec) -> RobotScale:
    """Every value of ``spec.scale``, the unset ones by :data:`SCALE_RULES`."""
    given = spec.scale.given() if spec.scale is not None else {}
    length = spec.length_m
    px = int(given.get("patch_px", 60))
    side = given.get("patch_side_m", round(round(2.4 * length / (px * 1e-3)) * px * 1e-3, 6))
    speed = given.get("drive_speed_mps", round(0.3 * length, 4))
    horizon = given.get("horizon_s", round(0.3 * length / speed, 3))
    threshold = given.get("threshold_m", round(0.8 * speed * horizon, 4))
    return RobotScale(
        patch_px=px, patch_side_m=side, drive_speed_mps=speed, horizon_s=horizon, threshold_m=threshold,
        edge_margin_m=given.get("edge_margin_m", math.ceil(round(100 * side / math.sqrt(2.0), 6)) / 100),
        start_max_spread_m=given.get("start_max_spread_m", round(0.3 * length, 4)),
        stop_site_radius_m=given.get("stop_site_radius_m", round(0.5 * length, 4)),
        plan_spacing_m=given.get("plan_spacing_m", round(1.5 * threshold, 4)),
    )


@dataclass(frozen=True)
class RobotSpec:
    """Geometry, drive, tyres and URDF of one skid-steer robot.

    Parameters
    ----------
    name : str
        Registry key or the robot file's name, e.g. ``"p3at"``.
    description : str
        One line on what the model follows.
    mass_kg : float
        Total mass [kg] (chassis plus wheels).
    length_m, width_m, height_m : float
        Overall size [m] along the robot's x, y, z (footprint and height; the width
        spans the outer faces of the wheels, the height the top of the chassis).
    wheel_radius_m, wheel_width_m : float
        Radius and width of the simulated tyre [m] (its collision shape; the drive
        commands ``speed / wheel_radius_m``).
    track_width_m : float
        Lateral distance between the left and right wheel centres [m].
    wheelbase_m : float
        Longitudinal distance between the front and rear axles [m].
    base_height_m : float
        Height of the base origin (the centre of mass) above flat ground when the robot
        rests on it [m].
    ground_clearance_m : float
        Height of the chassis underside above flat ground [m].
    max_wheel_torque_nm : float
        Torque limit of each wheel motor [N m] (the velocity controller's force).
    max_wheel_speed_radps : float
        Wheel speed limit [rad/s]; commands above it are refused.
    wheel_friction : float
        Coulomb friction coefficient of the tyres (pybullet combines it with the
        ground's by multiplication; travlib's ground has 1.0).
    wheel_lateral_friction_ratio : float
        Friction along the axle relative to ``wheel_friction`` (Bullet's anisotropic
        friction in the wheel frame): real tyres skid sideways more easily than they
        slip along their rolling direction, which is what lets a skid-steer robot turn.
    left_wheel_joints, right_wheel_joints : tuple of str
        URDF joint names of the wheels on each side; positive joint velocity drives the
        robot forward.
    body_width_m : float
        Width of the chassis body between the wheels [m] (generated URDF).
    plate_width_m : float
        Width of the top plate above the wheels [m] (generated URDF).
    wheel_mass_kg : float
        Mass of one wheel [kg] (generated URDF; the chassis has the rest).
    chassis_friction : float
        Friction coefficient of the chassis where it scrapes the ground.
    wheel_contact_stiffness_npm, wheel_contact_damping_nspm : float or None
        A compliant tyre-ground contact (Bullet's contact stiffness [N/m] and damping
        [N s/m]); ``None``: Bullet's rigid contact.
    urdf_file : str or None
        Absolute path of the robot's own URDF; ``None``: generated from the dimensions
        (:func:`travlib.sim.urdf.robot_urdf`).
    urdf_sha256 : str or None
        Digest of ``urdf_file`` when it was read (so that a cache key sees an edit).
    sources : str
        Where the figures come from (free text, kept in dataset and model metadata).
    drive : str or None
        One of :data:`DRIVES` (``None``: ``skid_steer``). A ``differential`` robot has its two drive
        wheels at ``x = +wheelbase_m / 2`` (joints ``left_wheel_joint``, ``right_wheel_joint`` unless
        named) and a ball caster at ``x = -wheelbase_m / 2``.
    caster_radius_m : float or None
        Radius of a differential robot's ball caster [m] (``None``: half the wheel radius); it
        touches the ground without friction (it rolls in every direction).
    scale : RobotScale or None
        What travlib asks of the robot (patch, drive speed, label, starts, planning grid) where it
        departs from :data:`SCALE_RULES`; ``None``: all by the rules (:meth:`scaled` gives the values).
    friction_cone : bool or None
        The friction model of the robot's runs where the physics leaves it open
        (:class:`~travlib.sim.physics.PhysicsConfig` ``friction_cone`` ``None``;
        :class:`~travlib.sim.run_config.RunConfig` fills it in): ``False`` Bullet's friction
        pyramid, ``None`` or ``True`` pybullet's default cone, under which tyres with anisotropic
        friction steer according to the robot's heading in the world (``PhysicsConfig``'s docstring,
        chapter 4). A tyre's friction is grounded under one model: the P3-AT's was fitted under the
        cone, so it keeps it until it is fitted again.
    """

    name: str
    description: str
    mass_kg: float
    length_m: float
    width_m: float
    height_m: float
    wheel_radius_m: float
    wheel_width_m: float
    track_width_m: float
    wheelbase_m: float
    base_height_m: float
    ground_clearance_m: float
    max_wheel_torque_nm: float
    max_wheel_speed_radps: float
    wheel_friction: float
    wheel_lateral_friction_ratio: float
    left_wheel_joints: tuple[str, ...] = ("front_left_wheel_joint", "rear_left_wheel_joint")
    right_wheel_joints: tuple[str, ...] = ("front_right_wheel_joint", "rear_right_wheel_joint")
    body_width_m: float = 0.27
    plate_width_m: float = 0.38
    wheel_mass_kg: float = 0.5
    chassis_friction: float = 0.5
    wheel_contact_stiffness_npm: float | None = None
    wheel_contact_damping_nspm: float | None = None
    urdf_file: str | None = None
    urdf_sha256: str | None = None
    sources: str = ""
    drive: str | None = field(default=None, metadata={OMIT_IF_NONE: True})
    caster_radius_m: float | None = field(default=None, metadata={OMIT_IF_NONE: True})
    scale: RobotScale | None = field(default=None, metadata={OMIT_IF_NONE: True})
    friction_cone: bool | None = field(default=None, metadata={OMIT_IF_NONE: True})

    def __post_init__(self) -> None:
        if self.friction_cone is not None and not isinstance(self.friction_cone, bool):
            raise TravlibError(f"robot {self.name!r}: friction_cone must be true, false or empty, "
                               f"got {self.friction_cone!r}")
        if self.drive not in (None, *DRIVES):
            raise TravlibError(f"robot {self.name!r}: drive must be one of {', '.join(DRIVES)}, "
                               f"got {self.drive!r}")
        if self.drive == "differential":
            if (tuple(self.left_wheel_joints), tuple(self.right_wheel_joints)) == _SKID_JOINTS:
                object.__setattr__(self, "left_wheel_joints", ("left_wheel_joint",))
                object.__setattr__(self, "right_wheel_joints", ("right_wheel_joint",))
            if self.caster_radius_m is not None and not (isinstance(self.caster_radius_m, (int, float))
                                                         and 0 < self.caster_radius_m < self.height_m):
                raise TravlibError(f"robot {self.name!r}: caster_radius_m must be positive and below the "
                                   f"robot's height, got {self.caster_radius_m!r}")
        elif self.caster_radius_m is not None:
            raise TravlibError(f"robot {self.name!r}: caster_radius_m is for a differential drive")
        if isinstance(self.scale, dict):
            data = {k: v for k, v in self.scale.items() if k != "__type__"}
            known = {f.name for f in fields(RobotScale)}
            if set(data) - known:
                raise TravlibError(f"robot {self.name!r}: unknown [scale] keys "
                                   f"{', '.join(sorted(set(data) - known))} "
                                   f"(known: {', '.join(sorted(known))})")
            object.__setattr__(self, "scale", RobotScale(**data) if data else None)
        for f in ("left_wheel_joints", "right_wheel_joints"):
            v = getattr(self, f)
            if isinstance(v, (list, str)):
                object.__setattr__(self, f, (v,) if isinstance(v, str) else tuple(v))
        positive = ("mass_kg", "length_m", "width_m", "height_m", "wheel_radius_m", "wheel_width_m",
                    "track_width_m", "wheelbase_m", "base_height_m", "max_wheel_torque_nm",
                    "max_wheel_speed_radps", "wheel_friction", "wheel_lateral_friction_ratio",
                    "body_width_m", "plate_width_m", "wheel_mass_kg")
        for f in positive:
            v = getattr(self, f)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not (v > 0 and math.isfinite(v)):
                raise TravlibError(f"robot {self.name!r}: {f} must be a positive number, got {v!r}")
        for f in ("ground_clearance_m", "chassis_friction"):
            v = getattr(self, f)
            if not isinstance(v, (int, float)) or not (v >= 0 and math.isfinite(v)):
                raise TravlibError(f"robot {self.name!r}: {f} must be a number >= 0, got {v!r}")
        for f in ("wheel_contact_stiffness_npm", "wheel_contact_damping_nspm"):
            v = getattr(self, f)
            if v is not None and not (isinstance(v, (int, float)) and v > 0 and math.isfinite(v)):
                raise TravlibError(f"robot {self.name!r}: {f} must be positive or empty, got {v!r}")
        if (self.wheel_contact_stiffness_npm is None) != (self.wheel_contact_damping_nspm is None):
            raise TravlibError(f"robot {self.name!r}: give both wheel_contact_stiffness_npm and "
                               "wheel_contact_damping_nspm, or neither")
        if self.n_wheels * self.wheel_mass_kg >= self.mass_kg:
            raise TravlibError(f"robot {self.name!r}: {self.n_wheels} wheels of {self.wheel_mass_kg} kg "
                               f"weigh more than the robot's {self.mass_kg} kg")
        if self.ground_clearance_m >= self.height_m:
            raise TravlibError(f"robot {self.name!r}: ground_clearance_m {self.ground_clearance_m} "
                               "is not below "
                               f"height_m {self.height_m}")
        if not self.left_wheel_joints or not self.right_wheel_joints:
            raise TravlibError(f"robot {self.name!r}: needs wheel joints on both sides")

    @property
    def scaled(self) -> RobotScale:
        """Every value of what travlib asks of this robot (:class:`RobotScale`): ``scale``'s own, the
        rest by :data:`SCALE_RULES`."""
        return _scaled(self)

    def with_scale(self, **values) -> RobotSpec:
        """A copy whose ``scale`` sets ``values`` (others kept)."""
        given = self.scale.given() if self.scale is not None else {}
        return replace(self, scale=RobotScale(**{**given, **values}))

    @property
    def footprint_radius_m(self) -> float:
        """Half-diagonal of the footprint [m]: the robot fits in a disc this wide."""
        return 0.5 * math.hypot(self.length_m, self.width_m)

    @property
    def chassis_mass_kg(self) -> float:
        """Mass of the chassis [kg]: the total less the wheels."""
        return self.mass_kg - self.n_wheels * self.wheel_mass_kg

    @property
    def n_wheels(self) -> int:
        """Wheels of the generated URDF: 4 (skid-steer) or 2 (differential, plus the caster)."""
        return 2 if self.drive == "differential" else 4

    @property
    def caster_m(self) -> float:
        """Radius of the ball caster [m] (differential drive)."""
        return float(self.caster_radius_m if self.caster_radius_m is not None else self.wheel_radius_m / 2)

    def nominal_turn_rate_radps(self, wheel_speed_mps: float) -> float:
        """Yaw rate [rad/s] of a turn in place with tyre surface speeds ``+-wheel_speed_mps``
        if the wheels did not slip (skid steering makes the real rate lower)."""
        return 2.0 * wheel_speed_mps / self.track_width_m

    def differences(self, other: RobotSpec) -> list[str]:
        """The fields in which ``other`` behaves differently (:data:`DESCRIPTIVE_FIELDS` left out)."""
        a, b = self.to_dict(), other.to_dict()
        a["scale"], b["scale"] = to_dict(self.scaled), to_dict(other.scaled)
        return [k for k in a if k not in DESCRIPTIVE_FIELDS and a[k] != b.get(k)]

    def to_dict(self) -> dict:
        """Plain dict of the fields, the keys of a robot file (:func:`travlib.config.to_dict` without
        its type tag)."""
        out = to_dict(self)
        out.pop("__type__")
        return out

    @classmethod
    def from_dict(cls, data: dict) -> RobotSpec:
        """A spec from :meth:`to_dict`'s output (a ``__type__`` key is ignored); unknown keys are an error."""
        return from_plain_dict(cls, data)


def recorded_robot(dataset_config: dict | None) -> RobotSpec | None:
    """The robot a dataset's config (its ``meta["config"]``, or a card's ``spec`` of it) records in
    ``["run"]["robot"]``, a robot file's values included; ``None`` when it records only a name."""
    recorded = ((dataset_config or {}).get("run") or {}).get("robot")
    return RobotSpec.from_dict(recorded) if isinstance(recorded, dict) else None


def robot_of_card(card: dict | None) -> RobotSpec | None:
    """The robot a model card's training data was simulated with (:func:`recorded_robot` of each
    ``card["training"]["datasets"][i]["spec"]``), or ``None`` when the card does not say."""
    for d in ((card or {}).get("training") or {}).get("datasets") or []:
        spec = recorded_robot(d.get("spec"))
        if spec is not None:
            return spec
    return None


def map_robot(tmap) -> RobotSpec | str | None:
    """The robot a traversability map was made for: its model card's (:func:`robot_of_card`, a robot
    file's values included), else the registered robot the card names; ``None`` when the map has no
    card."""
    card = ((getattr(tmap, "cards", None) or {}).get("model")) or {}
    if not card:
        return None
    spec = robot_of_card(card)
    if spec is not None:
        return spec
    name = card.get("robot")
    return ROBOTS.get(name, name) if isinstance(name, str) else None


def map_robot_spec(tmap) -> RobotSpec:
    """:func:`map_robot` as a spec: the default robot's for a map (or ``None``) that names no robot, or
    one not registered here."""
    robot = map_robot(tmap) if tmap is not None else None
    return robot if isinstance(robot, RobotSpec) else ROBOTS.get(robot, ROBOTS[DEFAULT_ROBOT])


def require_same_robot(have: RobotSpec | str, want: RobotSpec, what: str) -> None:
    """Raise a one-line :class:`TravlibError` unless ``have`` (a spec, or only a name when that is all
    ``what`` records) is the robot ``want`` (``--robot``): the same name and no field that behaves
    differently (:meth:`RobotSpec.differences`)."""
    name = have if isinstance(have, str) else have.name
    diff = [] if isinstance(have, str) else have.differences(want)
    if name != want.name or diff:
        extra = f" (they differ in {', '.join(diff[:4])}{' ...' if len(diff) > 4 else ''})" if diff else ""
        raise TravlibError(f"{what} is for robot {name!r}, not for --robot {want.name!r}{extra}")


#: The simulated Pioneer 3-AT: the paper's robot as its authors simulated it.
#:
#: Sources (also in ``sources``): the paper (49 x 50 x 29 cm); the P3-AT datasheet (12 kg,
#: 21.5 cm tyres, 50.8 x 49.7 x 27.7 cm, 0.7 m/s, maximum traversable grade 35 %); the
#: Webots ``Pioneer3at`` model (axles at x = +-0.133 m, wheels at y = +-0.197 m); the authors'
#: Gazebo model (romarcg/traversability_estimation, ``description/urdf/pioneer3at.urdf.xacro``):
#: collision tyres of 8.5 cm radius and 5 cm width (the tyre mesh scaled by 0.77), axles at
#: +0.135 / -0.134 m, track 0.394 m, tyre friction 1.
#:
#: The tyres are the authors' collision tyres, not the datasheet's 21.5 cm: held against the
#: authors' own published Gazebo runs (``travlib replay``, chapter 4), travlib's robot with
#: 21.5 cm tyres bridged the holes that stopped theirs (holes1: 2 % of samples non-traversable
#: against Gazebo's 42 %) and crossed the paper's 6 cm bar head-on in half the trials, which the
#: real robot never did. The chassis sits 2.25 cm lower with the smaller tyres (clearance
#: 5.75 cm, top at 26.75 cm).
#:
#: Drive and tyres, measured on chapter 2's strips and the Bars map with the ground texture of
#: ``PhysicsConfig`` (3 mm): at 2.0 N m per wheel and tyre friction 1 the robot climbs a 3 cm step
#: from every one of 9 start poses, crosses the paper's 6 cm x 6 cm bar head-on in 2 of 20 trials
#: and with one wheel side on it in 21 of 30 (the paper's real robot: never head-on, about half the
#: time with one wheel); at 2.5 N m it crossed the bar head-on in half. A lateral friction ratio of
#: 0.4 lets it turn in place on the textured ground in 15 of 16 trials (at 0.5: 5 in 6; at 0.3,
#: all, but a 3 cm step then stopped it in 8 of 9), at 70 to 100 degrees in the 4.1 s window (the
#: datasheet's 140 deg/s at 0.7 m/s, 69 % of the no-slip rate, is about 125 degrees).
P3AT = RobotSpec(
    name="p3at",
    description="Pioneer 3-AT as the paper simulated it: four-wheel skid-steer, 12 kg, 17 cm collision tyres",
    mass_kg=12.0,
    length_m=0.50,
    width_m=0.444,
    height_m=0.2675,
    wheel_radius_m=0.085,
    wheel_width_m=0.05,
    track_width_m=0.394,
    wheelbase_m=0.268,
    base_height_m=0.1375,
    ground_clearance_m=0.0575,
    max_wheel_torque_nm=2.0,
    max_wheel_speed_radps=8.0,
    wheel_friction=1.0,
    wheel_lateral_friction_ratio=0.4,
    body_width_m=0.27,
    plate_width_m=0.38,
    wheel_mass_kg=0.5,
    chassis_friction=0.5,
    sources="paper (49 x 50 x 29 cm); P3-AT datasheet (12 kg, 0.7 m/s); Webots Pioneer3at (axles, track); "
            "authors' Gazebo model romarcg/traversability_estimation pioneer3at.urdf.xacro (collision tyres "
            "r 0.085 m x 0.05 m, friction 1); torque and lateral friction set by the paper's bar test, "
            "a 3 cm "
            "step and turning in place (chapter 4)",
)

#: Tyres ``travlib fit-robot``'s ``wheel`` parameter tries (radius, width) [m]: the P3-AT's two
#: sourced tyres, the authors' Gazebo collision tyre and the datasheet's, and (``None``) the sphere
#: ring of the robot's own tyre.
TYRE_CANDIDATES = {"gazebo": (P3AT.wheel_radius_m, P3AT.wheel_width_m), "datasheet": (0.1075, 0.095),
                   "sphere_ring": None}

#: A Clearpath Husky A200: a four-wheel skid-steer twice the P3-AT's length and nearly five times its
#: mass, on pneumatic tyres of twice the radius with more than twice the ground clearance.
#:
#: Sources (also in ``sources``): Clearpath's ROS description (husky/husky, ``husky_description/urdf/
#: husky.urdf.xacro`` and ``wheel.urdf.xacro``, BSD): chassis 0.9874 x 0.5709 x 0.2475 m with its bottom
#: 3.28 cm below the axles (clearance 0.1651 - 0.0328 = 13.2 cm, the datasheet's 130 mm), wheelbase
#: 0.512 m, track 0.5708 m, tyres of 0.1651 m radius and 0.1143 m width (overall width 0.685 m, the
#: datasheet's 670 mm), chassis 46.03 kg with its centre of mass 6.2 cm above the chassis bottom,
#: wheels 2.637 kg each (56.6 kg in all; the datasheet says 50 kg); the datasheet's top speed of
#: 1.0 m/s (6.06 rad/s at the wheel).
#:
#: Chosen, not sourced (no recorded Husky runs to fit them to, as chapter 4 fits the P3-AT): the tyres
#: are pneumatic, so their contact is compliant (1e4 N/m, 700 N s/m: a quarter of the robot's weight
#: sags a tyre by 1.4 cm); the torque is 30 N m per wheel; friction and lateral ratio are the P3-AT's.
#: Measured on chapter 2's strips: with the P3-AT's torque-to-weight-and-tyre ratio (18 N m) and rigid
#: tyres the robot climbs a 5 cm step and stalls at 8 cm, its rear wheels unable to follow the front
#: ones up (traction-limited: 60 N m does not help, tyre friction 1.3 does); with the compliant tyres
#: and 30 N m it climbs a 10 cm step (a kerb, which a Husky is sold to climb) and stalls at 15 cm.
#: Its runs use Bullet's friction pyramid (``friction_cone=False``): under pybullet's default cone its
#: anisotropic tyres steer according to the world heading (chapter 4) and it turned 70 to 80 degrees in
#: place within its 3.0 s turn window and stalled on a 35 degree ramp; with the pyramid it turns 90 to
#: 107 degrees and climbs 35 degrees (tyre friction 1 holds it up to 45), the rest of chapter 2's table
#: unchanged.
#: The chassis body between the wheels is 0.42 m wide (the wheels' inner faces are 0.456 m apart) and
#: its top plate spans the fenders (0.67 m).
HUSKY = RobotSpec(
    name="husky",
    description="Clearpath Husky A200 class: four-wheel skid-steer, 57 kg, 33 cm tyres, 13 cm clearance",
    mass_kg=56.58,
    length_m=0.9874,
    width_m=0.685,
    height_m=0.38,
    wheel_radius_m=0.1651,
    wheel_width_m=0.1143,
    track_width_m=0.5708,
    wheelbase_m=0.512,
    base_height_m=0.194,
    ground_clearance_m=0.1323,
    max_wheel_torque_nm=30.0,
    max_wheel_speed_radps=6.06,
    wheel_friction=1.0,
    wheel_lateral_friction_ratio=0.4,
    body_width_m=0.42,
    plate_width_m=0.67,
    wheel_mass_kg=2.637,
    chassis_friction=0.5,
    wheel_contact_stiffness_npm=1.0e4,
    wheel_contact_damping_nspm=700.0,
    friction_cone=False,
    sources="Clearpath husky_description husky.urdf.xacro / wheel.urdf.xacro (chassis 0.9874 x 0.5709 x "
            "0.2475 m, wheelbase 0.512 m, track 0.5708 m, tyres r 0.1651 m x 0.1143 m, masses 46.03 + 4 x "
            "2.637 kg); Husky A200 datasheet (130 mm clearance, 670 mm width, 1.0 m/s); chosen, not fitted: "
            "30 N m per wheel, compliant pneumatic tyres (1e4 N/m), tyre friction as the P3-AT's, "
            "Bullet's friction pyramid (chapters 2 and 4)",
)

#: Registry of robots by name.
ROBOTS: dict[str, RobotSpec] = {P3AT.name: P3AT, HUSKY.name: HUSKY}

#: The robot of a config that names none (the paper's).
DEFAULT_ROBOT = P3AT.name
