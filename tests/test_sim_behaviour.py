"""The behaviour table of simple obstacles (chapter 2)."""

from __future__ import annotations

import numpy as np

from travlib.sim.behaviour import BEHAVIOUR_CASES, BehaviourCase, behaviour_strip, behaviour_table


def test_strips_have_their_obstacle():
    wall = behaviour_strip(BehaviourCase("w", "wall", 0.4))
    assert wall.shape == (150, 300) and wall.heights_m.max() == np.float32(0.4)
    ramp = behaviour_strip(BehaviourCase("r", "ramp", 30.0))
    dz = np.diff(ramp.heights_m[0]) / ramp.resolution_m
    assert np.isclose(dz.max(), np.tan(np.radians(30)), rtol=1e-3) and ramp.heights_m.max() <= 1.0 + 1e-6
    assert len({c.name for c in BEHAVIOUR_CASES}) == len(BEHAVIOUR_CASES)


def test_table_per_torque_limit():
    cases = (BehaviourCase("40 cm wall", "wall", 0.40), BehaviourCase("3 cm step", "step", 0.03))
    table = behaviour_table(torques_nm=(20.0, 2.5), cases=cases)
    assert list(table.columns.get_level_values(0).unique()) == ["20 N m", "2.5 N m"]
    assert list(table.index) == ["40 cm wall", "3 cm step"]
    for torque in ("20 N m", "2.5 N m"):
        assert table.loc["40 cm wall", (torque, "outcome")] == "stalled"
        assert table.loc["40 cm wall", (torque, "max |pitch| [deg]")] < 30
        assert table.loc["3 cm step", (torque, "outcome")] == "crossed"
    # on two worker processes: the same table, row for row
    assert behaviour_table(torques_nm=(20.0, 2.5), cases=cases, workers=2).equals(table)


def test_a_gentle_ramp_is_climbed_and_a_steep_one_is_not():
    """Each case drives long enough to reach the top of a 20 degree ramp (1 m of rise)."""
    cases = (BehaviourCase("20 deg ramp", "ramp", 20.0), BehaviourCase("35 deg ramp", "ramp", 35.0))
    table = behaviour_table(torques_nm=(2.5,), cases=cases)
    assert table.loc["20 deg ramp", ("2.5 N m", "outcome")] == "crossed"
    assert table.loc["35 deg ramp", ("2.5 N m", "outcome")] == "stalled"


def test_glancing_wall_table():
    from travlib.sim import RunConfig
    from travlib.sim.behaviour import glancing_wall

    t = glancing_wall(angles_deg=(5.0, 30.0), configs={"production": RunConfig()}, duration_s=8.0)
    assert list(t.columns) == ["along the wall [m]", "final heading to the wall [deg]", "non-traversable"]
    assert t.loc[("production", 5.0), "along the wall [m]"] > 0.9          # slides along at 0.15 m/s
    assert t.loc[("production", 5.0), "non-traversable"] == 0.0
    assert t.loc[("production", 30.0), "non-traversable"] > 0.5            # pinned against the wall


def test_the_two_robots_part_ways_on_a_step_and_a_passage():
    """Issue 19's probes in simulation: a 10 cm step stops the P3-AT (8.5 cm tyres) and not the Husky
    (16.5 cm pneumatic tyres); a 60 cm passage lets the P3-AT (0.44 m wide) through and not the Husky
    (0.685 m)."""
    from travlib.sim import RunConfig
    from travlib.sim.behaviour import SIZE_CASES, robot_behaviour, strip_shift_m

    step, passage = SIZE_CASES[0], SIZE_CASES[2]
    assert (step.name, passage.name) == ("10 cm step", "60 cm passage")
    outcome = {(r, c.name): robot_behaviour(c, RunConfig(robot=r))["outcome"]
               for r in ("p3at", "husky") for c in (step, passage)}
    assert outcome == {("p3at", "10 cm step"): "stalled", ("p3at", "60 cm passage"): "crossed",
                       ("husky", "10 cm step"): "crossed", ("husky", "60 cm passage"): "stalled"}
    assert strip_shift_m("p3at") == 0.0 and behaviour_strip(step, "husky").width_m > 6.0


def test_friction_pyramid_steers_alike_whatever_the_world_heading():
    """pybullet's default friction cone steers the robot by its heading in the world (90-degree
    period); the pyramid (``friction_cone=False``) does not; ``True`` is pybullet's default, and the
    setting does not leak from one run into the next (the cone is measured again after the pyramid)."""
    from travlib.sim import PhysicsConfig, RunConfig
    from travlib.sim.behaviour import steering_response

    smooth = dict(ground_roughness_m=0.0)
    table = steering_response({"cone": RunConfig(physics=PhysicsConfig(**smooth)),
                               "pyramid": RunConfig(physics=PhysicsConfig(**smooth, friction_cone=False)),
                               "cone again": RunConfig(physics=PhysicsConfig(**smooth, friction_cone=True))},
                              headings_deg=(15, 75), duration_s=3.0)
    assert list(table.index) == [15.0, 75.0] and table.index.name == "world heading [deg]"
    cone, pyramid = table["cone"], table["pyramid"]
    assert cone[15.0] - cone[75.0] > 0.4, table
    assert abs(pyramid[15.0] - pyramid[75.0]) < 0.25 and pyramid.min() > 0.5, table
    assert (table["cone again"] == cone).all()
