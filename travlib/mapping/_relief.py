"""Relief maps: the RMS deviation of the terrain from its local plane, over a disc around each cell.

The planning map of a traversability model treats *smooth* patches apart
(:mod:`travlib.classify._planning`): those whose inscribed disc deviates from its least-squares
plane by at most a tenth of the robot's wheel radius (RMS). :func:`patch_relief_m` measures it on a
patch; :func:`relief_map` gives the same number at every cell of a map, for every heading at once
(the disc does not turn with the robot).

How: over a disc ``D`` of offsets ``(u, v)`` from the cell, symmetric so that ``sum u = sum v =
sum u v = 0`` and ``sum u^2 = sum v^2 = I``, the plane's residual variance is
``S2 / n - (S1 / n)^2 - (Su^2 + Sv^2) / (n I)`` with ``S1 = sum h``, ``S2 = sum h^2``, ``Su = sum u h``,
``Sv = sum v h``: five correlations of the heightmap with the disc and its two moments, by FFT.
"""

from __future__ import annotations

import numpy as np

from ..heightmap import Heightmap

__all__ = ["relief_map"]


def _disc(radius_px: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(disc, u, v)`` on the odd square of pixel offsets that holds a disc of ``radius_px``."""
    k = int(np.ceil(radius_px))
    u = np.arange(-k, k + 1, dtype=np.float64)
    uu, vv = np.meshgrid(u, u)
    disc = (uu ** 2 + vv ** 2 <= radius_px ** 2).astype(np.float64)
    return disc, uu * disc, vv * disc


def relief_map(hm: Heightmap, x_m, y_m, radius_m: float) -> np.ndarray:
    """``(R, C)`` relief [m] at the cells ``(x_m[c], y_m[r])``: the RMS deviation of the heights within
    ``radius_m`` of the map pixel that holds the cell's centre from their least-squares plane (module
    docstring); NaN where the disc reaches an unknown height or the map's edge.

    With ``radius_m`` half the patch side it is :func:`travlib.classify.patch_relief_m` of the cell's
    patch, up to resampling (the map's pixels against the patch's; tested within 1 mm).
    """
    from scipy.signal import fftconvolve

    res = float(hm.resolution_m)
    disc, u, v = _disc(radius_m / res - 0.5)  # pixel centres within the patch's own inscribed disc
    z = hm.heights_m.astype(np.float64)
    known = np.isfinite(z)
    h = np.where(known, z - (np.mean(z[known]) if known.any() else 0.0), 0.0)

    def corr(a, kernel):
        return fftconvolve(a, kernel[::-1, ::-1], mode="same")

    n_disc = disc.sum()
    count = corr(known.astype(np.float64), disc)
    s1, s2 = corr(h, disc), corr(h * h, disc)
    su, sv = corr(h, u), corr(h, v)
    inertia = float((u * u).sum())
    var = s2 / n_disc - (s1 / n_disc) ** 2 - (su ** 2 + sv ** 2) / (n_disc * inertia)
    relief = np.sqrt(np.maximum(var, 0.0))  # FFT rounding: tiny negatives on a plane
    relief[count < n_disc - 0.5] = np.nan
    r = np.clip(np.floor(np.asarray(y_m, dtype=np.float64) / res).astype(int), 0, hm.shape[0] - 1)
    c = np.clip(np.floor(np.asarray(x_m, dtype=np.float64) / res).astype(int), 0, hm.shape[1] - 1)
    return relief[np.ix_(r, c)]
