"""The real evaluation maps of the paper, shipped with travlib and registered by name.

The files live in ``travlib/data/maps/`` with their attribution
(``ATTRIBUTION.md``: the maps were published by the paper's authors; the
fixed-wing ones come from senseFly's example datasets, ETH-ASL from Kaslin et
al. 2016). Each entry gives the scale the paper used (Table I and the
MANIFEST), the no-data convention and, for 8-bit maps, a smoothing that removes
the false steps of height quantisation.

=============  ==========  ==========  ===============  ===========================================
name           m/px        range [m]   file bits        notes
=============  ==========  ==========  ===============  ===========================================
quarry         0.019       10.0        16               mining quarry re-scaled 1/4.5 (30.4 m side)
sullens        0.03        10.0        8 (smoothed)     town: buildings, streets, sidewalks
gravelpit1     10/513      3.0         8 (smoothed)     gravel pit, area 1
gravelpit5     10/513      3.0         8 (smoothed)     gravel pit, area 5
eth_asl        0.02        0.739174    8 (smoothed)     indoor lab; pixel 0 = no data (NaN)
slope          0.02        2.5         8 (smoothed)     grass slope + ramp; NaN outside its mask
bars           10/513      1.0         16               floor with 3/6/12 cm bars; 1 m wall frame
=============  ==========  ==========  ===============  ===========================================

:data:`GAZEBO_MAPS` registers, as ``gazebo_<terrain>``, the 8 procedural terrains of the
authors' own Gazebo runs that travlib ships (``travlib/data/gazebo/``, with the runs: see
:mod:`travlib.recorded`): 513 px over 10 m (10/512 m/px) with the height of their Gazebo
``.world`` files (which is not what Gazebo made of every image: chapter 4 fits it).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .errors import HeightmapError
from .heightmap import Heightmap
from .io import load_png, read_png_array


@dataclass(frozen=True)
class RealMap:
    """A registered real heightmap and how to read it.

    Attributes
    ----------
    name : str
        Registry key.
    file : str
        PNG file in ``travlib/data/maps``.
    resolution_m : float
        Side of one pixel [m/px].
    height_range_m : float
        Height of the largest gray value [m].
    dataset : str
        The paper's Table I dataset it belongs to.
    bits : int
        8 or 16: bit depth of the file's gray values.
    smooth_sigma_px : float
        Gaussian smoothing applied after loading [px] (8-bit maps: removes quantisation steps).
    nodata_value : int or None
        Gray value meaning "no data".
    mask_file : str or None
        PNG whose alpha channel is 0 outside the valid area.
    description : str
        One line for tables.
    folder : str
        Folder of ``travlib/data`` holding the file.
    attribution : str
        The file of that folder that says where the map comes from.
    """

    name: str
    file: str
    resolution_m: float
    height_range_m: float
    dataset: str
    bits: int = 8
    smooth_sigma_px: float = 0.0
    nodata_value: int | None = None
    mask_file: str | None = None
    description: str = ""
    folder: str = "maps"
    attribution: str = "ATTRIBUTION.md"

    @property
    def quantum_m(self) -> float:
        """Height of one gray level of the file [m]."""
        return self.height_range_m / (2**self.bits - 1)

REAL_MAPS: dict[str, RealMap] = {m.name: m for m in [
    RealMap("quarry", "quarry_cropped4_scaled2cm.png", 0.019, 10.0, "Quarry", bits=16,
            description="mining quarry re-scaled to 1/4.5: roads, barriers, slopes"),
    RealMap("sullens", "sullens_me_8bit.png", 0.03, 10.0, "Sullens", smooth_sigma_px=2.0,
            description="town: buildings, streets, sidewalks, gardens"),
    RealMap("gravelpit1", "gravelpit1.png", 10 / 513, 3.0, "Gravelpit", smooth_sigma_px=1.5,
            description="gravel pit, area 1"),
    RealMap("gravelpit5", "gravelpit5.png", 10 / 513, 3.0, "Gravelpit", smooth_sigma_px=1.5,
            description="gravel pit, area 5"),
    RealMap("eth_asl", "gridmap_elevation_2_c_r.png", 0.02, 0.739174, "ETH-ASL", smooth_sigma_px=1.0,
            nodata_value=0, description="indoor lab mapped by a quadcopter; 37 % no data"),
    RealMap("slope", "idsia_outdoors_smoothed7.png", 0.02, 2.5, "Slope", smooth_sigma_px=1.5,
            mask_file="mask_alpha.png", description="outdoor grass slope beside a walkway ramp"),
    RealMap("bars", "bars_6_9_14_18.png", 10 / 513, 1.0, "Bars", bits=16,
            description="floor with horizontal bars of 3, 6 and 12 cm; 1 m wall frame"),
]}


#: The paper's Gazebo training terrains shipped with their runs (``travlib/data/gazebo``), by name;
#: heights from the ``.world`` files (``<size>10 10 H</size>``).
GAZEBO_WORLD_HEIGHTS_M = {"bars1": 0.3, "bumps1": 0.5, "custom1": 1.0, "gravelpit1": 3.0, "holes1": 1.0,
                          "rails1": 1.0, "slope_rocks1": 1.0, "steps1": 0.5}
GAZEBO_MAPS: dict[str, RealMap] = {f"gazebo_{t}": RealMap(
    f"gazebo_{t}", f"{t}.png", 10 / 512, h, "Gazebo runs", folder="gazebo", attribution="README.md",
    description=f"the paper's Gazebo terrain {t} (10 m, {h:g} m high in its .world file)")
    for t, h in GAZEBO_WORLD_HEIGHTS_M.items()}
#: Every registered map: the real maps, then the Gazebo terrains.
MAPS: dict[str, RealMap] = {**REAL_MAPS, **GAZEBO_MAPS}


def registered_map(name: str) -> RealMap | None:
    """The :class:`RealMap` registered as ``name`` (a real map or a Gazebo terrain), or ``None``."""
    return MAPS.get(name)


def map_file(filename: str, folder: str = "maps"):
    """A traversable resource for a file shipped in ``travlib/data/<folder>``."""
    return resources.files("travlib") / "data" / folder / filename


def smooth_nan(z: np.ndarray, sigma_px: float) -> np.ndarray:
    """Gaussian smoothing that ignores unknown (NaN) cells and keeps them unknown."""
    from scipy.ndimage import gaussian_filter

    known = np.isfinite(z)
    filled = np.where(known, z, 0.0).astype(np.float64)
    num = gaussian_filter(filled, sigma_px, mode="nearest")
    den = gaussian_filter(known.astype(np.float64), sigma_px, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        out = num / den
    return np.where(known, out, np.nan).astype(np.float32)


@functools.cache
def load_map(name: str) -> Heightmap:
    """The registered real map ``name`` as a :class:`Heightmap` (unknown cells NaN).

    Raises
    ------
    HeightmapError
        For a name that is not registered (the message lists the names).
    """
    spec = registered_map(name)
    if spec is None:
        raise HeightmapError(f"unknown map {name!r}; registered maps: {', '.join(MAPS)}")
    with resources.as_file(map_file(spec.file, spec.folder)) as path:
        hm = load_png(path, spec.resolution_m, spec.height_range_m, name=name, nodata_value=spec.nodata_value)
    z = np.array(hm.heights_m)
    if spec.mask_file is not None:
        with resources.as_file(map_file(spec.mask_file)) as mpath:
            _, _, alpha = read_png_array(mpath)
        if alpha is None or alpha.shape != z.shape:
            raise HeightmapError(f"mask {spec.mask_file} has no alpha channel of shape {z.shape}")
        z[np.flipud(alpha) == 0] = np.nan
    if spec.smooth_sigma_px > 0:
        z = smooth_nan(z, spec.smooth_sigma_px)
    meta = {**hm.meta, "dataset": spec.dataset, "smooth_sigma_px": spec.smooth_sigma_px,
            "attribution": f"travlib/data/{spec.folder}/{spec.attribution}"}
    return Heightmap(z, spec.resolution_m, name=name, meta=meta)
