"""Terrain quantities the real-map chapter bins by, map lookups, and the cached real maps."""

from __future__ import annotations

import numpy as np
import pytest

from travlib import Heightmap
from travlib.mapping import (
    TraversabilityMap,
    binned_mean,
    directional_slope,
    real_map,
    roughness,
    turn_prob_at,
)
from travlib.mapping._poses import heading_yaws, lattice_yaws


def _grid_map(shape=(20, 30), k=8, stride=0.1, fill=0.5) -> TraversabilityMap:
    r, c = shape
    prob = np.full((k, r, c), fill, np.float32)
    prob[2] = 0.9  # heading 90 deg
    turn = np.linspace(0, 1, 8)[:, None, None] * np.ones((8, r, c), np.float32)
    return TraversabilityMap(prob=prob, yaw_rad=heading_yaws(k), x_m=(np.arange(c) + 0.5) * stride,
                             y_m=(np.arange(r) + 0.5) * stride, turn_prob=turn.mean(0), cards={},
                             lattice_yaw_rad=lattice_yaws(k), turn_prob_oriented=turn.astype(np.float32),
                             turn_yaw_rad=heading_yaws(8), turn_lattice_yaw_rad=lattice_yaws(8),
                             meta={"stride_m": stride})


def test_directional_slope_and_roughness_of_a_ramp(ramp_map):
    tmap = _grid_map(shape=(20, 30))
    s = directional_slope(ramp_map, tmap)
    inner = s[:, 8:-8, 8:-8]  # away from the border, where the smoothing sees the edge
    assert inner[0] == pytest.approx(0.1, abs=1e-3)  # facing +x: up the ramp
    assert inner[4] == pytest.approx(-0.1, abs=1e-3)  # facing -x: down
    assert inner[2] == pytest.approx(0.0, abs=1e-3)  # across
    assert np.nanmax(roughness(ramp_map, tmap)[8:-8, 8:-8]) < 1e-3  # a plane is not rough
    rng = np.random.default_rng(0)
    rough = Heightmap(rng.normal(size=(100, 150)) * 0.02, 0.02)
    assert np.nanmedian(roughness(rough, tmap)) > 0.01


def test_lookups_nearest_cell_and_heading():
    tmap = _grid_map()
    assert tmap.prob_at(1.04, 0.55, np.pi / 2 + 0.3)[()] == pytest.approx(0.9)  # nearest heading 90
    assert tmap.prob_at(1.04, 0.55, 0.1)[()] == pytest.approx(0.5)
    assert np.isnan(tmap.prob_at(-0.1, 0.5, 0.0))  # outside the grid
    assert turn_prob_at(tmap, 0.5, 0.5, np.pi)[()] == pytest.approx(4 / 7)  # turn heading 4 of 8


def test_binned_mean():
    x = np.array([0.1, 0.2, 0.6, 0.7, np.nan, 0.9])
    p = np.array([1.0, 0.0, 1.0, 1.0, 1.0, np.nan])
    centres, mean, count = binned_mean(x, p, np.array([0.0, 0.5, 1.0]))
    assert centres.tolist() == [0.25, 0.75] and mean.tolist() == [0.5, 1.0] and count.tolist() == [2, 2]


def test_real_map_is_cached(monkeypatch):
    from test_mapping_dense import random_model  # the stand-in CNN of the dense-map tests

    import travlib.mapping._real as real

    calls = []
    original = real.dense_map

    def counting(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(real, "dense_map", counting)
    model, turn = random_model(), random_model(seed=5)
    first, hm = real_map("slope", 4, 0.3, model=model, turn_model=turn)
    again, _ = real_map("slope", 4, 0.3, model=model, turn_model=turn)
    assert len(calls) == 1 and hm.name == "slope"
    np.testing.assert_array_equal(first.prob, again.prob)
    assert np.isfinite(first.prob).any() and np.isnan(first.prob).any()  # outside the slope's mask
