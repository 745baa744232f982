"""Physics simulation of a robot on a heightmap (pybullet).

Public API
----------
Robots (:mod:`travlib.sim.robots`)
    :class:`RobotSpec`, :data:`ROBOTS`, :func:`get_robot`, :func:`load_robot_file`,
    :func:`save_robot_file`; URDFs (:mod:`travlib.sim.urdf`): :func:`robot_urdf`, :func:`urdf_path`.
World (:mod:`travlib.sim.world`)
    :class:`PhysicsConfig` (production defaults, ``PhysicsConfig.reference()``),
    :class:`Simulator`, :func:`get_simulator`, :class:`Terrain`, :func:`terrain_grid`, :class:`TerrainGrid`.
Runs (:mod:`travlib.sim.run`)
    :class:`RunConfig`, :class:`StartPose`, :class:`RunResult`, :func:`footprint_fit`,
    :func:`sample_start_pose`, :func:`simulate_run`, :func:`forward_progress_m`,
    :func:`turned_angle_rad`, :func:`turn_window_s`, :func:`is_turnable`.
"""

import importlib

from . import _quiet  # noqa: F401  (imports pybullet once, without its C-level banner)

# Names are imported on first use (PEP 562): ``travlib --help`` needs none of them.
_EXPORTS = {
    "robots": ("ROBOTS", "WHEEL_SHAPES", "RobotSpec", "get_robot", "load_robot_file", "save_robot_file"),
    "urdf": ("robot_urdf", "urdf_path"),
    "run": ("END_REASONS", "EXCLUDED_REASONS", "FAILURE_REASONS", "MODES", "POSE_COLUMNS", "RunConfig",
            "RunResult", "StartPose", "footprint_fit", "forward_progress_m", "is_turnable",
            "sample_start_pose", "simulate_run", "turn_window_s", "turned_angle_rad"),
    "world": ("PhysicsConfig", "Simulator", "Terrain", "TerrainGrid", "get_simulator", "terrain_grid"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'travlib.sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
