"""Calibration for the natural class prior: Platt fit, the bias folded into the CNN, cards, a 20/80 prior."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from travlib.classify import (
    CALIBRATIONS,
    CNNConfig,
    GeometricConfig,
    HogForestConfig,
    ModelError,
    SplitConfig,
    fit_temperature_bias,
    load_model,
    make_model,
    make_split,
    shift_prior,
    shipped_model,
    train_model,
    training_config,
)
from travlib.metrics import sigmoid
from travlib.profiles import get_profile

#: The noisy-wall problem: 20 % of the samples are positive (traversable).
PRIOR = 0.2


def noisy_walls(n: int, rng):
    """Walls of random height h ahead of the robot; P(traversable | h) = sigmoid((0.15 m - h) / 0.03 m)
    and h uniform in [0.10, 0.35] m, so about 20 % are traversable and no model is certain."""
    h = rng.uniform(0.10, 0.35, n)
    labels = rng.random(n) < sigmoid((0.15 - h) / 0.03)
    p = rng.normal(0.0, 0.004, (n, 60, 60)).astype(np.float32)
    p[:, :, 40:45] += h[:, None, None].astype(np.float32)
    return labels, p


@pytest.fixture(scope="module")
def prior_data(tmp_path_factory):
    from test_classify_models import write_dataset

    root = tmp_path_factory.mktemp("prior")
    return (write_dataset(root / "train", seed=11, n_runs=100, per_run=60, make=noisy_walls, name="train"),
            write_dataset(root / "test", seed=12, n_runs=50, per_run=60, make=noisy_walls, name="test"))


SPLIT = SplitConfig(val_by="run", val_fraction=0.4)
CNN_FAST = CNNConfig(optimizer="adam", batch_size=64, max_epochs=3, patience=3, val_samples=None, threads=1,
                     split=SPLIT)


def test_platt_fit_recovers_temperature_and_bias():
    rng = np.random.default_rng(0)
    m = rng.normal(1.0, 3.0, 200_000)
    y = rng.random(len(m)) < sigmoid(m / 2.0 - 1.5)
    t, b = fit_temperature_bias(m, y)
    assert t == pytest.approx(2.0, rel=0.03) and b == pytest.approx(-1.5, abs=0.05)
    assert fit_temperature_bias(m, np.zeros(len(m), bool)) == (1.0, 0.0)
    # a separable set does not drive the temperature to its bound (Platt's targets)
    sep = np.r_[rng.normal(-4, 1, 50), rng.normal(4, 1, 50)]
    assert fit_temperature_bias(sep, np.r_[np.zeros(50, bool), np.ones(50, bool)])[0] > 0.3


def test_natural_calibration_weights_the_validation_classes_to_the_training_prior():
    from travlib.classify._calibration import prior_weights

    rng = np.random.default_rng(1)
    m = rng.normal(0.0, 2.0, 200_000)
    y = rng.random(len(m)) < sigmoid(m - 1.0)  # a validation set about 35 % positive
    w = prior_weights(y, 0.6)
    assert np.average(y, weights=w) == pytest.approx(0.6)
    t0, b0 = fit_temperature_bias(m, y)
    t1, b1 = fit_temperature_bias(m, y, w)
    # a change of prior moves the log odds by the difference of the priors' log odds, nothing else
    shift = np.log(0.6 / 0.4) - np.log(y.mean() / (1 - y.mean()))
    assert t1 == pytest.approx(t0, rel=0.02) and b1 - b0 == pytest.approx(shift, abs=0.03)
    assert np.all(prior_weights(y, None) == 1) and np.all(prior_weights(np.ones(5, bool), 0.5) == 1)


def test_shift_prior_is_bayes_rule():
    p = np.array([0.1, 0.5, 0.9])
    q = shift_prior(p, 0.5, 0.2)
    assert q[1] == pytest.approx(0.2) and np.all(q < p)
    assert np.allclose(shift_prior(q, 0.2, 0.5), p)


def test_folded_bias_gives_the_platt_probabilities(tmp_path):
    import torch
    from test_classify_models import write_dataset

    ds = write_dataset(tmp_path / "d", seed=5, n_runs=6)
    model = train_model("cnn", [ds], replace(CNN_FAST, max_epochs=1, calibration="none"), progress=False,
                        cache=False)
    x = np.asarray(ds.patches[:300], dtype=np.float32)
    margin = model.raw_margins(x)
    t, b = 1.7, -0.9
    model._fold(t, b, x, margin)
    assert model.temperature == t and model.logit_shift == pytest.approx(b * t, rel=1e-6)
    p = model.predict_proba(x)
    with torch.no_grad():  # the agreed contract, exactly
        z = model.net(torch.from_numpy(x)[:, None])
        assert np.array_equal(p, torch.softmax(z / model.temperature, 1)[:, 1].double().numpy())
    assert np.max(np.abs(p - sigmoid(margin / t + b))) < 1e-6  # float32 rounding only
    raw, cal = model.proba_pair(x)
    assert np.allclose(raw, sigmoid(margin), atol=1e-6) and np.max(np.abs(cal - p)) < 1e-6
    again = load_model(model.save(tmp_path / "m.npz"))
    assert again.logit_shift == model.logit_shift and np.array_equal(again.predict_proba(x), p)
    assert np.array_equal(again.raw_proba(x), model.raw_proba(x))


@pytest.mark.parametrize("kind", ["cnn", "geometric"])
def test_natural_calibration_recovers_a_20_80_prior(kind, prior_data):
    train, test = prior_data
    assert train.labels.mean() == pytest.approx(PRIOR, abs=0.03)
    cfg = CNN_FAST if kind == "cnn" else GeometricConfig(split=SPLIT)
    natural = train_model(kind, [train], cfg, progress=False, cache=False)
    rate = test.labels.mean()
    p_raw, p_nat = natural.proba_pair(test.patches)
    assert abs(p_nat.mean() - rate) <= 0.02, (p_nat.mean(), rate)
    assert p_raw.mean() - rate > 0.05  # trained on the 50/50 view: too optimistic on the natural mix
    cal = natural.card["calibration"]
    assert cal["mode"] == "natural" and cal["bias"] < 0
    assert cal["validation"]["natural"]["positive_fraction"] == pytest.approx(PRIOR, abs=0.05)
    assert cal["validation"]["balanced"]["positive_fraction"] == pytest.approx(0.5, abs=0.05)
    assert cal["ece"]["natural"]["after"] < cal["ece"]["natural"]["before"]
    if kind == "geometric":  # the temperature alone cannot move the prior
        temperature_only = replace(cfg, calibration="balanced-temperature")
        balanced = train_model(kind, [train], temperature_only, progress=False, cache=False)
        assert balanced.card["calibration"]["bias"] == 0.0
        assert balanced.predict_proba(test.patches).mean() - rate > 0.1


def test_cards_record_the_calibration(walls_data):
    train, _ = walls_data
    model = train_model("cnn", [train], replace(CNN_FAST, max_epochs=1), progress=False, cache=False)
    card = model.card
    cal = card["calibration"]
    assert {"method", "mode", "temperature", "bias", "validation", "ece", "fold", "val_ece_before",
            "val_ece_after"} <= set(cal)
    assert cal["mode"] == "natural" and cal["temperature"] == model.temperature
    assert cal["training_positive_fraction"] == pytest.approx(train.labels.mean())
    assert cal["fold"]["parameter"] == "net.fc2.bias[1]" and cal["fold"]["added"] == model.logit_shift
    assert cal["fold"]["max_abs_difference"] < 1e-6
    for view in ("natural", "balanced"):
        assert {"n", "positive_fraction"} <= set(cal["validation"][view])
        assert {"before", "after"} <= set(cal["ece"][view])
    alt = cal["alternatives"]
    assert set(alt) == set(CALIBRATIONS) and alt["natural"]["bias"] == cal["bias"]
    assert alt["balanced-temperature"]["bias"] == 0.0 and alt["none"]["temperature"] == 1.0
    assert alt["none"]["ece_after"]["natural"] == pytest.approx(cal["ece"]["natural"]["before"])
    assert cal["validation"]["natural"]["n"] == card["training"]["n_val_natural"] >= card["training"]["n_val"]
    assert {"val", "val_natural"} <= set(card["metrics"])
    natural = card["metrics"]["val_natural"]["positive_fraction"]
    assert natural == card["training"]["val_natural_positive_fraction"]


@pytest.fixture
def walls_data(tmp_path):
    from test_classify_models import write_dataset

    return (write_dataset(tmp_path / "train", seed=1, n_runs=20, name="train", positive=0.75),
            write_dataset(tmp_path / "test", seed=2, name="test", positive=0.75))


def test_natural_validation_holds_every_sample_of_the_held_out_groups(walls_data):
    train, _ = walls_data
    split = make_split([train], SplitConfig(val_by="run", val_fraction=0.3))
    runs = train.samples["run_id"].to_numpy()
    held = set(runs[split.val.rows])
    assert set(runs[split.val_natural.rows]) == held
    assert len(split.val_natural) == np.isin(runs, list(held)).sum() > len(split.val)
    assert set(split.val.rows) <= set(split.val_natural.rows) and not held & set(runs[split.train.rows])
    assert np.array_equal(split.val_natural.rows[split.val.locate(split.val_natural)], split.val.rows)
    weighted = make_split([train], SplitConfig(balance="weights", val_by="run", val_fraction=0.3))
    assert np.array_equal(weighted.val_natural.rows, weighted.val.rows)
    assert (weighted.val_natural.weights == 1).all()


@pytest.mark.parametrize("kind", ["hog-rf", "geometric"])
def test_feature_models_calibrate_or_not(kind, walls_data):
    train, test = walls_data
    cfg = make_model(kind).config
    cfg = replace(cfg, split=replace(cfg.split, val_by="run"))
    none = train_model(kind, [train], replace(cfg, calibration="none"), progress=False, cache=False)
    x = np.asarray(test.patches[:200], dtype=np.float32)
    assert np.array_equal(none.predict_proba(x), none.raw_proba(x)) and none.temperature == 1.0
    nat = train_model(kind, [train], replace(cfg, max_train_samples=100), progress=False, cache=False)
    assert nat.card["calibration"]["mode"] == "natural" and nat.card["training"]["n_train_used"] == 100
    raw, cal = nat.proba_pair(x)
    assert np.array_equal(cal, nat.predict_proba(x)) and np.array_equal(raw, nat.raw_proba(x))
    assert np.array_equal(load_model(nat.save(test.folder / f"{kind}.npz")).predict_proba(x), cal)


def test_configs_and_old_cards():
    configs = (CNNConfig(), HogForestConfig(), GeometricConfig())
    assert {c.calibration for c in configs} == {"natural"}
    assert set(CALIBRATIONS) == {"natural", "natural-validation", "balanced-temperature", "none"}
    with pytest.raises(ModelError, match="calibration"):
        CNNConfig(calibration="isotonic")
    # a card of before the calibration field (``calibrate: true``) loads as temperature scaling on the
    # balanced view, which is what it was
    old = shipped_model("cnn")
    if "calibrate" in old.card["config"]:
        assert old.config.calibration == "balanced-temperature" and old.logit_shift == 0.0
    default = get_profile("default")
    assert training_config("hog-rf", default).max_train_samples == 40_000
    assert training_config("geometric", get_profile("paper")).max_train_samples is None
    assert training_config("hog-rf", get_profile("smoke")).max_train_samples is None
