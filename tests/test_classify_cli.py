"""The train and evaluate commands: their --json contracts and one-line errors (exit status 2)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from travlib.classify import load_model
from travlib.cli import main


@pytest.fixture
def folders(tmp_path):
    from test_classify_models import write_dataset

    write_dataset(tmp_path / "train", seed=1, name="train")
    write_dataset(tmp_path / "test", seed=2, name="test", n_runs=6)
    write_dataset(tmp_path / "small", seed=3, name="small", size_px=40, side_m=0.8)
    return tmp_path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_train_and_evaluate_json(folders, capsys):
    model = folders / "geo.npz"
    code, out, _ = run(capsys, "train", "--kind", "geometric", "--data", folders / "train", "--out", model,
                       "--val-by", "run", "--json")
    assert code == 0 and len(out.strip().splitlines()) == 1
    res = json.loads(out)
    assert {"kind", "out", "label_kind", "n_train", "n_val", "val_acc", "val_auc", "data_hash"} <= set(res)
    assert res["kind"] == "geometric" and res["val_by"] == "run" and load_model(model).kind == "geometric"
    code, out, _ = run(capsys, "evaluate", "--model", model, "--data", folders / "test", "--balanced",
                       "--json", "--n-boot", "50")
    assert code == 0 and len(out.strip().splitlines()) == 1
    res = json.loads(out)
    assert set(res) >= {"model", "datasets"} and list(res["datasets"]) == ["test"]
    row = res["datasets"]["test"]
    assert {"n", "acc", "auc", "acc_ci", "auc_ci", "ece"} <= set(row)
    assert 0 <= row["acc"] <= 1 and len(row["acc_ci"]) == 2
    assert row["auc_ci"][0] <= row["auc"] <= row["auc_ci"][1]
    code, out, _ = run(capsys, "evaluate", "--model", model, "--data", folders / "test", "--n-boot", "20")
    assert code == 0 and "test" in out and "AUC" in out


def test_train_cnn_epochs_flag(folders, capsys):
    model = folders / "cnn.npz"
    code, out, _ = run(capsys, "train", "--kind", "cnn", "--data", folders / "train", "--out", model,
                       "--epochs", "1", "--optimizer", "adam", "--val-by", "run", "--json")
    assert code == 0 and json.loads(out)["temperature"] > 0
    m = load_model(model)
    assert len(m.card["history"]) == 1 and m.card["config"]["optimizer"] == "adam"


def test_errors_are_one_line_exit_2(folders, capsys, tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"definitely not a model")
    code, out, err = run(capsys, "evaluate", "--model", bad, "--data", folders / "test")
    assert code == 2 and out == "" and err.count("\n") == 1 and "not a travlib model" in err
    model = folders / "bl.npz"
    code, _, _ = run(capsys, "train", "--kind", "baseline", "--data", folders / "train", "--out", model)
    assert code == 0
    code, out, err = run(capsys, "evaluate", "--model", model, "--data", folders / "small", "--json")
    assert code == 2 and out == "" and err.count("\n") == 1 and "40 px" in err
    code, _, err = run(capsys, "train", "--kind", "hog-rf", "--data", folders / "train", folders / "small",
                       "--out", tmp_path / "x.npz")
    assert code == 2 and "different patches" in err and not (tmp_path / "x.npz").exists()
    code, _, err = run(capsys, "train", "--kind", "hog-rf", "--data", tmp_path / "nowhere", "--out", bad)
    assert code == 2 and err.startswith("travlib: error:")


def test_evaluate_defaults_to_the_shipped_model(folders, capsys):
    code, out, _ = run(capsys, "evaluate", "--data", folders / "test", "--json", "--n-boot", "20")
    assert code == 0
    res = json.loads(out)
    assert "cnn" in res["model"] and np.isfinite(res["datasets"]["test"]["acc"])
