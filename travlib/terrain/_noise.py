"""Simplex noise fields, the x / y modulation ramps and weighted sums of noise components.

This module owns the one place where travlib calls :mod:`opensimplex`: one
``noise2array`` call per noise field (numba-compiled when numba is installed),
each with its own :class:`opensimplex.OpenSimplex` instance seeded from a
:class:`numpy.random.Generator`, never opensimplex's global seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import opensimplex

from ..errors import TravlibError, require_positive

#: The modulations a noise component may have: its weight ramps 0 -> 1 along x, along y, or is 1.
MODULATIONS = ("x", "y", "none")

Modulation = Literal["x", "y", "none"]

#: The largest ``|value|`` 2-D OpenSimplex noise reaches (about sqrt(3) / 2; the library promises <= 1).
NOISE_PEAK = 0.866


def as_rng(rng: int | np.random.Generator | None) -> np.random.Generator:
    """A :class:`numpy.random.Generator` from a seed, a generator (returned as is) or ``None`` (fresh)."""
    return np.random.default_rng(rng)


def cell_centres_m(n_px: int, resolution_m: float) -> np.ndarray:
    """Coordinates of the centres of ``n_px`` cells of side ``resolution_m`` [m]: ``(i + 0.5) * res``."""
    return (np.arange(n_px) + 0.5) * resolution_m


def modulation_weights(shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The two modulation ramps of a terrain: weights going 0 -> 1 along x and along y.

    Parameters
    ----------
    shape : tuple of int
        ``(ny, nx)`` of the map, in cells.

    Returns
    -------
    weight_x, weight_y : numpy.ndarray
        Arrays of ``shape`` (float64). ``weight_x[iy, ix] = ix / (nx - 1)`` is 0 on the
        first column (x smallest) and 1 on the last; ``weight_y[iy, ix] = iy / (ny - 1)``
        is 0 on row 0 (the bottom, y smallest) and 1 on the top row.

    Examples
    --------
    >>> wx, wy = modulation_weights((3, 5))
    >>> wx[0].tolist(), wy[:, 0].tolist()
    ([0.0, 0.25, 0.5, 0.75, 1.0], [0.0, 0.5, 1.0])
    """
    ny, nx = (int(n) for n in shape)
    return np.meshgrid(np.linspace(0.0, 1.0, nx), np.linspace(0.0, 1.0, ny))


def simplex_noise(shape: tuple[int, int], period_m: float, resolution_m: float,
                  rng: int | np.random.Generator | None = None) -> np.ndarray:
    """A field of 2-D OpenSimplex noise with a given spatial period.

    Parameters
    ----------
    shape : tuple of int
        ``(ny, nx)`` in cells; the field is indexed ``[iy, ix]`` like a heightmap.
    period_m : float
        Spatial period of the noise [m]: the noise is sampled at ``(x_m, y_m) / period_m``.
    resolution_m : float
        Side of one cell [m/px]; samples are taken at the cell centres.
    rng : int, numpy.random.Generator or None
        Source of the noise's permutation seed and of a random offset of the noise lattice.

    Returns
    -------
    numpy.ndarray
        Float64 array of ``shape`` with values in [-1, 1] (in practice about [-0.87, 0.87]).

    Examples
    --------
    >>> n = simplex_noise((64, 64), period_m=0.3, resolution_m=0.02, rng=0)
    >>> n.shape, bool(np.abs(n).max() <= 1)
    ((64, 64), True)
    """
    require_positive(period_m, "noise period", unit="m")
    rng = as_rng(rng)
    generator = opensimplex.OpenSimplex(int(rng.integers(2**63 - 1)))
    offset_x, offset_y = rng.uniform(0.0, 256.0, size=2)  # in periods; hides the lattice origin
    ny, nx = shape
    x = cell_centres_m(nx, resolution_m) / period_m + offset_x
    y = cell_centres_m(ny, resolution_m) / period_m + offset_y
    return generator.noise2array(x, y)  # shape (y.size, x.size) = (ny, nx)


@dataclass(frozen=True)
class NoiseComponent:
    """One term of a sum of simplex noise: ``amplitude_m * weight * noise(period_m)``.

    Parameters
    ----------
    period_m : float
        Spatial period of the noise [m] (0.3 gives rocks, 10 gives hills on a 10 m map).
    amplitude_m : float
        Peak amplitude [m]: the term lies in ``[-amplitude_m, amplitude_m]``, so the paper's
        "period 30 cm scaled to a height of 20 cm" is ``NoiseComponent(0.3, 0.1, ...)``.
    modulation : {"x", "y", "none"}
        The weight of the term: a ramp 0 -> 1 along x, along y (see
        :func:`modulation_weights`), or a constant 1.

    Examples
    --------
    >>> rocks = NoiseComponent(period_m=0.3, amplitude_m=0.1, modulation="x")
    """

    period_m: float
    amplitude_m: float
    modulation: Modulation = "none"

    def __post_init__(self) -> None:
        require_positive(self.period_m, "noise period", unit="m")
        if not (np.isfinite(self.amplitude_m) and self.amplitude_m >= 0):
            raise TravlibError(f"noise amplitude must be >= 0, got {self.amplitude_m} m")
        if self.modulation not in MODULATIONS:
            raise TravlibError(f"unknown modulation {self.modulation!r}; "
                               f"choose one of {', '.join(MODULATIONS)}")
        object.__setattr__(self, "period_m", float(self.period_m))
        object.__setattr__(self, "amplitude_m", float(self.amplitude_m))


def modulation_weight(modulation: Modulation, shape: tuple[int, int]) -> np.ndarray | float:
    """The weight of a component of ``modulation``, broadcastable to ``shape`` (a row, a column or 1.0)."""
    ny, nx = shape
    if modulation == "x":
        return np.linspace(0.0, 1.0, nx)[np.newaxis, :]
    if modulation == "y":
        return np.linspace(0.0, 1.0, ny)[:, np.newaxis]
    if modulation == "none":
        return 1.0
    raise TravlibError(f"unknown modulation {modulation!r}; choose one of {', '.join(MODULATIONS)}")


def noise_sum(components: tuple[NoiseComponent, ...] | list[NoiseComponent], shape: tuple[int, int],
              resolution_m: float, rng: int | np.random.Generator | None = None) -> np.ndarray:
    """The weighted sum of noise components, each drawn as a fresh noise field.

    Parameters
    ----------
    components : sequence of NoiseComponent
        The terms; an empty sequence gives zeros.
    shape : tuple of int
        ``(ny, nx)`` in cells.
    resolution_m : float
        Side of one cell [m/px].
    rng : int, numpy.random.Generator or None
        Source of every field's seed, drawn in the order of ``components``.

    Returns
    -------
    numpy.ndarray
        Float64 heights [m] of ``shape``, within ``+-sum(c.amplitude_m)``.

    Examples
    --------
    >>> rocky_hills = (NoiseComponent(0.3, 0.1, "x"), NoiseComponent(10.0, 1.5, "y"))
    >>> z = noise_sum(rocky_hills, (512, 512), 10 / 512, rng=7)
    >>> float(np.abs(z[0, 0])) < 1e-3  # both weights are zero at (x, y) = (0, 0)
    True
    """
    rng = as_rng(rng)
    total = np.zeros(shape)
    for c in components:
        total += c.amplitude_m * modulation_weight(c.modulation, shape) * simplex_noise(
            shape, c.period_m, resolution_m, rng)
    return total
