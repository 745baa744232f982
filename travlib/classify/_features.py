"""Hand-made patch features: HOG (the paper's feature-based classifier) and geometry (slope, step, roughness).

HOG and the paper's "324 features"
----------------------------------
The paper (Sec. III-C) computes "HOG over 6 orientations, 8 px x 8 px per cell, and a
block of 3 x 3 cells, [which] results in a descriptor with 324 features". scikit-image's
:func:`skimage.feature.hog` slides blocks one cell at a time: an ``s x s`` image has
``c = floor(s / 8)`` cells and ``(c - 2)^2`` blocks of ``3 x 3 x orientations`` values.
With 6 orientations that is ``54 (c - 2)^2`` features, never 324 (it would need 6 blocks);
the paper's 60 px patch gives 7 cells, 25 blocks, **1350** features. 324 is
``4 blocks x 9 cells x 9 orientations``: scikit-image's default of 9 orientations (8 x 8 px
cells, 3 x 3 blocks, its defaults in 2017 too) on a patch of 32 to 39 px. The authors'
public code (romarcg/traversability_estimation) resizes patches before a commented-out call
``skimage.feature.hog(skimage.transform.resize(patch, (s, s)))`` with those defaults. So the
default :class:`HogConfig` reproduces the 324 features that way: the 60 px patch resized
to 32 px (0.0375 m/px, anti-aliased), 9 orientations, 8 x 8 px cells, 3 x 3 cells per
block, L2-Hys block normalisation (scikit-image's default). :meth:`HogConfig.as_stated`
is the paper's text taken literally (6 orientations on the 60 px patch, 1350 features).

Geometric features (GEO)
------------------------
What elevation-mapping traversability filters compute (slope of a fitted plane, step
height as the largest height change over a short window, roughness as the spread about
that plane), in two regions of the patch: **under** the robot (its footprint,
``|u| <= L/2, |v| <= W/2``) and **ahead** of it (``L/2 < u <= L/2 + ahead_m``, same width).
See :data:`GEOMETRIC_FEATURES` for the list and :func:`geometric_features`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..patches import PatchConfig, patch_axes_m


@dataclass(frozen=True)
class HogConfig:
    """HOG descriptor of a patch (module docstring). Defaults: the paper's 324 features.

    Attributes
    ----------
    orientations : int
    pixels_per_cell, cells_per_block : int
        Square cells [px] and blocks [cells].
    resize_px : int or None
        Resize the patch to ``resize_px`` square first (anti-aliased); ``None`` keeps it.
    block_norm : str
        scikit-image's block normalisation.
    """

    orientations: int = 9
    pixels_per_cell: int = 8  # [px]
    cells_per_block: int = 3  # [cells]
    resize_px: int | None = 32  # [px]
    block_norm: str = "L2-Hys"

    @classmethod
    def as_stated(cls) -> HogConfig:
        """The paper's text literally: 6 orientations on the 60 px patch (1350 features)."""
        return cls(orientations=6, resize_px=None)

    def n_features(self, size_px: int = 60) -> int:
        """Length of the descriptor of a ``size_px`` patch."""
        s = self.resize_px or size_px
        blocks = max(0, s // self.pixels_per_cell - self.cells_per_block + 1)
        return blocks * blocks * self.cells_per_block ** 2 * self.orientations


def hog_features(patches: np.ndarray, config: HogConfig = HogConfig()) -> np.ndarray:
    """HOG descriptors ``(N, config.n_features())`` float32 of ``(N, m, m)`` patches."""
    from skimage.feature import hog
    from skimage.transform import resize

    patches = np.asarray(patches)
    n, m = len(patches), patches.shape[-1] if patches.ndim == 3 else 0
    out = np.empty((n, config.n_features(m)), dtype=np.float32)
    s = config.resize_px
    for i in range(n):
        p = np.asarray(patches[i], dtype=np.float64)
        if s is not None and s != m:
            p = resize(p, (s, s), anti_aliasing=True, mode="edge")
        out[i] = hog(p, orientations=config.orientations,
                     pixels_per_cell=(config.pixels_per_cell, config.pixels_per_cell),
                     cells_per_block=(config.cells_per_block, config.cells_per_block),
                     block_norm=config.block_norm, feature_vector=True)
    return out


# ================================================================ geometry
#: Names of :func:`geometric_features`' columns, per region (``under_*`` then ``ahead_*``):
#: slope of the least-squares plane [rad], its pitch along the heading (uphill > 0) [rad],
#: step height: the largest height range in a ``step_window_m`` square window [m],
#: roughness: RMS of the residuals about the plane [m], the highest and (negated) lowest
#: height relative to the robot [m].
GEOMETRIC_QUANTITIES = ("slope_rad", "pitch_rad", "step_m", "roughness_m", "rise_m", "drop_m")
GEOMETRIC_FEATURES = tuple(f"{r}_{q}" for r in ("under", "ahead") for q in GEOMETRIC_QUANTITIES)


@dataclass(frozen=True)
class GeometryConfig:
    """Regions and windows of the geometric features.

    Attributes
    ----------
    length_m, width_m : float or None
        The robot's footprint, the "under" region [m]; ``None``: the robot's ``length_m`` and
        ``width_m`` (:meth:`for_robot`; the P3-AT's 0.50 m x 0.444 m).
    ahead_m : float or None
        Depth of the "ahead" region in front of the footprint [m]; ``None``: 0.6 of the robot's
        length (0.30 m for the P3-AT), the ground it covers in 2 s at its drive speed.
    step_window_m : float
        Side of the window of the step-height filter [m].
    """

    length_m: float | None = None  # [m]
    width_m: float | None = None  # [m]
    ahead_m: float | None = None  # [m]
    step_window_m: float = 0.10  # [m]

    def for_robot(self, spec=None) -> GeometryConfig:
        """The same config with every ``None`` taken from ``spec`` (a
        :class:`~travlib.robot_spec.RobotSpec`; ``None``: the default robot)."""
        if None not in (self.length_m, self.width_m, self.ahead_m):
            return self
        if spec is None:
            from ..robot_spec import DEFAULT_ROBOT, ROBOTS

            spec = ROBOTS[DEFAULT_ROBOT]
        def pick(given, derived):
            return derived if given is None else given

        return replace(self, length_m=pick(self.length_m, spec.length_m),
                       width_m=pick(self.width_m, spec.width_m),
                       ahead_m=pick(self.ahead_m, round(AHEAD_LENGTHS * spec.length_m, 4)))


#: Depth of GEO's "ahead" region in robot lengths (:class:`GeometryConfig`).
AHEAD_LENGTHS = 0.6


_PATCH = PatchConfig()
_GEOMETRY = GeometryConfig()


def _region_masks(config: GeometryConfig, patch: PatchConfig):
    a = patch_axes_m(patch)
    u, v = np.meshgrid(a, a)  # [iv, iu]
    side = np.abs(v) <= config.width_m / 2
    under = side & (np.abs(u) <= config.length_m / 2)
    ahead = side & (u > config.length_m / 2) & (u <= config.length_m / 2 + config.ahead_m)
    return u, v, (under, ahead)


#: Patches per chunk of :func:`geometric_features`.
_GEO_CHUNK = 1024


def geometric_features(patches: np.ndarray, config: GeometryConfig = GeometryConfig(),
                       patch: PatchConfig = _PATCH) -> np.ndarray:
    """Slope, pitch, step, roughness, rise and drop under and ahead of the robot: ``(N, 12)`` float64.

    Columns in the order of :data:`GEOMETRIC_FEATURES`. Computed :data:`_GEO_CHUNK` patches at a
    time, on two threads (numpy and scipy release the GIL): the filters' and fits' temporaries of a
    whole dataset are gigabytes, a chunk's stay in cache (10,000 patches: 0.8 s instead of 3.5 s).
    """
    from concurrent.futures import ThreadPoolExecutor

    n = len(patches)
    config = config.for_robot()
    if n <= _GEO_CHUNK:
        return _geometric_chunk(np.asarray(patches), config, patch)
    chunks = [np.asarray(patches[i:i + _GEO_CHUNK]) for i in range(0, n, _GEO_CHUNK)]
    with ThreadPoolExecutor(2) as pool:
        return np.concatenate(list(pool.map(lambda c: _geometric_chunk(c, config, patch), chunks)))


def _geometric_chunk(patches: np.ndarray, config: GeometryConfig, patch: PatchConfig) -> np.ndarray:
    from scipy.ndimage import maximum_filter, minimum_filter

    z = np.asarray(patches, dtype=np.float64)
    u, v, regions = _region_masks(config, patch)
    w = max(1, int(round(config.step_window_m / patch.pixel_m)))
    local_range = maximum_filter(z, size=(1, w, w)) - minimum_filter(z, size=(1, w, w))
    cols = []
    for mask in regions:
        zr = z[:, mask]  # (N, P)
        design = np.column_stack([np.ones(mask.sum()), u[mask], v[mask]])
        coef = zr @ np.linalg.pinv(design).T  # (N, 3): z = c0 + cu u + cv v
        resid = zr - coef @ design.T
        cols += [np.arctan(np.hypot(coef[:, 1], coef[:, 2])), np.arctan(coef[:, 1]),
                 local_range[:, mask].max(axis=1), np.sqrt((resid ** 2).mean(axis=1)),
                 zr.max(axis=1), -zr.min(axis=1)]
    return np.column_stack(cols)


def describe_patches(groups: dict, config: GeometryConfig = _GEOMETRY, patch: PatchConfig = _PATCH):
    """Mean geometric features (:data:`GEOMETRIC_FEATURES`) of groups of patches, one row per group (pandas).

    ``groups`` maps a name to an ``(N, m, m)`` array of patches.
    """
    import pandas as pd

    rows = {}
    for name, patches in groups.items():
        f = geometric_features(np.asarray(patches, dtype=np.float32), config, patch) if len(patches) else None
        rows[name] = dict(zip(GEOMETRIC_FEATURES, f.mean(axis=0), strict=True)) if f is not None else {}
        rows[name]["patches"] = len(patches)
    return pd.DataFrame.from_dict(rows, orient="index")
