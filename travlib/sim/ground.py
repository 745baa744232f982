"""The terrain as pybullet gets it: the heightfield's vertices (:func:`terrain_grid`, a
:class:`TerrainGrid`), the ground's texture below the map's resolution
(:func:`ground_texture_m`) and :class:`Terrain`, a map inside a simulator, whole or in tiles.

The heightfield's vertices are the heightmap's cell centres, so the pybullet
surface passes through ``(x_m, y_m, heights_m)`` in travlib's frame (x right,
y up, z height; cell ``(iy, ix)`` centred at ``((ix + 0.5) r, (iy + 0.5) r)``).
Between vertices it is two triangles per cell, which matches
:meth:`Heightmap.height_at`'s bilinear interpolation to well under a millimetre on
smooth terrain.

Unknown cells (NaN) never become ground: their vertices are put
:data:`UNKNOWN_DEPTH_M` below the lowest known height of the whole map, so a
robot driving there falls in; :class:`TerrainGrid` keeps the mask of known
vertices, and the runs stop before a robot's patch would reach unknown cells.
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..errors import TravlibError
from ..heightmap import Heightmap, bilinear
from .physics import PhysicsConfig

__all__ = ["UNKNOWN_DEPTH_M", "Terrain", "TerrainGrid", "ground_texture_m", "terrain_grid",
           "unknown_fill_height"]

#: Unknown cells are filled this far below the map's lowest known height [m].
UNKNOWN_DEPTH_M = 1.0


@dataclass(frozen=True, eq=False)
class TerrainGrid:
    """The vertex grid given to pybullet (a crop of a heightmap, maybe downsampled).

    ``heights_m[j, i]`` is the height of the vertex at
    ``(x0_m + i * spacing_m, y0_m + j * spacing_m)``, in travlib's frame;
    unknown vertices hold ``fill_height_m`` and are ``False`` in ``known``.
    """

    heights_m: np.ndarray
    known: np.ndarray
    x0_m: float
    y0_m: float
    spacing_m: float
    fill_height_m: float

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)`` vertices."""
        return self.heights_m.shape

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the vertices [m]."""
        ny, nx = self.shape
        return (self.x0_m, self.x0_m + (nx - 1) * self.spacing_m,
                self.y0_m, self.y0_m + (ny - 1) * self.spacing_m)

    def height_at(self, x_m, y_m) -> np.ndarray:
        """Bilinear height of the grid (unknown cells filled) at ``(x_m, y_m)``; NaN outside."""
        return bilinear(self.heights_m, (np.asarray(x_m) - self.x0_m) / self.spacing_m,
                        (np.asarray(y_m) - self.y0_m) / self.spacing_m)


def unknown_fill_height(heightmap: Heightmap) -> float:
    """Height given to unknown cells: :data:`UNKNOWN_DEPTH_M` below the lowest known one."""
    return float(np.nanmin(heightmap.heights_m)) - UNKNOWN_DEPTH_M


#: Whole-map grids and textures kept per process: a dataset draws each run's terrain from a set of
#: 30 (a worker holds the set), so fewer re-build them on most runs (54 of 60 turn runs with 4).
_MAPS_KEPT = 32


@functools.lru_cache(maxsize=_MAPS_KEPT)  # heightmaps are immutable and hash by identity
def ground_texture_m(heightmap: Heightmap, roughness_m: float, length_m: float, seed: int = 0) -> np.ndarray:
    """The fixed sub-resolution texture of ``heightmap`` (``PhysicsConfig.ground_roughness_m``) [m].

    Normal noise per cell from a generator seeded by the digest of the map's heights (the
    same map always has the same texture; ``seed`` draws another), smoothed by a Gaussian of
    ``length_m`` [m] and scaled to a standard deviation of ``roughness_m``; float32, read-only.
    """
    from scipy.ndimage import gaussian_filter

    digest = int.from_bytes(hashlib.sha256(np.ascontiguousarray(heightmap.heights_m).tobytes()).digest()[:8],
                            "little")
    noise = np.random.default_rng([digest, int(seed)]).standard_normal(heightmap.shape)
    sigma_px = length_m / heightmap.resolution_m
    if sigma_px > 0.25:
        noise = gaussian_filter(noise, sigma_px, mode="wrap")
    noise *= roughness_m / max(float(noise.std()), 1e-12)
    noise = noise.astype(np.float32)
    noise.setflags(write=False)
    return noise


def terrain_grid(heightmap: Heightmap, box_m: tuple[float, float, float, float] | None = None,
                 downsample: int = 1, roughness_m: float = 0.0,
                 texture_length_m: float = 0.04, texture_seed: int = 0) -> TerrainGrid:
    """The vertices of ``heightmap`` covering ``box_m``, ready for pybullet.

    Parameters
    ----------
    heightmap : Heightmap
        The terrain.
    box_m : (x_min, x_max, y_min, y_max), optional
        Region to cover [m]; clipped to the map. ``None``: the whole map.
    downsample : int
        Keep vertices whose column and row indices are multiples of it (on the
        whole map's grid, so the surface does not depend on the box).
    roughness_m, texture_length_m : float
        Add the map's ground texture of this standard deviation and correlation length [m]
        (:func:`ground_texture_m`) to the known vertices.

    Returns
    -------
    TerrainGrid
        At least 2 x 2 vertices covering the box (as far as the map goes).
    """
    k = int(downsample)
    res = heightmap.resolution_m
    ny, nx = heightmap.shape

    def index_range(lo_m: float, hi_m: float, n: int) -> np.ndarray:
        last = (n - 1) // k * k                     # last vertex index on the k-grid
        lo = int(math.floor(lo_m / res - 0.5)) // k * k
        hi = -(-int(math.ceil(hi_m / res - 0.5)) // k) * k
        lo, hi = min(max(lo, 0), last), min(max(hi, 0), last)
        if hi - lo < k:                             # keep at least two vertices
            lo, hi = (max(hi - k, 0), hi) if hi >= k else (lo, min(lo + k, last))
        return np.arange(lo, hi + 1, k)

    if box_m is None:
        box_m = (0.0, heightmap.width_m, 0.0, heightmap.height_m)
    ix = index_range(box_m[0], box_m[1], nx)
    iy = index_range(box_m[2], box_m[3], ny)
    if len(ix) < 2 or len(iy) < 2:
        raise TravlibError(f"heightmap {heightmap.name!r} is too small to downsample by {k}")
    z = heightmap.heights_m[np.ix_(iy, ix)]
    if roughness_m > 0:
        texture = ground_texture_m(heightmap, float(roughness_m), float(texture_length_m), int(texture_seed))
        z = z + texture[np.ix_(iy, ix)]
    known = ~np.isnan(z)
    fill = unknown_fill_height(heightmap)
    z = np.where(known, z, np.float32(fill)).astype(np.float32)
    return TerrainGrid(heights_m=z, known=known, x0_m=(ix[0] + 0.5) * res, y0_m=(iy[0] + 0.5) * res,
                       spacing_m=k * res, fill_height_m=fill)


@functools.lru_cache(maxsize=_MAPS_KEPT)  # heightmaps are immutable and hash by identity
def _whole_map_grid(heightmap: Heightmap, downsample: int, roughness_m: float, texture_length_m: float,
                    texture_seed: int) -> TerrainGrid:
    """:func:`terrain_grid` of the whole map, built once per map and physics (read-only arrays:
    every run on a map shares it; building it cost about 25 ms a run on a 1600 x 1600 map)."""
    grid = terrain_grid(heightmap, None, downsample, roughness_m, texture_length_m, texture_seed)
    grid.heights_m.setflags(write=False)
    grid.known.setflags(write=False)
    return grid


class TerrainSink(Protocol):
    """Where a :class:`Terrain` puts its heightfields (a :class:`~travlib.sim.world.Simulator`)."""

    def add_terrain(self, grid: TerrainGrid) -> int: ...


class Terrain:
    """A heightmap inside a simulator (:class:`~travlib.sim.world.Simulator`): one heightfield of the
    whole map, or (``physics.crop``) tiles created on demand by :meth:`cover`.

    Attributes
    ----------
    grid : TerrainGrid
        All the (downsampled) vertices of the map; pybullet holds all or part of them.
    vertices : int
        Number of heightfield vertices given to pybullet so far.
    """

    def __init__(self, sim: TerrainSink, heightmap: Heightmap, physics: PhysicsConfig):
        self.sim = sim
        self.grid = _whole_map_grid(heightmap, physics.heightfield_downsample, physics.ground_roughness_m,
                                    physics.ground_texture_length_m, physics.ground_texture_seed)
        self.tiled = bool(physics.crop)
        self.tile = int(physics.crop_tile_cells)
        self.margin_m = float(physics.crop_margin_m)
        self._tiles: set[tuple[int, int]] = set()
        self.vertices = 0
        if not self.tiled:
            self.sim.add_terrain(self.grid)
            self.vertices = self.grid.heights_m.size

    @property
    def tiles(self) -> int:
        """Number of tiles created (0 for a whole-map heightfield)."""
        return len(self._tiles)

    def cover(self, x_m: float, y_m: float, radius_m: float) -> None:
        """Make sure pybullet has the terrain within ``radius_m + crop_margin_m`` of
        ``(x_m, y_m)`` (a square); a no-op for a whole-map heightfield."""
        if not self.tiled:
            return
        g, t = self.grid, self.tile
        ny, nx = g.shape
        r = radius_m + self.margin_m

        def tile_range(lo_m: float, hi_m: float, origin: float, n: int) -> range:
            n_tiles = max(1, -(-(n - 1) // t))
            lo = int(math.floor((lo_m - origin) / g.spacing_m)) // t
            hi = max(int(math.ceil((hi_m - origin) / g.spacing_m)) - 1, 0) // t
            return range(min(max(lo, 0), n_tiles - 1), min(max(hi, 0), n_tiles - 1) + 1)

        for b in tile_range(y_m - r, y_m + r, g.y0_m, ny):
            for a in tile_range(x_m - r, x_m + r, g.x0_m, nx):
                if (a, b) in self._tiles:
                    continue
                self._tiles.add((a, b))
                i0, j0 = a * t, b * t
                sub = TerrainGrid(
                    heights_m=g.heights_m[j0:j0 + t + 1, i0:i0 + t + 1],
                    known=g.known[j0:j0 + t + 1, i0:i0 + t + 1],
                    x0_m=g.x0_m + i0 * g.spacing_m, y0_m=g.y0_m + j0 * g.spacing_m,
                    spacing_m=g.spacing_m, fill_height_m=g.fill_height_m)
                self.sim.add_terrain(sub)
                self.vertices += sub.heights_m.size

