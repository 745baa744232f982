"""Dataset specs, generation, determinism across workers and schedulers, resuming and loading."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from travlib import TravlibError, get_profile
from travlib.patches import extract_patches
from travlib.sim import dataset as dsm
from travlib.sim.dataset import (
    DatasetSpec,
    cached_dataset,
    dataset_spec,
    generate_dataset,
    load_dataset,
    run_plan,
    spec_terrains,
    terrains_digest,
)
from travlib.sim.run import RunConfig

COMPARED = ("trajectories.parquet", "runs.parquet", "samples.parquet", "patches.npy")


@pytest.fixture(scope="module")
def step_file(tmp_path_factory):
    """A 3 m x 3 m map (0.02 m/px): flat, with a 0.2 m step up at x = 1.5 m."""
    res, n = 0.02, 150
    x = (np.arange(n) + 0.5) * res
    z = np.zeros((n, n))
    z[:, x > 1.5] = 0.2
    path = tmp_path_factory.mktemp("maps") / "step.npy"
    np.save(path, z)
    return path


@pytest.fixture(scope="module")
def spec(step_file):
    return DatasetSpec("step", str(step_file), resolution_m=0.02, n_runs=6, seed=3,
                       run=RunConfig(max_duration_s=4.0))


@pytest.fixture(scope="module")
def baseline(spec, tmp_path_factory):
    folder = tmp_path_factory.mktemp("ds") / "base"
    return generate_dataset(spec, folder, workers=1, progress=False)


def same_bytes(a, b) -> bool:
    return all((a / f).read_bytes() == (b / f).read_bytes() for f in COMPARED)


# ---------------------------------------------------------------------- specs
def test_spec_validation(step_file):
    with pytest.raises(TravlibError, match="exactly one"):
        DatasetSpec("x", "training")
    with pytest.raises(TravlibError, match="exactly one"):
        DatasetSpec("x", "training", n_runs=3, target_samples=10)
    with pytest.raises(TravlibError, match="mode"):
        DatasetSpec("x", "training", n_runs=3, mode="sideways")
    with pytest.raises(TravlibError, match="positive integer"):
        DatasetSpec("x", "training", n_runs=0)
    s = DatasetSpec("x", ["gravelpit", "bars"], n_runs=2)
    assert s.source == ("gravelpit", "bars") and s.sources == ("gravelpit1", "gravelpit5", "bars")
    assert s.label_kind == "traversable"
    assert DatasetSpec("x", "bars", n_runs=1, mode="turn").label_kind == "turnable"
    assert DatasetSpec("x", "bars", target_samples=1000).run_limit == 200


def test_dataset_spec_at_profile_scale():
    smoke, paper = get_profile("smoke"), get_profile("paper")
    tr = dataset_spec("training", smoke)
    assert (tr.source, tr.n_terrains, tr.target_samples, tr.n_runs, tr.mode) == ("training", 4, 1500, None,
                                                                                  "straight")
    assert dataset_spec("evaluation", paper).target_samples == 150_000
    assert dataset_spec("training", paper).target_samples == 450_000
    sizes = {k: dataset_spec(k, paper).target_samples for k in dsm.PAPER_REAL_SAMPLES}
    assert sizes == {"quarry": 100_000, "sullens": 100_000, "gravelpit": 60_000, "eth_asl": 30_000,
                     "slope": 40_000, "bars": 20_000}
    assert dataset_spec("gravelpit", smoke).sources == ("gravelpit1", "gravelpit5")
    turn = dataset_spec("quarry_turn", smoke)
    assert (turn.mode, turn.n_runs, turn.target_samples) == ("turn", smoke.turn_runs, None)
    assert turn.seed != dataset_spec("quarry", smoke).seed
    assert dataset_spec("bars", smoke, n_runs=3).target_samples is None
    assert dataset_spec("training").n_terrains == 4  # conftest: the smoke profile
    with pytest.raises(TravlibError, match="unknown dataset"):
        dataset_spec("mars")


def test_spec_terrains():
    names = [hm.name for hm in spec_terrains(DatasetSpec("x", "training", n_runs=1, n_terrains=2))]
    assert len(names) == 2 and names[0].startswith("training-00")
    assert [hm.name for hm in spec_terrains(DatasetSpec("x", "gravelpit", n_runs=1))] == ["gravelpit1",
                                                                                         "gravelpit5"]
    with pytest.raises(TravlibError, match="distinct names"):
        spec_terrains(DatasetSpec("x", ("bars", "bars"), n_runs=1))


def test_run_plans_depend_only_on_seed_and_run_id():
    s = DatasetSpec("x", "gravelpit", n_runs=30, seed=5, mode="turn")
    terrains = spec_terrains(s)
    plans = [run_plan(s, i, terrains) for i in range(30)]
    assert run_plan(s, 17, terrains) == plans[17]  # whatever ran before
    assert {p["terrain"] for p in plans} == {"gravelpit1", "gravelpit5"}
    assert {p["mode"] for p in plans} == {"turn_ccw", "turn_cw"}
    assert len({(p["x0_m"], p["y0_m"]) for p in plans}) == 30
    other = run_plan(dataclasses.replace(s, seed=6), 17, terrains)
    assert other != plans[17]


def test_eth_asl_runs_start_on_known_cells():
    s = DatasetSpec("x", "eth_asl", n_runs=40, seed=1)
    (hm,) = spec_terrains(s)
    for i in range(40):
        p = run_plan(s, i, [hm])
        _, ok = extract_patches(hm, p["x0_m"], p["y0_m"], p["yaw0_rad"])
        assert ok[0]  # the whole patch, hence the robot, is on known terrain


# ----------------------------------------------------------------- generation
def test_generated_dataset_describes_itself(baseline, spec):
    ds = baseline
    folder = ds.folder
    for f in (*COMPARED, "recording.rrd", "meta.json", "spec.json", "terrains/step.tif"):
        assert (folder / f).exists(), f
    meta = ds.meta
    assert meta["config_hash"] == dsm.config_hash(spec) and meta["seed"] == 3 and meta["robot"] == "p3at"
    assert (meta["horizon_s"], meta["threshold_m"]) == (1.0, 0.12)
    assert meta["patch"] == {"size_px": 60, "side_m": 1.2, "pixel_m": pytest.approx(0.02), "dtype": "float16"}
    assert meta["resolution_m"] == [0.02] and meta["travlib_version"]
    c = meta["counts"]
    assert c["runs"] == 6 and c["samples"] == len(ds) > 100 and c["excluded_runs"] == 0
    assert 0 < c["positive_fraction"] < 1  # the step blocks some runs
    assert sum(c["end_reasons"].values()) == 6
    # samples and patches line up
    assert ds.patches.dtype == np.float16 and ds.patches.shape == (len(ds), 60, 60)
    assert ds.labels.dtype == bool and (ds.labels == ds.samples["traversable"].to_numpy()).all()
    assert list(ds.samples.columns[:5]) == ["run_id", "terrain", "mode", "pose_index", "t_s"]
    hm = ds.terrains()["step"]
    i = np.arange(0, len(ds), 37)
    s = ds.samples.iloc[i]
    p, ok = extract_patches(hm, s["x_m"], s["y_m"], s["yaw_rad"])
    assert ok.all()
    np.testing.assert_array_equal(ds.patches[i], p.astype(np.float16))
    assert np.abs(ds.patches[:, 29:31, 29:31].astype(np.float32)).max() < 0.11  # centred on the robot
    # the labels follow the rule on the stored trajectories
    traj = ds.trajectories()
    runs = ds.runs()
    assert set(traj.columns[:7]) == set(dsm.RUN_COLUMNS) and (traj["seed"] == 3).all()
    for rid, poses in traj.groupby("run_id"):
        row = runs.set_index("run_id").loc[rid]
        assert row["n_labelled"] == max(0, len(poses) - 20)  # the last T = 1 s at 20 Hz
        mine = ds.samples[ds.samples["run_id"] == rid]
        x = poses["x_m"].to_numpy()
        y = poses["y_m"].to_numpy()
        k = mine["pose_index"].to_numpy()
        prog = (x[k + 20] - x[k]) * np.cos(mine["yaw_rad"]) + (y[k + 20] - y[k]) * np.sin(mine["yaw_rad"])
        assert ((prog > 0.12) == mine["label"]).all()
    # physics and spec in the files' schema metadata
    md = pq.read_schema(folder / "trajectories.parquet").metadata
    assert json.loads(md[b"travlib.physics"])["timestep_s"] == spec.run.physics.timestep_s
    assert md[b"travlib.spec_hash"].decode() == meta["config_hash"]
    assert "step" in repr(ds)


def test_same_bytes_with_two_workers_and_with_dask(baseline, spec, tmp_path):
    two = generate_dataset(spec, tmp_path / "two", workers=2, progress=False)
    assert same_bytes(baseline.folder, two.folder)
    assert len(list((two.folder / "runs").glob("runs-*.parquet"))) >= 2

    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dk = generate_dataset(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert same_bytes(baseline.folder, dk.folder)


def test_resume_keeps_written_runs(baseline, spec, tmp_path, monkeypatch):
    folder = tmp_path / "resumed"
    shutil.copytree(baseline.folder, folder)
    for f in (*COMPARED, "meta.json", "recording.rrd"):
        (folder / f).unlink()
    chunks = sorted((folder / "runs").glob("runs-*.parquet"))
    assert len(chunks) >= 3
    chunks[1].unlink()
    (folder / "runs" / ".runs-000009-000009.parquet.abc.tmp").write_bytes(b"half a file")
    with pytest.raises(TravlibError, match="incomplete"):
        load_dataset(folder)
    simulated = []
    real = dsm.simulate_runs

    def spy(spec_, run_ids, terrains):
        simulated.extend(run_ids)
        return real(spec_, run_ids, terrains)

    monkeypatch.setattr(dsm, "simulate_runs", spy)
    ds = generate_dataset(spec, folder, workers=1, progress=False)
    assert same_bytes(baseline.folder, ds.folder)
    assert 0 < len(simulated) < 6  # only the runs of the deleted chunk
    assert not list((folder / "runs").glob(".*.tmp"))
    # complete: a second call simulates nothing
    simulated.clear()
    assert len(generate_dataset(spec, folder, workers=1, progress=False)) == len(ds) and not simulated


def test_target_samples_keeps_the_smallest_prefix_of_runs_whose_balanced_view_reaches_it(spec, tmp_path):
    s = dataclasses.replace(spec, n_runs=None, target_samples=150)
    ds = generate_dataset(s, tmp_path / "t", workers=1, progress=False)
    runs = ds.runs()
    pos = runs["n_positive"].to_numpy()
    neg = runs["n_samples"].to_numpy() - pos
    balanced = 2 * np.minimum(np.cumsum(pos), np.cumsum(neg))
    assert runs["n_samples"].sum() == len(ds)
    assert balanced[-1] >= 150 > (balanced[-2] if len(balanced) > 1 else 0)
    assert len(ds.balanced_indices()) == balanced[-1] == ds.meta["counts"]["balanced_samples"]
    assert ds.meta["counts"]["simulated_runs_total"] >= len(runs)


def test_excluded_runs_are_counted_and_never_labelled(spec, tmp_path, monkeypatch):
    import travlib.sim.run as run_module

    real = run_module.simulate_run
    calls = []

    def flaky(*args, **kwargs):
        res = real(*args, **kwargs)
        calls.append(1)
        if len(calls) % 2 == 0:
            return dataclasses.replace(res, end_reason="blew_up", excluded=True)
        return res

    monkeypatch.setattr(run_module, "simulate_run", flaky)
    ds = generate_dataset(spec, tmp_path / "x", workers=1, progress=False)
    c = ds.meta["counts"]
    assert c["excluded_runs"] == 3 and c["excluded_by_reason"] == {"blew_up": 3}
    runs = ds.runs()
    excluded = runs.loc[runs["excluded"], "run_id"].tolist()
    assert excluded == [1, 3, 5] and (runs.loc[runs["excluded"], "n_samples"] == 0).all()
    assert not ds.samples["run_id"].isin(excluded).any()
    assert ds.trajectories()["run_id"].isin(excluded).any()  # poses kept for inspection


def test_turn_dataset_has_one_sample_per_run(step_file, tmp_path):
    s = DatasetSpec("turns", str(step_file), resolution_m=0.02, n_runs=4, seed=1, mode="turn")
    ds = generate_dataset(s, tmp_path / "turn", workers=1, progress=False, recording=False)
    assert ds.meta["label_kind"] == "turnable" and not (tmp_path / "turn" / "recording.rrd").exists()
    assert len(ds) <= 4 and (ds.samples["t_s"] == 0).all() and (ds.samples["pose_index"] == 0).all()
    assert set(ds.samples["mode"]) <= {"turn_ccw", "turn_cw"}
    assert (ds.samples["turnable"] == (ds.samples["turned_rad"] >= np.pi / 4)).all()
    assert s.run.turn_exit and (ds.runs()["end_reason"] == "turned").sum() == ds.samples["turnable"].sum()


def test_folders_that_do_not_match_are_refused(baseline, spec, tmp_path):
    with pytest.raises(TravlibError, match="not a travlib dataset"):
        load_dataset(tmp_path)
    other = dataclasses.replace(spec, seed=4)
    with pytest.raises(TravlibError, match="spec"):
        load_dataset(baseline.folder, other)
    with pytest.raises(TravlibError, match="spec"):
        generate_dataset(other, baseline.folder, workers=1)
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("mine")
    with pytest.raises(TravlibError, match="not empty"):
        generate_dataset(spec, tmp_path / "junk", workers=1)
    broken = tmp_path / "broken"
    shutil.copytree(baseline.folder, broken)
    (broken / "patches.npy").unlink()
    with pytest.raises(TravlibError, match="missing patches.npy"):
        load_dataset(broken)
    meta = json.loads((broken / "meta.json").read_text())
    meta["format"] = 99
    (broken / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(TravlibError, match="format"):
        load_dataset(broken)
    short = tmp_path / "short"
    shutil.copytree(baseline.folder, short)
    np.save(short / "patches.npy", np.zeros((3, 60, 60), dtype=np.float16))
    with pytest.raises(TravlibError, match="corrupt"):
        load_dataset(short)


def test_cached_dataset_is_keyed_by_spec_and_file_contents(spec, tmp_path, monkeypatch):
    from travlib.cache import cache_root

    mine = tmp_path / "mine.npy"
    shutil.copy(spec.source, mine)
    small = dataclasses.replace(spec, source=str(mine), n_runs=2)
    ds = cached_dataset(small, workers=1, progress=False)
    assert ds.folder == cache_root() / "dataset" / dsm.config_hash(dsm.cache_key(small))
    quarry = dataset_spec("quarry")                      # a registered map: keyed by its heights too
    digest = terrains_digest(spec_terrains(quarry))
    assert dsm.cache_key(quarry) == {"spec": quarry, "terrains_sha256": digest, "format": dsm.FORMAT_VERSION}

    def boom(*a, **k):
        raise AssertionError("should not simulate")

    monkeypatch.setattr(dsm, "simulate_runs", boom)
    again = cached_dataset(small, workers=1, progress=False)
    assert again.folder == ds.folder
    pd.testing.assert_frame_equal(again.samples, ds.samples)
    np.save(mine, np.zeros((150, 150)))  # the file changes: another entry
    assert dsm.config_hash(dsm.cache_key(small)) != ds.folder.name


def test_resume_refuses_changed_terrains(spec, tmp_path, monkeypatch):
    mine = tmp_path / "mine.npy"
    shutil.copy(spec.source, mine)
    s = dataclasses.replace(spec, source=str(mine), n_runs=2)
    folder = tmp_path / "d"
    generate_dataset(s, folder, workers=1, progress=False, recording=False)
    (folder / "meta.json").unlink()  # as if interrupted before the end
    np.save(mine, np.zeros((150, 150)))
    with pytest.raises(TravlibError, match="terrains .* changed"):
        generate_dataset(s, folder, workers=1, progress=False)


def test_summary_row_matches_the_counts(baseline):
    row = baseline.summary()
    c = baseline.meta["counts"]
    assert row["runs"] == c["runs"] and row["samples"] == c["samples"] == len(baseline)
    assert row["label"] == "traversable" and 0 <= row["positive fraction"] <= 1
    assert row["x real time per core"] > 0


def test_summary_fractions_and_counts_equal_a_recomputation_from_the_samples(baseline):
    s = baseline.samples
    c = baseline.meta["counts"]
    runs = baseline.runs()
    assert c["positive_fraction"] == pytest.approx(s["label"].mean())
    assert c["negative_fraction"] == pytest.approx(1 - s["label"].mean())
    assert c["stop_sites"] == s.loc[~s["label"], "stop_site"].nunique()
    assert c["balanced_samples"] == 2 * min(s["label"].sum(), (~s["label"]).sum())
    assert c["runs"] == len(runs) and c["end_reasons"] == runs["end_reason"].value_counts().to_dict()
    assert c["failures_by_reason"] == {k: v for k, v in c["end_reasons"].items() if k in ("flipped", "fell")}
    row = baseline.summary()
    assert row["stop sites"] == c["stop_sites"] and row["balanced samples"] == c["balanced_samples"]


def test_stop_sites_group_the_samples_of_one_stop(baseline):
    s = baseline.samples
    assert (s.loc[s["label"], "stop_site"] == -1).all() and (s.loc[~s["label"], "stop_site"] >= 0).all()
    neg = s[~s["label"]]
    assert neg["stop_site"].nunique() >= 1
    for _, site in neg.groupby("stop_site"):
        assert site["run_id"].nunique() == 1                       # a site belongs to one run
        first = site.iloc[0]
        d = np.hypot(site["x_m"] - first["x_m"], site["y_m"] - first["y_m"])
        assert d.max() <= 0.25 + 1e-9                              # ... and to one place
    # ids are dense and increase with the run
    ids = neg.drop_duplicates("stop_site")
    assert ids["stop_site"].tolist() == list(range(len(ids)))
    assert ids["run_id"].is_monotonic_increasing


def test_balanced_view_is_half_and_half_and_seeded(baseline):
    idx = baseline.balanced_indices()
    labels = baseline.labels[idx]
    assert len(idx) == 2 * min(baseline.labels.sum(), (~baseline.labels).sum()) > 0
    assert labels.sum() == (~labels).sum() and np.all(np.diff(idx) > 0)
    assert np.array_equal(idx, baseline.balanced_indices())
    assert np.array_equal(baseline.balanced_indices(7), baseline.balanced_indices(7))
    assert not np.array_equal(baseline.balanced_indices(7), baseline.balanced_indices(8))
    assert np.array_equal(baseline.indices(), np.arange(len(baseline)))
    assert np.array_equal(baseline.indices(balanced=True, seed=7), baseline.balanced_indices(7))


def test_dataset_checks_report_every_target(baseline):
    from travlib.sim.dataset import DATASET_TARGETS, dataset_checks

    table = dataset_checks({"training": baseline, "evaluation_turn": baseline})
    assert {"training: non-traversable fraction", "training: stop sites",
            "evaluation_turn: turnable fraction", "training: physics failures per run"} <= set(table.index)
    row = table.loc["training: non-traversable fraction"]
    lo, hi = DATASET_TARGETS["non_traversable_fraction"]
    assert row["measured"] == pytest.approx(baseline.meta["counts"]["negative_fraction"], abs=1e-4)
    assert row["holds"] == (lo <= row["measured"] <= hi)
    assert table.loc["training: stop sites", "measured"] == baseline.meta["counts"]["stop_sites"]


def test_stop_site_table_sums_to_the_negative_samples(baseline):
    sites = baseline.stop_site_table()
    neg = baseline.samples[~baseline.samples["label"]]
    assert len(sites) == baseline.meta["counts"]["stop_sites"] and sites["samples"].sum() == len(neg)
    assert np.allclose(sites["seconds"], sites["samples"] / 20.0)
    first = sites.iloc[0]
    members = neg[neg["stop_site"] == first["stop_site"]]
    assert first["x_m"] == pytest.approx(members["x_m"].mean())
    assert first["run_id"] == members["run_id"].iloc[0]
