"""The planner's input: a traversability map (:mod:`travlib.travmap`), and a geometric stand-in.

The planner reads the one map type and file of :mod:`travlib.travmap`
(:func:`~travlib.travmap.read_map`: a file that is not such a map is a
:class:`~travlib.errors.TravlibError`); :data:`PlanMap` is that type under the planner's name.

:func:`slope_proxy_map` builds a map of the same shape from a heightmap's
geometry alone (directional slope and roughness through logistic curves). It
is *not* a classifier: it stands in for the learned maps where those are not
available (timing benchmarks, examples), and says so in its ``cards``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TravlibError
from ..heightmap import Heightmap
from ..travmap import TraversabilityMap, read_map

#: The planner's map is the one traversability-map type (an alias kept for the planner's users).
PlanMap = TraversabilityMap


def load_planning_map(path: str | Path) -> TraversabilityMap:
    """A traversability map file (:func:`travlib.travmap.read_map`)."""
    return read_map(path)


# ------------------------------------------------------------------ geometric proxy
def _logistic(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.clip(x, -50, 50)))


def slope_proxy_map(heightmap: Heightmap, orientations: int = 32, stride_m: float = 0.1,
                    max_climb: float = 0.35, max_roughness_m: float = 0.03,
                    margin_m: float = 0.85) -> TraversabilityMap:
    """A geometric stand-in for a learned traversability map (module docstring).

    ``P(move along yaw)`` is a logistic of the uphill slope along ``yaw`` (rise over run,
    averaged over about 0.6 m; 50 % at ``max_climb``) times a logistic of the
    roughness (standard deviation of the heights around a 0.3 m smoothing; 50 % at
    ``max_roughness_m``); ``P(turn)`` uses the slope's magnitude and the roughness.
    Cells within ``margin_m`` of the border or of an unknown cell are NaN.
    """
    from scipy import ndimage

    res = heightmap.resolution_m
    z = heightmap.heights_m.astype(np.float64)
    known = np.isfinite(z)
    zf = np.where(known, z, np.nanmean(z))
    smooth = ndimage.gaussian_filter(zf, 0.3 / res)
    gy, gx = np.gradient(smooth, res)
    resid = zf - ndimage.gaussian_filter(zf, 0.15 / res)
    rough = np.sqrt(np.maximum(ndimage.uniform_filter(resid**2, int(round(0.4 / res)) | 1), 0.0))
    step = max(1, int(round(stride_m / res)))
    rows = np.arange(step // 2, z.shape[0], step)
    cols = np.arange(step // 2, z.shape[1], step)
    gx, gy, rough = (a[np.ix_(rows, cols)] for a in (gx, gy, rough))
    m = int(math.ceil(margin_m / res))
    bad = ndimage.binary_dilation(~known, iterations=m) if not known.all() else np.zeros_like(known)
    bad = np.pad(bad[m:-m, m:-m], m, constant_values=True)[np.ix_(rows, cols)]
    yaw = 2 * np.pi * np.arange(orientations) / orientations
    climb = np.cos(yaw)[:, None, None] * gx + np.sin(yaw)[:, None, None] * gy
    p_rough = _logistic((max_roughness_m - rough) / (0.15 * max_roughness_m))
    prob = _logistic((max_climb - climb) / (0.15 * max_climb)) * p_rough
    turn = _logistic((0.6 * max_climb - np.hypot(gx, gy)) / (0.15 * max_climb)) * p_rough
    prob[:, bad] = np.nan
    turn[bad] = np.nan
    cards = {"model": {"kind": "slope-proxy", "max_climb": max_climb, "max_roughness_m": max_roughness_m},
             "turn_model": {"kind": "slope-proxy"}}
    return TraversabilityMap(prob.astype(np.float32), yaw, (cols + 0.5) * res, (rows + 0.5) * res,
                             turn.astype(np.float32), cards, name=f"{heightmap.name}-proxy")


# ------------------------------------------------------------------ the book's maps, cached
@dataclass(frozen=True)
class ProxySpec:
    """Cache key of the geometric stand-in of :func:`planning_map`.

    Attributes
    ----------
    heightmap : str
        Registered map name (:func:`travlib.maps.load_map`).
    orientations : int
        Headings of the map.
    stride_m : float
        Cell side [m].
    kind : str
        ``"slope-proxy"`` (:func:`slope_proxy_map` with its defaults).
    seed : int
        Unused (the map is deterministic); kept for the cache's convention.
    """

    heightmap: str
    orientations: int = 32
    stride_m: float = 0.1  # [m]
    kind: str = "slope-proxy"
    seed: int = 0


def planning_map(heightmap: str, orientations: int = 32, stride_m: float = 0.1, progress: bool = False,
                 source: str = "auto"):
    """``(map, heightmap)``: the traversability map the book plans on, of a registered heightmap.

    ``source="auto"``: :func:`travlib.mapping.real_map` (the shipped CNNs' dense map, cached
    by the mapping stage), or, while no model is shipped, :func:`slope_proxy_map` (cached,
    kind ``plan_maps``; its ``cards["model"]["kind"]`` says ``"slope-proxy"``).
    ``"shipped"`` or ``"proxy"`` forces one (``"shipped"`` without a shipped model is a
    :class:`~travlib.classify.ModelError`).
    """
    from ..cache import cached
    from ..classify import ModelError
    from ..maps import load_map as load_heightmap

    if source not in ("auto", "shipped", "proxy"):
        raise TravlibError(f"unknown map source {source!r}; choose auto, shipped or proxy")
    if source != "proxy":
        from ..mapping import real_map

        try:
            return real_map(heightmap, orientations, stride_m, progress=progress)
        except ModelError:
            if source == "shipped":
                raise
    hm = load_heightmap(heightmap)

    def build(folder):
        tm = slope_proxy_map(hm, orientations, stride_m)
        np.savez_compressed(folder / "map.npz", prob=tm.prob, yaw_rad=tm.yaw_rad, x_m=tm.x_m, y_m=tm.y_m,
                            turn_prob=tm.turn_prob, cards=json.dumps(tm.cards))

    folder = cached("plan_maps", ProxySpec(heightmap, int(orientations), float(stride_m)), build)
    return load_planning_map(folder / "map.npz"), hm
