"""Robot models: the :class:`RobotSpec` registry and the shipped URDF files.

A robot is chosen by name from :data:`ROBOTS`; adding one means adding a URDF
under ``travlib/sim/robots/`` and a :class:`RobotSpec` entry, no code. URDF
files are read through :mod:`importlib.resources`, never from the working
directory.

Robot frame: ``x`` forward, ``y`` to the left, ``z`` up; the base link's origin
(which is also its centre of mass) is the chassis centre, midway between the
axles. A robot with yaw 0 in the world faces the world's ``+x``
(see :mod:`travlib.heightmap` for the world frame).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import resources

from ..errors import TravlibError

#: Package and folder holding the URDF files (``travlib/sim/robots/``).
URDF_PACKAGE = "travlib.sim"
URDF_FOLDER = "robots"

#: Wheel collision shapes a robot may offer (see ``RobotSpec.urdf_by_wheel_shape``).
WHEEL_SHAPES = ("cylinder", "sphere_ring")


@dataclass(frozen=True)
class RobotSpec:
    """Geometry, drive and the URDF resources of one skid-steer robot.

    Parameters
    ----------
    name : str
        Registry key, e.g. ``"p3at"``.
    urdf_by_wheel_shape : tuple of (str, str)
        ``(wheel_shape, resource)`` pairs: the URDF file (inside
        ``travlib/sim/robots/``) to load for each wheel collision shape in
        :data:`WHEEL_SHAPES`; the robots are otherwise identical.
    description : str
        One line on what the model follows.
    mass_kg : float
        Total mass [kg] (chassis plus wheels, as in the URDF).
    length_m, width_m, height_m : float
        Overall size [m] along the robot's x, y, z (footprint and height).
    wheel_radius_m, wheel_width_m : float
        Tyre radius and width [m].
    track_width_m : float
        Lateral distance between the left and right wheel centres [m].
    wheelbase_m : float
        Longitudinal distance between the front and rear axles [m].
    base_height_m : float
        Height of the base origin above flat ground when the robot rests on it [m].
    ground_clearance_m : float
        Height of the chassis underside above flat ground [m].
    max_wheel_torque_nm : float
        Torque limit of each wheel motor [N m] (the velocity controller's force).
    max_wheel_speed_radps : float
        Wheel speed limit [rad/s]; commands above it are refused.
    wheel_friction : float
        Coulomb friction coefficient of the tyres (pybullet combines it with
        the ground's by multiplication; travlib's ground has 1.0).
    wheel_lateral_friction_ratio : float
        Friction along the axle relative to ``wheel_friction`` (Bullet's
        anisotropic friction in the wheel frame): real tyres skid sideways more
        easily than they slip along their rolling direction, which is what lets
        a skid-steer robot turn.
    left_wheel_joints, right_wheel_joints : tuple of str
        URDF joint names of the wheels on each side; positive joint velocity
        drives the robot forward.
    """

    name: str
    urdf_by_wheel_shape: tuple[tuple[str, str], ...]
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
    left_wheel_joints: tuple[str, ...]
    right_wheel_joints: tuple[str, ...]

    @property
    def wheel_shapes(self) -> tuple[str, ...]:
        """Wheel collision shapes this robot ships a URDF for."""
        return tuple(shape for shape, _ in self.urdf_by_wheel_shape)

    @property
    def footprint_radius_m(self) -> float:
        """Half-diagonal of the footprint [m]: the robot fits in a disc this wide."""
        return 0.5 * math.hypot(self.length_m, self.width_m)

    def urdf_resource(self, wheel_shape: str = "cylinder") -> str:
        """File name (inside ``travlib/sim/robots``) of the URDF for ``wheel_shape``."""
        for shape, resource in self.urdf_by_wheel_shape:
            if shape == wheel_shape:
                return resource
        raise TravlibError(
            f"robot {self.name!r} has no URDF with {wheel_shape!r} wheels; "
            f"it has: {', '.join(self.wheel_shapes)}")

    def nominal_turn_rate_radps(self, wheel_speed_mps: float) -> float:
        """Yaw rate [rad/s] of a turn in place with tyre surface speeds ``+-wheel_speed_mps``
        if the wheels did not slip (skid steering makes the real rate lower)."""
        return 2.0 * wheel_speed_mps / self.track_width_m


@contextlib.contextmanager
def urdf_path(spec: RobotSpec, wheel_shape: str = "cylinder") -> Iterator[str]:
    """Context manager giving a file-system path of the robot's URDF.

    The file comes from the installed package through
    :func:`importlib.resources.as_file` (a temporary copy if the package is zipped).
    """
    ref = resources.files(URDF_PACKAGE).joinpath(URDF_FOLDER).joinpath(spec.urdf_resource(wheel_shape))
    with resources.as_file(ref) as path:
        yield str(path)


#: A Pioneer 3-AT-like robot. Sources (also cited in the URDF): the paper
#: (49 x 50 x 29 cm), the P3-AT datasheet (12 kg, 21.5 cm tyres, 50.8 x 49.7 x
#: 27.7 cm, 0.7 m/s, 140 deg/s, payload 12 kg on flat floor, maximum
#: traversable grade 35 %), the Webots ``Pioneer3at`` model (axles at
#: x = +-0.133 m, wheels at y = +-0.197 m, 6.4 rad/s) and the ROS p3at
#: description (wheel separation 0.4 m, axles at +0.135 / -0.134 m).
#:
#: Wheel torque: the Webots model's 20 N m per wheel lets four wheels push with up
#: to 744 N against the robot's 118 N weight, so only friction limited the model
#: (it climbed 35 degree slopes, reared up and flipped over tall ridges). The limit
#: is set from two datasheet figures instead. The maximum traversable grade, 35 %
#: (19.3 degrees), would ask for 1.6 to 1.8 N m (the model then stalls on 21 to 23
#: degree ramps), but with so little torque it no longer turns in place as the
#: datasheet's 140 deg/s (69 % of the no-slip rate) says it does: 35 degrees in the
#: 4.1 s turn window clockwise against 73 counter-clockwise at 1.8 N m. 2.5 N m is
#: the lowest limit, in steps of 0.5 N m, at which it turns evenly (77 / 81 degrees,
#: as at 20 N m: 92 / 96); it climbs 25 degree ramps (47 %) at 85 % of its speed
#: and stalls on 30 degrees and steeper: steeper than the datasheet's 35 %, the
#: compromise we accept. The datasheet's payload (12 kg on flat floor) costs no
#: torque on flat ground. Its 10 cm step is not reached (the model climbs 3 cm and
#: stalls at 5 cm with its front wheels up), nor was it by the paper's real robot,
#: which could not cross a 6 cm bar. Chapter 2 tabulates the behaviours at 20 and
#: 2.5 N m (:func:`travlib.sim.behaviour.behaviour_table`).
P3AT = RobotSpec(
    name="p3at",
    urdf_by_wheel_shape=(("cylinder", "p3at.urdf"), ("sphere_ring", "p3at_sphere_ring.urdf")),
    description="Pioneer 3-AT-like four-wheel skid-steer robot (12 kg, 21.5 cm tyres)",
    mass_kg=12.0,
    length_m=0.50,
    width_m=0.489,
    height_m=0.29,
    wheel_radius_m=0.1075,
    wheel_width_m=0.095,
    track_width_m=0.394,
    wheelbase_m=0.268,
    base_height_m=0.16,
    ground_clearance_m=0.08,
    max_wheel_torque_nm=2.5,
    max_wheel_speed_radps=6.4,
    wheel_friction=1.0,
    # The P3-AT turns at 140 deg/s with its 0.7 m/s top speed (Webots guide), 69 %
    # of the no-slip rate 2 v / track; with isotropic friction the model reaches
    # only 25-40 % of it (and unevenly), with half the friction sideways about 55 %.
    wheel_lateral_friction_ratio=0.5,
    left_wheel_joints=("front_left_wheel_joint", "rear_left_wheel_joint"),
    right_wheel_joints=("front_right_wheel_joint", "rear_right_wheel_joint"),
)

#: Registry of robots by name.
ROBOTS: dict[str, RobotSpec] = {P3AT.name: P3AT}


def get_robot(name: str | RobotSpec) -> RobotSpec:
    """The :class:`RobotSpec` registered as ``name`` (a spec is returned as is).

    Raises
    ------
    TravlibError
        If no robot has that name; the message lists the known names.

    Examples
    --------
    >>> get_robot("p3at").wheel_radius_m
    0.1075
    """
    if isinstance(name, RobotSpec):
        return name
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise TravlibError(
            f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}") from None
