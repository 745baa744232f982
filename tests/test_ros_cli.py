"""The ROS bridges on the command line: a user's grid map bag through ``travlib map``, ``plan``,
``simulate`` and ``export``; bad input is one line and exit status 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from ros_bags import TOPIC, user_bag

from travlib.cli import main

CENTRE = (7.5, -1.0)     # the grid map's centre in the odom frame [m]


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """A 3.6 x 3 m grid map of a gentle rough ramp, an unobserved patch, buffer start (37, 11)."""
    rng = np.random.default_rng(11)
    ny, nx = 150, 180
    x = (np.arange(nx) + 0.5) * 0.02
    z = np.tile(0.05 * x, (ny, 1)) + rng.normal(scale=0.002, size=(ny, nx))
    z[100:130, 140:170] = np.nan
    return user_bag(tmp_path_factory.mktemp("bag") / "elevation_mapping", z.astype(np.float32), 0.02, CENTRE,
                    start=(37, 11))


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_map_plan_and_export_a_users_bag(bag, tmp_path, capsys):
    m = tmp_path / "m.npz"
    code, out, err = _run(capsys, "map", bag, "--topic", TOPIC, "--orientations", "8", "--out", m, "--json")
    assert code == 0, err
    info = json.loads(out)
    assert 0 < info["known_fraction"] < 1
    code, out, err = _run(capsys, "info", bag, "--json")
    assert code == 0 and json.loads(out)["shape_px"] == [150, 180]
    assert json.loads(out)["frame_id"] == "odom" and json.loads(out)["topic"] == TOPIC
    code, out, err = _run(capsys, "plan", m, "--start", "0.8,1.0,0", "--goal", "2.6,1.0", "--out",
                          tmp_path / "p.json", "--json")
    assert code == 0, err
    assert json.loads(out)["complete"] is True
    local = json.loads((tmp_path / "p.json").read_text())
    ox, oy = CENTRE[0] - 180 * 0.02 / 2, CENTRE[1] - 150 * 0.02 / 2
    code, out, err = _run(capsys, "plan", m, "--start", f"{0.8 + ox},{1.0 + oy},0",
                          "--goal", f"{2.6 + ox},{1.0 + oy}", "--ros-frame", "--out", tmp_path / "q.json")
    assert code == 0, err
    odom = json.loads((tmp_path / "q.json").read_text())
    assert odom["frame"]["frame_id"] == "odom" and local["frame"]["frame_id"] is None
    for a, b in zip(local["paths"], odom["paths"], strict=True):   # the same plan, shifted by the origin
        assert a["probability"] == b["probability"]
        assert np.allclose(np.asarray(b["poses"]) - np.asarray(a["poses"]), [ox, oy, 0], atol=1e-5)
    code, out, err = _run(capsys, "export", m, "--to", "nav2", "--out", tmp_path / "nav2", "--json")
    assert code == 0, err
    info = json.loads(out)
    assert info["frame_id"] == "odom"                          # the bag's frame
    origin = [CENTRE[0] - 180 * 0.02 / 2, CENTRE[1] - 150 * 0.02 / 2]
    meta = yaml.safe_load((tmp_path / "nav2" / "traversability_min.yaml").read_text())
    assert meta["origin"][:2] == pytest.approx(origin)           # the map sits where the bag's grid was
    code, out, err = _run(capsys, "export", m, "--to", "bag", "--out", tmp_path / "t.mcap", "--frame", "map")
    assert code == 0 and (tmp_path / "t.mcap").is_file() and str(tmp_path / "t.mcap") in out


def test_simulate_reads_a_bag(bag, tmp_path, capsys):
    code, out, err = _run(capsys, "simulate", "--set", bag, "--topic", TOPIC, "--runs", "2",
                          "--out", tmp_path / "sim", "--json")
    assert code == 0, err
    assert json.loads(out)["runs"] == 2


@pytest.mark.parametrize("args, match", [
    (["--topic", "/nope"], "no topic '/nope'"),
    (["--topic", "/camera/image"], "not grid_map_msgs/msg/GridMap"),
    (["--topic", TOPIC, "--layer", "traversability"], "no layer 'traversability'"),
])
def test_bad_bag_requests_exit_2_in_one_line(bag, tmp_path, capsys, args, match):
    code, out, err = _run(capsys, "map", bag, *args, "--out", tmp_path / "m.npz")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("travlib: error: ") and match in err
    assert not (tmp_path / "m.npz").exists()


def test_corrupt_bag_and_bad_exports_exit_2(tmp_path, capsys):
    bad = tmp_path / "broken.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x07" * 64)
    for argv in (["map", bad, "--out", tmp_path / "m.npz"], ["info", bad],
                 ["export", bad, "--to", "nav2", "--out", tmp_path / "d"],
                 ["info", "quarry", "--topic", TOPIC]):
        code, out, err = _run(capsys, *argv)
        assert code == 2 and err.count("\n") == 1 and err.startswith("travlib: error: "), (argv, err)


def test_negative_coordinates_need_no_equals_sign(bag, tmp_path, capsys):
    m = tmp_path / "m.npz"
    assert _run(capsys, "map", bag, "--orientations", "8", "--out", m, "--json")[0] == 0
    code, out, err = _run(capsys, "export", m, "--to", "nav2", "--origin", "-15.2,-0.5",
                          "--out", tmp_path / "n")
    assert code == 0, err
    meta = yaml.safe_load((tmp_path / "n" / "traversability_min.yaml").read_text())
    assert meta["origin"][:2] == pytest.approx([-15.2, -0.5])

