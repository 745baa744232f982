"""The terrain in pybullet matches the Heightmap (frame, centring, data order), and the simulator."""

from __future__ import annotations

import numpy as np
import pytest

from travlib.errors import TravlibError
from travlib.heightmap import Heightmap
from travlib.sim import PhysicsConfig, Simulator, Terrain, get_simulator, terrain_grid
from travlib.sim.world import UNKNOWN_DEPTH_M, ground_texture_m

RES = 0.02
FULL = PhysicsConfig(crop=False, heightfield_downsample=1)      # one full-resolution heightfield


def smooth_asymmetric(ny: int, nx: int, offset_m: float = 0.37) -> Heightmap:
    """Smooth terrain with different slopes along x and y and no symmetry: a flip or a
    transpose of the data, or a half-cell shift, moves the surface by centimetres."""
    x = (np.arange(nx) + 0.5) * RES
    y = (np.arange(ny) + 0.5) * RES
    xx, yy = np.meshgrid(x, y)
    z = (offset_m + 0.15 * xx - 0.05 * yy + 0.08 * np.sin(2.1 * xx + 0.3) * np.cos(1.3 * yy)
         + 0.03 * np.sin(0.7 * xx * yy))
    return Heightmap(z, RES, name=f"asym-{ny}x{nx}")


@pytest.fixture(scope="module")
def sim():
    with Simulator() as s:
        yield s


def ray_errors(sim: Simulator, hm: Heightmap, physics: PhysicsConfig, n: int = 400, seed: int = 0,
               expected=None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.5 * RES, hm.width_m - 0.5 * RES, n)      # inside the vertex grid
    y = rng.uniform(0.5 * RES, hm.height_m - 0.5 * RES, n)
    sim.reset(physics)
    terrain = Terrain(sim, hm, physics)
    for xi, yi in zip(x, y, strict=True):
        terrain.cover(xi, yi, 0.0)
    z_ray = sim.ray_heights(x, y, 50.0, -50.0)
    if expected is None and physics.ground_roughness_m > 0:          # the map plus its fixed texture
        texture = ground_texture_m(hm, physics.ground_roughness_m, physics.ground_texture_length_m,
                                   physics.ground_texture_seed)
        expected = hm.with_heights(hm.heights_m + texture).height_at
    z_true = hm.height_at(x, y) if expected is None else expected(x, y)
    assert not np.isnan(z_ray).any(), "a ray missed the terrain"
    return z_ray - z_true


@pytest.mark.parametrize("shape", [(90, 160), (200, 75), (128, 128)])
@pytest.mark.parametrize("crop", [False, True])
def test_surface_matches_height_at(sim, shape, crop):
    """Random vertical rays hit pybullet's surface at Heightmap.height_at within 1 mm."""
    hm = smooth_asymmetric(*shape)
    err = ray_errors(sim, hm, PhysicsConfig(crop=crop, crop_tile_cells=17, heightfield_downsample=1))
    assert np.abs(err).max() < 1e-3


def test_ground_texture_is_fixed_per_map_and_of_the_stated_size():
    """The texture: the stated standard deviation and correlation, the same for the same heights,
    another for another seed or another map; patches do not see it (it is added in pybullet only)."""
    hm = smooth_asymmetric(150, 150)
    a = ground_texture_m(hm, 0.004, 0.04)
    assert a.std() == pytest.approx(0.004, rel=1e-3) and not a.flags.writeable
    assert np.array_equal(a, ground_texture_m(Heightmap(np.array(hm.heights_m), RES), 0.004, 0.04))
    assert not np.allclose(a, ground_texture_m(hm, 0.004, 0.04, seed=1))
    assert not np.allclose(a, ground_texture_m(smooth_asymmetric(150, 150, offset_m=0.5), 0.004, 0.04))
    lag = 2                                                   # 4 cm: neighbours are strongly correlated
    assert np.corrcoef(a[:, :-lag].ravel(), a[:, lag:].ravel())[0, 1] > 0.5
    plain = terrain_grid(hm, None, 1)
    rough = terrain_grid(hm, None, 1, roughness_m=0.004)
    assert np.allclose(rough.heights_m - plain.heights_m, a, atol=1e-6)


def test_flip_or_transpose_would_be_caught(sim):
    """The test terrain is asymmetric enough: the flipped/transposed maps differ by centimetres."""
    hm = smooth_asymmetric(90, 160)
    for wrong in (hm.heights_m[::-1], hm.heights_m[:, ::-1]):
        err = ray_errors(sim, hm.with_heights(np.ascontiguousarray(wrong)), FULL, expected=hm.height_at)
        assert np.abs(err).max() > 0.05
    shifted = np.roll(hm.heights_m, 1, axis=1)                  # one cell along x
    err = ray_errors(sim, hm.with_heights(shifted), FULL, expected=hm.height_at)
    assert np.abs(err).max() > 0.002


def test_downsampled_surface_matches_its_grid(sim):
    hm = smooth_asymmetric(100, 140)
    physics = PhysicsConfig(heightfield_downsample=3, crop=True, crop_tile_cells=8)
    grid = terrain_grid(hm, None, 3)
    rng = np.random.default_rng(1)
    x0, x1, y0, y1 = grid.bounds_m
    x, y = rng.uniform(x0, x1, 300), rng.uniform(y0, y1, 300)
    sim.reset(physics)
    terrain = Terrain(sim, hm, physics)
    for xi, yi in zip(x, y, strict=True):
        terrain.cover(xi, yi, 0.0)
    err = sim.ray_heights(x, y, 50.0, -50.0) - terrain.grid.height_at(x, y)   # the grid given to pybullet
    assert np.abs(err).max() < 1e-3
    # coarse vertices are the map's own cell centres
    assert np.array_equal(grid.heights_m, hm.heights_m[::3, ::3][:grid.shape[0], :grid.shape[1]])
    assert grid.x0_m == pytest.approx(0.5 * RES) and grid.spacing_m == pytest.approx(3 * RES)


def test_crop_is_aligned_with_the_whole_grid():
    hm = smooth_asymmetric(100, 140)
    full = terrain_grid(hm, None, 2)
    crop = terrain_grid(hm, (0.43, 1.91, 0.77, 1.5), 2)
    i0 = round((crop.x0_m - full.x0_m) / full.spacing_m)
    j0 = round((crop.y0_m - full.y0_m) / full.spacing_m)
    ny, nx = crop.shape
    assert np.array_equal(crop.heights_m, full.heights_m[j0:j0 + ny, i0:i0 + nx])
    bx = crop.bounds_m
    assert bx[0] <= 0.43 and bx[1] >= 1.91 and bx[2] <= 0.77 and bx[3] >= 1.5


def test_unknown_cells_are_deep_pits(sim):
    hm0 = smooth_asymmetric(100, 100)
    z = hm0.heights_m.copy()
    z[40:60, 30:50] = np.nan
    hm = hm0.with_heights(z)
    grid = terrain_grid(hm)
    assert not grid.known[40:60, 30:50].any() and grid.known.sum() == z.size - 400
    fill = float(np.nanmin(z)) - UNKNOWN_DEPTH_M
    assert grid.fill_height_m == pytest.approx(fill)
    sim.reset(FULL)
    Terrain(sim, hm, FULL)
    xc, yc = (np.arange(32, 48) + 0.5) * RES, (np.arange(42, 58) + 0.5) * RES
    xx, yy = np.meshgrid(xc, yc)
    hits = sim.ray_heights(xx, yy, 50.0, -50.0)
    assert np.allclose(hits, fill, atol=1e-3), "unknown cells must be ground 1 m below the lowest known"


def test_physics_config_validation_and_roundtrip():
    ref = PhysicsConfig.reference()
    assert ref.timestep_s == pytest.approx(1 / 240) and ref.solver_iterations == 50
    assert ref.heightfield_downsample == 1 and not ref.crop and ref.wheel_shape == "cylinder"
    prod = PhysicsConfig()
    assert prod.timestep_s > ref.timestep_s
    assert PhysicsConfig.from_dict(prod.to_dict()) == prod
    for bad in (dict(timestep_s=0), dict(solver_iterations=0), dict(heightfield_downsample=1.5),
                dict(wheel_shape="square"), dict(crop_margin_m=-1), dict(crop_tile_cells=0)):
        with pytest.raises(TravlibError):
            PhysicsConfig(**bad)
    with pytest.raises(TravlibError, match="unknown PhysicsConfig fields"):
        PhysicsConfig.from_dict({"timestep": 0.01})


def test_simulator_owns_its_client():
    a = get_simulator()
    assert get_simulator() is a
    with Simulator() as b:
        assert b.client._client != a.client._client
    assert b.closed
    with pytest.raises(TravlibError, match="closed"):
        b.reset(PhysicsConfig())


def test_friction_cone_field_keeps_the_hashes_of_older_configs():
    from travlib.config import config_hash

    assert "friction_cone" not in PhysicsConfig().to_dict()
    assert config_hash(PhysicsConfig(friction_cone=None)) == config_hash(PhysicsConfig())
    pyramid = PhysicsConfig(friction_cone=False)
    assert PhysicsConfig.from_dict(pyramid.to_dict()) == pyramid
    assert config_hash(pyramid) != config_hash(PhysicsConfig())

