"""``travlib map``: the JSON line, the files it writes, and one-line errors with no partial output."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import warnings

import numpy as np
import pytest

from travlib.classify import shipped_model_path
from travlib.cli import main
from travlib.mapping import load_traversability_map

JSON_KEYS = {"cells", "orientations", "known_fraction", "seconds", "ms_per_m2", "out", "method", "turn",
             "turn_directions", "move_prob", "feasible_fraction"}


@pytest.fixture
def rough_npy(tmp_path):
    rng = np.random.default_rng(0)
    z = (np.cumsum(rng.normal(size=(130, 150)), 0) + np.cumsum(rng.normal(size=(130, 150)), 1)) * 0.003
    z[60:70, 20:40] = np.nan
    path = tmp_path / "rough.npy"
    np.save(path, z)
    return path


def test_json_line_and_outputs(rough_npy, tmp_path):
    out = tmp_path / "out" / "m.npz"
    proc = subprocess.run([sys.executable, "-m", "travlib", "map", str(rough_npy), "--resolution", "0.02",
                           "--orientations", "8", "--out", str(out), "--png", str(tmp_path / "m.png"),
                           "--geotiff", str(tmp_path / "m.tif"), "--json"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1
    info = json.loads(lines[0])
    assert JSON_KEYS <= set(info)
    tmap = load_traversability_map(out)
    assert info["cells"] == tmap.shape[0] * tmap.shape[1] == 26 * 30 and info["orientations"] == 8
    assert info["known_fraction"] == pytest.approx(tmap.known_fraction, abs=1e-4)
    assert 0 < info["known_fraction"] < 1
    assert info["out"] == str(out) and info["ms_per_m2"] > 0
    assert np.isfinite(tmap.turn_prob).any() and tmap.cards["turn_model"]["kind"] == "turn-cnn"
    assert (tmp_path / "m.png").stat().st_size > 1000
    # the shipped models: directions told apart, planning semantics, feasible poses on this rough ground
    assert info["turn_directions"] == "ccw+cw" and info["move_prob"] == "planning"
    assert 0.5 < info["feasible_fraction"] <= 1.0
    with np.load(out) as f:
        assert {"turn_prob_ccw", "turn_prob_cw", "move_prob", "pose_ok"} <= set(f.files)


def test_geotiff_aligned_with_a_georeferenced_input(tmp_path):
    import rasterio
    from rasterio.transform import from_origin

    rng = np.random.default_rng(1)
    z = (np.cumsum(rng.normal(size=(120, 140)), 1) * 0.003).astype(np.float32)
    src = tmp_path / "dem.tif"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        with rasterio.open(src, "w", driver="GTiff", height=120, width=140, count=1, dtype="float32",
                           transform=from_origin(500000.0, 5100000.0, 0.02, 0.02), crs="EPSG:32632") as ds:
            ds.write(z, 1)
    assert main(["map", str(src), "--orientations", "4", "--no-turn", "--out", str(tmp_path / "m.npz"),
                 "--geotiff", str(tmp_path / "m.tif")]) == 0
    tmap = load_traversability_map(tmp_path / "m.npz")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        with rasterio.open(tmp_path / "m.tif") as ds:
            t, crs, bands = ds.transform, ds.crs, ds.read()
    bottom = 5100000.0 - 120 * 0.02
    assert (t.a, t.e) == pytest.approx((0.1, -0.1))
    assert (t.c, t.f) == pytest.approx((500000.0, bottom + tmap.shape[0] * 0.1))
    assert crs.to_epsg() == 32632 and bands.shape == (4 + 2,) + tmap.shape
    np.testing.assert_array_equal(np.flipud(bands[0]), tmap.min_prob())  # row 0 of the file is the top
    np.testing.assert_array_equal(np.flipud(bands[3]), tmap.prob[2])


@pytest.mark.parametrize("case, message", [
    ("small", "smaller than one"), ("stride_fine", "finer than a pixel"), ("stride_zero", "positive"),
    ("stride_negative", "positive"), ("orientations_zero", "positive integer"),
    ("orientations_negative", "positive integer"), ("model_corrupt", "not a travlib model"),
    ("model_missing", "no such"),
    ("all_unknown", "no known cell"), ("no_patch", "nothing to map"), ("out_unwritable", "cannot write"),
    ("out_not_npz", "must be a .npz")])
def test_bad_inputs_one_line_exit_2_no_file(case, message, rough_npy, tmp_path, capsys):
    out = tmp_path / "res" / "m.npz"
    src, extra = rough_npy, []
    if case == "small":
        src = tmp_path / "small.npy"
        np.save(src, np.zeros((50, 50)))
    elif case == "all_unknown":
        src = tmp_path / "nan.npy"
        np.save(src, np.full((100, 100), np.nan))
    elif case == "no_patch":
        src = tmp_path / "holes.npy"
        z = np.zeros((100, 100))
        z[::20] = np.nan
        np.save(src, z)
    elif case.startswith("stride"):
        extra = ["--stride-m", {"stride_fine": "0.01", "stride_zero": "0", "stride_negative": "-0.1"}[case]]
    elif case.startswith("orientations"):
        extra = ["--orientations", "0" if case == "orientations_zero" else "-2"]
    elif case == "model_corrupt":
        bad = tmp_path / "bad.npz"
        bad.write_bytes(b"not a model at all")
        extra = ["--model", str(bad)]
    elif case == "model_missing":
        extra = ["--model", str(tmp_path / "nowhere.npz")]
    elif case == "out_unwritable":
        (tmp_path / "res").write_text("a file where the folder should be")
    elif case == "out_not_npz":
        out = tmp_path / "res" / "m.png"
    code = main(["map", str(src), "--resolution", "0.02", "--orientations", "4", *extra, "--out", str(out),
                 "--png", str(tmp_path / "res2" / "m.png")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("travlib: error:") and message in err[0], err
    assert not out.exists() and not (tmp_path / "res2" / "m.png").exists()
    leftovers = [p for p in tmp_path.rglob("*") if p.is_file() and p.suffix in (".npz", ".png", ".tmp")
                 and p.name != "bad.npz"]
    assert leftovers == []


def test_model_file_and_shipped_name(rough_npy, tmp_path):
    model = tmp_path / "mine.npz"
    shutil.copy(shipped_model_path("cnn"), model)
    args = ["map", str(rough_npy), "--resolution", "0.02", "--orientations", "4", "--no-turn", "--json"]
    assert main([*args, "--model", str(model), "--out", str(tmp_path / "a.npz")]) == 0
    assert main([*args, "--model", "cnn", "--out", str(tmp_path / "b.npz")]) == 0
    a, b = (load_traversability_map(tmp_path / f) for f in ("a.npz", "b.npz"))
    np.testing.assert_array_equal(a.prob, b.prob)
    assert a.cards["turn_model"] is None and np.isnan(a.turn_prob).all()
