"""Relief maps: the same number as the relief of each cell's patch, NaN where the disc is not known."""

from __future__ import annotations

import numpy as np
import pytest

from travlib.classify import patch_relief_m
from travlib.heightmap import Heightmap
from travlib.mapping import relief_map
from travlib.patches import PatchConfig, extract_patches


def test_relief_map_matches_the_patches_relief():
    rng = np.random.default_rng(0)
    res = 0.02
    yy, xx = np.mgrid[0:200, 0:200] * res
    z = 0.2 * xx - 0.1 * yy + 0.03 * np.sin(xx * 3.0) * np.cos(yy * 5.0)     # a slope with a ripple
    z[120:126, 60:140] += 0.05                                                # a rail
    z += rng.normal(0.0, 0.001, z.shape)
    hm = Heightmap(z.astype(np.float32), res)
    x_m = np.arange(0.7, 3.3, 0.3)
    y_m = np.arange(0.7, 3.3, 0.3)
    got = relief_map(hm, x_m, y_m, radius_m=0.6)
    cx, cy = np.meshgrid((np.floor(x_m / res) + 0.5) * res, (np.floor(y_m / res) + 0.5) * res)
    for yaw in (0.0, 0.7):                                                    # the disc does not turn
        patches, ok = extract_patches(hm, cx.ravel(), cy.ravel(), yaw, PatchConfig())
        want = np.full(cx.size, np.nan)
        want[ok] = patch_relief_m(patches[ok])
        known = np.isfinite(want.reshape(got.shape))
        assert known.sum() >= 40
        assert got[known] == pytest.approx(want.reshape(got.shape)[known], abs=1e-3)
    assert got.max() > 0.02 and got.min() < 0.025


def test_relief_map_is_unknown_near_unknown_heights_and_edges():
    z = np.zeros((150, 150), np.float32)
    z[75, 75] = np.nan
    hm = Heightmap(z, 0.02)
    got = relief_map(hm, np.array([0.3, 1.51, 2.3]), np.array([1.51, 0.7]), radius_m=0.6)
    assert np.isnan(got[:, 0]).all()                   # the disc leaves the map
    assert np.isnan(got[0, 1])                         # the disc holds the unknown height
    assert got[0, 2] == pytest.approx(0.0, abs=1e-9) or np.isnan(got[0, 2])
    assert got[1, 2] == pytest.approx(0.0, abs=1e-9)
