"""Traversability and turnability labels from synthetic poses."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from travlib import TravlibError
from travlib.sim.labels import LabelConfig, traversability_labels, turnability_labels
from travlib.sim.run import RunConfig, turn_window_s

RATE = 20.0


def run(x, y, yaw, rate: float = RATE) -> pd.DataFrame:
    n = len(x)
    return pd.DataFrame({"t_s": np.arange(n) / rate, "x_m": x, "y_m": y,
                         "yaw_rad": np.broadcast_to(yaw, (n,)).astype(float)})


def test_config_defaults_are_the_papers_and_validated():
    assert LabelConfig() == LabelConfig(horizon_s=1.0, threshold_m=0.12)
    with pytest.raises(TravlibError):
        LabelConfig(horizon_s=0.0)
    with pytest.raises(TravlibError):
        LabelConfig(threshold_m=float("nan"))


def test_free_robot_is_traversable_and_last_horizon_is_unlabelled():
    t = np.arange(100) / RATE
    progress, label = traversability_labels(run(0.15 * t, 0 * t, 0.0))
    assert np.isnan(progress[-20:]).all() and not np.isnan(progress[:-20]).any()
    np.testing.assert_allclose(progress[:-20], 0.15)
    assert label[:-20].all() and not label[-20:].any()


def test_robot_blocked_by_an_obstacle():
    t = np.arange(120) / RATE
    x = np.minimum(0.15 * t, 0.6)  # stops at 4 s
    progress, label = traversability_labels(run(x, 0 * t, 0.0))
    # t + 1 s beyond 4 s: progress below 0.12 m once the stop is less than 0.8 s ahead
    assert label[0] and label[int(3.2 * RATE) - 1]
    assert not label[int(3.2 * RATE) + 1:].any()
    assert np.nanmin(progress) == pytest.approx(0.0)


def test_progress_is_along_the_heading_at_t():
    t = np.arange(60) / RATE
    _, back = traversability_labels(run(-0.15 * t, 0 * t, 0.0))  # reversing
    _, side = traversability_labels(run(0.15 * t, 0 * t, np.pi / 2))  # sliding sideways
    _, diag = traversability_labels(run(0.15 * t, 0.15 * t, np.pi / 4))  # 0.21 m/s along heading
    assert not back.any() and not side.any() and diag[:-20].all()
    p_slow, _ = traversability_labels(run(0.13 * t * np.cos(0.5), 0.13 * t * np.sin(0.5), 0.5))
    np.testing.assert_allclose(p_slow[:-20], 0.13)


def test_threshold_and_horizon_are_configurable():
    t = np.arange(80) / RATE
    poses = run(0.1 * t, 0 * t, 0.0)
    assert not traversability_labels(poses)[1].any()  # 0.10 m in 1 s < 0.12 m
    assert traversability_labels(poses, LabelConfig(threshold_m=0.05))[1][:-20].all()
    p2, l2 = traversability_labels(poses, LabelConfig(horizon_s=2.0))
    assert np.isnan(p2[-40:]).all() and l2[:-40].all()


def test_times_must_increase():
    poses = run([0.0, 0.1, 0.2], [0, 0, 0], 0.0)
    poses.loc[2, "t_s"] = 0.0
    with pytest.raises(TravlibError, match="increasing"):
        traversability_labels(poses)
    progress, label = traversability_labels(poses.iloc[:0])
    assert len(progress) == len(label) == 0


def turn_run(rate_radps: float, mode: str, seconds: float | None = None, yaw0: float = 3.0):
    n = int(round((seconds if seconds is not None else turn_window_s()) * RATE)) + 1
    t = np.arange(n) / RATE
    sign = 1 if mode == "turn_ccw" else -1
    yaw = np.angle(np.exp(1j * (yaw0 + sign * rate_radps * t)))  # wrapped, crosses +-pi
    return pd.DataFrame({"t_s": t, "x_m": 1.0, "y_m": 1.0, "yaw_rad": yaw})


def test_turnability_labels_the_start_pose_only():
    w = turn_window_s()
    cfg = RunConfig()
    no_slip_s = cfg.turn_angle_rad / cfg.robot_spec.nominal_turn_rate_radps(cfg.speed_mps)
    assert w == pytest.approx(cfg.turn_window_factor * no_slip_s)  # 4.1 s for the P3-AT at 0.15 m/s
    assert 0.4 * w > np.pi / 4 > 0.15 * w
    for mode in ("turn_ccw", "turn_cw"):
        turned, label = turnability_labels(turn_run(0.4, mode), mode)  # 0.4 rad/s: 1.65 rad in the window
        assert label[0] and not label[1:].any() and np.isnan(turned[1:]).all()
        assert turned[0] == pytest.approx(0.4 * np.floor(w * RATE) / RATE, abs=1e-6)
        turned, label = turnability_labels(turn_run(0.15, mode), mode)  # 0.6 rad < 45 deg
        assert not label[0] and turned[0] == pytest.approx(0.15 * np.floor(w * RATE) / RATE, abs=1e-6)


def test_turning_the_wrong_way_is_not_turnable():
    turned, label = turnability_labels(turn_run(0.5, "turn_cw"), "turn_ccw")
    assert turned[0] < 0 and not label[0]
    with pytest.raises(TravlibError, match="turn run"):
        turnability_labels(turn_run(0.5, "turn_cw"), "straight")


def test_a_turn_cut_short_is_labelled_only_if_it_got_there():
    fast = turn_run(1.0, "turn_ccw", seconds=1.0)  # 1 rad by t = 1 s, then left the map
    slow = turn_run(0.2, "turn_ccw", seconds=1.0)
    assert turnability_labels(fast, "turn_ccw")[1][0]
    turned, label = turnability_labels(slow, "turn_ccw")
    assert np.isnan(turned[0]) and not label.any()
    # the window follows the run config: a longer window of a slower robot
    cfg = RunConfig(speed_mps=0.05)
    assert turn_window_s(cfg) == pytest.approx(3 * turn_window_s())


def test_last_horizon_of_a_failed_run_is_non_traversable():
    t = np.arange(100) / RATE
    poses = run(0.15 * t, 0 * t, 0.0)                      # moving forward until the event
    progress, label = traversability_labels(poses, failed=True)
    assert label[:-20].all() and not label[-20:].any()
    assert not np.isnan(progress).any()
    np.testing.assert_allclose(progress[-20:], 0.15 * (t[-1] - t[-20:]), atol=1e-12)


def test_driving_off_a_50cm_ledge_gives_non_traversable_samples_before_the_fall():
    from travlib import Heightmap
    from travlib.sim import FAILURE_REASONS, simulate_run

    x = (np.arange(300) + 0.5) * 0.02
    ledge = Heightmap(np.tile(np.where(x > 3.0, -0.5, 0.0), (120, 1)), 0.02)
    r = simulate_run(ledge, (1.8, 1.2, 0.0), RunConfig())
    assert r.end_reason in FAILURE_REASONS
    progress, label = traversability_labels(r.poses, failed=True)
    t = r.poses["t_s"].to_numpy()
    before = t > t[-1] - 1.0
    assert not label[before].any() and label[t < 2.0].all()
    assert (progress[before] > 0).any()                    # it was moving forward, into the fall


def test_a_turn_cut_short_by_a_flip_is_not_turnable():
    t = np.arange(30) / RATE                                  # 1.5 s, far short of the window
    poses = run(0 * t, 0 * t, 0.2 * t)                        # turned 0.29 rad before the event
    turned, label = turnability_labels(poses, "turn_ccw", failed=True)
    assert turned[0] == pytest.approx(0.2 * t[-1]) and not label[0]
    turned, label = turnability_labels(poses, "turn_ccw")     # cut short by the edge: no label
    assert np.isnan(turned[0]) and not label.any()


def _straight_result(x, end_reason: str = "timeout", excluded: bool = False):
    """A :class:`RunResult` of a straight run along ``x`` at 20 Hz."""
    from travlib.sim.run_config import RunResult, StartPose

    poses = run(x, 0 * x, 0.0)
    return RunResult(poses=poses, end_reason=end_reason, excluded=excluded,
                     start_pose=StartPose(0.0, 0.0, 0.0), mode="straight", robot="p3at",
                     sim_time_s=float(poses["t_s"].iloc[-1]), wall_time_s=0.0, cpu_time_s=0.0,
                     config=RunConfig())


def test_a_runs_start_label_is_its_first_pose_a_flip_fails_it_an_excluded_run_has_none():
    from travlib.sim.labels import start_label

    t = np.arange(40) / RATE                                  # 2 s: T and a second
    progress, label = start_label(_straight_result(0.15 * t))
    assert progress == pytest.approx(0.15) and label is True  # the robot's own label config: d 0.12 m
    assert start_label(_straight_result(0.05 * t)) == (pytest.approx(0.05), False)
    flipped = _straight_result(0.15 * t[:15], "flipped")      # flipped at 0.7 s, 0.105 m on
    assert start_label(flipped) == (pytest.approx(0.105), False)
    assert start_label(flipped, LabelConfig(horizon_s=0.5, threshold_m=0.05))[1]   # the given rule
    progress, label = start_label(_straight_result(0.15 * t, "blew_up", excluded=True))
    assert np.isnan(progress) and label is False
