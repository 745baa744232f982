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


def test_ahead_relief_map_matches_the_patches_relief_ahead_at_every_heading():
    from travlib.classify import ahead_region_m, ahead_relief_m
    from travlib.mapping import ahead_relief_map

    rng = np.random.default_rng(1)
    res = 0.02
    yy, xx = np.mgrid[0:220, 0:220] * res
    z = 0.15 * xx - 0.1 * yy + 0.02 * np.sin(xx * 3.0) * np.cos(yy * 5.0)
    z[120:126, 60:160] += 0.05                                                # a rail
    z += rng.normal(0.0, 0.0005, z.shape)
    hm = Heightmap(z.astype(np.float32), res)
    region = ahead_region_m("p3at")
    centre = 0.5 * (region[0] + region[1])
    x_m = np.arange(0.9, 3.5, 0.29)
    y_m = np.arange(0.9, 3.5, 0.31)
    yaws = np.array([0.0, 0.7, np.pi / 2, np.pi, np.pi + 0.7])
    got, tilt = ahead_relief_map(hm, x_m, y_m, yaws, region, return_tilt=True)
    assert got.shape == tilt.shape == (len(yaws), len(y_m), len(x_m))
    assert ahead_relief_map(hm, x_m, y_m, yaws, region) == pytest.approx(got, nan_ok=True)
    X, Y = np.meshgrid(x_m, y_m)
    for k, yaw in enumerate(yaws):
        # the map takes the rectangle's centre at the pixel that holds it: put the patch's robot there
        cx = (np.floor((X + centre * np.cos(yaw)) / res) + 0.5) * res - centre * np.cos(yaw)
        cy = (np.floor((Y + centre * np.sin(yaw)) / res) + 0.5) * res - centre * np.sin(yaw)
        patches, ok = extract_patches(hm, cx.ravel(), cy.ravel(), yaw, PatchConfig())
        want, want_tilt = np.full(cx.size, np.nan), np.full(cx.size, np.nan)
        want[ok], want_tilt[ok] = ahead_relief_m(patches[ok], "p3at", return_tilt=True)
        want, want_tilt = want.reshape(X.shape), want_tilt.reshape(X.shape)
        known = np.isfinite(want)
        assert known.sum() >= 40
        # the rectangles rasterise apart (map pixels against patch pixels): 1.5 mm near the smooth
        # threshold (8.5 mm for the P3-AT), 15 % on a rail at the rectangle's edge
        assert got[k][known] == pytest.approx(want[known], rel=0.15, abs=1.5e-3)
        # the plane's tilt: about 10 degrees here (0.15 and -0.1 m/m), within a quarter degree, 5 % where
        # the rail at the rectangle's edge rasterises apart
        assert tilt[k][known] == pytest.approx(want_tilt[known], rel=0.05, abs=0.25)
        assert np.median(np.abs(tilt[k][known] - want_tilt[known])) < 0.05
        assert np.isnan(tilt[k][~np.isfinite(got[k])]).all()
    assert np.nanmax(got) > 0.01 and np.nanmin(got) < 0.005
    edge = ahead_relief_map(hm, np.array([0.1]), np.array([2.0]), np.array([np.pi]), region)
    assert np.isnan(edge).all()                                               # the rectangle leaves the map
