"""The robot registry and the shipped P3-AT-like URDFs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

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
    simulate_run,
)
from travlib.sim.robots import urdf_path


def test_registry_lookup_and_unknown_names():
    spec = get_robot("p3at")
    assert isinstance(spec, RobotSpec) and ROBOTS["p3at"] is spec
    assert get_robot(spec) is spec
    with pytest.raises(TravlibError, match="known robots: p3at"):
        get_robot("p4at")
    with pytest.raises(TravlibError, match="unknown robot"):
        RunConfig(robot="nope")
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.mass_kg = 1.0


def test_p3at_parameters_follow_the_public_spec():
    s = get_robot("p3at")
    assert s.mass_kg == 12.0                                   # datasheet
    assert s.wheel_radius_m * 2 == pytest.approx(0.215)        # 21.5 cm tyres
    assert (s.length_m, s.width_m, s.height_m) == pytest.approx((0.50, 0.49, 0.29), abs=0.005)  # paper
    assert s.track_width_m == pytest.approx(0.394) and s.wheelbase_m == pytest.approx(0.268)
    assert set(s.wheel_shapes) == set(WHEEL_SHAPES)
    with pytest.raises(TravlibError, match="no URDF"):
        s.urdf_resource("hexagon")


@pytest.mark.parametrize("wheel_shape", WHEEL_SHAPES)
def test_urdf_loads_with_the_spec_geometry(wheel_shape):
    """The URDF (read through importlib.resources) has the spec's mass, size, wheels and rest height."""
    spec = get_robot("p3at")
    with urdf_path(spec, wheel_shape) as path:
        assert path.endswith(spec.urdf_resource(wheel_shape))
    hm = Heightmap(np.zeros((80, 80)), 0.02)
    with Simulator() as sim:
        physics = PhysicsConfig(wheel_shape=wheel_shape, crop=False)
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


def test_a_second_robot_by_config_alone(monkeypatch):
    """A registry entry (here: the P3-AT with weaker motors) is all a new robot needs."""
    weak = dataclasses.replace(get_robot("p3at"), name="p3at_weak", max_wheel_torque_nm=0.3)
    monkeypatch.setitem(ROBOTS, weak.name, weak)
    z = np.zeros((100, 200))
    x = (np.arange(200) + 0.5) * 0.02
    z[:, x > 2.3] = 0.03                                         # a 3 cm step
    hm = Heightmap(z, 0.02)
    base = RunConfig(max_duration_s=12.0)
    strong = simulate_run(hm, (1.2, 1.0, 0.0), base)
    weak_run = simulate_run(hm, (1.2, 1.0, 0.0), dataclasses.replace(base, robot="p3at_weak"))
    assert weak_run.robot == "p3at_weak"
    assert strong.poses["x_m"].iloc[-1] > 2.9                   # over the step
    assert weak_run.end_reason == "timeout" and weak_run.poses["x_m"].iloc[-1] < 2.3
