"""travlib.classify models: each kind learns flat vs wall, files round-trip, mismatches fail cleanly."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from travlib.classify import (
    MODEL_KINDS,
    CNNConfig,
    HogConfig,
    ModelError,
    SplitConfig,
    TraversabilityNet,
    TurnCNNConfig,
    geometric_features,
    hog_features,
    load_model,
    make_model,
    make_split,
    shipped_model,
    train_model,
)
from travlib.classify._features import GEOMETRIC_FEATURES
from travlib.sim.dataset import FORMAT_VERSION, load_dataset


def wall_patches(labels: np.ndarray, rng, size_px: int = 60) -> np.ndarray:
    """Noisy flat patches; the negative ones have a 25 cm wall 0.2-0.3 m ahead of the robot."""
    p = rng.normal(0.0, 0.004, (len(labels), size_px, size_px)).astype(np.float32)
    a, b = int(size_px * 0.67), int(size_px * 0.75)
    p[~labels, :, a:b] += 0.25
    return p


def write_dataset(folder, *, n_runs: int = 16, per_run: int = 25, seed: int = 0,
                  label_kind: str = "traversable", size_px: int = 60, side_m: float = 1.2,
                  robot: str = "p3at", terrains: int = 4, name: str = "fake", positive: float = 0.6,
                  make=None):
    """A dataset folder that :func:`travlib.sim.dataset.load_dataset` accepts, with wall patches
    (or ``make(n, rng) -> (labels, patches)``)."""
    rng = np.random.default_rng(seed)
    n = n_runs * per_run
    labels, patches = make(n, rng) if make is not None else (rng.random(n) < positive, None)
    run = np.repeat(np.arange(n_runs), per_run)
    samples = pd.DataFrame({"run_id": run, "terrain": [f"t{r % terrains}" for r in run],
                            "mode": "straight" if label_kind == "traversable" else "turn",
                            "pose_index": np.tile(np.arange(per_run), n_runs).astype(np.int32),
                            "x_m": rng.random(n), "y_m": rng.random(n), "yaw_rad": rng.random(n),
                            "label": labels, label_kind: labels, "stop_site": np.where(labels, -1, run)})
    folder.mkdir(parents=True, exist_ok=True)
    samples.to_parquet(folder / "samples.parquet")
    if patches is None:
        patches = wall_patches(labels, rng, size_px)
    np.save(folder / "patches.npy", np.asarray(patches).astype(np.float16))
    meta = {"kind": "dataset", "format": FORMAT_VERSION, "name": name,
            "config_hash": f"{name}-{seed}-{size_px}", "seed": seed, "robot": robot,
            "label_kind": label_kind, "terrains_sha256": "fake",
            "patch": {"size_px": size_px, "side_m": side_m, "pixel_m": side_m / size_px},
            "resolution_m": [0.02], "terrains": [], "files": ["samples.parquet", "patches.npy"],
            "counts": {"samples": n, "positive_fraction": float(labels.mean())}}
    (folder / "meta.json").write_text(json.dumps(meta))
    return load_dataset(folder)


@pytest.fixture
def walls(tmp_path):
    return (write_dataset(tmp_path / "train", seed=1, n_runs=20, name="train"),
            write_dataset(tmp_path / "test", seed=2, name="test"))


@pytest.fixture
def turn_walls(tmp_path):
    return (write_dataset(tmp_path / "turn_train", seed=3, n_runs=20, label_kind="turnable",
                          name="turn_train"),
            write_dataset(tmp_path / "turn_test", seed=4, label_kind="turnable", name="turn_test"))


FAST_CNN = CNNConfig(optimizer="adam", batch_size=32, max_epochs=3, patience=3,
                     split=SplitConfig(val_by="run"))
#: The paper's optimiser (Adadelta with Keras' defaults and initialisation; Adam is the default).
PAPER_CNN = CNNConfig(batch_size=32, max_epochs=5, patience=5, optimizer="adadelta",
                      split=SplitConfig(val_by="run"))


def fast_config(kind: str):
    if kind == "cnn":
        return PAPER_CNN
    if kind == "turn-cnn":
        return TurnCNNConfig(optimizer="adam", batch_size=32, max_epochs=3, patience=3,
                             split=SplitConfig(val_by="run"))
    cfg = make_model(kind).config
    return replace(cfg, split=replace(cfg.split, val_by="run"))


def test_registry_has_every_kind():
    assert set(MODEL_KINDS) >= {"cnn", "turn-cnn", "hog-rf", "geometric", "baseline"}
    cfg = CNNConfig()
    assert cfg.optimizer == "adam" and cfg.init == "keras" and cfg.offset_invariant   # measured best
    assert PAPER_CNN.optimizer == "adadelta"                                        # the paper's, kept
    assert CNNConfig(optimizer="adadelta").optimizer == "adadelta"
    with pytest.raises(ModelError, match="unknown model kind"):
        make_model("svm")


@pytest.mark.parametrize("kind", ["cnn", "hog-rf", "geometric", "baseline", "turn-cnn"])
def test_each_kind_learns_walls_and_round_trips(kind, walls, turn_walls, tmp_path):
    train, test = turn_walls if kind == "turn-cnn" else walls
    model = train_model(kind, [train], fast_config(kind), progress=False, cache=False)
    assert model.kind == kind and model.label_kind == train.meta["label_kind"] and model.robot == "p3at"
    p = model.predict_proba(test.patches)
    assert p.shape == (len(test),) and p.dtype == np.float64 and np.all((p >= 0) & (p <= 1))
    acc = np.mean((p > 0.5) == test.labels)
    if kind == "baseline":  # the most frequent training class, whatever the patch
        assert np.all(p == p[0]) and p[0] == 1.0 and acc == pytest.approx(test.labels.mean())
    else:
        assert acc >= 0.9, f"{kind} accuracy {acc:.3f}"
    path = model.save(tmp_path / f"{kind}.npz")
    again = load_model(path)
    assert type(again) is type(model) and again.card == model.card
    assert np.array_equal(again.predict_proba(test.patches), p)
    card = again.card
    assert card["kind"] == kind and card["robot"] == "p3at" and card["patch"]["size_px"] == 60
    assert card["training"]["datasets"][0]["config_hash"] == train.meta["config_hash"]
    assert card["training"]["val_by"] == "run" and card["travlib_version"]
    assert "seed" in card and "calibration" in card and "metrics" in card


def test_cnn_card_calibration_and_temperature(walls):
    train, test = walls
    model = train_model("cnn", [train], replace(FAST_CNN, max_epochs=1), progress=False, cache=False)
    cal = model.card["calibration"]
    assert cal["temperature"] == model.temperature > 0
    assert {"val_ece_before", "val_ece_after"} <= set(cal)
    import torch

    x = np.asarray(test.patches[:16], dtype=np.float32)
    with torch.no_grad():
        z = model.net(torch.from_numpy(x)[:, None])
        q = torch.softmax(z / model.temperature, 1)[:, 1].double().numpy()
    assert np.array_equal(model.predict_proba(x), q)
    assert not model.net.training and next(model.net.parameters()).dtype == torch.float32
    assert len(model.card["history"]) >= 1 and "val_auc" in model.card["history"][0]


def test_cnn_training_is_deterministic(walls):
    cfg = CNNConfig(optimizer="adam", batch_size=32, max_epochs=1, split=SplitConfig(val_by="run"))
    a = train_model("cnn", [walls[0]], cfg, progress=False, cache=False)
    b = train_model("cnn", [walls[0]], cfg, progress=False, cache=False)
    x = walls[1].patches[:20]
    assert np.array_equal(a.predict_proba(x), b.predict_proba(x))


def test_augmentations_are_the_patch_symmetries():
    from travlib.classify._cnn import augment

    x = np.random.default_rng(1).normal(size=(400, 60, 60)).astype(np.float32)
    assert augment(x, (), np.random.default_rng(0)) is x
    for kinds, flip in ((("mirror",), lambda p: p[::-1, :]), (("rot180",), lambda p: p[::-1, ::-1])):
        y = augment(x, kinds, np.random.default_rng(0))
        same = np.array([np.array_equal(a, b) for a, b in zip(x, y, strict=True)])
        flipped = np.array([np.array_equal(flip(a), b) for a, b in zip(x, y, strict=True)])
        assert np.all(same | flipped) and 0.35 < flipped.mean() < 0.65  # a random half, the rest untouched
    assert np.array_equal(augment(x, ("mirror", "rot180"), np.random.default_rng(3)),
                          augment(x, ("mirror", "rot180"), np.random.default_rng(3)))
    with pytest.raises(ModelError, match="unknown augmentation"):
        CNNConfig(augment=("shear",))
    from travlib.classify._base import config_from_dict
    from travlib.config import to_dict

    cfg = config_from_dict(CNNConfig, json.loads(json.dumps(to_dict(CNNConfig(augment=["mirror"])))))
    assert cfg.augment == ("mirror",)
    assert TurnCNNConfig().augment == ("rot180",)  # the mirror would swap a turn's direction
    assert TurnCNNConfig().split.balance == "weights"


def test_offset_invariant_and_paper_network():
    x = np.random.default_rng(0).normal(0, 0.05, (4, 1, 60, 60)).astype(np.float32)
    import torch

    for oi in (True, False):
        with torch.random.fork_rng():  # fixed weights: some random draws kill every ReLU of the shifted input
            torch.manual_seed(0)
            net = TraversabilityNet(offset_invariant=oi).eval()
        with torch.no_grad():
            a, b = net(torch.from_numpy(x)), net(torch.from_numpy(x + 3.0))
        assert torch.allclose(a, b, atol=1e-4) == oi
    cfg = CNNConfig(offset_invariant=False)
    assert make_model("cnn", cfg).net.offset_invariant is False


def test_cache_returns_the_same_model(walls):
    a = train_model("geometric", [walls[0]], fast_config("geometric"), progress=False)
    b = train_model("geometric", [walls[0]], fast_config("geometric"), progress=False)
    assert a.card == b.card


def test_split_holds_out_whole_groups(walls):
    split = make_split([walls[0]], SplitConfig(val_by="terrain", val_fraction=0.25))
    s = walls[0].samples
    tr = set(s["terrain"].to_numpy()[split.train.rows])
    va = set(s["terrain"].to_numpy()[split.val.rows])
    assert split.val_by_used == "terrain" and va and not tr & va
    split = make_split([walls[0]], SplitConfig(val_by="run"))
    assert not set(s["run_id"].to_numpy()[split.train.rows]) & set(s["run_id"].to_numpy()[split.val.rows])
    assert split.train.positive_fraction == pytest.approx(0.5, abs=0.15)  # balanced view by default
    weighted = make_split([walls[0]], SplitConfig(balance="weights", val_by="run"))
    t = weighted.train
    assert len(t) > len(split.train)
    assert np.sum(t.weights[t.labels]) == pytest.approx(np.sum(t.weights[~t.labels]))


def test_hog_has_the_papers_324_features():
    x = np.random.default_rng(0).normal(0, 0.05, (3, 60, 60)).astype(np.float32)
    assert HogConfig().n_features() == 324 and hog_features(x).shape == (3, 324)
    assert HogConfig.as_stated().n_features() == 1350 == hog_features(x, HogConfig.as_stated()).shape[1]


def test_geometric_features_see_a_wall():
    rng = np.random.default_rng(0)
    labels = np.array([True, False])
    f = geometric_features(wall_patches(labels, rng))
    col = {name: f[:, i] for i, name in enumerate(GEOMETRIC_FEATURES)}
    assert col["ahead_step_m"][1] > 0.2 > col["ahead_step_m"][0]
    assert col["ahead_rise_m"][1] > 0.2 and abs(col["under_slope_rad"][0]) < 0.05


def test_geometric_features_in_chunks_are_those_of_each_patch():
    from travlib.classify._features import _GEO_CHUNK

    x = np.random.default_rng(1).normal(0, 0.05, (2 * _GEO_CHUNK + 7, 60, 60)).astype(np.float32)
    whole = geometric_features(x)
    assert whole.shape == (len(x), len(GEOMETRIC_FEATURES))
    for i in (0, _GEO_CHUNK - 1, _GEO_CHUNK, len(x) - 1):          # across chunk boundaries
        np.testing.assert_allclose(whole[i], geometric_features(x[i:i + 1])[0], rtol=0, atol=1e-12)


def test_cnn_logits_do_not_depend_on_the_batch():
    from travlib.classify._cnn_train import INFERENCE_BATCH, net_logits
    from travlib.classify._net import TraversabilityNet

    net = TraversabilityNet().eval()
    x = np.random.default_rng(2).normal(0, 0.05, (3 * INFERENCE_BATCH + 5, 60, 60)).astype(np.float32)
    # the same logits to float32 rounding (a batch's kernels may sum in another order)
    np.testing.assert_allclose(net_logits(net, x), net_logits(net, x, batch_size=256), rtol=1e-6, atol=1e-7)


def test_mismatched_data_and_models_fail_cleanly(walls, tmp_path):
    model = train_model("baseline", [walls[0]], progress=False, cache=False)
    path = model.save(tmp_path / "bl.npz")
    small = write_dataset(tmp_path / "small", size_px=40, side_m=0.8)
    coarse = write_dataset(tmp_path / "coarse", size_px=60, side_m=2.4)
    other = write_dataset(tmp_path / "other", robot="husky")
    turn = write_dataset(tmp_path / "turn", label_kind="turnable")
    for ds, msg in ((small, "40 px"), (coarse, "m/px"), (other, "husky"), (turn, "turnable")):
        with pytest.raises(ModelError, match=msg):
            model.check_dataset(ds)
    with pytest.raises(ModelError, match="robot"):
        load_model(path, robot="husky")
    with pytest.raises(ModelError, match="patch"):
        model.predict_proba(np.zeros((2, 40, 40), np.float32))
    with pytest.raises(ModelError, match="different patches"):
        train_model("baseline", [walls[0], small], progress=False, cache=False)
    with pytest.raises(ModelError, match="turn-cnn"):
        train_model("cnn", [turn], progress=False, cache=False)


def test_bad_model_files_fail_cleanly(tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not a model")
    arrays = tmp_path / "arrays.npz"
    np.savez(arrays, x=np.zeros(3))
    truncated = tmp_path / "cut.npz"
    truncated.write_bytes(shipped_model_bytes()[:5000])
    for path, msg in ((tmp_path / "missing.npz", "no such"), (text, "not a travlib model"),
                      (arrays, "not a travlib model"), (truncated, "not a travlib model|damaged")):
        with pytest.raises(ModelError, match=msg):
            load_model(path)


def shipped_model_bytes() -> bytes:
    from travlib.classify import shipped_model_path

    return shipped_model_path("cnn").read_bytes()


def test_shipped_models_load_and_describe_themselves():
    for kind, label in (("cnn", "traversable"), ("turn-cnn", "turnable")):
        m = shipped_model(kind)
        assert m.kind == kind and m.label_kind == label and m.robot == "p3at"
        assert m.patch.size_px == 60 and m.patch.pixel_m == pytest.approx(0.02)
        assert m.net.offset_invariant and m.temperature > 0
        assert {"training", "metrics", "calibration", "seed", "travlib_version", "provisional"} <= set(m.card)
    with pytest.raises(ModelError, match="no shipped model"):
        shipped_model("hog-rf")
