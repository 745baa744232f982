"""Tests of travlib.terrain: determinism, size and frame, height ranges, each family's feature, sets."""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import re
import subprocess
import sys
import time
from functools import cache
from pathlib import Path

import numpy as np
import opensimplex
import pytest

import travlib.terrain as terrain
from travlib.errors import TravlibError
from travlib.heightmap import Heightmap
from travlib.terrain import (
    FAMILIES,
    SET_FAMILIES,
    SET_SIZES,
    NoiseComponent,
    TerrainConfig,
    generate_set,
    generate_terrain,
    modulation_weights,
    noise_sum,
    register_family,
    simplex_noise,
    terrain_set,
)

BUILTIN = ("bumps", "holes", "slope_rocks", "steps", "rails", "bars", "hills", "rough", "mixed")
SEEDS = (0, 1, 2, 3, 4)
RES_M = 10 / 512


@cache
def terrain_map(family: str, seed: int) -> Heightmap:
    return generate_terrain(TerrainConfig(family, seed))


def z_of(family: str, seed: int) -> np.ndarray:
    return terrain_map(family, seed).heights_m.astype(np.float64)


def tile_roughness_m(z: np.ndarray, tile_px: int = 32) -> np.ndarray:
    """Std dev [m] of the heights of each ``tile_px`` square tile after removing its best-fit plane."""
    n = z.shape[0] // tile_px
    tiles = z[:n * tile_px, :n * tile_px].reshape(n, tile_px, n, tile_px).transpose(0, 2, 1, 3)
    tiles = tiles.reshape(n, n, tile_px * tile_px)
    yy, xx = np.mgrid[:tile_px, :tile_px]
    a = np.c_[np.ones(tile_px * tile_px), xx.ravel(), yy.ravel()]
    residual = tiles - tiles @ (a @ np.linalg.pinv(a)).T
    return residual.std(axis=-1)


def run_lengths(mask_1d: np.ndarray) -> np.ndarray:
    """Lengths of the runs of True in a 1-D boolean array."""
    padded = np.r_[False, mask_1d, False].astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return edges[1::2] - edges[::2]


# ------------------------------------------------------------------ public API and registry
def test_public_api_is_exported():
    for name in ("FAMILIES", "TerrainConfig", "NoiseComponent", "generate_terrain", "terrain_set",
                 "generate_set", "SET_SIZES", "modulation_weights", "register_family"):
        assert name in terrain.__all__ and hasattr(terrain, name)
    assert tuple(FAMILIES)[:len(BUILTIN)] == BUILTIN
    assert set(SET_FAMILIES) == set(BUILTIN)


def test_unknown_family_lists_the_known_ones():
    with pytest.raises(TravlibError, match="unknown terrain family 'lava'") as info:
        TerrainConfig("lava", seed=0)
    for name in BUILTIN:
        assert name in str(info.value)
    with pytest.raises(TravlibError, match="known sets: training, evaluation"):
        terrain_set("testing")


def test_register_family_adds_a_generator_by_name():
    @register_family("test-plateau", height_range_m=(0.0, 0.1))
    def plateau(canvas):
        """A plateau of random height."""
        return np.full(canvas.shape, canvas.uniform("height_m", 0.0, 0.1))

    try:
        assert FAMILIES["test-plateau"].description == "A plateau of random height."
        hm = generate_terrain(TerrainConfig("test-plateau", seed=5, size_px=64, side_m=2.0))
        assert np.all(hm.heights_m == np.float32(hm.meta["params"]["height_m"]))
        with pytest.raises(TravlibError, match="already registered"):
            register_family("test-plateau", height_range_m=(0, 1))(plateau)
    finally:
        del FAMILIES["test-plateau"]


def test_docstring_table_matches_the_registry():
    doc = inspect.getdoc(terrain)
    for name in BUILTIN:
        row = re.search(rf"^{name}\s+.*?\s(-?[\d.]+) \.\. (-?[\d.]+)$", doc, re.MULTILINE)
        assert row, f"family {name} missing from the table in travlib.terrain's docstring"
        assert (float(row[1]), float(row[2])) == FAMILIES[name].height_range_m


def test_config_validates_and_round_trips_through_json():
    config = TerrainConfig("hills", seed=3, extra_components=[{"period_m": 0.3, "amplitude_m": 0.1,
                                                                "modulation": "x"}], label="demo")
    assert config.extra_components == (NoiseComponent(0.3, 0.1, "x"),)
    assert TerrainConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config
    assert config.name == "demo-hills" and TerrainConfig("hills", 3).name == "hills-3"
    for bad in ({"seed": -1}, {"seed": 1.5}, {"size_px": 1}, {"side_m": 0.0}):
        with pytest.raises(TravlibError):
            TerrainConfig(**{"family": "hills", "seed": 0, **bad})
    with pytest.raises(TravlibError, match="modulation"):
        NoiseComponent(1.0, 0.1, "z")
    with pytest.raises(TravlibError, match="period"):
        NoiseComponent(0.0, 0.1)
    with pytest.raises(TravlibError, match="unknown terrain config field"):
        TerrainConfig.from_dict({"family": "hills", "seed": 0, "colour": "red"})


# ----------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("family", BUILTIN)
def test_same_seed_same_bytes_and_other_seed_differs(family):
    first = terrain_map(family, 0).heights_m
    again = generate_terrain(TerrainConfig(family, 0)).heights_m
    assert first.tobytes() == again.tobytes()
    assert first.tobytes() != terrain_map(family, 1).heights_m.tobytes()


def test_no_global_noise_state():
    before = generate_terrain(TerrainConfig("rough", 9)).heights_m.tobytes()
    opensimplex.seed(12345)  # the library's global seed must not matter
    np.random.seed(54321)  # nor numpy's
    assert generate_terrain(TerrainConfig("rough", 9)).heights_m.tobytes() == before


def test_same_bytes_with_one_numba_thread_in_a_fresh_process():
    config = TerrainConfig("mixed", seed=11)
    here = hashlib.sha256(generate_terrain(config).heights_m.tobytes()).hexdigest()
    code = ("import hashlib; from travlib.terrain import TerrainConfig, generate_terrain; "
            "print(hashlib.sha256(generate_terrain(TerrainConfig('mixed', seed=11))"
            ".heights_m.tobytes()).hexdigest())")
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "PYTHONPATH": str(root)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == here


def test_helpers_take_rng_as_int_or_generator():
    a = simplex_noise((40, 50), 0.5, 0.02, rng=3)
    b = simplex_noise((40, 50), 0.5, 0.02, rng=np.random.default_rng(3))
    assert a.shape == (40, 50) and np.array_equal(a, b)
    assert not np.array_equal(a, simplex_noise((40, 50), 0.5, 0.02, rng=4))
    assert np.abs(a).max() <= 1.0


# --------------------------------------------------------------------- size, frame, ranges
@pytest.mark.parametrize("family", BUILTIN)
def test_shape_resolution_dtype_and_meta(family):
    hm = terrain_map(family, 0)
    assert hm.shape == (512, 512) and hm.resolution_m == RES_M
    assert hm.width_m == hm.height_m == 10.0
    assert hm.heights_m.dtype == np.float32 and np.isfinite(hm.heights_m).all()
    assert hm.name == f"{family}-0"
    assert hm.meta["family"] == family and hm.meta["seed"] == 0
    assert TerrainConfig.from_dict(hm.meta["config"]) == TerrainConfig(family, 0)
    assert hm.meta["params"], "the drawn parameters are recorded"
    json.dumps(hm.meta)


@pytest.mark.parametrize("family", BUILTIN)
def test_heights_within_the_documented_range(family):
    low_m, high_m = FAMILIES[family].height_range_m
    for seed in SEEDS:
        z = terrain_map(family, seed).heights_m
        assert z.min() >= low_m - 1e-6 and z.max() <= high_m + 1e-6, (seed, z.min(), z.max())
        assert high_m - low_m <= 3.5  # sensible for a 29 cm robot


def test_extra_components_add_noise_and_widen_the_range():
    base = terrain_map("bars", 0).heights_m
    config = TerrainConfig("bars", 0, extra_components=(NoiseComponent(0.3, 0.05, "y"),))
    hm = generate_terrain(config)
    low_m, high_m = FAMILIES["bars"].height_range_m
    assert hm.meta["height_range_m"] == [low_m - 0.05, high_m + 0.05]
    assert 0 < np.abs(hm.heights_m - base).max() <= 0.05 + 1e-6
    assert np.array_equal(hm.heights_m[0], base[0])  # the y ramp is 0 on row 0


# ---------------------------------------------------------------------------- the features
def test_bumps_protrude_from_a_flat_base():
    for seed in SEEDS:
        z = z_of("bumps", seed)
        assert z.min() == 0.0
        assert (z == 0.0).mean() > 0.5, "most of the ground is exactly at the base"
        assert z.max() > 0.05, "and the bumps are not negligible"


def test_holes_go_below_the_ground():
    for seed in SEEDS:
        z = z_of("holes", seed)
        assert z.max() == 0.0
        assert (z == 0.0).mean() > 0.5
        assert z.min() < -0.05


def test_steps_have_vertical_jumps_of_at_least_5_cm():
    for seed in SEEDS:
        hm = terrain_map("steps", seed)
        z = hm.heights_m.astype(np.float64)
        jumps = np.abs(np.r_[np.diff(z, axis=0).ravel(), np.diff(z, axis=1).ravel()])
        nonzero = jumps[jumps > 1e-6]
        assert nonzero.size > 100, "there are risers"
        assert nonzero.min() >= 0.05 - 1e-6
        step_m = hm.meta["params"]["step_height_m"]
        levels = z / step_m
        assert np.allclose(levels, np.round(levels), atol=1e-4), "every tread is a whole number of steps up"


def test_rails_are_narrow_grooves():
    for seed in SEEDS:
        z = z_of("rails", seed)
        assert z.max() == 0.0 and z.min() < -0.03
        groove = z < -0.005
        assert 0.01 < groove.mean() < 0.25
        runs_m = np.concatenate([run_lengths(row) for row in groove] + [run_lengths(col) for col in groove.T])
        crossing_m = np.median(runs_m) * RES_M                # grooves 20-32 cm wide, crossed at any angle
        assert 0.20 <= crossing_m <= 0.40, "a groove is wider than a wheel (21.5 cm), crossed in tens of cm"


def test_bars_are_straight_with_different_heights():
    for seed in SEEDS:
        hm = terrain_map("bars", seed)
        z = hm.heights_m
        across = hm.meta["params"]["across"]
        profile = z[0] if across == "x" else z[:, 0]
        assert (z == profile[np.newaxis, :]).all() if across == "x" else (z == profile[:, np.newaxis]).all()
        heights_m = hm.meta["params"]["bar_heights_m"]
        assert len(heights_m) >= 5 and len(set(heights_m)) == len(heights_m)
        assert profile.max() > 0.03 and (profile == 0).mean() > 0.5


def test_slope_rocks_rise_along_x():
    for seed in SEEDS:
        hm = terrain_map("slope_rocks", seed)
        near, far = hm.heights_m[:, :25].mean(), hm.heights_m[:, -25:].mean()
        assert far - near >= 0.4 and (hm.heights_m >= 0).all()


def test_hills_have_metres_of_relief_and_small_rocks():
    reliefs = [terrain_map("hills", seed).relief_m() for seed in SEEDS]
    assert min(reliefs) > 0.5 and max(reliefs) > 1.0


# ------------------------------------------------------------------------------ modulation
def test_modulation_weights_ramp_along_x_and_y():
    wx, wy = modulation_weights((4, 6))
    assert wx.shape == wy.shape == (4, 6)
    assert np.allclose(wx[:, 0], 0) and np.allclose(wx[:, -1], 1) and (wx == wx[0]).all()
    assert np.allclose(wy[0], 0) and np.allclose(wy[-1], 1) and (wy == wy[:, :1]).all()
    assert (np.diff(wx[0]) > 0).all() and (np.diff(wy[:, 0]) > 0).all()


def test_noise_sum_is_flat_at_the_origin_and_bounded():
    components = (NoiseComponent(0.3, 0.1, "x"), NoiseComponent(10.0, 1.5, "y"))
    z = noise_sum(components, (128, 128), 10 / 128, rng=2)
    assert abs(z[0, 0]) < 1e-9 and np.abs(z).max() <= 1.6
    assert np.abs(z[0]).max() <= 0.1 + 1e-9  # row 0: only the x component, 0.1 m at most


@pytest.mark.parametrize("family", BUILTIN)
def test_corner_is_nearly_flat_and_far_corner_rough(family):
    for seed in SEEDS:
        rough = tile_roughness_m(z_of(family, seed))  # 0.625 m tiles, row 0 = y smallest
        corner, far = rough[0, 0], rough[8:, 8:].mean()
        assert corner < 0.005, f"seed {seed}: the (0, 0) corner is rough ({corner * 1e3:.1f} mm)"
        assert far > max(3 * corner, 0.001), f"seed {seed}: far {far * 1e3:.1f} mm vs {corner * 1e3:.1f} mm"


# ------------------------------------------------------------------------------------ sets
def test_sets_have_30_and_10_terrains_with_disjoint_seeds_and_all_families():
    assert dict(SET_SIZES) == {"training": 30, "evaluation": 10}
    training, evaluation = terrain_set("training"), terrain_set("evaluation")
    assert len(training) == 30 and len(evaluation) == 10
    assert not {c.seed for c in training} & {c.seed for c in evaluation}
    for configs in (training, evaluation):
        assert {c.family for c in configs} == set(BUILTIN)
        assert len({c.seed for c in configs}) == len(configs)
    assert [c.seed for c in training] == list(range(1000, 1030))
    assert training[7].name == "training-07-" + training[7].family


def test_set_seed_argument_offsets_and_never_collides():
    assert terrain_set("training", seed=0) == terrain_set("training")
    moved = {c.seed for c in terrain_set("training", seed=3)}
    assert moved.isdisjoint(c.seed for c in terrain_set("training"))
    for s1 in range(4):
        for s2 in range(4):
            assert {c.seed for c in terrain_set("training", s1)}.isdisjoint(
                c.seed for c in terrain_set("evaluation", s2))
    with pytest.raises(TravlibError):
        terrain_set("training", seed=-1)


def test_generate_set_is_deterministic():
    maps = generate_set("evaluation")
    assert [hm.name for hm in maps] == [c.name for c in terrain_set("evaluation")]
    assert all(hm.shape == (512, 512) for hm in maps)
    assert maps[3].heights_m.tobytes() == generate_terrain(terrain_set("evaluation")[3]).heights_m.tobytes()


def test_a_map_takes_well_under_a_second():
    generate_terrain(TerrainConfig("mixed", 0))  # numba warm-up
    start = time.perf_counter()
    generate_terrain(TerrainConfig("mixed", 1))
    assert time.perf_counter() - start < 1.0
