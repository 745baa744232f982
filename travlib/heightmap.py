"""The :class:`Heightmap` type and travlib's one frame convention.

Frame (used everywhere in travlib)
----------------------------------
* ``x`` points to the right of the map, ``y`` points up (away from the viewer
  of a top-down plot), ``z`` is height; all in metres.
* ``yaw`` is measured counter-clockwise from ``+x``, in radians.
* The array ``heights_m[iy, ix]`` is indexed row = y, column = x, with
  ``iy`` growing with ``+y``: row 0 is the *bottom* (south) edge. Plot it with
  ``imshow(..., origin="lower")``. Image files store row 0 at the *top*; the
  loaders in :mod:`travlib.io` flip them.
* Cell ``(iy, ix)`` is a square of side ``resolution_m`` whose centre is at
  ``x = (ix + 0.5) * resolution_m``, ``y = (iy + 0.5) * resolution_m``; the map
  covers ``[0, width_m] x [0, height_m]``.
* Unknown cells are NaN and are never treated as ground.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import HeightmapError, require_positive
from .robot_spec import ROBOTS

#: Side of the smallest robot-centred patch of a registered robot [m] (the Pioneer 3-AT's 1.2 m;
#: :data:`travlib.robot_spec.SCALE_RULES`): no map may be smaller.
PATCH_SIDE_M = min(float(r.scaled.patch_side_m) for r in ROBOTS.values())


@dataclass(frozen=True, eq=False)
class Heightmap:
    """A regular grid of terrain heights.

    Parameters
    ----------
    heights_m : numpy.ndarray
        2-D array ``[ny, nx]`` of heights [m], converted to float32; NaN marks
        unknown cells. Row 0 is the bottom (``y`` smallest) edge.
    resolution_m : float
        Side of one cell [m/px]; must be positive.
    name : str, optional
        A label for plots and metadata.

    Raises
    ------
    HeightmapError
        If the array is not 2-D, the resolution is not positive, the map is
        smaller than one patch (:data:`PATCH_SIDE_M`) on a side, or every cell is unknown.

    Examples
    --------
    >>> hm = Heightmap(np.zeros((100, 80)), resolution_m=0.02)
    >>> hm.width_m, hm.height_m
    (1.6, 2.0)
    """

    heights_m: np.ndarray
    resolution_m: float
    name: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        z = np.asarray(self.heights_m, dtype=np.float32)
        if z.ndim != 2:
            raise HeightmapError(f"heightmap must be a 2-D array, got shape {z.shape}")
        res = float(self.resolution_m)
        require_positive(res, "resolution", unit="m/px", error=HeightmapError)
        side_m = min(z.shape) * res
        if side_m < PATCH_SIDE_M - 1e-9:
            raise HeightmapError(
                f"heightmap is {z.shape[1]} x {z.shape[0]} px = {z.shape[1] * res:.3g} x "
                f"{z.shape[0] * res:.3g} m, smaller than one {PATCH_SIDE_M} m patch"
            )
        z = np.where(np.isfinite(z), z, np.float32(np.nan)).astype(np.float32)
        if np.isnan(z).all():
            raise HeightmapError("heightmap has no known cell (all cells unknown)")
        z.setflags(write=False)
        object.__setattr__(self, "heights_m", z)
        object.__setattr__(self, "resolution_m", res)

    # ------------------------------------------------------------------ shape
    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)`` in cells."""
        return self.heights_m.shape

    @property
    def width_m(self) -> float:
        """Extent along x [m]."""
        return round(self.shape[1] * self.resolution_m, 9)

    @property
    def height_m(self) -> float:
        """Extent along y [m]."""
        return round(self.shape[0] * self.resolution_m, 9)

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` for ``imshow(extent=..., origin="lower")``."""
        return (0.0, self.width_m, 0.0, self.height_m)

    @property
    def known(self) -> np.ndarray:
        """Boolean mask of known cells (``True`` where the height is not NaN)."""
        return ~np.isnan(self.heights_m)

    @property
    def known_fraction(self) -> float:
        """Fraction of known cells."""
        return float(self.known.mean())

    def x_m(self) -> np.ndarray:
        """x of the cell centres of each column [m]."""
        return (np.arange(self.shape[1]) + 0.5) * self.resolution_m

    def y_m(self) -> np.ndarray:
        """y of the cell centres of each row [m]."""
        return (np.arange(self.shape[0]) + 0.5) * self.resolution_m

    def relief_m(self) -> float:
        """Max minus min of the known heights [m]."""
        return float(np.nanmax(self.heights_m) - np.nanmin(self.heights_m))

    # --------------------------------------------------------------- sampling
    def height_at(self, x_m, y_m) -> np.ndarray:
        """Bilinear height at points ``(x_m, y_m)`` [m] (broadcast arrays).

        Outside the map, or where any of the four surrounding cells is unknown,
        the result is NaN.
        """
        return bilinear(self.heights_m, np.asarray(x_m) / self.resolution_m - 0.5,
                        np.asarray(y_m) / self.resolution_m - 0.5)

    def with_heights(self, heights_m: np.ndarray, **changes) -> Heightmap:
        """A copy with other heights (same resolution, name and metadata unless changed)."""
        kw = dict(resolution_m=self.resolution_m, name=self.name, meta=dict(self.meta))
        kw.update(changes)
        return Heightmap(heights_m, **kw)

    def __repr__(self) -> str:
        return (f"Heightmap(name={self.name!r}, shape={self.shape}, resolution_m={self.resolution_m:.5g}, "
                f"size={self.width_m:.3g}x{self.height_m:.3g} m, relief={self.relief_m():.3g} m, "
                f"known={self.known_fraction:.0%})")


def bilinear(grid: np.ndarray, fx, fy) -> np.ndarray:
    """Bilinear interpolation of ``grid[iy, ix]`` at fractional indices ``(fx, fy)``.

    Points outside ``[0, nx-1] x [0, ny-1]`` give NaN, as do points next to a NaN cell.
    """
    fx = np.asarray(fx, dtype=np.float64)
    fy = np.asarray(fy, dtype=np.float64)
    ny, nx = grid.shape
    inside = (fx >= 0) & (fx <= nx - 1) & (fy >= 0) & (fy <= ny - 1)
    x0 = np.clip(np.floor(fx).astype(np.int64), 0, max(nx - 2, 0))
    y0 = np.clip(np.floor(fy).astype(np.int64), 0, max(ny - 2, 0))
    tx = np.clip(fx - x0, 0.0, 1.0)
    ty = np.clip(fy - y0, 0.0, 1.0)
    def at(iy, ix):  # gather, then widen: a float32 grid is never copied whole (same values)
        return grid[iy, ix].astype(np.float64, copy=False)

    z = ((at(y0, x0) * (1 - tx) + at(y0, x0 + 1) * tx) * (1 - ty)
         + (at(y0 + 1, x0) * (1 - tx) + at(y0 + 1, x0 + 1) * tx) * ty)
    return np.where(inside, z, np.nan)
