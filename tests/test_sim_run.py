"""Simulated runs: driving, stopping, climbing, turning, exclusions, determinism, start poses."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from travlib.errors import TravlibError
from travlib.heightmap import Heightmap
from travlib.sim import (
    POSE_COLUMNS,
    PhysicsConfig,
    RunConfig,
    Simulator,
    StartPose,
    forward_progress_m,
    is_turnable,
    sample_start_pose,
    simulate_run,
    turn_window_s,
    turned_angle_rad,
)
from travlib.sim import world as sim_world

RES = 0.02
PROD = RunConfig()
REF = RunConfig(physics=PhysicsConfig.reference())


def terrain(nx: int = 300, ny: int = 120, feature=None) -> Heightmap:
    """A flat map of nx x ny cells; ``feature(x, y) -> z`` adds relief."""
    x = (np.arange(nx) + 0.5) * RES
    y = (np.arange(ny) + 0.5) * RES
    xx, yy = np.meshgrid(x, y)
    z = np.zeros_like(xx) if feature is None else feature(xx, yy)
    return Heightmap(z.astype(np.float32), RES)


def labels(result) -> np.ndarray:
    """The paper's traversability labels of the samples that have one."""
    p = forward_progress_m(result.poses, 1.0)
    return p[~np.isnan(p)] > 0.12


FLAT = terrain()
WALL = terrain(feature=lambda x, y: np.where((x > 3.0) & (x < 3.2), 0.30, 0.0))
STEP = terrain(feature=lambda x, y: np.where(x > 2.5, 0.03, 0.0))
HIGH_STEP = terrain(feature=lambda x, y: np.where(x > 2.5, 0.05, 0.0))


def test_flat_ground_drives_at_speed_and_is_traversable():
    r = simulate_run(FLAT, (1.2, 1.2, 0.0), RunConfig(max_duration_s=15.0))
    p = r.poses
    assert list(p.columns) == list(POSE_COLUMNS)
    assert np.allclose(np.diff(p["t_s"]), 0.05)                 # 20 Hz of simulated time
    assert r.end_reason == "timeout" and not r.excluded and r.sim_time_s == pytest.approx(15.0)
    late = p[p["t_s"] >= 1.0]
    speed = (late["x_m"].iloc[-1] - late["x_m"].iloc[0]) / (late["t_s"].iloc[-1] - late["t_s"].iloc[0])
    assert speed == pytest.approx(0.15, rel=0.10)
    assert abs(p["y_m"].iloc[-1] - 1.2) < 0.05 and np.abs(p["yaw_rad"]).max() < 0.05
    base = PROD.robot_spec.base_height_m                          # at rest on the flat ground and its texture
    assert p["z_m"].between(base - 0.01, base + 0.01).all()
    lab = labels(r)
    assert len(lab) == len(p) - 20 and lab.all()


def test_run_ends_at_the_edge_margin():
    r = simulate_run(FLAT, (4.0, 1.2, 0.0), PROD)
    assert r.end_reason == "edge" and not r.excluded
    x_end = r.poses["x_m"].iloc[-1]
    assert FLAT.width_m - PROD.edge_margin_m <= x_end < FLAT.width_m - PROD.edge_margin_m + 0.02


@pytest.mark.parametrize("config", [PROD, REF], ids=["production", "reference"])
def test_wall_stops_the_robot_level(config):
    """The paper's protocol: the run lasts its 20 s, the robot stalls against the wall (a wall
    higher than its 21.5 cm wheels) without rearing up, and every second there is non-traversable."""
    r = simulate_run(WALL, (1.5, 1.2, 0.0), config)
    assert r.end_reason == "timeout" and not r.excluded
    assert r.sim_time_s == pytest.approx(config.max_duration_s)
    p = r.poses
    assert p["x_m"].iloc[-1] < 3.0 - 0.24                        # the bumper at the wall, not over it
    assert np.degrees(np.abs(p["pitch_rad"])).max() < 30.0
    lab = labels(r)
    t = p["t_s"].to_numpy()[:len(lab)]
    assert not lab[t >= 12.0].any()                              # pushing against it: non-traversable
    assert lab[(t > 0.5) & (t < 5.0)].all()                      # approaching it: traversable


def test_stuck_exit_is_an_option():
    r = simulate_run(WALL, (1.5, 1.2, 0.0), dataclasses.replace(PROD, stuck_exit=True))
    assert r.end_reason == "stuck" and r.sim_time_s < 15.0


@pytest.mark.parametrize("config", [PROD, REF], ids=["production", "reference"])
def test_climbs_a_3cm_step_and_stalls_at_5cm(config):
    r = simulate_run(STEP, (1.5, 1.2, 0.0), dataclasses.replace(config, max_duration_s=30.0))
    assert r.end_reason == "edge", r.end_detail
    assert r.poses["x_m"].iloc[-1] > 5.0
    assert r.poses["z_m"].iloc[-1] == pytest.approx(0.03 + config.robot_spec.base_height_m, abs=0.01)
    high = simulate_run(HIGH_STEP, (1.5, 1.2, 0.0), config)       # front wheels up, rear ones blocked
    assert high.end_reason == "timeout" and high.poses["x_m"].iloc[-1] < 2.5 + 0.2


@pytest.mark.parametrize("mode,sign", [("turn_ccw", 1), ("turn_cw", -1)])
def test_turn_in_place_on_flat_ground(mode, sign):
    r = simulate_run(FLAT, (3.0, 1.2, 0.5), PROD, mode=mode)
    window = turn_window_s(PROD)
    assert window == pytest.approx(4.0 * (math.pi / 4) / (2 * 0.15 / 0.394))
    assert r.end_reason == "timeout" and r.sim_time_s >= window - 0.05
    angle = turned_angle_rad(r.poses, window)
    assert sign * angle >= math.pi / 4 and is_turnable(r)
    p = r.poses
    # in place: the centre drifts by less than an eighth of the robot's length (5.3 cm in the
    # clockwise turn with the 2.5 N m torque limit, 3 cm with 20 N m)
    assert math.hypot(p["x_m"].iloc[-1] - 3.0, p["y_m"].iloc[-1] - 1.2) < 0.0625
    assert sign * turned_angle_rad(p, 0.5) < sign * angle                        # still turning later
    with pytest.raises(TravlibError):
        is_turnable(simulate_run(FLAT, (3.0, 1.2, 0.0), RunConfig(max_duration_s=1.0)))


@pytest.mark.parametrize("mode,sign", [("turn_ccw", 1), ("turn_cw", -1)])
def test_a_turn_with_turn_exit_ends_once_turned(mode, sign):
    full = simulate_run(FLAT, (3.0, 1.2, 0.5), PROD, mode=mode)
    cfg = dataclasses.replace(PROD, turn_exit=True)
    short = simulate_run(FLAT, (3.0, 1.2, 0.5), cfg, mode=mode)
    assert short.end_reason == "turned" and short.sim_time_s < 0.75 * turn_window_s(PROD)
    yaw = sign * np.unwrap(full.poses["yaw_rad"].to_numpy())
    first = int(np.argmax(yaw - yaw[0] >= math.pi / 4))            # where the whole window got there
    assert len(short.poses) == first + 1 and is_turnable(short)
    np.testing.assert_array_equal(short.poses.to_numpy(), full.poses.iloc[:first + 1].to_numpy())
    from travlib.config import config_hash
    assert config_hash(dataclasses.replace(PROD, turn_exit=None)) == config_hash(RunConfig())  # old hashes


def test_flip_on_a_steep_side_slope_is_an_outcome():
    slope = terrain(ny=200, feature=lambda x, y: math.tan(math.radians(65)) * y)
    r = simulate_run(slope, (3.0, 2.0, 0.0), PROD)                # the slope is across the robot
    assert r.end_reason in ("flipped", "fell") and not r.excluded  # it rolls down the slope


def test_driving_off_a_50cm_ledge_ends_the_run_as_a_failure():
    ledge = terrain(feature=lambda x, y: np.where(x > 3.0, -0.5, 0.0))
    r = simulate_run(ledge, (1.8, 1.2, 0.0), PROD)
    assert r.end_reason in ("flipped", "fell") and not r.excluded
    assert r.poses["x_m"].iloc[-1] > 2.9 and r.sim_time_s < 15.0


def test_a_hole_is_a_fall():
    hole = terrain(nx=300, ny=150, feature=lambda x, y: np.where((x > 2.6) & (x < 4.0), -1.5, 0.0))
    r = simulate_run(hole, (1.5, 1.5, 0.0), PROD)
    assert r.end_reason in ("fell", "flipped") and not r.excluded


def test_follow_mode_drives_with_the_controller():
    commands = []

    def controller(row):
        commands.append(row)
        if row[0] >= 3.0:
            return None
        return (0.15, 0.15) if row[0] < 1.0 else (-0.15, 0.15)           # straight, then turn left

    r = simulate_run(FLAT, (1.5, 1.2, 0.0), PROD, mode="follow", controller=controller)
    assert r.end_reason == "done" and r.sim_time_s == pytest.approx(3.0)
    assert len(commands) == len(r.poses) and len(commands[0]) == len(POSE_COLUMNS)
    assert r.poses["x_m"].iloc[20] > 1.6 and r.poses["yaw_rad"].iloc[-1] > 0.2
    with pytest.raises(TravlibError, match="controller"):
        simulate_run(FLAT, (1.5, 1.2, 0.0), PROD, mode="follow")
    with pytest.raises(TravlibError, match="controller"):
        simulate_run(FLAT, (1.5, 1.2, 0.0), PROD, controller=controller)


def test_fall_through_and_blow_up_are_excluded(monkeypatch):
    blow = simulate_run(FLAT, (1.5, 1.2, 0.0), dataclasses.replace(PROD, max_speed_mps=0.05))
    assert blow.end_reason == "blew_up" and blow.excluded
    real_add = sim_world.Simulator.add_terrain

    def sunk(self, grid):                                           # pybullet's ground 1 m too low
        return real_add(self, dataclasses.replace(grid, heights_m=grid.heights_m - 1.0))

    monkeypatch.setattr(sim_world.Simulator, "add_terrain", sunk)
    fell = simulate_run(FLAT, (1.5, 1.2, 0.0), PROD)
    assert fell.end_reason == "fell_through" and fell.excluded


def test_unknown_terrain_ends_the_run_before_the_patch_reaches_it():
    z = FLAT.heights_m.copy()
    z[:, 200:] = np.nan                                              # unknown from x = 4 m
    hm = FLAT.with_heights(z)
    r = simulate_run(hm, (1.5, 1.2, 0.0), PROD)
    assert r.end_reason == "edge" and "unknown" in r.end_detail
    assert r.poses["x_m"].iloc[-1] <= 4.0 - PROD.edge_margin_m + 0.03
    with pytest.raises(TravlibError, match="known terrain"):
        simulate_run(hm, (4.1, 1.2, 0.0), PROD)


def test_same_inputs_give_identical_poses_whatever_ran_before():
    bumpy = terrain(feature=lambda x, y: 0.04 * np.sin(3 * x) * np.cos(2 * y) + 0.02 * np.sin(7 * x + 5 * y))
    run_a = dict(heightmap=bumpy, start_pose=(1.3, 1.1, 0.2), config=RunConfig(max_duration_s=6.0))
    other = RunConfig(max_duration_s=3.0, physics=PhysicsConfig(contact_breaking_threshold_m=0.005,
                                                                solver_iterations=7))
    with Simulator() as sim:
        first = simulate_run(**run_a, sim=sim).poses
        simulate_run(STEP, (2.0, 1.0, 1.0), other, sim=sim)          # something else in between
        simulate_run(FLAT, (3.0, 1.2, 0.0), other, mode="turn_cw", sim=sim)
        again = simulate_run(**run_a, sim=sim).poses
    with Simulator() as fresh_sim:
        fresh = simulate_run(**run_a, sim=fresh_sim).poses
    pd.testing.assert_frame_equal(first, again, check_exact=True)
    pd.testing.assert_frame_equal(first, fresh, check_exact=True)


def test_a_run_restarted_from_a_recorded_state_carries_on():
    """A sample of a run is a state to start from: the next second from it (same physics) gives
    that sample's label, against the wall and driving up to it, and the arguments are checked."""
    run = simulate_run(WALL, (1.5, 1.2, 0.0), PROD)
    progress = forward_progress_m(run.poses, 1.0)
    window = dataclasses.replace(PROD, max_duration_s=1.0)
    for t_s in (2.0, 15.0):                                   # moving; pushing against the wall
        row = run.poses[np.isclose(run.poses["t_s"], t_s)].iloc[0]
        again = simulate_run(WALL, None, window, state=row.to_numpy())
        assert again.end_reason == "timeout" and len(again.poses) == 21
        assert abs(again.poses["x_m"].iloc[0] - row["x_m"]) < 1e-9 and again.poses["t_s"].iloc[0] == 0.0
        p0 = forward_progress_m(again.poses, 1.0)[0]
        i = int(round(t_s * 20))
        assert abs(p0 - progress[i]) < 0.01 and (p0 > 0.12) == (progress[i] > 0.12)
    with pytest.raises(TravlibError, match="either"):
        simulate_run(WALL, (1.5, 1.2, 0.0), window, state=row.to_numpy())
    with pytest.raises(TravlibError, match="either"):
        simulate_run(WALL, None, window)
    with pytest.raises(TravlibError, match="pose columns"):
        simulate_run(WALL, None, window, state=row.to_numpy()[:7])


def test_run_arguments_are_checked():
    with pytest.raises(TravlibError, match="mode"):
        simulate_run(FLAT, (1.5, 1.2, 0.0), PROD, mode="reverse")
    with pytest.raises(TravlibError, match="edge_margin_m"):
        RunConfig(edge_margin_m=0.5)
    with pytest.raises(TravlibError, match="whole number"):
        RunConfig(physics=PhysicsConfig(timestep_s=1 / 70))
    with pytest.raises(TravlibError):
        RunConfig(speed_mps=0)
    cfg = RunConfig(max_duration_s=12.0, physics=PhysicsConfig(solver_iterations=7))
    assert RunConfig.from_dict(cfg.to_dict()) == cfg
    r = simulate_run(FLAT, StartPose(1.5, 1.2, 0.0), RunConfig(max_duration_s=0.5))
    assert r.start_pose == StartPose(1.5, 1.2, 0.0) and r.physics == PROD.physics
    assert r.terrain_vertices > 0 and r.wall_time_s > 0 and r.cpu_time_s > 0


# ----------------------------------------------------------------- start poses
def test_start_pose_yaw_independent_of_position():
    hm = terrain(nx=300, ny=250)
    rng = np.random.default_rng(7)
    poses = np.array([dataclasses.astuple(sample_start_pose(hm, PROD, rng)) for _ in range(3000)])
    x, y, yaw = poses.T
    m = PROD.edge_margin_m
    assert x.min() >= m and x.max() <= hm.width_m - m and y.min() >= m and y.max() <= hm.height_m - m
    assert yaw.min() >= -math.pi and yaw.max() < math.pi
    for a in (x, y):
        assert abs(np.corrcoef(a, yaw)[0, 1]) < 0.06
        assert abs(np.corrcoef(a, np.abs(yaw))[0, 1]) < 0.06
    # uniform: each quadrant of headings and each half of the region gets its share
    assert np.histogram(yaw, bins=4, range=(-math.pi, math.pi))[0].min() > 650
    assert abs(np.mean(y < hm.height_m / 2) - 0.5) < 0.04
    again = sample_start_pose(hm, PROD, 123), sample_start_pose(hm, PROD, 123)
    assert again[0] == again[1]


def test_start_pose_respects_mask_and_unknown_cells():
    hm0 = terrain(nx=300, ny=250)
    z = hm0.heights_m.copy()
    z[100:150, 100:150] = np.nan                                      # unknown 1 m square at (2-3, 2-3) m
    hm = hm0.with_heights(z)
    rng = np.random.default_rng(3)
    m = PROD.edge_margin_m
    for _ in range(400):
        p = sample_start_pose(hm, PROD, rng)
        inside_x = 2.0 - m <= p.x_m <= 3.0 + m
        inside_y = 2.0 - m <= p.y_m <= 3.0 + m
        assert not (inside_x and inside_y), "the patch around the pose would cover unknown cells"
    mask = np.zeros(hm.shape, bool)
    mask[:, :100] = True                                              # x < 2 m only
    for _ in range(200):
        assert sample_start_pose(hm, PROD, rng, valid_mask=mask).x_m < 2.0
    with pytest.raises(TravlibError, match="shape"):
        sample_start_pose(hm, PROD, rng, valid_mask=mask[:, :10])
    with pytest.raises(TravlibError, match="no valid start"):
        sample_start_pose(hm, PROD, rng, valid_mask=np.zeros(hm.shape, bool))


def test_backed_start_puts_the_rear_against_the_obstacle_behind():
    from travlib.sim.starts import backed_start_pose

    z = np.zeros((300, 300), np.float32)
    z[:, :100] = 0.4                                   # a 40 cm wall: its face at x = 2.0 m
    hm = Heightmap(z, 0.02, name="wall")
    config = RunConfig()
    half = config.robot_spec.length_m / 2
    rng = np.random.default_rng(0)
    reach = half + config.robot_spec.width_m / 2
    for _ in range(8):
        pose, backed = backed_start_pose(hm, config, rng)
        assert backed
        c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
        # the footprint's corner nearest the wall's edge (x = 2 m), on whichever side the robot stands
        below = pose.x_m > 2.0                          # at the foot of the wall, or on top of it
        corner = pose.x_m - (half * abs(c) + config.robot_spec.width_m / 2 * abs(s)) * (1 if below else -1)
        assert (c > 0) == below                         # facing away from the edge
        assert abs(corner - 2.0) <= 0.05 and abs(pose.x_m - 2.0) <= reach
    flat = Heightmap(np.zeros((300, 300), np.float32), 0.02, name="flat")
    pose, backed = backed_start_pose(flat, config, 1, tries=3)    # nothing behind anywhere
    assert not backed


def test_start_pose_of_kind_draws_what_the_two_rules_draw():
    from travlib.sim.starts import backed_start_pose, sample_start_pose, start_pose_of_kind

    z = np.zeros((300, 300), np.float32)
    z[:, :100] = 0.4
    hm, config = Heightmap(z, 0.02, name="wall"), RunConfig()
    assert start_pose_of_kind(hm, "random", config, 3) == sample_start_pose(hm, config, 3)
    assert start_pose_of_kind(hm, "backed", config, 3) == backed_start_pose(hm, config, 3)[0]
    flat = Heightmap(np.zeros((300, 300), np.float32), 0.02, name="flat")
    assert start_pose_of_kind(flat, "backed", config, 1) is None       # no obstacle behind: none
    with pytest.raises(TravlibError, match="unknown start kind"):
        start_pose_of_kind(hm, "sideways", config, 1)
