"""Robot files: a serialised :class:`~travlib.robot_spec.RobotSpec` in TOML or YAML
(:func:`load_robot_file`, :func:`save_robot_file`, :func:`robot_file_text`).

Robot file format (TOML shown; YAML has the same keys)::

    # travlib robot file: lengths [m], masses [kg], torques [N m], speeds [rad/s]
    name = "p3at-light"
    base = "p3at"                 # optional: start from a registered robot
    mass_kg = 10.0                # any RobotSpec field overrides the base's value
    max_wheel_torque_nm = 2.0
    # urdf = "my_robot.urdf"      # optional, relative to this file; default: generated
    [physics]                     # optional: PhysicsConfig fields for this robot's runs
    ground_roughness_m = 0.004

Without ``base`` every field without a default must be given. An unknown key, a missing
field or a value of the wrong type is one :class:`~travlib.errors.TravlibError`.
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

from ..errors import TravlibError
from ..robot_spec import ROBOTS, RobotSpec

__all__ = ["ROBOT_FILE_SUFFIXES", "is_robot_file", "load_robot_file", "robot_file_text", "save_robot_file"]

#: File suffixes read as robot files.
ROBOT_FILE_SUFFIXES = (".toml", ".yaml", ".yml")



def is_robot_file(value) -> bool:
    """Whether ``value`` names a robot file (by its suffix) rather than a registered robot."""
    return isinstance(value, (str, Path)) and Path(str(value)).suffix.lower() in ROBOT_FILE_SUFFIXES



def _file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def load_robot_file(path) -> tuple[RobotSpec, dict]:
    """A robot file (module docstring) as its :class:`RobotSpec` and its physics options.

    Returns
    -------
    spec : RobotSpec
    physics : dict
        The ``[physics]`` table (PhysicsConfig fields, checked where they are applied:
        :func:`travlib.sim.run.robot_from_arg`; empty if none).
    """
    path = Path(str(path)).expanduser()
    if not path.exists():
        raise TravlibError(f"cannot read robot file {path}: no such file")
    text = path.read_text()
    try:
        if path.suffix.lower() == ".toml":
            import tomllib

            data = tomllib.loads(text)
        elif path.suffix.lower() in (".yaml", ".yml"):
            import yaml

            data = yaml.safe_load(text) or {}
        else:
            raise TravlibError(f"cannot read robot file {path}: use .toml, .yaml or .yml")
    except TravlibError:
        raise
    except Exception as exc:  # tomllib.TOMLDecodeError, yaml.YAMLError
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TravlibError(f"cannot read robot file {path}: {first}") from None
    if not isinstance(data, dict):
        raise TravlibError(f"robot file {path} must hold a table of keys, got {type(data).__name__}")
    data = dict(data)
    physics = data.pop("physics", {}) or {}
    if not isinstance(physics, dict):
        raise TravlibError(f"robot file {path}: [physics] must be a table")
    data.pop("format", None)
    base = data.pop("base", None)
    urdf = data.pop("urdf", None)
    fields = {f.name for f in dataclasses.fields(RobotSpec)}
    extra = sorted(set(data) - fields)
    if extra:
        raise TravlibError(f"robot file {path}: unknown key{'s' if len(extra) > 1 else ''} "
                           f"{', '.join(extra)} "
                           f"(keys are RobotSpec fields, base, urdf and [physics])")
    values = {}
    if base is not None:
        if base not in ROBOTS:
            raise TravlibError(f"robot file {path}: base {base!r} is not a registered robot "
                               f"({', '.join(sorted(ROBOTS))})")
        values = ROBOTS[base].to_dict()
        values.update(urdf_file=None, urdf_sha256=None)
    values.update(data)
    values.setdefault("name", path.stem)
    values.setdefault("description", f"robot file {path.name}")
    if urdf is not None:
        upath = (path.parent / str(urdf)).resolve()
        if not upath.exists():
            raise TravlibError(f"robot file {path}: its URDF {upath} does not exist")
        values.update(urdf_file=str(upath), urdf_sha256=_file_sha256(upath))
    elif values.get("urdf_file"):
        upath = Path(values["urdf_file"])
        if not upath.exists():
            raise TravlibError(f"robot file {path}: its URDF {upath} does not exist")
        values["urdf_sha256"] = _file_sha256(upath)
    missing = sorted(f.name for f in dataclasses.fields(RobotSpec)
                     if f.default is dataclasses.MISSING and f.name not in values)
    if missing:
        raise TravlibError(f"robot file {path}: missing {', '.join(missing)} (or start from a registered "
                           f"robot with base = \"{next(iter(ROBOTS))}\")")
    try:
        spec = RobotSpec(**values)
    except TypeError as exc:
        raise TravlibError(f"robot file {path}: {exc}") from None
    return spec, dict(physics)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def robot_file_text(spec: RobotSpec, physics: dict | None = None, base: str | None = None,
                    comment: str = "") -> str:
    """The TOML text of a robot file for ``spec`` (with ``base``: only the fields that differ)."""
    lines = ["# travlib robot file (travlib.sim.robots): lengths [m], masses [kg], torques [N m]"]
    lines += [f"# {c}" for c in comment.splitlines()]
    ref = ROBOTS[base].to_dict() if base is not None else {}
    if base is not None:
        lines.append(f"base = {_toml_value(base)}")
    for k, v in spec.to_dict().items():
        if k in ("urdf_sha256",) or v is None or (base is not None and ref.get(k) == v and k != "name"):
            continue
        if k == "urdf_file":
            lines.append(f"urdf = {_toml_value(v)}")
            continue
        lines.append(f"{k} = {_toml_value(v)}")
    if physics:
        lines.append("")
        lines.append("[physics]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in physics.items()]
    return "\n".join(lines) + "\n"


def save_robot_file(spec: RobotSpec, path, physics: dict | None = None, base: str | None = None,
                    comment: str = "") -> Path:
    """Write ``spec`` (and physics options) as a TOML robot file; :func:`load_robot_file` reads it back."""
    from ..cache import atomic_write

    path = Path(path)
    if path.suffix.lower() != ".toml":
        raise TravlibError(f"write robot files as .toml, not {path.suffix or '(no suffix)'}")
    with atomic_write(path, "w") as fh:
        fh.write(robot_file_text(spec, physics, base, comment))
    return path
