"""The robot registry, robot files and the generated URDFs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import travlib.cli as cli
from travlib.errors import TravlibError
from travlib.heightmap import Heightmap
from travlib.sim import (
    ROBOTS,
    WHEEL_SHAPES,
    PhysicsConfig,
    RobotSpec,
    RunConfig,
    Simulator,
    Terrain,
    get_robot,
    load_robot_file,
    robot_urdf,
    save_robot_file,
    simulate_run,
    urdf_path,
)


def test_registry_lookup_and_unknown_names():
    spec = get_robot("p3at")
    assert isinstance(spec, RobotSpec) and ROBOTS["p3at"] is spec
    assert get_robot(spec) is spec
    with pytest.raises(TravlibError, match="known robots: husky, p3at"):
        get_robot("p4at")
    with pytest.raises(TravlibError, match="unknown robot"):
        RunConfig(robot="nope")
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.mass_kg = 1.0


def test_p3at_follows_the_papers_gazebo_model():
    """Size from the paper and datasheet; tyres as the authors simulated them (8.5 cm x 5 cm)."""
    s = get_robot("p3at")
    assert s.mass_kg == 12.0                                              # datasheet
    assert (s.wheel_radius_m, s.wheel_width_m) == (0.085, 0.05)          # authors' Gazebo collision tyres
    assert s.length_m == pytest.approx(0.50) and s.width_m == pytest.approx(s.track_width_m + s.wheel_width_m)
    assert s.track_width_m == pytest.approx(0.394) and s.wheelbase_m == pytest.approx(0.268)
    assert s.base_height_m - s.wheel_radius_m == pytest.approx(0.0525)    # axles 5.25 cm below the centre
    assert "pioneer3at.urdf.xacro" in s.sources


@pytest.mark.parametrize("wheel_shape", WHEEL_SHAPES)
def test_generated_urdf_loads_with_the_spec_geometry(wheel_shape):
    """The generated URDF has the spec's mass, size, wheels and rest height."""
    spec = get_robot("p3at")
    assert "<robot" in robot_urdf(spec, wheel_shape)
    with urdf_path(spec, wheel_shape) as path:
        assert path.endswith(".urdf")
    hm = Heightmap(np.zeros((80, 80)), 0.02)
    with Simulator() as sim:
        physics = PhysicsConfig(wheel_shape=wheel_shape, crop=False, ground_roughness_m=0.0)
        sim.reset(physics)
        Terrain(sim, hm, physics)
        robot = sim.add_robot(spec, (0.8, 0.8, spec.base_height_m + 0.01), 0.0, wheel_shape)
        c = sim.client
        n = c.getNumJoints(robot.body)
        mass = sum(c.getDynamicsInfo(robot.body, j)[0] for j in range(-1, n))
        assert mass == pytest.approx(spec.mass_kg)
        assert len(robot.left_joints) == len(robot.right_joints) == 2
        sim.drive(robot, 0.0, 0.0)
        sim.step(round(2.0 / physics.timestep_s))                      # 2 s to settle
        pos = c.getBasePositionAndOrientation(robot.body)[0]
        assert pos[2] == pytest.approx(spec.base_height_m, abs=0.005)   # resting height on flat ground
        if wheel_shape == "cylinder":
            lo = np.min([c.getAABB(robot.body, j)[0] for j in range(-1, n)], axis=0)
            hi = np.max([c.getAABB(robot.body, j)[1] for j in range(-1, n)], axis=0)
            size = hi - lo
            # AABBs carry Bullet's collision margin (~1-2 cm in all)
            assert size[0] == pytest.approx(spec.length_m, abs=0.02)
            assert size[1] == pytest.approx(spec.width_m, abs=0.02)
            assert hi[2] == pytest.approx(spec.height_m, abs=0.02)
        with pytest.raises(TravlibError, match="limit"):
            sim.drive(robot, 10.0, 10.0)
        at_limit = spec.max_wheel_speed_radps * spec.wheel_radius_m * (1 + 1e-15)   # rounds above it
        sim.drive(robot, at_limit, -at_limit)                             # the limit itself is allowed


def test_a_second_robot_by_config_alone(monkeypatch):
    """A registry entry (here: the P3-AT with weaker motors) is all a new robot needs."""
    weak = dataclasses.replace(get_robot("p3at"), name="p3at_weak", max_wheel_torque_nm=0.3)
    monkeypatch.setitem(ROBOTS, weak.name, weak)
    z = np.zeros((100, 200))
    x = (np.arange(200) + 0.5) * 0.02
    z[:, x > 2.3] = 0.03                                         # a 3 cm step
    hm = Heightmap(z, 0.02)
    base = RunConfig(max_duration_s=16.0)
    strong = simulate_run(hm, (1.2, 1.0, 0.0), base)
    weak_run = simulate_run(hm, (1.2, 1.0, 0.0), dataclasses.replace(base, robot="p3at_weak"))
    assert weak_run.robot == "p3at_weak"
    assert strong.poses["x_m"].iloc[-1] > 2.9                   # over the step
    assert weak_run.end_reason == "timeout" and weak_run.poses["x_m"].iloc[-1] < 2.3


# ---------------------------------------------------------------- robot files
def test_robot_file_round_trip_toml_and_yaml(tmp_path):
    spec = dataclasses.replace(get_robot("p3at"), name="light", mass_kg=10.0, max_wheel_torque_nm=2.0)
    path = save_robot_file(spec, tmp_path / "light.toml", physics={"ground_roughness_m": 0.002}, base="p3at")
    text = path.read_text()
    assert 'base = "p3at"' in text and "mass_kg = 10.0" in text and "track_width_m" not in text
    back, physics = load_robot_file(path)
    assert back == spec and physics == {"ground_roughness_m": 0.002}
    (tmp_path / "light.yaml").write_text("base: p3at\nname: yl\nwheel_friction: 0.9\n"
                                          "physics:\n  crop: false\n")
    y, yp = load_robot_file(tmp_path / "light.yaml")
    assert y.name == "yl" and y.wheel_friction == 0.9 and yp == {"crop": False}
    assert get_robot(str(path)) == spec                           # a file name is a robot too
    assert RunConfig(robot=str(path)).robot == spec               # ... and a config holds its values


def test_a_robots_friction_model_fills_the_physics_it_leaves_open(tmp_path):
    from travlib.config import config_hash

    assert get_robot("p3at").friction_cone is None and get_robot("husky").friction_cone is False
    assert "friction_cone" not in get_robot("p3at").to_dict()           # the P3-AT's hashes are kept
    p3at, husky = RunConfig(), RunConfig(robot="husky")
    assert p3at.physics == PhysicsConfig() and husky.physics == PhysicsConfig(friction_cone=False)
    assert config_hash(p3at.physics) == config_hash(PhysicsConfig())
    assert RunConfig(robot="husky", physics=PhysicsConfig(friction_cone=True)).physics.friction_cone is True
    assert p3at.with_robot("husky").physics.friction_cone is False      # the robot's own model moves
    assert husky.with_robot("p3at").physics == PhysicsConfig()
    assert RunConfig.from_dict(husky.to_dict()) == husky
    path = tmp_path / "pyramid.toml"
    path.write_text('base = "p3at"\nname = "p3at-pyramid"\nfriction_cone = false\n')
    spec, _ = load_robot_file(path)
    assert spec.friction_cone is False and RunConfig(robot=spec).physics.friction_cone is False


@pytest.mark.parametrize("text, message", [
    ('base = "p3at"\nwings = 2\n', "unknown key wings"),
    ('base = "p3at"\nfriction_cone = 2\n', "friction_cone must be"),
    ('name = "x"\nmass_kg = 3.0\n', "missing base_height_m"),
    ('base = "p4at"\n', "base 'p4at' is not a registered robot"),
    ('base = "p3at"\nurdf = "nowhere.urdf"\n', "nowhere.urdf does not exist"),
    ('base = "p3at"\nmass_kg = -1.0\n', "mass_kg must be a positive number"),
    ('base = "p3at"\nmass_kg = \n', "cannot read robot file"),
])
def test_bad_robot_files_are_one_clear_error(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(TravlibError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_robot_file(path)


def test_unknown_physics_keys_of_a_robot_file_are_refused(tmp_path):
    from travlib.sim.run import robot_from_arg

    path = tmp_path / "bad.toml"
    path.write_text('base = "p3at"\n[physics]\nwarp = 9\n')
    with pytest.raises(TravlibError, match=r"unknown \[physics\] key warp"):
        robot_from_arg(str(path))


def test_a_robot_whose_urdf_cannot_be_simulated_is_one_line_exit_2(tmp_path, capsys):
    hm = Heightmap(np.zeros((100, 100)), 0.02)
    np.save(tmp_path / "flat.npy", np.zeros((100, 100)))
    (tmp_path / "broken.urdf").write_text("<robot name='x'><link name='base_link'></robot>")
    (tmp_path / "nowheels.urdf").write_text(
        '<?xml version="1.0"?><robot name="x"><link name="base_link"><inertial><mass value="1"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>')
    for name, urdf, message in (("broken", "broken.urdf", "pybullet cannot load its URDF"),
                                ("nowheels", "nowheels.urdf", "URDF has no joint")):
        robot = tmp_path / f"{name}.toml"
        robot.write_text(f'base = "p3at"\nname = "{name}"\nurdf = "{urdf}"\n')
        with pytest.raises(TravlibError, match=message):
            simulate_run(hm, (1.0, 1.0, 0.0), RunConfig(robot=str(robot), max_duration_s=1.0))
        rc = cli.main(["simulate", "--set", str(tmp_path / "flat.npy"), "--resolution", "0.02", "--runs", "1",
                       "--robot", str(robot), "--workers", "1", "--out", str(tmp_path / f"d_{name}"),
                       "--json"])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and err[-1].startswith("travlib: error:") and message in err[-1]


def test_simulate_takes_a_robot_file(tmp_path, capsys):
    import json

    from travlib.sim.dataset import load_dataset

    np.save(tmp_path / "flat.npy", np.zeros((100, 150)))
    robot = save_robot_file(dataclasses.replace(get_robot("p3at"), name="slow", max_wheel_torque_nm=1.0),
                            tmp_path / "slow.toml", physics={"ground_roughness_m": 0.0}, base="p3at")
    rc = cli.main(["simulate", "--set", str(tmp_path / "flat.npy"), "--resolution", "0.02", "--runs", "2",
                   "--max-duration", "3", "--robot", str(robot), "--workers", "1",
                   "--out", str(tmp_path / "d"),
                   "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out)["runs"] == 2
    ds = load_dataset(tmp_path / "d")
    cfg = ds.meta["config"]
    assert cfg["robot"] == "slow" and cfg["run"]["robot"]["max_wheel_torque_nm"] == 1.0
    assert cfg["run"]["physics"]["ground_roughness_m"] == 0.0


def test_a_generated_differential_drive_with_a_caster_drives_and_turns():
    """Issue 19: travlib generates a URDF for a differential drive with caster, from dimensions alone."""
    from travlib.sim.behaviour import turn_behaviour
    from travlib.sim.robot_check import check_robot

    spec = RobotSpec(name="dd", description="a differential drive", mass_kg=10.0, length_m=0.45, width_m=0.40,
                     height_m=0.25, wheel_radius_m=0.08, wheel_width_m=0.04, track_width_m=0.34,
                     wheelbase_m=0.30, base_height_m=0.13, ground_clearance_m=0.05, max_wheel_torque_nm=2.0,
                     max_wheel_speed_radps=8.0, wheel_friction=1.0, wheel_lateral_friction_ratio=0.4,
                     drive="differential", body_width_m=0.28, plate_width_m=0.36)
    assert spec.left_wheel_joints == ("left_wheel_joint",) and spec.n_wheels == 2 and spec.caster_m == 0.04
    text = robot_urdf(spec)
    assert text.count("<joint") == 3 and 'name="caster"' in text
    out = check_robot(spec)
    assert abs(out["settled_height_m"] - 0.13) < 0.01 and out["speed_mps"] > 0.7 * out["nominal_speed_mps"]
    turn = turn_behaviour(RunConfig(robot=spec), trials=2)
    assert turn["turn_ccw >= 45 deg"] == "2 of 2" and turn["turn_cw >= 45 deg"] == "2 of 2"
    with pytest.raises(TravlibError, match="drive must be one of"):
        dataclasses.replace(spec, drive="tracks")
    with pytest.raises(TravlibError, match="caster_radius_m is for a differential drive"):
        dataclasses.replace(get_robot("p3at"), caster_radius_m=0.03)
