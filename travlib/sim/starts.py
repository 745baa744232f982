"""Where a run may start and where a robot may be: the allowed region (:class:`Region`, one rule
for start poses and for the run's edge check), the robot's footprint lattice
(:func:`footprint_lattice`, one for resting checks and for spawning), :func:`footprint_fit` and
:func:`sample_start_pose`.

The rule: the robot's centre is at least ``RunConfig.edge_margin_m`` from the map's border and
from every unknown cell, so that its 1.2 m patch is inside known terrain whatever its heading.
A start pose must also be one where the robot could rest (:func:`footprint_fit`).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..errors import TravlibError
from ..heightmap import Heightmap
from ..robot_spec import RobotSpec
from .run_config import RunConfig, StartPose

__all__ = ["START_KINDS", "Region", "backed_start_pose", "footprint_fit", "footprint_lattice",
           "footprint_points", "sample_start_pose", "start_pose_of_kind"]


def footprint_lattice(spec: RobotSpec, n_along: int, n_across: int) -> tuple[np.ndarray, np.ndarray]:
    """Robot-frame ``(u, v)`` [m] of an ``n_across x n_along`` lattice over the footprint
    (``length_m`` along ``u``, the heading, by ``width_m`` along ``v``, to the left), corners included."""
    return np.meshgrid(np.linspace(-spec.length_m / 2, spec.length_m / 2, n_along),
                       np.linspace(-spec.width_m / 2, spec.width_m / 2, n_across))


def footprint_points(spec: RobotSpec, start: StartPose, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """World ``(x, y)`` of a lattice covering the robot's footprint at ``start``, points at most
    ``spacing_m`` apart (where a spawned robot must be on known terrain)."""
    nx = max(2, int(math.ceil(spec.length_m / spacing_m)) + 1)
    ny = max(2, int(math.ceil(spec.width_m / spacing_m)) + 1)
    u, v = footprint_lattice(spec, nx, ny)
    c, s = math.cos(start.yaw_rad), math.sin(start.yaw_rad)
    return start.x_m + c * u - s * v, start.y_m + s * u + c * v


class Region:
    """Where the robot's centre may be on ``heightmap``: inside the edge margin of the map's
    border and away from unknown cells (the module's rule).

    :meth:`why_outside` tests a point; :meth:`cells` gives the mask of cells whose whole
    margin window is on the map and known (the same rule per cell, as start poses are drawn).
    """

    def __init__(self, heightmap: Heightmap, config: RunConfig):
        m = config.edge_margin_m
        self.heightmap = heightmap
        self.margin_m = m
        self.map_box = (m, heightmap.width_m - m, m, heightmap.height_m - m)
        self.unknown = None if heightmap.known.all() else ~heightmap.known
        self.res = heightmap.resolution_m
        self.half = int(math.ceil(m / self.res - 1e-9))

    @property
    def empty(self) -> bool:
        """No point of the map is far enough from its border."""
        x0, x1, y0, y1 = self.map_box
        return x1 <= x0 or y1 <= y0

    def cells(self) -> np.ndarray:
        """``[ny, nx]`` read-only mask of the cells allowed (off the map counts as unknown)."""
        return _known_window_mask(self.heightmap, self.margin_m)

    def why_outside(self, x: float, y: float) -> str:
        """Empty string if ``(x, y)`` is allowed, else the reason."""
        x0, x1, y0, y1 = self.map_box
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return "reached the map's edge margin"
        if self.unknown is not None:
            ix, iy, h = int(x / self.res), int(y / self.res), self.half
            if self.unknown[max(iy - h, 0):iy + h + 1, max(ix - h, 0):ix + h + 1].any():
                return "unknown terrain within the edge margin"
        return ""


@functools.lru_cache(maxsize=16)  # heightmaps are immutable and hash by identity
def _known_window_mask(heightmap: Heightmap, half_side_m: float) -> np.ndarray:
    """Cells whose square neighbourhood of half-side ``half_side_m`` is inside the
    map and fully known (an integral image of the unknown cells)."""
    res = heightmap.resolution_m
    h = int(math.ceil(half_side_m / res - 1e-9))
    unknown = np.pad(~heightmap.known, h, constant_values=True).astype(np.int64)
    s = np.pad(unknown.cumsum(0).cumsum(1), ((1, 0), (1, 0)))
    w = 2 * h + 1
    count = s[w:, w:] - s[:-w, w:] - s[w:, :-w] + s[:-w, :-w]
    mask = count == 0
    mask.setflags(write=False)
    return mask


def footprint_fit(heightmap: Heightmap, x_m, y_m, yaw_rad, spec: RobotSpec,
                  points_per_side: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """How the terrain under the robot's footprint departs from a plane, at poses ``(x, y, yaw)``.

    The heights at a ``points_per_side`` x ``points_per_side`` lattice over the footprint
    (``length_m`` x ``width_m``, bilinear) are fitted by a least-squares plane.

    Returns
    -------
    spread_m : numpy.ndarray
        Max minus min of the residuals from the plane [m] (about ``h`` astride a step of
        height ``h``); NaN where a point is unknown or off the map.
    slope_rad : numpy.ndarray
        Tilt of the plane [rad].
    """
    x, y, yaw = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (x_m, y_m, yaw_rad))
    u, v = footprint_lattice(spec, points_per_side, points_per_side)
    u, v = u.ravel(), v.ravel()
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    z = heightmap.height_at(x[:, None] + c * u - s * v, y[:, None] + s * u + c * v)   # (n, points)
    design = np.stack([u, v, np.ones_like(u)], axis=1)                              # robot frame
    coef = np.nan_to_num(z) @ np.linalg.pinv(design).T                               # (n, 3)
    resid = z - coef @ design.T
    spread = resid.max(axis=1) - resid.min(axis=1)                                   # NaN if any NaN
    slope = np.arctan(np.hypot(coef[:, 0], coef[:, 1]))
    return spread, np.where(np.isnan(spread), np.nan, slope)


def sample_start_pose(heightmap: Heightmap, config: RunConfig | None = None,
                      rng: int | np.random.Generator | None = None,
                      valid_mask: np.ndarray | None = None) -> StartPose:
    """Draw a random start pose where the robot could stand: ``x``, ``y`` and ``yaw`` uniform,
    kept only where the footprint could rest.

    Candidates ``(x, y, yaw)`` are drawn independently and uniformly (``(x, y)`` over the
    region where the robot's patch is inside the map and known, ``edge_margin_m`` from the
    border and from unknown cells, and where ``valid_mask`` is true at the cell under it;
    ``yaw`` in ``[-pi, pi)``); the first candidate whose footprint could rest on the terrain
    is returned. *Could rest* (:func:`footprint_fit`): the heights under the footprint depart
    from their best-fit plane by a spread of at most ``start_max_spread_m`` (0.15 m: rocks
    are allowed, but the robot does not straddle a wall, a ledge or a roof edge) and the
    plane is tilted by at most ``start_max_slope_rad`` (30 degrees). On smooth terrain every
    candidate passes, so ``x``, ``y`` and ``yaw`` stay independent and uniform.

    Parameters
    ----------
    heightmap : Heightmap
    config : RunConfig, optional
        For ``edge_margin_m``, the start rule and the robot; defaults to ``RunConfig()``.
    rng : int, numpy.random.Generator or None
        Seed or generator.
    valid_mask : numpy.ndarray of bool, optional
        ``[ny, nx]`` mask of allowed cells (same shape as the heightmap).

    Raises
    ------
    TravlibError
        If ``valid_mask`` has the wrong shape or no allowed pose is found.
    """
    config = config or RunConfig()
    rng = np.random.default_rng(rng)
    region = Region(heightmap, config)
    allowed = region.cells()
    if valid_mask is not None:
        valid_mask = np.asarray(valid_mask, dtype=bool)
        if valid_mask.shape != heightmap.shape:
            raise TravlibError(f"valid_mask has shape {valid_mask.shape}, the heightmap {heightmap.shape}")
        allowed = allowed & valid_mask
    m = config.edge_margin_m
    lo_x, hi_x, lo_y, hi_y = region.map_box
    if not allowed.any() or region.empty:
        raise TravlibError(f"heightmap {heightmap.name!r} has no valid start position "
                           f"(edge margin {m} m, known cells and mask)")
    res = heightmap.resolution_m
    ny, nx = heightmap.shape
    for _ in range(1000):
        x = rng.uniform(lo_x, hi_x, 256)
        y = rng.uniform(lo_y, hi_y, 256)
        yaw = rng.uniform(-math.pi, math.pi, 256)
        ix = np.clip((x / res).astype(np.int64), 0, nx - 1)
        iy = np.clip((y / res).astype(np.int64), 0, ny - 1)
        ok = np.flatnonzero(allowed[iy, ix])
        if len(ok):
            spread, slope = footprint_fit(heightmap, x[ok], y[ok], yaw[ok], config.robot_spec)
            with np.errstate(invalid="ignore"):
                rest = ok[(spread <= config.start_max_spread_m) & (slope <= config.start_max_slope_rad)]
            if len(rest):
                i = rest[0]
                return StartPose(float(x[i]), float(y[i]), float(yaw[i]))
    raise TravlibError(f"heightmap {heightmap.name!r}: no start pose where the robot could stand found in "
                       f"256000 draws (edge margin, known cells, mask, footprint spread <= "
                       f"{config.start_max_spread_m} m and slope <= "
                       f"{math.degrees(config.start_max_slope_rad):.0f} deg)")


def backed_start_pose(heightmap: Heightmap, config: RunConfig | None = None,
                      rng: int | np.random.Generator | None = None, *, contact_spread_m: float = 0.05,
                      max_back_m: float = 1.0, step_m: float = 0.02,
                      tries: int = 100) -> tuple[StartPose, bool]:
    """A start pose with an obstacle right behind the robot, facing away from it: the pose a turn in
    place next to an obstacle leaves a planned robot in (issue 18's "rear against a wall").

    A random start pose (:func:`sample_start_pose`) is moved back against its heading in ``step_m``
    steps until the terrain under the footprint departs from its best-fit plane by a spread of more
    than ``contact_spread_m`` (:func:`footprint_fit`: something rises or drops under the rear); the
    last pose before that is returned, the rear within ``step_m`` of the obstacle. A pose with
    nothing within ``max_back_m`` behind it (or the region's edge first) is drawn again, up to
    ``tries`` times. Returns ``(pose, backed)``: ``backed`` is false when no try found an obstacle
    (then the pose is the last random one, as drawn).
    """
    config = config or RunConfig()
    rng = np.random.default_rng(rng)
    region = Region(heightmap, config)
    spec = config.robot_spec
    steps = np.arange(0.0, max_back_m + 1e-9, step_m)
    start = sample_start_pose(heightmap, config, rng)
    for _ in range(tries):
        c, s = math.cos(start.yaw_rad), math.sin(start.yaw_rad)
        xs, ys = start.x_m - c * steps, start.y_m - s * steps
        spread, slope = footprint_fit(heightmap, xs, ys, np.full(len(steps), start.yaw_rad), spec)
        with np.errstate(invalid="ignore"):
            touch = np.flatnonzero(~(spread <= contact_spread_m))                # NaN: off the map
        if len(touch) and touch[0] > 0:
            k = int(touch[0]) - 1
            inside = all(not region.why_outside(float(x), float(y))
                         for x, y in zip(xs[:k + 1], ys[:k + 1], strict=True))
            ok = inside and spread[k] <= config.start_max_spread_m and slope[k] <= config.start_max_slope_rad
            if ok and np.isfinite(spread[touch[0]]):
                return StartPose(float(xs[k]), float(ys[k]), start.yaw_rad), True
        start = sample_start_pose(heightmap, config, rng)
    return start, False


#: Kinds of start pose :func:`start_pose_of_kind` draws.
START_KINDS = ("random", "backed")


def start_pose_of_kind(heightmap: Heightmap, kind: str, config: RunConfig | None = None,
                       rng: int | np.random.Generator | None = None) -> StartPose | None:
    """A start pose of ``kind``: ``"random"`` (:func:`sample_start_pose`) or ``"backed"`` against an
    obstacle (:func:`backed_start_pose`; ``None`` when no try found one)."""
    if kind == "random":
        return sample_start_pose(heightmap, config, rng)
    if kind != "backed":
        raise TravlibError(f"unknown start kind {kind!r}; choose one of {', '.join(START_KINDS)}")
    pose, backed = backed_start_pose(heightmap, config, rng)
    return pose if backed else None
