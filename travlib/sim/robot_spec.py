"""What a robot is: :class:`RobotSpec` (geometry, drive, tyres, URDF) and the registry :data:`ROBOTS`
(the Pioneer 3-AT as the paper's authors simulated it).

Robot frame: ``x`` forward, ``y`` to the left, ``z`` up; the base link's origin
(which is also its centre of mass) is the chassis centre, midway between the axles.
A robot with yaw 0 in the world faces the world's ``+x`` (see :mod:`travlib.heightmap`
for the world frame). Robot files are :mod:`travlib.sim.robot_files`; names and files are
resolved by :func:`travlib.sim.robots.get_robot`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..config import from_plain_dict, to_dict
from ..errors import TravlibError

__all__ = ["DESCRIPTIVE_FIELDS", "P3AT", "ROBOTS", "WHEEL_SHAPES", "RobotSpec", "recorded_robot",
           "require_same_robot", "robot_of_card"]

#: Fields that name or describe a robot rather than make it behave: :meth:`RobotSpec.differences` leaves
#: them out (its own URDF is compared by ``urdf_sha256``, not by where the file lies).
DESCRIPTIVE_FIELDS = ("name", "description", "sources", "urdf_file")

#: Wheel collision shapes a generated URDF may use (:mod:`travlib.sim.urdf`).
WHEEL_SHAPES = ("cylinder", "sphere_ring")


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

    def __post_init__(self) -> None:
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
        if 4 * self.wheel_mass_kg >= self.mass_kg:
            raise TravlibError(f"robot {self.name!r}: four wheels of {self.wheel_mass_kg} kg weigh more than "
                               f"the robot's {self.mass_kg} kg")
        if self.ground_clearance_m >= self.height_m:
            raise TravlibError(f"robot {self.name!r}: ground_clearance_m {self.ground_clearance_m} "
                               "is not below "
                               f"height_m {self.height_m}")
        if not self.left_wheel_joints or not self.right_wheel_joints:
            raise TravlibError(f"robot {self.name!r}: needs wheel joints on both sides")

    @property
    def footprint_radius_m(self) -> float:
        """Half-diagonal of the footprint [m]: the robot fits in a disc this wide."""
        return 0.5 * math.hypot(self.length_m, self.width_m)

    @property
    def chassis_mass_kg(self) -> float:
        """Mass of the chassis [kg]: the total less the wheels."""
        return self.mass_kg - 4 * self.wheel_mass_kg

    def nominal_turn_rate_radps(self, wheel_speed_mps: float) -> float:
        """Yaw rate [rad/s] of a turn in place with tyre surface speeds ``+-wheel_speed_mps``
        if the wheels did not slip (skid steering makes the real rate lower)."""
        return 2.0 * wheel_speed_mps / self.track_width_m

    def differences(self, other: RobotSpec) -> list[str]:
        """The fields in which ``other`` behaves differently (:data:`DESCRIPTIVE_FIELDS` left out)."""
        a, b = self.to_dict(), other.to_dict()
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

#: Registry of robots by name.
ROBOTS: dict[str, RobotSpec] = {P3AT.name: P3AT}
