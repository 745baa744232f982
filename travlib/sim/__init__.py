"""Physics simulation of a robot on a heightmap (pybullet).

Public API
----------
Robots (:mod:`travlib.sim.robots`)
    :class:`RobotSpec`, :data:`ROBOTS`, :func:`get_robot`, :func:`load_robot_file`,
    :func:`save_robot_file`; URDFs (:mod:`travlib.sim.urdf`): :func:`robot_urdf`, :func:`urdf_path`.
Physics and terrain (:mod:`travlib.sim.physics`, :mod:`travlib.sim.ground`)
    :class:`PhysicsConfig` (production defaults, ``PhysicsConfig.reference()``),
    :func:`terrain_grid`, :class:`TerrainGrid`, :class:`Terrain`.
World (:mod:`travlib.sim.world`)
    :class:`Simulator` (runs reach pybullet only through it; :mod:`travlib.sim.render` has its own
    client for pictures), :func:`get_simulator`.
Runs (:mod:`travlib.sim.run_config`, :mod:`travlib.sim.starts`, :mod:`travlib.sim.run`)
    :class:`RunConfig`, :class:`StartPose`, :class:`RunResult`; the allowed :class:`Region`,
    :func:`footprint_fit`, :func:`sample_start_pose`; :func:`simulate_run`.
Labels and measures (:mod:`travlib.sim.labels`)
    :func:`forward_progress_m`, :func:`turned_angle_rad`, :func:`turn_window_s`, :func:`is_turnable`,
    the labellers; datasets in :mod:`travlib.sim.dataset`.

Layers, bottom up: robots, urdf < physics < ground < world; robots, physics < run_config < starts,
labels < run < behaviour, dataset, cli. A module imports only from its own layer or below.
Outside itself it imports :mod:`travlib.terrain` (the dataset terrains) and the modules below the
stages (heightmap, patches, io, maps, sources, cache, config, parallel, profiles, errors); never
classify, mapping, plan or recorded, which use it.
"""

from .._lazy import lazy_face
from . import _quiet  # noqa: F401  (imports pybullet once, without its C-level banner)

# Names are imported on first use (PEP 562): ``travlib --help`` needs none of them.
_EXPORTS = {
    ".robots": ("ROBOTS", "WHEEL_SHAPES", "RobotSpec", "get_robot", "load_robot_file", "save_robot_file"),
    ".urdf": ("robot_urdf", "urdf_path"),
    ".physics": ("PhysicsConfig",),
    ".ground": ("Terrain", "TerrainGrid", "terrain_grid"),
    ".run_config": ("END_REASONS", "EXCLUDED_REASONS", "FAILURE_REASONS", "MODES", "POSE_COLUMNS",
                    "RunConfig", "RunResult", "StartPose", "turn_window_s"),
    ".starts": ("Region", "footprint_fit", "sample_start_pose"),
    ".labels": ("forward_progress_m", "is_turnable", "turned_angle_rad"),
    ".run": ("simulate_run",),
    ".world": ("Simulator", "get_simulator"),
}
__getattr__, __dir__, __all__ = lazy_face(__name__, _EXPORTS, globals())
