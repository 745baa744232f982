"""The ``travlib plan`` command: its file, its flags and its errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from travlib.cli import main


@pytest.fixture
def map_file(tmp_path):
    """A 2 m x 1.4 m map every 0.1 m, 16 headings: p = 0.95, a wall at x = 1 m with a gap at y = 1 m."""
    xs, ys = (np.arange(20) + 0.5) * 0.1, (np.arange(14) + 0.5) * 0.1
    prob = np.full((16, 14, 20), 0.95, dtype=np.float32)
    prob[:, :, 9:11] = 0.0
    prob[:, 9:12, 9:11] = 0.95
    prob[:, :, 0] = np.nan
    turn = np.full((14, 20), 0.9, dtype=np.float32)
    path = tmp_path / "map.npz"
    np.savez(path, prob=prob, yaw_rad=2 * np.pi * np.arange(16) / 16, x_m=xs, y_m=ys, turn_prob=turn,
             cards=json.dumps({"model": None, "turn_model": None}))
    return path


def test_plan_writes_the_most_probable_and_the_shortest_path(map_file, tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", str(map_file), "--start", "0.3,0.3,0", "--goal", "1.7,0.3", "--out", str(out),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip())
    data = json.loads(out.read_text())
    assert data["start"] == [0.3, 0.3, 0.0] and data["goal"] == [1.7, 0.3]
    kinds = [p["kind"] for p in data["paths"]]
    assert kinds == ["most_probable", "shortest"] and summary["paths"] == 2
    for p in data["paths"]:
        assert 0 < p["probability"] <= 1 and p["length_m"] > 1.4
        poses = np.array(p["poses"])
        through_gap = (poses[:, 0] > 0.85) & (poses[:, 0] < 1.1) & (poses[:, 1] > 0.8)
        assert poses.shape[1] == 3 and through_gap.any()


def test_plan_pareto_front_sorted_by_length_with_pictures(map_file, tmp_path):
    out, png, reach = tmp_path / "front.json", tmp_path / "paths.png", tmp_path / "reach.png"
    assert main(["plan", str(map_file), "--start", "0.3,0.3,0", "--goal", "1.7,0.3", "--pareto", "--out",
                 str(out), "--png", str(png), "--reach", str(reach)]) == 0
    paths = json.loads(out.read_text())["paths"]
    lengths = [p["length_m"] for p in paths]
    probs = [p["probability"] for p in paths]
    assert lengths == sorted(lengths) and probs == sorted(probs) and len(paths) >= 1
    assert png.read_bytes()[:4] == b"\x89PNG" and reach.read_bytes()[:4] == b"\x89PNG"


def test_plan_unreachable_goal_gives_probability_zero(map_file, tmp_path):
    # from inside the wall's gap region, a goal beyond an unknown column is fine; block instead with p = 0
    data = dict(np.load(map_file))
    data["prob"][:, 9:12, 9:11] = 0.0
    blocked = tmp_path / "blocked.npz"
    np.savez(blocked, **data)
    out = tmp_path / "none.json"
    assert main(["plan", str(blocked), "--start", "0.3,0.3,0", "--goal", "1.7,0.3", "--out", str(out)]) == 0
    paths = json.loads(out.read_text())["paths"]
    assert len(paths) == 2 and all(p["probability"] == 0 and p["poses"] == [] for p in paths)


@pytest.mark.parametrize("args, message", [
    (["--start", "5,0.3,0", "--goal", "1.7,0.3"], "off the map"),
    (["--start", "0.3,0.3,0", "--goal", "1.7,-3"], "off the map"),
    (["--start", "0.05,0.3,0", "--goal", "1.7,0.3"], "unknown"),
    (["--start", "0.3,0.3,0", "--goal", "0.05,0.3"], "unknown"),
    (["--start", "0.3,0.3", "--goal", "1.7,0.3"], "3 comma-separated"),
    (["--start", "0.3,0.3,0", "--goal", "a,b"], "2 comma-separated"),
])
def test_plan_errors_are_one_line_exit_2_and_no_file(map_file, tmp_path, capsys, args, message):
    out = tmp_path / "x.json"
    assert main(["plan", str(map_file), *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("travlib: error:") and message in err and "\n" not in err
    assert not out.exists()


def test_plan_refuses_a_file_that_is_not_a_map(tmp_path, capsys):
    out = tmp_path / "x.json"
    for name, content in (("text.npz", b"hello"), ("other.npz", None)):
        bad = tmp_path / name
        if content is None:
            np.savez(bad, a=np.zeros(3))
        else:
            bad.write_bytes(content)
        assert main(["plan", str(bad), "--start", "0,0,0", "--goal", "1,1", "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("travlib: error:") and "\n" not in err
    assert main(["plan", str(tmp_path / "missing.npz"), "--start", "0,0,0", "--goal", "1,1", "--out",
                 str(out)]) == 2
    assert not out.exists()
