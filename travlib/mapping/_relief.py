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

:func:`ahead_relief_map` does the same over the rectangle a move from rest drives over
(:func:`travlib.classify.ahead_region_m`), which turns with the robot: one set of correlations per
heading, shared by opposite headings (the rectangle about its centre is symmetric under a half turn,
``u, v -> -u, -v``, and the residual is quadratic in ``Su, Sv``), sampled at the rectangle's centre.
The discrete rectangle's offsets need not have ``sum u v = 0``: the plane's residual variance is
``S2 / n - (S1 / n)^2 - s^T M^-1 s / n`` with ``s = (Su, Sv)`` and ``M`` the offsets' second moments;
the plane's slopes are ``M^-1 s`` (``return_tilt``: its tilt, the angle of their norm, the same for
opposite headings).
"""

from __future__ import annotations

import numpy as np

from ..heightmap import Heightmap

__all__ = ["ahead_relief_map", "relief_map"]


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


def _rectangle_relief(spectra, shape: list[int], image_shape, k: int, res: float, yaw: float,
                      half_length: float, half_width: float) -> tuple[np.ndarray, np.ndarray]:
    """Relief [m] and tilt [deg] of the plane at every map pixel over the rectangle ``|u| <= half_length``,
    ``|v| <= half_width`` about it, turned by ``yaw`` (module docstring); ``spectra``: the map's ``h``,
    ``h^2`` and known mask, transformed at ``shape``; ``k``: the kernel's half side [px]."""
    from scipy import fft

    d = np.arange(-k, k + 1, dtype=np.float64) * res
    dx, dy = np.meshgrid(d, d)
    c, s = np.cos(yaw), np.sin(yaw)
    u, v = c * dx + s * dy, -s * dx + c * dy
    mask = ((np.abs(u) <= half_length) & (np.abs(v) <= half_width)).astype(np.float64)
    uu, vv = u * mask, v * mask
    n = mask.sum()
    m_inv = np.linalg.inv(np.array([[(uu * uu).sum(), (uu * vv).sum()],
                                    [(uu * vv).sum(), (vv * vv).sum()]]))

    def corr(spectrum, kernel):  # correlation = convolution with the flipped kernel, offset by k
        full = fft.irfft2(spectrum * fft.rfft2(kernel[::-1, ::-1], shape), shape)
        return full[k:k + image_shape[0], k:k + image_shape[1]]

    h_spec, h2_spec, known_spec = spectra
    s1, s2, count = corr(h_spec, mask), corr(h2_spec, mask), corr(known_spec, mask)
    su, sv = corr(h_spec, uu), corr(h_spec, vv)
    quad = m_inv[0, 0] * su * su + 2 * m_inv[0, 1] * su * sv + m_inv[1, 1] * sv * sv
    relief = np.sqrt(np.maximum(s2 / n - (s1 / n) ** 2 - quad / n, 0.0))  # FFT rounding: tiny negatives
    slope_u = m_inv[0, 0] * su + m_inv[0, 1] * sv
    slope_v = m_inv[0, 1] * su + m_inv[1, 1] * sv
    tilt = np.degrees(np.arctan(np.hypot(slope_u, slope_v)))
    unknown = count < n - 0.5
    relief[unknown] = np.nan
    tilt[unknown] = np.nan
    return relief, tilt


def ahead_relief_map(hm: Heightmap, x_m, y_m, yaws_rad, region_m: tuple[float, float, float], *,
                     return_tilt: bool = False):
    """``(K, R, C)`` relief ahead [m] at the cells ``(x_m[c], y_m[r])`` for the headings ``yaws_rad``
    ``(K,)``: the RMS deviation from their least-squares plane of the heights whose pixel centres lie in
    the robot-frame rectangle ``region_m = (u_rear, u_front, half_width)``
    (:func:`travlib.classify.ahead_region_m`) of a robot at the cell heading ``yaw`` (module docstring);
    NaN where it reaches an unknown height or the map's edge. With ``return_tilt``: the pair ``(relief_m,
    tilt_deg)``, ``tilt_deg`` the angle of that plane to the horizontal [deg].

    It is :func:`travlib.classify.ahead_relief_m` of the cell's patch, up to resampling (the map's pixels
    against the patch's, the rectangle's centre taken at the map pixel that holds it).
    """
    from scipy import fft

    res = float(hm.resolution_m)
    rear, front, half_width = (float(v) for v in region_m)
    half_length, centre = 0.5 * (front - rear), 0.5 * (front + rear)
    z = hm.heights_m.astype(np.float64)
    known = np.isfinite(z)
    h = np.where(known, z - (np.mean(z[known]) if known.any() else 0.0), 0.0)
    k = int(np.ceil(np.hypot(half_length, half_width) / res)) + 1
    shape = [fft.next_fast_len(n + 2 * k, real=True) for n in h.shape]
    spectra = [fft.rfft2(a, shape) for a in (h, h * h, known.astype(np.float64))]
    x = np.asarray(x_m, dtype=np.float64)
    y = np.asarray(y_m, dtype=np.float64)
    yaws = np.asarray(yaws_rad, dtype=np.float64)
    out = np.full((len(yaws), len(y), len(x)), np.nan)
    tilt = np.full_like(out, np.nan)
    by_axis: dict[float, tuple[np.ndarray, np.ndarray]] = {}   # opposite headings share one rectangle
    for i, yaw in enumerate(yaws):
        axis = round(float(np.degrees(yaw)) % 180.0, 6) % 180.0
        if axis not in by_axis:
            by_axis[axis] = _rectangle_relief(spectra, shape, h.shape, k, res, float(yaw), half_length,
                                              half_width)
        r = np.floor((y + centre * np.sin(yaw)) / res).astype(int)
        c = np.floor((x + centre * np.cos(yaw)) / res).astype(int)
        inside = ((r >= 0) & (r < hm.shape[0]))[:, None] & ((c >= 0) & (c < hm.shape[1]))[None, :]
        at = np.ix_(np.clip(r, 0, hm.shape[0] - 1), np.clip(c, 0, hm.shape[1] - 1))
        out[i] = np.where(inside, by_axis[axis][0][at], np.nan)
        tilt[i] = np.where(inside, by_axis[axis][1][at], np.nan)
    return (out, tilt) if return_tilt else out
