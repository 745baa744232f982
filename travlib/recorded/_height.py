"""Fitting a heightmap's height scale to recorded base heights (``import-runs --fit-height``).

A heightmap image says *where* the terrain is high, not always *how* high: the paper's
Gazebo worlds scale each PNG by a height of their own (and Gazebo seems to stretch some
images to their brightest pixel). Where the runs log the robot's height ``z_m`` (the
published turn-in-place runs do), the scale can be measured. A robot resting on the terrain
has each wheel centre where its rim first touches the ground, and a rigid chassis stands on
the diagonal pair of wheels whose midpoint is higher; for a trial scale ``s``,
:func:`wheel_rest_height_m` predicts that midpoint for each logged pose (the robot's wheel
positions and radius, heading only: the logged orientation refers to a base frame whose
offset from the wheels is not known), which is the logged base height up to a constant
(where the recorded robot's base frame sits). On runs of travlib's own robot on bumps
scaled by 1.5 it finds 1.43; on the paper's turn runs, 1.0 on bumps1 and slope_rocks1, 1.06
on steps1, 1.2 on gravelpit1 and 3.5 on bars1. :func:`fit_height_scale` picks
the ``s`` whose predictions, offset by their median residual, leave the smallest trimmed RMS
residual (the 80 % best poses: a robot in mid-air after a bump, or tilted onto a wheel edge,
is not resting), over the poses where the ground under the wheels is uneven (flat ground
does not depend on the scale).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import TravlibError
from ..heightmap import Heightmap


def wheel_offsets(spec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact-arc sample points of each wheel in the level robot frame: ``(u, v, lift)`` arrays of
    shape ``(4, K)``: forward and left offsets [m] and how far the wheel centre sits above a
    ground point there (``sqrt(r^2 - a^2)`` for a point ``a`` ahead of the centre)."""
    r, w = spec.wheel_radius_m, spec.wheel_width_m
    a = np.linspace(-r, r, 9)
    us, vs, lifts = [], [], []
    for x in (spec.wheelbase_m / 2, -spec.wheelbase_m / 2):
        for y in (spec.track_width_m / 2, -spec.track_width_m / 2):
            u, v = np.meshgrid(x + a, y + np.array([-w / 2, 0.0, w / 2]))
            us.append(u.ravel())
            vs.append(v.ravel())
            lifts.append(np.sqrt(np.maximum(r * r - (u.ravel() - x) ** 2, 0.0)))
    return np.array(us), np.array(vs), np.array(lifts)


def wheel_rest_height_m(
    heightmap: Heightmap, spec, x_m, y_m, yaw_rad, scale: float = 1.0, _offsets=None
) -> np.ndarray:
    """Height [m] of the centre of the wheels' plane of a rigid four-wheeled robot resting at
    ``(x, y, yaw)`` on the heightmap scaled by ``scale``.

    Each wheel's centre would rest where its rim first touches the ground; a rigid chassis
    stands on the diagonal pair of wheels whose midpoint is higher (the other two touch or
    hang), and the centre of the rectangle is that midpoint.
    """
    u, v, lift = _offsets if _offsets is not None else wheel_offsets(spec)
    x, y, yaw = (np.asarray(a, dtype=np.float64)[:, None, None] for a in (x_m, y_m, yaw_rad))
    c, s = np.cos(yaw), np.sin(yaw)
    h = heightmap.height_at(x + c * u - s * v, y + s * u + c * v)  # (N, 4, K)
    w = np.max(scale * h + lift, axis=2)  # FL, FR, RL, RR
    return np.maximum(w[:, 0] + w[:, 3], w[:, 1] + w[:, 2]) / 2


@dataclass(frozen=True)
class HeightFit:
    """The result of :func:`fit_height_scale`.

    Attributes
    ----------
    scale : float
        Factor on the heightmap's heights that best explains the logged base heights.
    offset_m : float
        Logged base height minus travlib's robot's rest height at that scale [m] (median).
    rms_m : float
        Trimmed RMS residual at ``scale`` [m]; ``rms_at_1_m`` the same at scale 1.
    rms_at_1_m : float
    poses, runs : int
        Poses and runs used.
    scales, rms_curve_m : tuple of float
        The scales tried and their trimmed RMS residuals (for a plot).
    """

    scale: float
    offset_m: float
    rms_m: float
    rms_at_1_m: float
    poses: int
    runs: int
    scales: tuple[float, ...]
    rms_curve_m: tuple[float, ...]

    def to_dict(self) -> dict:
        return {
            "scale": round(self.scale, 4),
            "offset_m": round(self.offset_m, 4),
            "rms_m": round(self.rms_m, 5),
            "rms_at_1_m": round(self.rms_at_1_m, 5),
            "poses": self.poses,
            "runs": self.runs,
        }


def _trimmed_rms(resid: np.ndarray, keep: float = 0.8) -> float:
    r = np.sort(np.abs(resid[np.isfinite(resid)]))
    r = r[: max(1, int(keep * len(r)))]
    return float(np.sqrt(np.mean(r**2))) if len(r) else float("inf")


def fit_height_scale(
    runs,
    heightmap: Heightmap,
    spec,
    max_poses: int = 3000,
    max_tilt_rad: float = 0.5,
    scales=None,
    min_relief_m: float = 0.01,
) -> HeightFit:
    """The height scale of ``heightmap`` that the logged base heights of ``runs`` support.

    Parameters
    ----------
    runs : list of RecordedRun
        Runs with ``z_m`` logged (others are ignored).
    heightmap : Heightmap
        The map as read (scale 1).
    spec : travlib.sim.RobotSpec
        The robot whose wheel positions and radius rest the poses (the recorded robot's, or
        the closest travlib has).
    max_poses : int
        Poses used, evenly spread over the informative ones.
    max_tilt_rad : float
        Poses with ``|roll|`` or ``|pitch|`` above it are left out (not resting).
    scales : array_like, optional
        Scales to try (default 0.25 to 5 in steps of 0.05, then refined to 0.01).
    min_relief_m : float
        Only poses where the map's heights under the wheels span more than this [m] are used:
        over flat ground the prediction does not depend on the scale.

    Raises
    ------
    TravlibError
        If no run logs its height or too few poses remain.
    """
    logged = [r for r in runs if r.has_height]
    if not logged:
        raise TravlibError("--fit-height needs runs that log the robot's height (z_m); these do not")
    cols = ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")
    data = np.concatenate([r.poses[list(cols)].to_numpy() for r in logged])
    ok = (
        np.isfinite(data).all(axis=1)
        & (np.abs(data[:, 3]) < max_tilt_rad)
        & (np.abs(data[:, 4]) < max_tilt_rad)
    )
    data = data[ok]
    if len(data) > 8 * max_poses:
        data = data[np.linspace(0, len(data) - 1, 8 * max_poses).astype(np.int64)]
    x, y, z, _, _, yaw = data.T
    offsets = wheel_offsets(spec)
    u, v, _ = offsets
    c, s = np.cos(yaw)[:, None, None], np.sin(yaw)[:, None, None]
    h = heightmap.height_at(x[:, None, None] + c * u - s * v, y[:, None, None] + s * u + c * v)
    informative = np.isfinite(h).all(axis=(1, 2)) & (
        (np.nanmax(h, axis=(1, 2)) - np.nanmin(h, axis=(1, 2))) > min_relief_m
    )
    if informative.sum() < 50:
        raise TravlibError(
            f"--fit-height: only {int(informative.sum())} resting poses over uneven ground with a "
            "logged height; need 50"
        )
    x, y, z, yaw = (a[informative] for a in (x, y, z, yaw))
    if len(x) > max_poses:
        pick = np.linspace(0, len(x) - 1, max_poses).astype(np.int64)
        x, y, z, yaw = (a[pick] for a in (x, y, z, yaw))

    def rms(s: float) -> tuple[float, float]:
        pred = wheel_rest_height_m(heightmap, spec, x, y, yaw, s, _offsets=offsets)
        resid = z - pred
        off = float(np.nanmedian(resid))
        return _trimmed_rms(resid - off), off

    grid = np.round(np.arange(0.25, 5.0001, 0.05), 4) if scales is None else np.asarray(scales, dtype=float)
    curve = [rms(float(s))[0] for s in grid]
    best = float(grid[int(np.argmin(curve))])
    if scales is None:
        fine = np.round(np.arange(max(0.05, best - 0.05), best + 0.0501, 0.01), 4)
        fine_rms = [rms(float(s))[0] for s in fine]
        best = float(fine[int(np.argmin(fine_rms))])
    best_rms, offset = rms(best)
    return HeightFit(
        scale=best,
        offset_m=offset,
        rms_m=best_rms,
        rms_at_1_m=rms(1.0)[0],
        poses=len(x),
        runs=len(logged),
        scales=tuple(float(s) for s in grid),
        rms_curve_m=tuple(curve),
    )
