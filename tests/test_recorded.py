"""Recorded runs: the table format, the paper's published CSVs, import-runs, replay, fit-height, fit-robot."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import travlib.cli as cli
from travlib.errors import TravlibError
from travlib.heightmap import Heightmap
from travlib.recorded import (
    REPORT_KEYS,
    RecordedRun,
    fit_height_scale,
    import_runs,
    read_paper_gazebo,
    read_runs,
    read_table,
    replay,
    write_table,
)
from travlib.sim import RunConfig, get_robot, simulate_run
from travlib.sim.dataset import load_dataset
from travlib.sources import read_heightmap

DATA = Path(__file__).resolve().parent / "data" / "gazebo"
HALF_M = 513 * 10 / 512 / 2  # half the width of a published 513 px map


def table(rows=4, run="a", t0=0.0, dt=0.05, **changes) -> pd.DataFrame:
    t = t0 + np.arange(rows) * dt
    df = pd.DataFrame(
        {
            "run": run,
            "t_s": t,
            "x_m": 1.0 + 0.15 * t,
            "y_m": 1.0,
            "z_m": np.nan,
            "roll_rad": 0.0,
            "pitch_rad": 0.0,
            "yaw_rad": 0.0,
        }
    )
    return df.assign(**changes)


@pytest.fixture(scope="module")
def flat_file(tmp_path_factory):
    """A 4 m x 3 m map with a 0.25 m wall across it at x = 2.2 m (0.02 m/px), as .npy."""
    x = (np.arange(200) + 0.5) * 0.02
    z = np.zeros((150, 200))
    z[:, (x > 2.2) & (x < 2.4)] = 0.25
    path = tmp_path_factory.mktemp("maps") / "wall.npy"
    np.save(path, z)
    return path


# ----------------------------------------------------------------- the table
def test_table_round_trip_csv_and_parquet(tmp_path):
    runs = [
        RecordedRun("r1", table(5).drop(columns="run")),
        RecordedRun("r2", table(3).drop(columns="run"), mode="turn_cw", turn_rate_radps=1.2),
    ]
    for suffix in (".csv", ".parquet"):
        path = write_table(runs, tmp_path / f"runs{suffix}")
        back, skipped = read_table(path)
        assert [r.run for r in back] == ["r1", "r2"] and not skipped
        assert back[1].mode == "turn_cw" and back[1].turn_rate_radps == pytest.approx(1.2)
        np.testing.assert_allclose(back[0].poses["x_m"], runs[0].poses["x_m"], rtol=1e-6)
        assert np.isnan(back[0].poses["z_m"]).all()


@pytest.mark.parametrize(
    "change, message",
    [
        ({"drop": "yaw_rad"}, "missing column yaw_rad"),
        ({"t_s": [0.0, 0.1, 0.05, 0.2]}, "time goes backwards at row 2"),
        ({"t_s": [0.0, 0.1, 0.1, 0.2]}, "time repeats at row 2"),
        ({"x_m": [1.0, np.nan, 1.0, 1.0]}, "x_m is empty or not a number at row 1"),
        ({"mode": "sideways"}, "unknown mode 'sideways'"),
    ],
)
def test_bad_tables_are_one_clear_error(tmp_path, change, message):
    df = table(4)
    if "drop" in change:
        df = df.drop(columns=change["drop"])
    else:
        df = df.assign(**change)
    path = tmp_path / "bad.csv"
    df.to_csv(path, index=False)
    with pytest.raises(TravlibError, match=message):
        read_table(path)


def test_header_only_table_is_skipped_with_a_reason(tmp_path):
    path = tmp_path / "empty.csv"
    table(0).to_csv(path, index=False)
    runs, skipped = read_table(path)
    assert runs == [] and skipped[0].reason == "no rows (header only)"


# ----------------------------------------------------- the published format
def test_published_straight_csv_read_as_published():
    """Frame (centre origin, y up), time base (a row is 10 ms) and heights (not logged): hand-checked rows."""
    runs, skipped = read_paper_gazebo(DATA / "bumps1_training_0.csv", (2 * HALF_M, 2 * HALF_M))
    assert not skipped and len(runs) == 1
    r = runs[0]
    raw = pd.read_csv(DATA / "bumps1_training_0.csv")
    assert r.run == "bumps1_training_0.csv" and r.mode == "straight" and len(r) == len(raw)
    # row 0 as published: S_RCP_X 1.13788308652, S_RCP_Y 2.34509093184, yaw -1.71124311478
    assert r.poses["x_m"].iloc[0] == pytest.approx(1.13788308652 + 5.009765625)
    assert r.poses["y_m"].iloc[0] == pytest.approx(2.34509093184 + 5.009765625)
    assert r.poses["yaw_rad"].iloc[0] == pytest.approx(-1.71124311478)
    assert r.poses["t_s"].iloc[100] == pytest.approx(1.0)  # rows, not TIMESTAMP
    assert raw["TIMESTAMP"].iloc[100] != pytest.approx(1.0)  # (wall-clock time differs)
    assert not r.has_height  # S_RCP_Z is 0: not logged
    # the logged forward speed agrees with the row time base: 0.15 m/s over a free stretch
    x, y = r.poses["x_m"].to_numpy(), r.poses["y_m"].to_numpy()
    speed = np.hypot(np.diff(x), np.diff(y)) / 0.01
    assert np.median(speed[300:]) == pytest.approx(0.15, abs=0.02)


@pytest.mark.parametrize("name", ["bars1_training_0.csv", "steps1_training_1.csv"])
def test_published_header_only_files_are_skipped(name):
    runs, skipped = read_paper_gazebo(DATA / name, (10.0, 10.0))
    assert runs == [] and "header only" in skipped[0].reason


def test_published_turn_csv():
    runs, _ = read_paper_gazebo(DATA / "rotate_steps1_training_0.csv", (2 * HALF_M, 2 * HALF_M))
    r = runs[0]
    assert r.mode == "turn_cw" and r.turn_rate_radps == pytest.approx(1.7) and r.has_height
    assert r.poses["z_m"].iloc[0] == pytest.approx(0.08065648855541016)


def test_poses_off_the_map_are_refused():
    hm = Heightmap(np.zeros((100, 100)), 0.02, name="small")  # 2 m: the runs are on a 10 m map
    with pytest.raises(TravlibError, match="off the 2.000 x 2.000 m heightmap"):
        read_runs([DATA / "bumps1_training_0.csv"], "paper-gazebo", hm)
    with pytest.raises(TravlibError, match="unknown recorded-runs format 'gazebo'"):
        read_runs([DATA / "bumps1_training_0.csv"], "gazebo", hm)


# --------------------------------------------------------------- import-runs
def test_import_runs_writes_a_dataset_like_simulate(tmp_path):
    rep = import_runs(
        [DATA / "bumps1_training_0.csv", DATA / "bars1_training_0.csv"],
        "gazebo_bumps1",
        tmp_path / "d",
        fmt="paper-gazebo",
    )
    d = rep.to_dict()
    assert d["runs"] == 1 and d["skipped_by_reason"] == {"no rows (published header only)": 1}
    ds = load_dataset(tmp_path / "d")
    assert len(ds) == d["samples"] > 50 and ds.patches.shape == (len(ds), 60, 60)
    assert (tmp_path / "d" / "recording.rrd").exists() and ds.meta["recorded"]["start_s"] == 2.0
    assert ds.runs()["source_run"].tolist() == ["bumps1_training_0.csv"]
    # the samples start at 2 s (the landing is dropped) and are 20 Hz
    assert ds.samples["t_s"].iloc[0] == 0.0 and np.allclose(np.diff(ds.samples["t_s"])[:5], 0.05)
    # the same import again returns the dataset; another into the same folder is refused
    again = import_runs([DATA / "bumps1_training_0.csv"], "gazebo_bumps1", tmp_path / "d", fmt="paper-gazebo")
    assert again.dataset.meta["config_hash"] == ds.meta["config_hash"]
    with pytest.raises(TravlibError, match="holds another dataset"):
        import_runs(
            [DATA / "bumps1_training_0.csv"], "gazebo_bumps1", tmp_path / "d", fmt="paper-gazebo", start_s=3.0
        )


@pytest.mark.parametrize(
    "argv_tail, message",
    [
        (["--format", "paper-gazebo", "--heightmap", "nosuchmap"], "no such file or registered map"),
        (["--format", "travlib", "--heightmap", "gazebo_bumps1"], "missing column"),
        (
            ["--format", "paper-gazebo", "--heightmap", "gazebo_bumps1", "--fit-height"],
            "log the robot's height",
        ),
    ],
)
def test_import_runs_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, argv_tail, message):
    out = tmp_path / "never"
    rc = cli.main(["import-runs", str(DATA / "bumps1_training_0.csv"), "--out", str(out), *argv_tail])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("travlib: error:") and message in err and "\n" not in err
    assert not out.exists() and not list(tmp_path.glob(".never*"))


def test_import_runs_cli_unknown_format_and_empty_runs(tmp_path, capsys):
    rc = cli.main(
        [
            "import-runs",
            str(DATA / "bumps1_training_0.csv"),
            "--heightmap",
            "gazebo_bumps1",
            "--format",
            "ros",
            "--out",
            str(tmp_path / "x"),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert (
        rc == 2 and err == "travlib: error: unknown recorded-runs format 'ros'; known: travlib, paper-gazebo"
    )
    rc = cli.main(
        [
            "import-runs",
            str(DATA / "bars1_training_0.csv"),
            str(DATA / "steps1_training_1.csv"),
            "--heightmap",
            "gazebo_bars1",
            "--format",
            "paper-gazebo",
            "--out",
            str(tmp_path / "y"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "no run left to import (2 skipped: no rows (published header only))" in err


# ---------------------------------------------------- own runs: replay, height
@pytest.fixture(scope="module")
def own_runs(flat_file, tmp_path_factory):
    """Three runs of travlib's robot towards the wall, written as a recorded-runs table."""
    hm = read_heightmap(flat_file, resolution_m=0.02)
    cfg = RunConfig(max_duration_s=12.0)
    runs = []
    for i, (y, yaw) in enumerate([(1.5, 0.0), (1.2, 0.2), (1.8, -0.3)]):
        r = simulate_run(hm, (1.2, y, yaw), cfg)
        runs.append(
            RecordedRun(f"own{i}", r.poses[["t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"]])
        )
    path = write_table(runs, tmp_path_factory.mktemp("own") / "own.parquet")
    return path, runs


def test_replay_of_our_own_robot_agrees_with_itself(flat_file, own_runs, tmp_path):
    path, _ = own_runs
    import_runs([path], str(flat_file), tmp_path / "rec", resolution_m=0.02)
    rep = replay(tmp_path / "rec", tmp_path / "sim", start_s=0.0, workers=1, progress=False)
    d = rep.to_dict()
    assert set(REPORT_KEYS) <= set(d)
    assert d["rated"] == 3 and d["run_agreement"] == 1.0 and d["label_agreement"] >= 0.97
    nt = d["non_traversable_fraction"]
    assert nt["recorded"] > 0.2 and abs(nt["recorded"] - nt["simulated"]) < 0.03  # all stop at the wall
    assert d["mean_final_distance_m"] < 0.05
    on_disk = json.loads((tmp_path / "sim" / "replay.json").read_text())
    assert on_disk["run_agreement"] == 1.0 and (tmp_path / "sim" / "recording.rrd").exists()
    assert load_dataset(tmp_path / "sim").meta["replay"]["start_s"] == 0.0


def test_replay_cli_json_and_start_before_import(flat_file, own_runs, tmp_path, capsys):
    path, _ = own_runs
    import_runs([path], str(flat_file), tmp_path / "rec", resolution_m=0.02, start_s=1.0, recording=False)
    rc = cli.main(
        ["replay", str(tmp_path / "rec"), "--out", str(tmp_path / "sim"), "--start-s", "0.5", "--json"]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "imported from 1 s on; --start-s must be at least that" in err
    rc = cli.main(
        [
            "replay",
            str(tmp_path / "rec"),
            "--out",
            str(tmp_path / "sim"),
            "--start-s",
            "1",
            "--workers",
            "1",
            "--json",
            "--no-recording",
        ]
    )
    out = capsys.readouterr().out.strip().splitlines()
    assert rc == 0 and len(out) == 1 and set(REPORT_KEYS) <= set(json.loads(out[0]))


def test_fit_height_recovers_a_known_scale(tmp_path):
    """Runs of travlib's robot on bumps scaled by 1.5, fitted on the map as read (scale 1)."""
    x = (np.arange(200) + 0.5) * 0.02
    X, Y = np.meshgrid(x, x[:150])
    z = 0.05 * (np.sin(X * 3.1) + np.cos(Y * 2.3)) + 0.03 * np.sin(X * 7 + Y * 5)
    hm = Heightmap(z, 0.02, name="bumps")
    hm15 = hm.with_heights(hm.heights_m * 1.5)
    runs = []
    for i, (x0, y0, yaw) in enumerate([(1.0, 1.0, 0.3), (1.2, 2.0, -0.4), (3.0, 1.5, 3.0)]):
        p = simulate_run(hm15, (x0, y0, yaw), RunConfig(max_duration_s=8.0)).poses
        runs.append(RecordedRun(str(i), p[["t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"]]))
    fit = fit_height_scale(runs, hm, get_robot("p3at"))
    assert fit.scale == pytest.approx(1.5, abs=0.1) and fit.rms_m < fit.rms_at_1_m / 2


def test_fit_robot_writes_a_loadable_robot_file(flat_file, own_runs, tmp_path, capsys):
    """Two recorded terrains (the same runs on two copies of the map), one round over one parameter."""
    from travlib.sim.robots import load_robot_file

    path, _ = own_runs
    z = np.load(flat_file)
    dirs = []
    for k in range(2):
        f = tmp_path / f"map{k}.npy"
        np.save(f, z)
        import_runs([path], str(f), tmp_path / f"rec{k}", resolution_m=0.02, recording=False)
        dirs.append(str(tmp_path / f"rec{k}"))
    rc = cli.main(
        [
            "fit-robot",
            *dirs,
            "--out",
            str(tmp_path / "fit.toml"),
            "--params",
            "torque",
            "--rounds",
            "1",
            "--start-s",
            "0",
            "--workers",
            "1",
            "--json",
        ]
    )
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["evaluations"] >= 6
    assert set(out["before"]) == {"train", "holdout"} and out["after"]["holdout"]["run_agreement"] is not None
    spec, physics = load_robot_file(tmp_path / "fit.toml")
    assert spec.name == "p3at-fitted" and (tmp_path / "fit.toml.json").exists()
    rc = cli.main(["fit-robot", *dirs, "--out", str(tmp_path / "f.toml"), "--params", "wings"])
    assert rc == 2 and "unknown fit parameter wings" in capsys.readouterr().err


def test_replay_of_turn_runs_compares_turn_labels(flat_file, tmp_path):
    """Turn-in-place runs of travlib's robot, recorded and replayed: the turn labels agree."""
    hm = read_heightmap(flat_file, resolution_m=0.02)
    runs = []
    for i, (x, mode) in enumerate([(1.2, "turn_ccw"), (1.5, "turn_cw"), (1.8, "turn_ccw")]):
        p = simulate_run(hm, (x, 1.5, 0.3), RunConfig(), mode=mode).poses
        runs.append(RecordedRun(f"t{i}", p[["t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"]],
                                mode=mode))
    path = write_table(runs, tmp_path / "turns.csv")
    rep = import_runs([path], str(flat_file), tmp_path / "rec", resolution_m=0.02, recording=False)
    assert rep.dataset.meta["label_kind"] == "turnable" and rep.dataset.labels.all()
    d = replay(tmp_path / "rec", tmp_path / "sim", start_s=0.0, workers=1, progress=False,
               recording=False).to_dict()
    assert d["mode"] == "turn" and d["rated"] == 3 and d["run_agreement"] == 1.0
    assert d["non_traversable_fraction"] == {"recorded": 0.0, "simulated": 0.0}


def test_replay_refuses_what_is_not_recorded_runs(flat_file, tmp_path, capsys):
    rc = cli.main(["simulate", "--set", str(flat_file), "--resolution", "0.02", "--runs", "1",
                   "--max-duration", "2", "--workers", "1", "--out", str(tmp_path / "sim"), "--json"])
    assert rc == 0
    capsys.readouterr()
    for target, message in ((tmp_path / "sim", "is not a dataset of recorded runs"),
                            (tmp_path / "nothing", "is not a travlib dataset")):
        rc = cli.main(["replay", str(target), "--out", str(tmp_path / "r"), "--json"])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and message in err and "\n" not in err


# ----------------------------------------------------------------- walls
def _wall_run(behaviour: str) -> pd.DataFrame:
    """A run driving at 15 degrees towards the wall of the test below; from the contact on (y >= 2.2 m,
    the wall's face at 2.6 m) it turns to face the wall, swings away, keeps on along it or stops."""
    t = np.arange(0, 10.0, 0.05)
    x, y, yaw = [1.0], [2.23], [np.radians(15.0)]
    for _ in t[1:]:
        h, v = yaw[-1], 0.15
        if y[-1] >= 2.2:
            if behaviour == "turned in":
                h, v = min(h + np.radians(1.0), np.radians(85.0)), 0.0
            elif behaviour == "swung away":
                h = max(h - np.radians(1.0), np.radians(-20.0))
            elif behaviour == "stopped":
                v = 0.0
        x.append(x[-1] + v * 0.05 * np.cos(h))
        y.append(min(y[-1] + v * 0.05 * np.sin(h), 2.35))
        yaw.append(h)
    return pd.DataFrame({"run": behaviour, "t_s": t, "x_m": x, "y_m": y, "z_m": np.nan, "roll_rad": 0.0,
                         "pitch_rad": 0.0, "yaw_rad": yaw})


def test_wall_contacts_tell_what_the_robot_did(tmp_path):
    from travlib.recorded import WALL_OUTCOMES, wall_contact_table, wall_contacts

    z = np.zeros((200, 300))
    yc = (np.arange(200) + 0.5) * 0.02
    z[(yc > 2.6) & (yc < 3.0), :] = 0.4
    np.save(tmp_path / "wall.npy", z)
    runs = pd.concat([_wall_run(b) for b in WALL_OUTCOMES])
    runs.to_csv(tmp_path / "runs.csv", index=False)
    rep = import_runs([tmp_path / "runs.csv"], str(tmp_path / "wall.npy"), tmp_path / "d", resolution_m=0.02,
                      start_s=0.0, recording=False)
    c = wall_contacts(rep.dataset)
    names = rep.dataset.runs().set_index("run_id")["source_run"]
    got = dict(zip(names.loc[c["run_id"]], c["outcome"], strict=True))
    assert got == {b: b for b in WALL_OUTCOMES}
    assert c["incidence_deg"].between(70, 80).all()
    table = wall_contact_table({"these": c})
    assert table.loc["these", "contacts"] == 4 and table.loc["these", "turned in"] == 0.25


def _candidate(below: int, agree: float) -> dict:
    gazebo = {"run_agreement": agree, "run_agreement_per_terrain": {"steps1": agree - 0.1}}
    return {"steering": {a: {"below_quarter": below} for a in ("0.33", "0", "-1")},
            "gazebo_straight": gazebo, "gazebo_turn": {"run_agreement": agree + 0.01},
            "hole_largest_roll_deg": 10.5,
            "probes_arrived": {"husky step": 6, "p3at passage": 2, "husky passage": 0, "p3at step": 0}}


def test_steering_candidates_table_puts_production_first():
    from travlib.recorded import steering_candidates_table

    table = steering_candidates_table({"candidates": {"lateral 0.3": _candidate(4, 0.83),
                                                      "production": _candidate(8, 0.84)}})
    assert list(table.index) == ["production", "lateral 0.3"]
    assert table.loc["production", "below 1/4, a = -1"] == 8 and table["below 1/4, a = -1"].dtype.kind == "i"
    assert table.loc["lateral 0.3", "Gazebo turns agree"] == pytest.approx(0.84)
    assert table.loc["production", "Husky over 10 cm step (of 6)"] == 6


def test_turn_physics_table_by_training_and_scoring_physics():
    from travlib.recorded import turn_physics_table

    row = {"evaluation_turn": {"auc": 0.857, "auc_ci": [0.808, 0.899]}}
    table = turn_physics_table({"scores": {"model production, data candidate": row,
                                           "model candidate, data candidate": row}})
    assert table.index.names == ["turn CNN trained on", "scored on"]
    assert table.loc[("production", "candidate"), "evaluation_turn"] == "0.857 [0.808, 0.899]"
