"""The built-in terrain families: sums and scalar functions of noise (see the table in the package docs).

Every family follows the paper's modulation scheme: one feature's weight (its
height, depth or density) ramps 0 -> 1 along x and another's along y, so every
map is flat ground around ``(x, y) = (0, 0)`` and hardest at the far corner.
Features come from applying scalar functions to noise values: a threshold gives
bumps and holes, ``floor`` gives terraces, ``|noise| / |grad noise|`` (the
distance to the noise's zero line) gives narrow grooves.

Difficulty: the ranges are chosen so that the hard half of every family defeats the
simulated P3-AT (:mod:`travlib.sim.robots`): it stalls at 5 cm steps, on slopes of
30 degrees and more, in holes and grooves deeper than about 5 cm that are wider than a
third of its 21.5 cm wheels, and against bumps, bars and rocks of more than about
10 cm; the features here reach 30 cm steps and bars, 50 cm bumps, rocks and holes,
slopes beyond 40 degrees and 2 m of relief (chapter 1 shows where the robot ends
stopped on each family).
"""

from __future__ import annotations

import numpy as np

from ._noise import NOISE_PEAK, NoiseComponent
from ._registry import FAMILIES, Canvas, register_family


def _blobs(noise: np.ndarray, threshold, sharpness: float) -> np.ndarray:
    """Where ``noise`` exceeds ``threshold``, a blob rising from 0 to 1; exactly 0 elsewhere.

    The blob reaches 1 where the noise reaches its peak (:data:`NOISE_PEAK`); ``sharpness`` < 1
    gives steep sides and flat tops, > 1 smooth domes.
    """
    return np.clip((noise - threshold) / (NOISE_PEAK - threshold), 0.0, 1.0) ** sharpness


def _grooves(noise: np.ndarray, resolution_m: float, half_width_m: float) -> np.ndarray:
    """1 within ``half_width_m`` [m] of the zero line of ``noise``, else 0 (grooves of constant width).

    The distance to the zero line is estimated to first order as ``|noise| / |grad noise|``.
    """
    grad_y, grad_x = np.gradient(noise, resolution_m)
    distance_m = np.abs(noise) / np.maximum(np.hypot(grad_x, grad_y), 1e-9)
    return (distance_m < half_width_m).astype(np.float64)


@register_family("bumps", height_range_m=(0.0, 0.5))
def bumps(c: Canvas) -> np.ndarray:
    """Bumps protruding from flat ground, up to 50 cm: taller along y, denser along x."""
    period_m = c.uniform("period_m", 0.5, 1.6)
    height_m = c.uniform("height_m", 0.35, 0.50)
    sharpness = c.uniform("sharpness", 0.3, 0.8)  # steep sides, rounded tops
    threshold = 0.4 - 0.5 * c.wx  # few bumps at x = 0, about half of the ground at x = max
    return height_m * c.wy * _blobs(c.noise(period_m), threshold, sharpness)


@register_family("holes", height_range_m=(-0.6, 0.0))
def holes(c: Canvas) -> np.ndarray:
    """Holes dug into flat ground, up to 60 cm deep and 0.4-1.5 m wide: deeper along y, denser along x."""
    period_m = c.uniform("period_m", 0.8, 2.5)
    depth_m = c.uniform("depth_m", 0.35, 0.60)
    sharpness = c.uniform("sharpness", 0.15, 0.45)  # steep walls, flat bottoms
    threshold = 0.4 - 0.5 * c.wx
    return -depth_m * c.wy * _blobs(-c.noise(period_m), threshold, sharpness)


@register_family("slope_rocks", height_range_m=(0.0, 2.8))
def slope_rocks(c: Canvas) -> np.ndarray:
    """A slope rising along x, with undulations steepening along x (up to 40-60 degrees) and rocks
    up to 50 cm growing along y."""
    rise_m = c.uniform("rise_m", 0.5, 1.5)  # height gained over the map along x
    wave_m = c.uniform("wave_amplitude_m", 0.4, 0.8)
    wave_period_m = c.uniform("wave_period_m", 1.5, 3.5)
    rock_period_m = c.uniform("rock_period_m", 0.3, 0.8)
    rock_height_m = c.uniform("rock_height_m", 0.20, 0.50)
    threshold = c.uniform("rock_threshold", 0.0, 0.3)
    slope = rise_m * c.wx**2  # level at x = 0, steepest (2 * rise / side) at x = max
    waves = wave_m * c.wx * 0.5 * (c.noise(wave_period_m) + 1.0)  # in [0, wave_m]
    return slope + waves + rock_height_m * c.wy * _blobs(c.noise(rock_period_m), threshold, 0.7)


@register_family("steps", height_range_m=(0.0, 1.6))
def steps(c: Canvas) -> np.ndarray:
    """Terraces: smooth relief growing along x and y, quantised into steps of 6 to 30 cm."""
    step_m = c.uniform("step_height_m", 0.06, 0.30)
    relief = np.zeros(c.shape)
    for axis, weight in (("x", c.wx), ("y", c.wy)):
        relief_m = c.uniform(f"relief_{axis}_m", 0.4, 0.8)
        period_m = c.uniform(f"period_{axis}_m", 1.5, 4.0)
        relief = relief + relief_m * weight * 0.5 * (c.noise(period_m) + 1.0)  # in [0, relief_m]
    return np.floor(relief / step_m) * step_m  # flat treads, vertical risers of one step or more


@register_family("rails", height_range_m=(-0.3, 0.0))
def rails(c: Canvas) -> np.ndarray:
    """Rail-like grooves 20 to 32 cm wide and up to 30 cm deep along curved lines: deeper along x for
    one set, along y for the other. A wheel (21.5 cm) falls into one; narrower grooves are bridged by
    the wheels and stop the robot only when the heightfield is coarser than the map (chapter 2)."""
    half_width_m = c.uniform("half_width_m", 0.10, 0.16)
    depth = np.zeros(c.shape)
    for axis, weight in (("x", c.wx), ("y", c.wy)):
        depth_m = c.uniform(f"depth_{axis}_m", 0.18, 0.30)
        period_m = c.uniform(f"period_{axis}_m", 1.8, 4.5)
        grooves = _grooves(c.noise(period_m), c.resolution_m, half_width_m)
        depth = np.maximum(depth, depth_m * weight * grooves)
    return -depth


@register_family("bars", height_range_m=(0.0, 0.3))
def bars(c: Canvas) -> np.ndarray:
    """Straight raised bars (blocks or rounded speed bumps) across x or y, up to 30 cm, taller towards
    the far edge."""
    across = c.choice("across", ("x", "y"))  # bars are strips of constant `across` coordinate
    max_height_m = c.uniform("max_height_m", 0.20, 0.30)
    u_m = c.x_m[0] if across == "x" else c.y_m[:, 0]
    ramp = c.wx[0] if across == "x" else c.wy[:, 0]
    profile = np.zeros_like(u_m)
    heights_m = []
    start_m = 0.0
    while True:
        start_m += float(c.rng.uniform(0.3, 1.0))  # gap before the bar
        width_m = float(c.rng.uniform(0.05, 0.40))
        if start_m + width_m > c.side_m:
            break
        centre = min(int((start_m + width_m / 2) / c.resolution_m), len(ramp) - 1)
        height_m = max_height_m * float(ramp[centre]) * float(c.rng.uniform(0.7, 1.0))
        t = (u_m - start_m) / width_m
        inside = (t >= 0) & (t < 1)
        rounded = bool(c.rng.random() < 0.5)
        profile[inside] = height_m * (np.sin(np.pi * t[inside]) if rounded else 1.0)
        heights_m.append(height_m)
        start_m += width_m
    c.record("bar_heights_m", heights_m)
    return profile[np.newaxis, :] if across == "x" else profile[:, np.newaxis]


@register_family("hills", height_range_m=(-1.28, 1.28))
def hills(c: Canvas) -> np.ndarray:
    """The paper's example: rocks (period 0.3-0.6 m, up to 56 cm) growing along x plus hills (period
    2-4.5 m, up to 2 m of relief, slopes beyond 40 degrees) growing along y."""
    u = c.uniform
    rocks = NoiseComponent(u("rock_period_m", 0.3, 0.6), u("rock_amplitude_m", 0.18, 0.28), "x")
    hill = NoiseComponent(u("hill_period_m", 2.0, 4.5), u("hill_amplitude_m", 0.7, 1.0), "y")
    return c.noise_sum((rocks, hill))


@register_family("rough", height_range_m=(-0.48, 0.48))
def rough(c: Canvas) -> np.ndarray:
    """Small-scale roughness: gravel and stones (0.1-0.5 m) along x, lumps (0.6-1.5 m) along y."""
    u = c.uniform
    return c.noise_sum((
        NoiseComponent(u("gravel_period_m", 0.10, 0.20), u("gravel_amplitude_m", 0.01, 0.05), "x"),
        NoiseComponent(u("stone_period_m", 0.25, 0.50), u("stone_amplitude_m", 0.10, 0.18), "x"),
        NoiseComponent(u("lump_period_m", 0.6, 1.5), u("lump_amplitude_m", 0.15, 0.25), "y"),
    ))


#: Families that ``mixed`` lays over its base of gentle hills.
MIXED_FEATURES = ("bumps", "holes", "rails", "bars")


@register_family("mixed", height_range_m=(-1.412, 1.312))
def mixed(c: Canvas) -> np.ndarray:
    """Families mixed on one map: 40 % of ``hills`` with three of bumps, holes, rails and bars on top."""
    z = FAMILIES["hills"](c.sub("hills")) * 0.4
    for name in c.choice("features", MIXED_FEATURES, size=3):
        z = z + FAMILIES[name](c.sub(name))
    return z
