"""Robot models: the :class:`RobotSpec` registry, robot files and the robots' URDFs.

A robot is chosen by name from :data:`ROBOTS`, or given as a **robot file** (TOML or
YAML, :func:`load_robot_file`): a serialised :class:`RobotSpec` that may start from a
registered robot and change a few values, name its own URDF, and set physics options
for its runs. Every command that simulates takes ``--robot NAME|FILE``.

The URDF a robot is simulated with is its own file (``urdf_file``) or, by default, one
travlib writes from the spec's dimensions (:mod:`travlib.sim.urdf`: a four-wheel
skid-steer with a box chassis), so that fitting a wheel's size or the chassis' height
is a change of numbers, not of files.

Modules: :mod:`travlib.robot_spec` (the spec and the registry), :mod:`travlib.sim.robot_files`
(the file format, documented there); this module resolves a name, a file, a dict or a spec
(:func:`get_robot`) and re-exports both.
"""

from __future__ import annotations

from ..errors import TravlibError
from ..robot_spec import P3AT, ROBOTS, WHEEL_SHAPES, RobotSpec
from .robot_files import (
    ROBOT_FILE_SUFFIXES,
    is_robot_file,
    load_robot_file,
    robot_file_text,
    save_robot_file,
)

__all__ = ["P3AT", "ROBOTS", "ROBOT_FILE_SUFFIXES", "WHEEL_SHAPES", "RobotSpec", "get_robot", "is_robot_file",
           "load_robot_file", "robot_file_text", "save_robot_file"]


def get_robot(name) -> RobotSpec:
    """The :class:`RobotSpec` registered as ``name``, read from a robot file, or ``name`` itself
    if it is a spec.

    Raises
    ------
    TravlibError
        If no robot has that name (the message lists the known names) or the file is bad.

    Examples
    --------
    >>> get_robot("p3at").wheel_radius_m
    0.085
    """
    if isinstance(name, RobotSpec):
        return name
    if isinstance(name, dict):
        return RobotSpec.from_dict(name)
    if is_robot_file(name):
        return load_robot_file(name)[0]
    try:
        return ROBOTS[name]
    except (KeyError, TypeError):
        raise TravlibError(
            f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))} (or a robot file: "
            f"{', '.join(ROBOT_FILE_SUFFIXES)})") from None
