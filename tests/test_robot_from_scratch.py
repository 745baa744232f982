"""The README's robot from scratch goes through simulate, train, map and plan (issue 19), smoke profile."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from travlib import cli

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_robot_file() -> str:
    """The TOML block of the README that starts ``# my_robot.toml``."""
    blocks = re.findall(r"```toml\n(.*?)```", README.read_text(), flags=re.S)
    mine = [b for b in blocks if b.startswith("# my_robot.toml")]
    assert mine, "the README lost its robot from scratch"
    return mine[0]


def _run(args, capsys) -> dict:
    assert cli.main(args + ["--json"]) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_a_robot_from_scratch_goes_through_the_whole_chain(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("TRAVLIB_PROFILE", "smoke")
    monkeypatch.setenv("TRAVLIB_CACHE", str(tmp_path / "cache"))
    robot = tmp_path / "my_robot.toml"
    robot.write_text(readme_robot_file())
    assert not re.search(r"^base\s*=", readme_robot_file(), flags=re.M)   # every figure from the file
    sim = _run(["simulate", "--set", "training", "--robot", str(robot), "--runs", "12", "--max-duration", "6",
                "--workers", "1", "--out", str(tmp_path / "d")], capsys)
    assert sim["runs"] == 12 and 0 < sim["traversable_fraction"] < 1
    trained = _run(["train", "--kind", "cnn", "--data", str(tmp_path / "d"), "--out", str(tmp_path / "m.npz"),
                    "--epochs", "1", "--robot", str(robot)], capsys)
    assert trained["robot"] == "my-robot"
    np.save(tmp_path / "flat.npy", np.zeros((300, 300), np.float32))
    mapped = _run(["map", str(tmp_path / "flat.npy"), "--resolution", "0.02", "--model",
                   str(tmp_path / "m.npz"), "--no-turn", "--orientations", "8", "--stride-m", "0.2",
                   "--out", str(tmp_path / "map.npz")], capsys)
    assert mapped["feasible_fraction"] == 1.0 and mapped["known_fraction"] > 0.3
    planned = _run(["plan", str(tmp_path / "map.npz"), "--start", "1.5,3,0", "--goal", "4.5,3",
                    "--out", str(tmp_path / "p.json"), "--robot", str(robot)], capsys)
    assert planned["paths"] == 2 and all(p > 0 for p in planned["probabilities"])
    from travlib.classify import load_model

    model = load_model(tmp_path / "m.npz")
    assert model.robot_spec.mass_kg == 15.0 and model.robot_spec.name == "my-robot"   # no registry needed


def test_train_map_and_plan_refuse_another_robots_data_models_and_maps(tmp_path, capsys, monkeypatch):
    """``--robot`` on train, map and plan: the shipped P3-AT models and their maps are refused for the
    README's robot, in one line with exit 2, and accepted for the P3-AT."""
    monkeypatch.setenv("TRAVLIB_PROFILE", "smoke")
    monkeypatch.setenv("TRAVLIB_CACHE", str(tmp_path / "cache"))
    robot = tmp_path / "my_robot.toml"
    robot.write_text(readme_robot_file())
    np.save(tmp_path / "flat.npy", np.zeros((150, 150), np.float32))
    base = ["map", str(tmp_path / "flat.npy"), "--resolution", "0.02", "--no-turn", "--orientations", "8",
            "--stride-m", "0.2", "--out", str(tmp_path / "map.npz")]
    assert cli.main(base + ["--robot", str(robot)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == ("travlib: error: the cnn model (--model) is for robot 'p3at', not for --robot "
                       "'my-robot' (they differ in mass_kg, length_m, width_m, height_m ...)")
    _run(base + ["--robot", "p3at"], capsys)
    plan = ["plan", str(tmp_path / "map.npz"), "--start", "1,1.5,0", "--goal", "2,1.5",
            "--out", str(tmp_path / "p.json")]
    assert cli.main(plan + ["--robot", str(robot)]) == 2
    assert "is for robot 'p3at', not for --robot 'my-robot'" in capsys.readouterr().err
    _run(plan + ["--robot", "p3at"], capsys)
    _run(["simulate", "--set", str(tmp_path / "flat.npy"), "--resolution", "0.02", "--runs", "2",
          "--max-duration", "3", "--workers", "1", "--out", str(tmp_path / "d")], capsys)
    assert cli.main(["train", "--kind", "baseline", "--data", str(tmp_path / "d"),
                     "--out", str(tmp_path / "b.npz"), "--robot", str(robot)]) == 2
    assert "dataset " in capsys.readouterr().err
