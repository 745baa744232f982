"""A robot that cannot be simulated is refused before any run: check_robot on flat ground."""

from __future__ import annotations

import dataclasses
import re

import pytest

from travlib import cli
from travlib.errors import TravlibError
from travlib.sim.robot_check import MIN_SPEED_FRACTION, check_robot
from travlib.sim.robots import get_robot
from travlib.sim.urdf import robot_urdf


def _own_urdf(tmp_path, text: str, name: str):
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    spec = dataclasses.replace(get_robot("p3at"), name=name, urdf_file=str(path))
    return spec


def test_the_p3at_passes_on_flat_ground():
    out = check_robot(get_robot("p3at"))
    assert abs(out["settled_height_m"] - out["base_height_m"]) < 0.01
    assert out["speed_mps"] > max(MIN_SPEED_FRACTION, 0.8) * out["nominal_speed_mps"]


def test_a_robot_without_collision_shapes_falls_through(tmp_path):
    text = re.sub(r"<collision>.*?</collision>", "", robot_urdf(get_robot("p3at")), flags=re.S)
    with pytest.raises(TravlibError, match="falls through flat ground"):
        check_robot(_own_urdf(tmp_path, text, "ghost"))


def test_wheels_turning_backwards_and_a_urdf_that_disagrees_with_the_spec(tmp_path):
    text = robot_urdf(get_robot("p3at"))
    with pytest.raises(TravlibError, match="goes backwards"):
        check_robot(_own_urdf(tmp_path, text.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 -1 0"/>'), "rev"))
    tall = dataclasses.replace(_own_urdf(tmp_path, text, "tall"), base_height_m=0.30)
    with pytest.raises(TravlibError, match="the URDF and the spec disagree"):
        check_robot(tall)
    weak = dataclasses.replace(get_robot("p3at"), name="weak", max_wheel_torque_nm=0.002)
    with pytest.raises(TravlibError, match="max_wheel_torque_nm"):
        check_robot(weak)


def test_simulate_refuses_a_robot_file_that_cannot_drive_in_one_line(tmp_path, capsys):
    import numpy as np

    text = robot_urdf(get_robot("p3at")).replace('<axis xyz="0 1 0"/>', '<axis xyz="0 -1 0"/>')
    (tmp_path / "rev.urdf").write_text(text)
    (tmp_path / "rev.toml").write_text('base = "p3at"\nname = "rev"\nurdf = "rev.urdf"\n')
    np.save(tmp_path / "flat.npy", np.zeros((100, 100)))
    rc = cli.main(["simulate", "--set", str(tmp_path / "flat.npy"), "--resolution", "0.02", "--runs", "1",
                   "--robot", str(tmp_path / "rev.toml"), "--workers", "1", "--out", str(tmp_path / "d"),
                   "--json"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("travlib: error: robot file")
    assert "goes backwards" in err[0] and not (tmp_path / "d").exists()
