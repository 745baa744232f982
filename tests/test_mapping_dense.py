"""Dense maps: the shared path equals per-patch evaluation, tiles and Dask change nothing, walls."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from travlib import Heightmap
from travlib.classify import TraversabilityNet
from travlib.mapping import MappingError, TraversabilityMap, cell_poses, dense_map, load_traversability_map
from travlib.mapping._engine import SharedCNN
from travlib.mapping._poses import lattice_groups, lattice_yaws, make_tiles
from travlib.patches import PatchConfig, extract_patches


class NetModel:
    """The attributes of a CNN model that the mapping stage reads."""

    kind = "cnn"
    label_kind = "traversable"
    robot = "p3at"
    patch = PatchConfig()

    def __init__(self, net: TraversabilityNet, temperature: float = 1.0) -> None:
        self.net = net.eval()
        self.temperature = temperature
        self.card = {"kind": "cnn", "test": True}

    def predict_proba(self, patches) -> np.ndarray:
        with torch.no_grad():
            z = self.net(torch.from_numpy(np.asarray(patches, np.float32))[:, None])
            return torch.softmax(z / self.temperature, dim=1)[:, 1].double().numpy()


def random_model(seed: int = 0, offset_invariant: bool = True, scale: float = 4.0) -> NetModel:
    """A random net whose outputs vary over the map (weights scaled up from torch's init)."""
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        net = TraversabilityNet(offset_invariant=offset_invariant)
    with torch.no_grad():
        for p in net.parameters():
            p.mul_(scale)
    return NetModel(net, temperature=1.7)


def wall_model() -> NetModel:
    """Hand-set net: P(traversable) falls with the rises of the terrain ahead (forward gradient)."""
    net = TraversabilityNet(offset_invariant=True)
    with torch.no_grad():
        for p in net.parameters():
            p.zero_()
        net.conv1.weight[0, 0, 1] = torch.tensor([-1.0, 0.0, 1.0])  # d height / d u (forward), zero sum
        net.conv2.weight[0, 0, 1, 1] = 1.0
        net.conv3.weight[0, 0, 1, 1] = 1.0
        net.fc1.weight[0, :26 * 26] = 1.0  # sum of the forward rises of channel 0
        net.fc2.weight[1, 0] = -4.0
        net.fc2.bias[1] = 3.0
    return NetModel(net)


def rough_map(res: float, side_m: float = 3.6, seed: int = 0, hole: bool = True, base_m: float = 120.0):
    """Random rough terrain at a large altitude, optionally with an unknown hole."""
    rng = np.random.default_rng(seed)
    n = int(round(side_m / res))
    z = (np.cumsum(rng.normal(size=(n, n)), 0) + np.cumsum(rng.normal(size=(n, n)), 1)) * 0.004 + base_m
    if hole:
        z[int(0.55 * n):int(0.62 * n), int(0.3 * n):int(0.42 * n)] = np.nan
    return Heightmap(z, res, name="rough")


@pytest.fixture(scope="module")
def model():
    return random_model()


@pytest.mark.parametrize("res, orientations, stride", [(0.02, 8, 0.1), (0.03, 6, 0.07), (0.019, 32, 0.15)])
def test_dense_equals_per_patch(model, res, orientations, stride):
    hm = rough_map(res)
    dense = dense_map(hm, model, False, orientations, stride, tile_px=140)
    ref = dense_map(hm, model, False, orientations, stride, method="per-patch")
    assert dense.meta["method"] == "shared" and ref.meta["method"] == "per-patch"
    known = np.isfinite(ref.prob)
    assert np.array_equal(np.isfinite(dense.prob), known)
    assert 0.05 < known.mean() < 0.9  # borders and the hole are unknown, the rest known
    assert np.abs(dense.prob[known] - ref.prob[known]).max() < 1e-4
    assert np.ptp(ref.prob[known]) > 0.05  # the comparison is not between constants


def test_per_patch_reference_is_extract_patches(model):
    """The poses the map states are the poses evaluated: check a few cells by hand."""
    hm = rough_map(0.02, hole=False)
    tmap = dense_map(hm, model, False, 16, 0.1)
    rng = np.random.default_rng(1)
    for k in (0, 3, 5, 12):
        X, Y = tmap.poses(k)
        r, c = rng.integers(8, tmap.shape[0] - 8, 5), rng.integers(8, tmap.shape[1] - 8, 5)
        p, ok = extract_patches(hm, X[r, c], Y[r, c], tmap.yaw_rad[k])
        assert ok.all()
        assert np.abs(model.predict_proba(p) - tmap.prob[k, r, c]).max() < 1e-4


def test_pose_rule():
    x = (np.arange(40) + 0.5) * 0.1
    y = (np.arange(30) + 0.5) * 0.1
    xx, yy = np.meshgrid(x, y)
    for k, beta in enumerate(lattice_yaws(32)):
        X, Y = cell_poses(x, y, beta, 0.02)
        assert np.hypot(X - xx, Y - yy).max() <= 0.02 / np.sqrt(2) + 1e-12
        assert 0 <= beta < np.pi / 2
        assert np.isclose(np.mod(2 * np.pi * k / 32 - beta, np.pi / 2), 0) or \
            np.isclose(np.mod(2 * np.pi * k / 32 - beta, np.pi / 2), np.pi / 2)
    X, Y = cell_poses(x, y, 0.0, 0.02)  # axis-aligned: on the cell centres
    assert np.allclose(X, xx) and np.allclose(Y, yy)
    assert [len(ks) for _, ks, _ in lattice_groups(32)] == [4] * 8
    assert sorted(k for _, ks, _ in lattice_groups(6) for k in ks) == list(range(6))


def test_tiles_partition_cells():
    hm = rough_map(0.02, side_m=5.0, hole=False)
    x = (np.arange(50) + 0.5) * 0.1
    for beta in lattice_yaws(8)[:2]:
        tiles = make_tiles(x, x, beta, 0.02, hm.shape, hm.resolution_m, tile_px=100)
        cells = np.concatenate([t.cells for t in tiles])
        assert len(tiles) > 4 and len(np.unique(cells)) == len(cells)
        assert all(t.width_px <= 100 and t.height_px <= 100 for t in tiles)
        assert all((t.rows >= 0).all() and (t.rows + 60 <= t.height_px).all() for t in tiles)


def test_tiles_give_one_piece(model):
    hm = rough_map(0.02, side_m=4.4)
    one = dense_map(hm, model, False, 8, 0.1, tile_px=4096)
    tiled = dense_map(hm, model, False, 8, 0.1, tile_px=90)
    assert np.array_equal(np.isfinite(one.prob), np.isfinite(tiled.prob))
    assert np.nanmax(np.abs(one.prob - tiled.prob)) < 1e-6


def test_dask_same_as_local(model):
    from distributed import Client, LocalCluster

    hm = rough_map(0.02, side_m=3.0)
    local = dense_map(hm, model, False, 4, 0.1, tile_px=100)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster:
        with Client(cluster) as client:
            remote = dense_map(hm, model, False, 4, 0.1, tile_px=100, scheduler=client)
        by_address = dense_map(hm, model, False, 4, 0.1, tile_px=100, scheduler=cluster.scheduler_address)
    for other in (remote, by_address):
        assert np.array_equal(np.isfinite(local.prob), np.isfinite(other.prob))
        assert np.nanmax(np.abs(local.prob - other.prob)) < 1e-6


def test_wall_low_heading_in_high_heading_away():
    res = 0.02
    x = (np.arange(200) + 0.5) * res
    z = np.tile(np.where(x > 2.0, 0.3, 0.0), (150, 1))  # a 0.3 m wall face at x = 2 m
    hm = Heightmap(z, res, name="wall")
    tmap = dense_map(hm, wall_model(), False, 8, 0.1)
    y = np.full(3, 1.5)
    into = tmap.prob_at(np.array([1.75, 1.65, 1.85]), y, 0.0)  # facing +x, the wall 0.15-0.35 m ahead
    away = tmap.prob_at(np.array([1.75, 1.65, 1.85]), y, np.pi)  # facing -x, the wall behind
    along = tmap.prob_at(np.array([1.75, 1.65, 1.85]), y, np.pi / 2)
    flat = tmap.prob_at(np.array([0.9]), np.array([1.5]), 0.0)
    assert (into < 0.05).all() and (away > 0.9).all() and (along > 0.9).all() and flat[0] > 0.9
    down = tmap.prob_at(np.array([2.2]), np.array([1.5]), np.pi)  # on top, driving off the edge
    assert down[0] > 0.9


def test_offset_dependent_net_uses_per_patch(model):
    hm = rough_map(0.03, side_m=2.4, hole=False)
    paper = random_model(offset_invariant=False)
    tmap = dense_map(hm, paper, False, 4, 0.15)
    assert tmap.meta["method"] == "per-patch" and np.isfinite(tmap.prob).any()
    with pytest.raises(MappingError, match="offset-invariant"):
        dense_map(hm, paper, False, 4, 0.15, method="shared")


def test_engine_windows_equal_network_on_rotated_windows(model):
    rng = np.random.default_rng(2)
    image = (rng.normal(size=(97, 131)) * 0.05 + 30).astype(np.float32)
    rows, cols = rng.integers(0, 97 - 59, 25), rng.integers(0, 131 - 59, 25)
    got = SharedCNN(model.net, model.temperature).windows(image, rows, cols, rotations=(0, 1, 2, 3))
    for r in range(4):
        wins = np.stack([np.rot90(image[a:a + 60, b:b + 60], r) for a, b in zip(rows, cols, strict=True)])
        ref = model.predict_proba(wins - wins[:, 29:31, 29:31].mean(axis=(1, 2), keepdims=True))
        assert np.abs(got[r] - ref).max() < 1e-5


def test_turn_map_and_file_roundtrip(model, tmp_path):
    hm = rough_map(0.02, side_m=2.6)
    tmap = dense_map(hm, model, random_model(seed=3), 8, 0.1)
    assert tmap.turn_prob_oriented.shape == (8,) + tmap.shape
    known = np.isfinite(tmap.turn_prob)
    assert known.any()
    assert np.allclose(tmap.turn_prob[known], tmap.turn_prob_oriented.mean(axis=0)[known])
    back = load_traversability_map(tmap.save(tmp_path / "m.npz"))
    assert isinstance(back, TraversabilityMap)
    for key in ("prob", "yaw_rad", "x_m", "y_m", "turn_prob", "turn_prob_oriented", "lattice_yaw_rad"):
        assert np.array_equal(getattr(back, key), getattr(tmap, key), equal_nan=True), key
    assert back.cards["model"]["test"] and back.stride_m == pytest.approx(0.1)
    assert np.array_equal(back.min_prob(), tmap.prob.min(axis=0), equal_nan=True)
    with np.load(tmp_path / "m.npz") as f:
        assert {"prob", "yaw_rad", "x_m", "y_m", "turn_prob", "cards"} <= set(f.files)


@pytest.mark.parametrize("kwargs, match", [
    (dict(stride_m=0.01), "finer than a pixel"), (dict(stride_m=0.0), "positive"),
    (dict(stride_m=-0.1), "positive"), (dict(orientations=0), "positive integer"),
    (dict(orientations=-4), "positive integer")])
def test_bad_arguments(model, kwargs, match):
    with pytest.raises(MappingError, match=match):
        dense_map(rough_map(0.02, side_m=2.0), model, False, **kwargs)


def test_no_known_patch_is_an_error(model):
    z = np.zeros((100, 100))
    z[::20] = np.nan  # every 1.2 m patch touches an unknown row
    with pytest.raises(MappingError, match="nothing to map"):
        dense_map(Heightmap(z, 0.02), model, False, 4, 0.1)
    with pytest.raises(MappingError, match="nothing to map"):
        dense_map(Heightmap(np.zeros((61, 61)), 0.02), model, False, 4, 0.1)  # 1.22 m: no room at 45 deg


def test_directions_of_a_ccw_turn_model_and_the_new_map_keys(model, tmp_path):
    """A turn model in the counter-clockwise frame: ``turn_prob_ccw`` is the model on the patch,
    ``turn_prob_cw`` the model on the mirrored patch (up to the lattice's pixel); the map file keeps
    both, ``move_prob`` and ``pose_ok``; a model without the frame gives the same array for both."""
    hm = rough_map(0.02, side_m=3.0, hole=False, base_m=0.0)
    z = hm.heights_m.copy()
    z[60:, 70:76] += 0.3                               # a wall: the two directions see it differently
    hm = Heightmap(z, 0.02, name="wall")
    turn = random_model(seed=5)
    turn.card = {"kind": "turn-cnn", "turn_frame": "ccw"}
    tmap = dense_map(hm, model, turn, 8, 0.1)
    for key in ("turn_prob_ccw", "turn_prob_cw", "pose_ok", "move_prob"):
        assert getattr(tmap, key) is not None, key
    assert np.array_equal(tmap.move_prob, tmap.prob, equal_nan=True)  # no planning entry: the paper's P
    known = np.isfinite(tmap.turn_prob_cw) & np.isfinite(tmap.turn_prob_ccw)
    assert known.mean() > 0.2
    assert np.abs(tmap.turn_prob_cw - tmap.turn_prob_ccw)[known].max() > 0.05
    mean = 0.5 * (tmap.turn_prob_cw + tmap.turn_prob_ccw)
    assert np.allclose(tmap.turn_prob_oriented, mean, equal_nan=True)
    rng = np.random.default_rng(0)
    k_all, r_all, c_all = np.nonzero(known)
    pick = rng.choice(len(k_all), 40, replace=False)
    errs = []
    for k, r, c in zip(k_all[pick], r_all[pick], c_all[pick], strict=True):
        p, ok = extract_patches(hm, np.array([tmap.x_m[c]]), np.array([tmap.y_m[r]]), 2 * np.pi * k / 8)
        assert ok[0]
        errs.append((tmap.turn_prob_ccw[k, r, c] - turn.predict_proba(p)[0],
                     tmap.turn_prob_cw[k, r, c] - turn.predict_proba(p[:, ::-1, :].copy())[0]))
    errs = np.abs(np.array(errs))
    assert errs.mean(axis=0).max() < 0.02 and errs.max() < 0.1  # one lattice pixel off the exact pose at most
    back = load_traversability_map(tmap.save(tmp_path / "m.npz"))
    for key in ("turn_prob_ccw", "turn_prob_cw", "pose_ok", "move_prob"):
        assert np.array_equal(getattr(back, key), getattr(tmap, key), equal_nan=True), key
    assert back.pose_ok.dtype == bool and "turn_directions" in back.meta
    turn.card = {"kind": "turn-cnn"}
    same = dense_map(hm, model, turn, 8, 0.1)
    assert np.array_equal(same.turn_prob_cw, same.turn_prob_ccw, equal_nan=True)


def test_planning_map_of_the_card_gives_move_prob(model):
    hm = rough_map(0.02, side_m=2.6, hole=False)
    model.card = {"kind": "cnn", "planning": {"knots_p": [0.0, 0.5, 1.0], "knots_q": [0.1, 0.9, 0.99]}}
    try:
        tmap = dense_map(hm, model, False, 8, 0.1)
    finally:
        model.card = {"kind": "cnn", "test": True}
    known = np.isfinite(tmap.prob)
    expect = np.interp(tmap.prob[known], [0.0, 0.5, 1.0], [0.1, 0.9, 0.99])
    assert np.allclose(tmap.move_prob[known], expect, atol=1e-6)
    assert np.isnan(tmap.move_prob[~known]).all()
