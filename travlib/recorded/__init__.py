"""Recorded runs: trajectories logged outside travlib, as data, and travlib's robot held against them.

A recorded run is a robot's trajectory on a known heightmap, from another simulator (the
paper's own Gazebo runs, shipped in ``travlib/data/gazebo``) or a real robot's log. This
subpackage reads them (:func:`read_runs`: travlib's table format, documented in
:mod:`travlib.recorded._table`, or the authors' published CSV format,
:mod:`travlib.recorded._paper`), labels them as datasets (:func:`import_runs`,
``travlib import-runs``), replays each run with travlib's robot from the recorded pose
(:func:`replay`, ``travlib replay``) and fits the robot's parameters to recorded runs
(:func:`fit_robot`, ``travlib fit-robot``).

It uses :mod:`travlib.sim` (runs, labels, datasets) and the heightmap readers; nothing
below it imports it.
"""

from ._compare import REPORT_KEYS, ReplayReport, ReplayRules, compare
from ._fit import DEFAULT_PARAMS, FIT_PARAMS, FitResult, fit_robot, write_fit
from ._height import HeightFit, fit_height_scale, wheel_rest_height_m
from ._import import FORMATS, ImportReport, import_runs, imported_runs, read_runs, turn_window_for
from ._paper import LANDING_S, ROW_PERIOD_S, read_paper_gazebo
from ._replay import load_report, replay
from ._report import (
    drive_table,
    fit_table,
    paper_runs_table,
    parting_runs,
    plot_replay_pairs,
    replay_table,
    steering_candidates_table,
    turn_physics_table,
)
from ._shipped import (
    PAPER_START_S,
    PAPER_TERRAINS,
    PAPER_TURN_TERRAINS,
    cached_replay,
    paper_dataset,
    paper_height_scales,
    paper_runs_file,
    robot_file,
)
from ._table import POSE_COLUMNS, RUN_MODES, TABLE_COLUMNS, RecordedRun, Skipped, read_table, write_table
from ._walls import WALL_OUTCOMES, wall_contact_table, wall_contacts

__all__ = ["cached_replay", "compare", "DEFAULT_PARAMS", "drive_table", "fit_table", "fit_height_scale",
           "FIT_PARAMS", "fit_robot",
           "FitResult", "FORMATS", "HeightFit", "import_runs", "imported_runs", "ImportReport",
           "LANDING_S", "load_report", "paper_dataset", "paper_height_scales", "paper_runs_file",
           "paper_runs_table", "PAPER_START_S", "PAPER_TERRAINS", "PAPER_TURN_TERRAINS", "parting_runs",
           "plot_replay_pairs", "POSE_COLUMNS", "read_paper_gazebo", "read_runs", "read_table",
           "RecordedRun", "replay", "replay_table", "ReplayReport", "ReplayRules", "REPORT_KEYS",
           "robot_file", "ROW_PERIOD_S", "RUN_MODES", "Skipped", "steering_candidates_table", "TABLE_COLUMNS",
           "turn_physics_table",
           "turn_window_for", "wheel_rest_height_m", "write_fit", "write_table", "WALL_OUTCOMES",
           "wall_contact_table", "wall_contacts"]
