"""The recorded-runs table: travlib's format for trajectories logged outside travlib.

A *recorded run* is a trajectory of a robot driving on a known heightmap, logged by
another simulator or by a real robot's localisation. travlib reads it as a table (CSV
or Parquet), one row per pose:

==============  ==========================================================================
column          meaning
==============  ==========================================================================
``run``         run identifier (text or integer); the rows of a run share it, in time order
``t_s``         time [s], simulated or real; strictly increasing within a run
``x_m, y_m``    the robot's centre [m] in the heightmap's frame (:mod:`travlib.heightmap`:
                x to the right, y up, origin at the map's lower-left corner)
``z_m``         height of the robot's base [m]; may be empty (not logged)
``roll_rad``    orientation [rad], ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (REP-103: roll positive
``pitch_rad``   with the left side up, pitch positive with the nose down, yaw counter-clockwise
``yaw_rad``     from ``+x``)
``mode``        optional: ``straight`` (default), ``turn_ccw`` or ``turn_cw``: what the robot
                was commanded to do (straight ahead, or turn in place)
``turn_rate_    optional: the yaw rate a turn run commanded [rad/s] (it sets the run's turn
radps``         window); empty: travlib's robot's rate
==============  ==========================================================================

Other columns are ignored. :func:`read_table` checks a table and returns one
:class:`RecordedRun` per run; every problem (a missing column, time going backwards,
a non-finite pose) is a :class:`~travlib.errors.TravlibError` naming the file and run.
A run with no row is skipped with its reason (:class:`Skipped`), not an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import TravlibError

#: Columns of the table, in order (``z_m`` may be empty; ``mode`` is optional).
TABLE_COLUMNS = ("run", "t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")
#: Pose columns of :attr:`RecordedRun.poses`.
POSE_COLUMNS = TABLE_COLUMNS[1:]
#: Values of the optional ``mode`` column.
RUN_MODES = ("straight", "turn_ccw", "turn_cw")


@dataclass(frozen=True, eq=False)
class RecordedRun:
    """One recorded run, in travlib's frame.

    Attributes
    ----------
    run : str
        Its identifier (the ``run`` column; for a published CSV, the file name).
    poses : pandas.DataFrame
        Columns :data:`POSE_COLUMNS` (float64; ``z_m`` NaN where not logged), time in order.
    mode : str
        ``straight``, ``turn_ccw`` or ``turn_cw``.
    source : str
        The file it was read from.
    turn_rate_radps : float or None
        For a turn run, the commanded yaw rate [rad/s] when the log says it (it sets the
        run's turn window, :func:`travlib.recorded.turn_window_for`); ``None``: unknown.
    meta : dict
        What the reader knew about the run (format, time base, ...).
    """

    run: str
    poses: pd.DataFrame
    mode: str = "straight"
    source: str = ""
    turn_rate_radps: float | None = None
    meta: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last pose [s]."""
        t = self.poses["t_s"].to_numpy()
        return float(t[-1] - t[0]) if len(t) else 0.0

    @property
    def has_height(self) -> bool:
        """Whether ``z_m`` was logged (any finite value)."""
        return bool(np.isfinite(self.poses["z_m"].to_numpy()).any())

    def __len__(self) -> int:
        return len(self.poses)


@dataclass(frozen=True)
class Skipped:
    """A run (or file) left out while reading, and why."""

    run: str
    source: str
    reason: str


def check_poses(poses: pd.DataFrame, where: str) -> pd.DataFrame:
    """``poses`` with the columns of :data:`POSE_COLUMNS` as float64, checked.

    Raises
    ------
    TravlibError
        A missing column, a non-finite time or pose (``z_m`` may be NaN), or times that
        do not strictly increase (``where`` names the run in the message).
    """
    missing = [c for c in POSE_COLUMNS if c not in poses.columns]
    if missing:
        raise TravlibError(
            f"{where}: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
            f"(a recorded-runs table has {', '.join(TABLE_COLUMNS)})"
        )
    out = pd.DataFrame(
        {c: pd.to_numeric(poses[c], errors="coerce").to_numpy(dtype=np.float64) for c in POSE_COLUMNS}
    )
    for c in POSE_COLUMNS:
        if c == "z_m":
            continue
        bad = ~np.isfinite(out[c].to_numpy())
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise TravlibError(f"{where}: {c} is empty or not a number at row {i} ({poses[c].iloc[i]!r})")
    t = out["t_s"].to_numpy()
    if len(t) > 1:
        dt = np.diff(t)
        if (dt <= 0).any():
            i = int(np.flatnonzero(dt <= 0)[0])
            what = "goes backwards" if dt[i] < 0 else "repeats"
            raise TravlibError(
                f"{where}: time {what} at row {i + 1} (t_s {t[i]:g} then {t[i + 1]:g} s); "
                "a run's times must strictly increase"
            )
    return out


def _read_any(path: Path) -> pd.DataFrame:
    suffix = path.suffix.lower()
    try:
        if suffix == ".parquet":
            return pd.read_parquet(path)
        if suffix in (".csv", ".txt"):
            return pd.read_csv(path)
    except FileNotFoundError:
        raise TravlibError(f"cannot read recorded runs {path}: no such file") from None
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TravlibError(f"cannot read recorded runs {path}: {first}") from None
    raise TravlibError(
        f"cannot read recorded runs {path}: unsupported file type {suffix or '(none)'!r} "
        "(use .csv or .parquet)"
    )


def read_table(path) -> tuple[list[RecordedRun], list[Skipped]]:
    """The runs of one table file in travlib's format (module docstring).

    Returns
    -------
    runs : list of RecordedRun
        In order of first appearance in the file.
    skipped : list of Skipped
        Runs without a pose (an empty file is one skipped entry).
    """
    path = Path(path)
    if not path.exists():
        raise TravlibError(f"cannot read recorded runs {path}: no such file")
    df = _read_any(path)
    if df.empty:
        if "run" not in df.columns:
            missing = [c for c in TABLE_COLUMNS if c not in df.columns]
            if missing and len(df.columns):
                raise TravlibError(
                    f"{path}: missing columns {', '.join(missing)} "
                    f"(a recorded-runs table has {', '.join(TABLE_COLUMNS)})"
                )
        return [], [Skipped(run=path.name, source=str(path), reason="no rows (header only)")]
    if "run" not in df.columns:
        raise TravlibError(
            f"{path}: missing column run (a recorded-runs table has {', '.join(TABLE_COLUMNS)})"
        )
    if "z_m" not in df.columns:
        df = df.assign(z_m=np.nan)
    runs: list[RecordedRun] = []
    for key, rows in df.groupby("run", sort=False):
        where = f"{path}, run {key!r}"
        poses = check_poses(rows, where)
        mode = "straight"
        if "mode" in rows.columns:
            modes = rows["mode"].dropna().astype(str).unique()
            if len(modes) > 1:
                raise TravlibError(f"{where}: one run has several modes ({', '.join(modes)})")
            mode = modes[0] if len(modes) else "straight"
            if mode not in RUN_MODES:
                raise TravlibError(f"{where}: unknown mode {mode!r}; known: {', '.join(RUN_MODES)}")
        rate = None
        if "turn_rate_radps" in rows.columns:
            rates = pd.to_numeric(rows["turn_rate_radps"], errors="coerce").dropna().unique()
            rate = float(abs(rates[0])) if len(rates) and rates[0] != 0 else None
        runs.append(
            RecordedRun(
                run=str(key),
                poses=poses,
                mode=mode,
                source=str(path),
                turn_rate_radps=rate,
                meta={"format": "travlib"},
            )
        )
    return runs, []


def write_table(runs, path) -> Path:
    """Write ``runs`` (RecordedRun) as a table in travlib's format (``.csv`` or ``.parquet``, atomically)."""
    from ..cache import atomic_write

    path = Path(path)
    cols = ["run", *POSE_COLUMNS, "mode", "turn_rate_radps"]
    frames = [
        r.poses.assign(
            run=r.run, mode=r.mode, turn_rate_radps=np.nan if r.turn_rate_radps is None else r.turn_rate_radps
        )[cols]
        for r in runs
    ]
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=cols)
    if path.suffix.lower() == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(
            df.astype({c: np.float32 for c in (*POSE_COLUMNS, "turn_rate_radps")}), preserve_index=False
        )
        with atomic_write(path) as fh:
            pq.write_table(table, fh, compression="zstd")
    elif path.suffix.lower() == ".csv":
        with atomic_write(path, mode="w") as fh:
            df.to_csv(fh, index=False, float_format="%.6g")
    else:
        raise TravlibError(f"cannot write recorded runs to {path}: use .csv or .parquet")
    return path


def resample(poses: pd.DataFrame, rate_hz: float, start_s: float = 0.0) -> pd.DataFrame:
    """Poses on a regular grid ``t0 + start_s + k / rate_hz`` [s] (``t_s`` restarts at 0).

    Positions and heights are interpolated linearly, angles through their unwrapped values
    (then wrapped to ``[-pi, pi)``). A log already on that grid (every k-th row, as the
    paper's 100 Hz runs at 20 Hz) gives its own rows.
    """
    t = poses["t_s"].to_numpy()
    if len(t) == 0:
        return poses.iloc[:0].copy()
    period = 1.0 / rate_hz
    t0 = t[0] + start_s
    n = int(math.floor((t[-1] - t0) / period + 1e-6)) + 1 if t[-1] >= t0 - 1e-9 else 0
    grid = t0 + np.arange(max(n, 0)) * period
    out = {"t_s": grid - t0}
    for c in ("x_m", "y_m", "z_m"):
        out[c] = np.interp(grid, t, poses[c].to_numpy()) if len(grid) else grid
    for c in ("roll_rad", "pitch_rad", "yaw_rad"):
        a = np.interp(grid, t, np.unwrap(poses[c].to_numpy())) if len(grid) else grid
        out[c] = (a + np.pi) % (2 * np.pi) - np.pi
    return pd.DataFrame(out)
