"""travlib.classify metrics: weighted AUC, bootstrap over runs, ECE, temperature, the evaluation table."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.metrics import roc_auc_score

from travlib.classify import (
    CALIBRATIONS,
    PAPER_TABLE_I,
    bootstrap_ci,
    calibration_alternatives,
    check_targets,
    compare_models,
    evaluate,
    evaluation_table,
    expected_calibration_error,
    fit_temperature,
    missed_targets,
    reliability_curve,
    score,
    table_i,
    train_model,
)
from travlib.metrics import RankedAUC


def test_ranked_auc_equals_sklearn_with_weights_and_ties():
    rng = np.random.default_rng(0)
    y = rng.random(3000) < 0.4
    p = np.round(rng.random(3000) * 0.7 + 0.3 * y, 2)  # many ties
    w = rng.integers(0, 4, 3000).astype(float)
    r = RankedAUC(y, p)
    assert r() == pytest.approx(roc_auc_score(y, p), abs=1e-12)
    assert r(w) == pytest.approx(roc_auc_score(y, p, sample_weight=w), abs=1e-12)
    assert RankedAUC(np.ones(5, bool), np.arange(5.0))() is None


def grouped_sample(rng, n_runs: int, per_run: int = 40):
    """Runs with their own offset (correlated samples); positives score higher by 1 on average."""
    run = np.repeat(np.arange(n_runs), per_run)
    y = rng.random(n_runs * per_run) < 0.5
    offset = rng.normal(0, 0.8, n_runs)[run]
    p = 1 / (1 + np.exp(-(y * 1.0 + offset + rng.normal(0, 1, len(run)) - 0.5)))
    return y, p, run


def test_bootstrap_over_runs_covers_the_true_value():
    rng = np.random.default_rng(1)
    y, p, _ = grouped_sample(rng, 20_000, per_run=10)  # the population
    true_auc, true_acc = roc_auc_score(y, p), np.mean((p > 0.5) == y)
    covered_auc = covered_acc = 0
    trials = 40
    for _ in range(trials):
        y, p, run = grouped_sample(rng, 40)
        lo, hi = bootstrap_ci(y, p, run, "auc", n_boot=300, rng=rng)
        covered_auc += lo <= true_auc <= hi
        lo, hi = bootstrap_ci(y, p, run, "acc", n_boot=300, rng=rng)
        covered_acc += lo <= true_acc <= hi
    assert covered_auc >= 0.85 * trials and covered_acc >= 0.85 * trials
    # resampling samples instead of runs would ignore the run offsets: intervals too narrow
    y, p, run = grouped_sample(rng, 40)
    by_run = bootstrap_ci(y, p, run, "auc", n_boot=300, rng=0)
    by_sample = bootstrap_ci(y, p, np.arange(len(y)), "auc", n_boot=300, rng=0)
    assert by_run[1] - by_run[0] > by_sample[1] - by_sample[0]


def test_score_single_class_has_no_auc():
    r = score(np.ones(50, bool), np.linspace(0, 1, 50), np.arange(50) // 10, n_boot=20, rng=0)
    assert r["auc"] is None and r["auc_ci"] is None and "both classes" in r["auc_note"]
    assert r["acc"] == pytest.approx(np.mean(np.linspace(0, 1, 50) > 0.5)) and r["n"] == 50 and r["runs"] == 5


def test_ece_and_reliability():
    rng = np.random.default_rng(2)
    p = rng.random(200_000)
    y = rng.random(len(p)) < p  # calibrated by construction
    assert expected_calibration_error(y, p) < 0.01
    assert expected_calibration_error(y, np.clip(p * 0.5 + 0.5, 0, 1)) > 0.2  # over-confident positives
    c = reliability_curve(y, p)
    assert c["count"].sum() == len(p) and np.allclose(c["positive_rate"], c["mean_predicted"], atol=0.01)


def test_probability_bins_are_the_reliability_curves():
    from travlib.metrics import probability_bin

    assert probability_bin([0.0, 0.05, 0.1, 0.3, 0.999, 1.0], 10).tolist() == [0, 0, 1, 3, 9, 9]
    p = np.random.default_rng(4).random(1000)
    counts = np.bincount(probability_bin(p, 7), minlength=7)
    assert np.array_equal(counts, reliability_curve(np.ones(len(p), bool), p, 7)["count"])


def test_temperature_recovers_the_true_scale():
    rng = np.random.default_rng(3)
    z = rng.normal(0, 3, 100_000)
    y = rng.random(len(z)) < 1 / (1 + np.exp(-z / 2.5))  # logits 2.5 times too confident
    assert fit_temperature(z, y) == pytest.approx(2.5, rel=0.05)
    assert fit_temperature(z, np.ones(len(z), bool)) == 1.0


def test_evaluation_table_has_every_dataset(tmp_path):
    from test_classify_models import write_dataset

    train = write_dataset(tmp_path / "train", seed=1, name="train")
    sets = [write_dataset(tmp_path / n, seed=i + 5, name=n, n_runs=6)
            for i, n in enumerate(["evaluation", "quarry"])]
    sets.append(write_dataset(tmp_path / "single", seed=9, name="single", positive=1.0, n_runs=4))
    models = {"GEO": train_model("geometric", [train], progress=False, cache=False),
              "BL": train_model("baseline", [train], progress=False, cache=False)}
    table = evaluation_table(models, sets, n_boot=50)
    assert set(table["dataset"]) == {"evaluation", "quarry", "single"}
    assert set(table["view"]) == {"balanced", "natural"} and set(table["model"]) == {"GEO", "BL"}
    assert len(table) == 3 * 2 * 2
    single = table[(table["dataset"] == "single") & (table["view"] == "natural")]
    assert single["auc"].isna().all() and single["auc_note"].notna().all()
    wide = table_i(table)
    assert list(wide.index) == ["evaluation", "quarry", "single"] and "GEO AUC" in wide.columns
    res = evaluate(models["GEO"], sets, balanced=True, n_boot=50)
    assert set(res["datasets"]) == {"evaluation", "quarry", "single"} and res["view"] == "balanced"
    assert {"n", "acc", "auc", "acc_ci", "auc_ci", "ece"} <= set(res["datasets"]["quarry"])
    assert res["datasets"]["single"]["auc"] is None and res["datasets"]["single"]["auc_note"]
    p, raw = {}, {}  # one pass serves both views
    natural = evaluate(models["GEO"], sets, n_boot=50, predictions=p, raw_predictions=raw)
    assert all(np.isfinite(p[k]).all() and np.isfinite(raw[k]).all() for k in natural["datasets"])
    assert evaluate(models["GEO"], sets, balanced=True, n_boot=50, predictions=p) == res
    two = compare_models(table, "GEO", "BL")
    assert list(two.index) == ["evaluation", "quarry", "single"]
    assert np.allclose(two["difference"].dropna(), (two["GEO"] - two["BL"]).dropna())
    assert set(two["intervals"]) <= {"GEO better", "BL better", "overlap"}
    alts = calibration_alternatives(models)
    assert {("GEO", m) for m in CALIBRATIONS} == set(alts.index)  # BL is not calibrated: no rows
    assert set(PAPER_TABLE_I) == {"evaluation", "quarry", "sullens", "gravelpit", "eth_asl", "slope", "bars"}


def test_missed_targets_give_their_evidence():
    import pandas as pd

    rows = []
    for d, aucs in {"evaluation": {"CNN": 0.95, "FB": 0.7, "GEO": 0.96, "BL": 0.5},
                    "quarry": {"CNN": 0.9, "FB": 0.8, "GEO": 0.7, "BL": 0.5}}.items():
        for m, a in aucs.items():
            rows.append({"dataset": d, "view": "balanced", "model": m, "runs": 7, "auc": a,
                         "auc_lo": a - 0.05, "auc_hi": a + 0.02,
                         "paper_auc": {"evaluation": 0.97, "quarry": 0.84}[d]})
    table = pd.DataFrame(rows)
    missed = missed_targets(check_targets(table), table)
    assert set(zip(missed["dataset"], missed["target"], strict=True)) == {("evaluation", "CNN >= paper"),
                                                                        ("evaluation", "CNN > GEO")}
    geo = missed[missed["target"] == "CNN > GEO"].iloc[0]
    assert geo["AUC"] == 0.95 and geo["compared with"] == 0.96 and geo["gap"] == pytest.approx(-0.01)
    assert geo["CNN AUC 95% CI"] == "[0.900, 0.970]" and geo["runs"] == 7 and "stop sites" not in missed


def test_no_bootstrap_gives_no_interval():
    from travlib.classify import bootstrap_ci, score

    y = np.array([True, False, True, False])
    p = np.array([0.9, 0.2, 0.7, 0.4])
    assert bootstrap_ci(y, p, [0, 0, 1, 1], "auc", n_boot=0) is None
    row = score(y, p, [0, 0, 1, 1], n_boot=0)
    assert row["acc_ci"] is None and row["auc_ci"] is None and row["auc"] == 1.0
