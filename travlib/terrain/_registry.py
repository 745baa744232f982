"""The registry of terrain families and the canvas a family generator draws on.

A family is a function ``generate(canvas) -> heights`` registered under a name
with :func:`register_family`; :data:`FAMILIES` maps names to
:class:`TerrainFamily` records, which are callable like the function. Families are
always picked by name through :func:`get_family`, never by evaluating a string.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import TravlibError
from ._noise import NoiseComponent, as_rng, cell_centres_m, simplex_noise

#: Fractions of the map's side where the modulation ramps of :class:`Canvas` leave 0 and reach 1.
RAMP_START, RAMP_END = 0.05, 0.6


class Canvas:
    """The grid, the modulation ramps and the random stream of one terrain being generated.

    Family generators take a canvas and return heights [m] (an array broadcastable to
    :attr:`shape`). Every random choice goes through the canvas (:meth:`noise`,
    :meth:`uniform`, :meth:`choice`), so it comes from the one generator seeded by the
    terrain's config, and every drawn parameter is recorded in :attr:`params`.

    Parameters
    ----------
    size_px : int
        Side of the square map [px].
    side_m : float
        Side of the square map [m].
    rng : int, numpy.random.Generator or None
        The random stream.
    params : dict, optional
        Where drawn parameters are recorded (shared by sub-canvases).
    prefix : str, optional
        Prefix of the keys recorded by this canvas (``"hills."`` inside ``mixed``).

    Attributes
    ----------
    shape : tuple of int
        ``(ny, nx)`` = ``(size_px, size_px)``.
    resolution_m : float
        Cell side [m/px].
    x_m, y_m : numpy.ndarray
        Cell-centre coordinates, a row ``(1, nx)`` and a column ``(ny, 1)`` [m].
    wx, wy : numpy.ndarray
        The modulation ramps 0 -> 1 along x (a row) and along y (a column): 0 over the first
        :data:`RAMP_START` of the side (a flat margin at the easy corner), rising linearly
        to 1 at :data:`RAMP_END` of the side and 1 beyond, so that the hard half of a map
        has its features at 80 % of their strength or more.
    """

    def __init__(self, size_px: int, side_m: float, rng: int | np.random.Generator | None = None,
                 params: dict | None = None, prefix: str = "") -> None:
        self.size_px = int(size_px)
        self.side_m = float(side_m)
        self.shape = (self.size_px, self.size_px)
        self.resolution_m = self.side_m / self.size_px
        centres = cell_centres_m(self.size_px, self.resolution_m)
        self.x_m = centres[np.newaxis, :]
        self.y_m = centres[:, np.newaxis]
        ramp = np.clip((np.linspace(0.0, 1.0, self.size_px) - RAMP_START) / (RAMP_END - RAMP_START), 0.0, 1.0)
        self.wx = ramp[np.newaxis, :]
        self.wy = ramp[:, np.newaxis]
        self.rng = as_rng(rng)
        self.params = {} if params is None else params
        self.prefix = prefix

    def sub(self, name: str) -> Canvas:
        """A canvas on the same grid and random stream that records its parameters as ``name.key``."""
        return Canvas(self.size_px, self.side_m, self.rng, self.params, f"{self.prefix}{name}.")

    def record(self, key: str, value):
        """Record a drawn parameter and return it."""
        self.params[self.prefix + key] = value
        return value

    def uniform(self, key: str, low: float, high: float) -> float:
        """A float drawn uniformly from ``[low, high)``, recorded as ``key``."""
        return self.record(key, float(self.rng.uniform(low, high)))

    def choice(self, key: str, options: tuple, size: int | None = None):
        """One option (or ``size`` distinct options, as a tuple) drawn uniformly, recorded as ``key``."""
        if size is None:
            return self.record(key, options[int(self.rng.integers(len(options)))])
        picked = self.rng.choice(len(options), size=size, replace=False)
        return self.record(key, tuple(options[int(i)] for i in picked))

    def noise(self, period_m: float) -> np.ndarray:
        """A fresh simplex noise field of period ``period_m`` [m], values in [-1, 1]."""
        return simplex_noise(self.shape, period_m, self.resolution_m, self.rng)

    def noise_sum(self, components: tuple[NoiseComponent, ...]) -> np.ndarray:
        """The weighted sum of noise components (see :class:`travlib.terrain.NoiseComponent`), each
        weighted by this canvas's ramp along its modulation axis (:attr:`wx`, :attr:`wy`, or 1)."""
        total = np.zeros(self.shape)
        for comp in components:
            weight = {"x": self.wx, "y": self.wy, "none": 1.0}[comp.modulation]
            total = total + comp.amplitude_m * weight * self.noise(comp.period_m)
        return total


@dataclass(frozen=True)
class TerrainFamily:
    """A registered terrain family.

    Attributes
    ----------
    name : str
        Registry key.
    generate : callable
        ``generate(canvas) -> heights`` [m].
    height_range_m : tuple of float
        ``(lowest, highest)`` height [m] any terrain of the family can have (ground level is 0).
    description : str
        One line saying what the family has (the first line of the generator's docstring).
    """

    name: str
    generate: Callable[[Canvas], np.ndarray]
    height_range_m: tuple[float, float]
    description: str = ""

    def __call__(self, canvas: Canvas) -> np.ndarray:
        return self.generate(canvas)


#: Terrain families by name, in registration order.
FAMILIES: dict[str, TerrainFamily] = {}


def register_family(name: str, height_range_m: tuple[float, float]):
    """Decorator registering ``generate(canvas) -> heights`` as the terrain family ``name``.

    Parameters
    ----------
    name : str
        The family's name; registering a taken name is an error.
    height_range_m : tuple of float
        ``(lowest, highest)`` height [m] the generator can produce.

    Examples
    --------
    >>> @register_family("flat-doc-example", height_range_m=(0.0, 0.0))
    ... def flat(canvas):
    ...     '''Nothing at all.'''
    ...     return np.zeros(canvas.shape)
    >>> FAMILIES["flat-doc-example"].description
    'Nothing at all.'
    >>> del FAMILIES["flat-doc-example"]
    """
    low, high = (float(h) for h in height_range_m)
    if not low <= high:
        raise TravlibError(f"height range of family {name!r} must be (low, high), got {height_range_m}")

    def decorator(generate: Callable[[Canvas], np.ndarray]) -> Callable[[Canvas], np.ndarray]:
        if name in FAMILIES:
            raise TravlibError(f"terrain family {name!r} is already registered")
        doc = (generate.__doc__ or "").strip().splitlines()
        FAMILIES[name] = TerrainFamily(name, generate, (low, high), doc[0] if doc else "")
        return generate

    return decorator


def get_family(name: str) -> TerrainFamily:
    """The family registered as ``name``; a :class:`~travlib.errors.TravlibError` listing the known ones."""
    try:
        return FAMILIES[name]
    except (KeyError, TypeError):
        known = ", ".join(FAMILIES)
        raise TravlibError(f"unknown terrain family {name!r}; known families: {known}") from None
