"""Where each map cell's patches are taken: the output grid, the pose rule and the tiles.

Output grid
-----------
Cells of side ``stride_m`` cover the heightmap from its origin: cell ``(r, c)``
has its centre at ``x = (c + 0.5) * stride_m``, ``y = (r + 0.5) * stride_m``
(frame of :mod:`travlib.heightmap`), ``C = floor(width_m / stride_m)`` columns
and ``R = floor(height_m / stride_m)`` rows.

Pose rule (exact sharing of the convolutions)
---------------------------------------------
A patch's pixels are ``p = pixel_m`` (0.02 m) apart along its own axes, so two
patches of the same heading share pixels only if their centres differ by whole
pixels along those axes. For heading ``yaw_k = 2 pi k / K`` let the *lattice
angle* be ``beta_k = yaw_k mod 90 deg`` (computed exactly as
``(pi / 2) * ((4 k) mod K) / K``) and the lattice the points
``R(beta_k) p (i, j)``, integers ``i, j``, through the map origin ``(0, 0)``.
A robot on a lattice *half-point* ``R(beta_k) p (i + 1/2, j + 1/2)`` has its
patch pixels exactly on lattice points. The pose of cell ``(r, c)`` for heading
``k`` is the half-point nearest to the cell centre ``q``::

    (i, j) = floor(R(-beta_k) q / p),   pose = R(beta_k) p (i + 1/2, j + 1/2),   yaw = yaw_k

at most ``p / sqrt(2)`` = 1.41 cm from the cell centre. The four headings
``yaw_k + m * 90 deg`` share a lattice and therefore the pose. An axis-aligned
heading on a map whose resolution divides the stride puts the pose exactly on
the cell centre. :func:`cell_poses` recomputes the poses from the lattice
angles and the pixel size stored in a map file.

Tiles
-----
For each lattice angle the cells are grouped by ``floor(i / S), floor(j / S)``
(``S`` half-points a side); a tile's lattice image is the bounding box of its
cells' 60 x 60 windows (the cells plus a halo of half a patch) and its
heightmap crop the map cells under that image. Tiles are independent: the
result does not depend on their size or on where they run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import TravlibError
from ..travmap import cell_poses, lattice_index, lattice_point_m, lattice_yaws  # noqa: F401

#: Side of the network's input [px]; the window of half-point ``i + 1/2`` spans lattice ``i - 29 .. i + 30``.
WINDOW_PX = 60
HALF_PX = WINDOW_PX // 2


def cell_grid(width_m: float, height_m: float, stride_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Cell-centre coordinates ``(x_m (C,), y_m (R,))`` of the output grid [m]."""
    nc = int(np.floor(width_m / stride_m + 1e-9))
    nr = int(np.floor(height_m / stride_m + 1e-9))
    return (np.arange(nc) + 0.5) * stride_m, (np.arange(nr) + 0.5) * stride_m


def heading_yaws(orientations: int) -> np.ndarray:
    """``yaw_k = 2 pi k / K`` [rad] for ``k = 0 .. K-1``."""
    return 2.0 * np.pi * np.arange(orientations) / orientations


def lattice_groups(orientations: int) -> list[tuple[float, list[int], list[int]]]:
    """Headings grouped by lattice: ``[(beta_rad, [k, ...], [quarter_turns, ...]), ...]``.

    ``yaw_k = beta + quarter_turns * pi / 2`` for each ``k`` of a group.
    """
    groups: dict[int, tuple[list[int], list[int]]] = {}
    for k in range(orientations):
        g = (4 * k) % orientations
        ks, rs = groups.setdefault(g, ([], []))
        ks.append(k)
        rs.append((4 * k) // orientations)
    return [(0.5 * np.pi * g / orientations, ks, rs) for g, (ks, rs) in sorted(groups.items())]


def inside_map(i, j, beta_rad: float, pixel_m: float, shape: tuple[int, int], resolution_m: float,
               tol: float = 1e-6) -> np.ndarray:
    """Whether every pixel of the windows of half-points ``(i, j)`` can be sampled inside the map.

    A pixel at fractional cell index ``f`` needs ``0 <= f <= n - 1`` (bilinear); the
    window is a square of lattice points, so its four corners decide. ``tol`` [cells]
    keeps borderline windows (the sampler then decides exactly).
    """
    ny, nx = shape
    ok = np.ones(np.shape(i), bool)
    for da in (-HALF_PX + 1, HALF_PX):
        for db in (-HALF_PX + 1, HALF_PX):
            x, y = lattice_point_m(i + da, j + db, beta_rad, pixel_m)
            fx, fy = x / resolution_m - 0.5, y / resolution_m - 0.5
            ok &= (fx >= -tol) & (fx <= nx - 1 + tol) & (fy >= -tol) & (fy <= ny - 1 + tol)
    return ok


@dataclass(frozen=True)
class Tile:
    """One tile of one lattice: its cells and the lattice image that holds their windows.

    Attributes
    ----------
    beta_rad : float
        Lattice angle [rad].
    cells : numpy.ndarray
        Flat indices ``r * C + c`` of the tile's cells.
    i, j : numpy.ndarray
        Their half-points' integer lattice coordinates.
    i0, j0 : int
        Lattice coordinates of the image's first column and row.
    width_px, height_px : int
        Size of the image [lattice px].
    """

    beta_rad: float
    cells: np.ndarray
    i: np.ndarray
    j: np.ndarray
    i0: int
    j0: int
    width_px: int
    height_px: int

    @property
    def rows(self) -> np.ndarray:
        """Row of each cell's window corner in the tile image."""
        return self.j - (HALF_PX - 1) - self.j0

    @property
    def cols(self) -> np.ndarray:
        """Column of each cell's window corner in the tile image."""
        return self.i - (HALF_PX - 1) - self.i0


def make_tiles(x_m: np.ndarray, y_m: np.ndarray, beta_rad: float, pixel_m: float, shape: tuple[int, int],
               resolution_m: float, tile_px: int) -> list[Tile]:
    """Split the cells whose windows fit in the map into tiles of at most ``tile_px`` lattice px a side."""
    if tile_px < WINDOW_PX + 1:
        raise TravlibError(f"tile side must exceed the {WINDOW_PX} px window, got {tile_px} px")
    side = tile_px - WINDOW_PX + 1  # half-points per tile side
    xx, yy = np.meshgrid(x_m, y_m)
    i, j = lattice_index(xx.ravel(), yy.ravel(), beta_rad, pixel_m)
    cells = np.flatnonzero(inside_map(i, j, beta_rad, pixel_m, shape, resolution_m))
    if len(cells) == 0:
        return []
    i, j = i[cells], j[cells]
    ti = (i - i.min()) // side
    tj = (j - j.min()) // side
    key = tj * (int(ti.max()) + 1) + ti
    order = np.argsort(key, kind="stable")
    bounds = np.flatnonzero(np.diff(key[order])) + 1
    tiles = []
    for sel in np.split(order, bounds):
        ti_, tj_ = i[sel], j[sel]
        i0 = int(ti_.min()) - (HALF_PX - 1)
        j0 = int(tj_.min()) - (HALF_PX - 1)
        tiles.append(Tile(beta_rad, cells[sel], ti_, tj_, i0, j0, int(ti_.max()) + HALF_PX + 1 - i0,
                          int(tj_.max()) + HALF_PX + 1 - j0))
    return tiles
