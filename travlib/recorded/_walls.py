"""What a robot does when it drives into a wall at a glancing angle (chapter 4).

:func:`wall_contacts` finds, in the trajectories of a dataset (recorded or simulated), the moments
a run first comes up against a wall: terrain at least ``min_rise_m`` above the ground under the
robot's centre within ``reach_m`` of it, ahead of its sideways line. At that moment the wall's
direction is the gradient of the (smoothed) heightmap at the highest point found, and the
*incidence* is the angle between the robot's heading and that direction (0 degrees: head-on,
90: parallel to the wall). ``after_s`` later it records the incidence again, how far the robot
went along its heading, and what it did:

``"turned in"``
    the incidence fell by more than ``turn_deg`` (the robot swung to face the wall),
``"swung away"``
    it grew by more than ``turn_deg`` (the robot turned parallel to the wall, or away from it),
``"kept on"``
    neither, and the robot moved on by more than ``moved_m``,
``"stopped"``
    neither, and it did not.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

__all__ = ["WALL_OUTCOMES", "wall_contacts", "wall_contact_table"]

#: What a robot did after a glancing contact (module docstring).
WALL_OUTCOMES = ("turned in", "swung away", "kept on", "stopped")


def _smoothed(heightmap, sigma_px: float = 1.5):
    from scipy.ndimage import gaussian_filter

    z = np.nan_to_num(np.asarray(heightmap.heights_m, dtype=np.float64),
                      nan=float(np.nanmin(heightmap.heights_m)))
    return gaussian_filter(z, sigma_px)


def _incidence_deg(yaw_rad: float, wall_rad: float) -> float:
    """Angle [deg] between a heading and the direction into a wall (0: head-on, 90: parallel)."""
    return abs(math.degrees(math.remainder(yaw_rad - wall_rad, 2 * math.pi)))


def wall_contacts(dataset, min_rise_m: float = 0.2, reach_m: float = 0.4, after_s: float = 3.0,
                  turn_deg: float = 15.0, moved_m: float = 0.1, incidence_deg=(50.0, 85.0)) -> pd.DataFrame:
    """The first glancing contact of each run of ``dataset`` with a wall (module docstring).

    Returns
    -------
    pandas.DataFrame
        One row per run that met a wall at an incidence inside ``incidence_deg`` and lasted
        ``after_s`` more: ``run_id, terrain, t_s, incidence_deg, incidence_after_deg,
        progress_m, outcome``.
    """
    traj = dataset.trajectories()
    terrains = dataset.terrains()
    rows = []
    angles = np.radians(np.arange(-90, 91, 10))
    radii = np.linspace(0.2, reach_m, 5)
    slopes = {name: np.gradient(_smoothed(hm), hm.resolution_m) for name, hm in terrains.items()}
    for (rid, name), run in traj.groupby(["run_id", "terrain"], sort=True):
        hm = terrains[name]
        gy, gx = slopes[name]
        t = run["t_s"].to_numpy()
        x, y, yaw = (run[c].to_numpy() for c in ("x_m", "y_m", "yaw_rad"))
        ground = hm.height_at(x, y)
        for i in range(len(t)):
            a = yaw[i] + angles[None, :]
            px = x[i] + radii[:, None] * np.cos(a)
            py = y[i] + radii[:, None] * np.sin(a)
            rise = hm.height_at(px, py) - ground[i]
            if not np.isfinite(rise).any() or np.nanmax(rise) < min_rise_m:
                continue
            k = np.unravel_index(np.nanargmax(rise), rise.shape)
            ix = int(np.clip(px[k] / hm.resolution_m, 0, hm.shape[1] - 1))
            iy = int(np.clip(py[k] / hm.resolution_m, 0, hm.shape[0] - 1))
            g = np.array([gx[iy, ix], gy[iy, ix]])
            if np.hypot(*g) < 1e-6:
                break
            wall = math.atan2(g[1], g[0])
            before = _incidence_deg(yaw[i], wall)
            j = int(np.searchsorted(t, t[i] + after_s - 1e-9))
            if not incidence_deg[0] <= before <= incidence_deg[1] or j >= len(t):
                break
            after = _incidence_deg(yaw[j], wall)
            progress = (x[j] - x[i]) * math.cos(yaw[i]) + (y[j] - y[i]) * math.sin(yaw[i])
            if after < before - turn_deg:
                outcome = "turned in"
            elif after > before + turn_deg:
                outcome = "swung away"
            else:
                outcome = "kept on" if progress > moved_m else "stopped"
            rows.append({"run_id": int(rid), "terrain": name, "t_s": float(t[i]),
                         "incidence_deg": round(before, 1), "incidence_after_deg": round(after, 1),
                         "progress_m": round(float(progress), 3), "outcome": outcome})
            break
    return pd.DataFrame(rows, columns=["run_id", "terrain", "t_s", "incidence_deg", "incidence_after_deg",
                                       "progress_m", "outcome"])


def wall_contact_table(contacts: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per source (``{"Gazebo": ..., "travlib": ...}``): glancing contacts and the share of each
    outcome."""
    out = {}
    for label, c in contacts.items():
        n = len(c)
        mean = round(float(c["incidence_deg"].mean()), 1) if n else None
        row = {"contacts": n, "mean incidence [deg]": mean}
        for o in WALL_OUTCOMES:
            row[o] = round(float((c["outcome"] == o).mean()), 3) if n else None
        out[label] = row
    return pd.DataFrame(out).T
