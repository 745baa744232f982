"""Checking plans in simulation: the path follower, drawing and executing plans, calibration."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from travlib import Heightmap
from travlib.plan import (
    CheckConfig,
    FollowConfig,
    PathFollower,
    PlanCheck,
    PlanMap,
    PlanningGraph,
    draw_plans,
    log_checks,
    plan,
    run_plans,
    wilson_interval,
)
from travlib.plan import arrival_calibration as calibration_table
from travlib.plan._follow import path_segments


@pytest.fixture
def flat():
    return Heightmap(np.zeros((250, 250), dtype=np.float32), 0.02, name="flat")


def _flat_map(p=0.9, turn=0.8, side=50):
    xs = (np.arange(side) + 0.5) * 0.1
    prob = np.full((8, side, side), p, np.float32)
    prob[:, :9, :] = prob[:, -9:, :] = prob[:, :, :9] = prob[:, :, -9:] = np.nan   # the 0.85 m margin
    return PlanMap(prob, 2 * np.pi * np.arange(8) / 8, xs, xs, np.full((side, side), turn, np.float32))


def test_path_segments_group_moves_and_rotations():
    poses = np.array([[0, 0, 0], [0, 0, np.pi / 4], [0.18, 0.18, np.pi / 4], [0.36, 0.36, np.pi / 4],
                      [0.36, 0.36, 0.0], [0.54, 0.36, 0.0]])
    segs = path_segments(poses)
    assert [s[0] for s in segs] == ["turn", "move", "turn", "move"]
    assert segs[1][1:3] == (1, 2) and segs[1][4] == (0.36, 0.36) and segs[2] == ("turn", 3, 0.0)


def test_follower_drives_a_planned_path_on_flat_ground(flat):
    from travlib.sim import RunConfig, simulate_run, turn_window_s

    g = PlanningGraph.from_map(_flat_map())
    path = plan(g, (1.5, 1.5, 0.0), (3.2, 2.6)).paths[1]        # the shortest: moves and turns
    assert len(path_segments(path.poses)) >= 2
    cfg = RunConfig(max_duration_s=60.0)
    spec = cfg.robot_spec
    follower = PathFollower(path.poses, FollowConfig(), spec.track_width_m,
                            spec.max_wheel_speed_radps * spec.wheel_radius_m, turn_window_s(cfg))
    res = simulate_run(flat, tuple(path.poses[0]), cfg, mode="follow", controller=follower)
    end = res.poses[["x_m", "y_m"]].to_numpy()[-1]
    assert res.end_reason == "done" and follower.outcome == "arrived"
    assert math.hypot(*(end - path.poses[-1, :2])) <= FollowConfig().for_robot(spec).goal_tolerance_m


def test_follower_reports_a_stuck_robot():
    f = PathFollower(np.array([[0, 0, 0], [0.18, 0, 0], [0.36, 0, 0]]), FollowConfig(), 0.4, 0.7, 4.1)
    for k in range(200):                       # the robot never moves
        if f(np.array([k * 0.05, 0.0, 0.0, 0, 0, 0, 0.0, 0, 0, 0, 0, 0, 0])) is None:
            break
    assert f.outcome == "stuck" and k * 0.05 == pytest.approx(FollowConfig().stall_time_s, abs=0.1)


def test_wilson_interval_and_calibration_table():
    lo, hi = wilson_interval(5, 10)
    assert (round(float(lo), 4), round(float(hi), 4)) == (0.2366, 0.7634)
    lo, hi = wilson_interval(10, 10)
    assert float(hi) == 1.0 and float(lo) < 1.0
    pred = np.r_[np.full(30, 0.15), np.full(25, 0.85), [0.5]]
    obs = np.r_[np.zeros(24), np.ones(6), np.ones(5), np.zeros(20), [1]].astype(bool)
    t = calibration_table(pred, obs)
    assert t["paths"].sum() == 56 and len(t) == 10
    b1, b8 = t.iloc[1], t.iloc[8]
    assert b1["paths"] == 30 and b1["arrived_rate"] == pytest.approx(0.2) and b1["within"]
    assert b8["arrived_rate"] == pytest.approx(0.2) and not b8["within"]
    assert t.iloc[5]["within"] is None                       # too few paths to judge


def test_draw_and_run_plans_and_their_outcomes(flat, tmp_path):
    tmap = _flat_map()
    config = CheckConfig(n_paths=2, seed=3, min_distance_m=0.8, max_distance_m=1.2, time_margin_s=5.0)
    plans = draw_plans(tmap, flat, config)
    again = draw_plans(tmap, flat, config)
    assert len(plans) == 2 and np.allclose(plans["predicted"], again["predicted"])
    for r in plans.itertuples():
        assert 0 < r.predicted <= 1 and r.length_m <= config.max_length_m
        assert r.predicted == pytest.approx(np.prod(r.edge_probabilities))
    done = run_plans(flat, plans, config, workers=1)
    assert done["arrived"].all() and (done["outcome"] == "arrived").all()
    check = PlanCheck(done, {})
    edges = check.edge_outcomes()
    assert len(edges) == done["n_edges"].sum() and edges["succeeded"].all()
    assert check.calibration()["paths"].sum() == 2
    rrd = log_checks(tmp_path / "checks.rrd", flat, done)
    assert rrd.stat().st_size > 1000


def test_check_plans_on_a_heightmap_object_is_cached_by_its_heights(flat):
    from travlib.plan import check_plans

    tmap = _flat_map()
    config = CheckConfig(n_paths=1, seed=3, min_distance_m=0.8, max_distance_m=1.2, time_margin_s=5.0)
    first = check_plans(flat, tmap, config, workers=1, recording=False)
    assert len(first.results) == 1 and first.results["arrived"].all()
    again = check_plans(flat, tmap, config, workers=1, recording=False)
    assert again.meta["folder"] == first.meta["folder"]                       # read from the cache
    bumped = flat.with_heights(flat.heights_m + np.float32(0.01))
    other = check_plans(bumped, tmap, config, workers=1, recording=False)
    assert other.meta["folder"] != first.meta["folder"]                       # other heights, other entry


def test_edge_outcomes_of_a_failed_path():
    poses = np.array([[0, 0, 0], [0.18, 0, 0], [0.18, 0, np.pi / 4], [0.36, 0.18, np.pi / 4]])
    probs = np.array([0.9, 0.5, 0.8])
    results = pd.DataFrame({"check_id": [0], "poses": [poses], "edge_probabilities": [probs],
                            "arrived": [False], "edge_reached": [1], "excluded": [False],
                            "outcome": ["turn_failed"], "predicted": [0.36], "min_edge_probability": [0.5]})
    e = PlanCheck(results, {}).edge_outcomes()
    assert e["succeeded"].tolist() == [True, False] and e["kind"].tolist() == ["move", "turn"]
    f = PlanCheck(results, {}).failed_edges()
    assert f["probability"].tolist() == [0.5] and f["outcome"].tolist() == ["turn_failed"]


def test_edge_bias_and_verdict_blame_the_edges():
    # 40 one-move paths predicted 0.9 that all fail, 40 predicted 0.5 that all arrive: the paths are
    # miscalibrated and so are their single edges, so observed edge rates cannot make it worse
    move = np.array([[0, 0, 0], [0.18, 0, 0]])
    rows = []
    for i, (p, arrived) in enumerate([(0.9, False)] * 40 + [(0.5, True)] * 40):
        rows.append({"check_id": i, "poses": move, "edge_probabilities": np.array([p]), "arrived": arrived,
                     "edge_reached": 0, "excluded": False, "outcome": "arrived" if arrived else "stuck",
                     "predicted": p, "min_edge_probability": p})
    check = PlanCheck(pd.DataFrame(rows), {})
    bias = check.edge_bias()
    assert list(bias.index) == ["move"] and bias.loc["move", "edges"] == 80
    assert bias.loc["move", "mean_predicted"] == pytest.approx(0.7)
    assert bias.loc["move", "observed - predicted"] == pytest.approx(0.5 - 0.7)
    v = check.verdict()
    assert not v["met"] and v["worst_kind"] == "move" and "Target missed" in v["text"]
    assert v["scores"]["(a) product of predicted edges"]["bins_judged"] == 2
    assert v["scores"]["(a) product of predicted edges"]["bins_within"] == 0
    assert check.calibration("recalibrated")["paths"].sum() == 80


def test_arrival_ece_length_bands_and_the_winners_curse():
    from travlib.plan import winners_curse

    move = np.array([[0, 0, 0], [0.18, 0, 0]])
    rows = []
    for i, (p, arrived, length) in enumerate([(0.9, True, 5.0)] * 30 + [(0.9, False, 25.0)] * 30):
        rows.append({"check_id": i, "poses": move, "edge_probabilities": np.array([p]), "arrived": arrived,
                     "edge_reached": 0, "excluded": False, "outcome": "arrived" if arrived else "stuck",
                     "predicted": p, "min_edge_probability": p, "length_m": length})
    check = PlanCheck(pd.DataFrame(rows), {})
    assert check.arrival_ece() == pytest.approx(0.4)           # predicted 0.9, half arrived
    bands = check.calibration_by_length()
    assert bands["length_band"].tolist() == ["0-10 m", "20-inf m"]
    assert bands["arrived_rate"].tolist() == [1.0, 0.0]
    rng = np.random.default_rng(0)
    chosen = np.full(200, 0.95)
    chosen_ok = rng.random(200) < 0.80                         # the planner's picks do worse ...
    random_p = np.full(400, 0.95)
    random_ok = rng.random(400) < 0.95                         # ... than unchosen edges rated the same
    wc = winners_curse(chosen, chosen_ok, random_p, random_ok)
    assert len(wc) == 1 and wc.loc[0, "chosen edges"] == 200 and wc.loc[0, "random edges"] == 400
    assert wc.loc[0, "curse"] == pytest.approx(random_ok.mean() - chosen_ok.mean())
    assert winners_curse(chosen[:5], chosen_ok[:5], random_p, random_ok)["curse"].isna().all()


def test_choice_calibration_corrects_over_rated_edges_out_of_sample():
    from travlib.plan import apply_choice_calibration, choice_calibration

    rng = np.random.default_rng(2)
    move = np.array([[0, 0, 0], [0.18, 0, 0], [0.36, 0, 0]])
    rows = []
    for i in range(400):
        p = rng.uniform(0.5, 1.0, 2)
        ok = rng.random(2) < p - 0.15                               # every edge over-rated by 0.15
        arrived = bool(ok.all())
        rows.append({"check_id": i, "poses": move, "edge_probabilities": p, "arrived": arrived,
                     "edge_reached": 2 if arrived else int(np.argmin(ok)), "excluded": False,
                     "outcome": "arrived" if arrived else "stuck", "predicted": float(np.prod(p)),
                     "min_edge_probability": float(p.min()), "length_m": 0.36})
    check = PlanCheck(pd.DataFrame(rows), {})
    calib = choice_calibration(check.edge_outcomes())
    assert set(calib) == {"move"} and calib["move"]["edges"] == len(check.edge_outcomes())
    fixed = apply_choice_calibration(calib, [0.7, 0.95, 0.7], [False, False, True])
    assert fixed[0] == pytest.approx(0.55, abs=0.08) and fixed[1] == pytest.approx(0.8, abs=0.08)
    assert fixed[2] == 0.7                                          # no turn map: unchanged
    cross = check.cross_fitted_predictions()
    assert list(cross.index) == list(check.valid["check_id"]) and cross.notna().all()
    arrived = check.valid["arrived"].to_numpy()
    from travlib.metrics import expected_calibration_error

    before = expected_calibration_error(arrived, check.valid["predicted"].to_numpy())
    after = expected_calibration_error(arrived, cross.to_numpy())
    assert after < 0.5 * before
    assert check.arrival_ece(predictor="cross_fitted") == pytest.approx(after)
    assert check.calibration("cross_fitted")["paths"].sum() == len(cross)


def test_a_rotation_succeeds_by_the_labels_rule():
    poses = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, math.pi / 4]])

    def turned_when_done(rule, start_yaw=0.0):
        f = PathFollower(poses, FollowConfig(turn_rule=rule), 0.4, 1.0, turn_time_s=10.0)
        for i, deg in enumerate(np.arange(0.0, 60.0, 0.5)):
            yaw = start_yaw + math.radians(deg)
            row = [0.05 * i, 1.0, 1.0, 0, 0, 0, yaw]
            if f(row) is None:
                return deg, f.outcome
        return None, f.outcome

    assert turned_when_done("tolerance") == (39.5, "arrived")        # 6 degrees short of the target
    assert turned_when_done("label") == (45.0, "arrived")            # the label's 45 degrees
    assert turned_when_done("label", math.radians(5.0))[0] == 45.0   # from 5 degrees in: 45 more
    with pytest.raises(Exception, match="turn_rule"):
        FollowConfig(turn_rule="loose")


def test_moves_from_rest_are_told_apart():
    poses = np.array([[0, 0, 0], [0, 0, math.pi / 4], [0.127, 0.127, math.pi / 4],
                      [0.254, 0.254, math.pi / 4]])
    rows = [{"check_id": i, "poses": poses, "edge_probabilities": np.array([0.9, 0.95, 0.99]), "arrived": ok,
             "edge_reached": 2 if ok else 1, "excluded": False, "outcome": "arrived" if ok else "stuck",
             "predicted": 0.9 * 0.95 * 0.99, "min_edge_probability": 0.9, "length_m": 0.36}
            for i, ok in enumerate([True, False, True, True])]
    check = PlanCheck(pd.DataFrame(rows), {})
    e = check.edge_outcomes()
    assert e.loc[e["edge"] == 1, "from_rest"].all() and not e.loc[e["edge"] == 2, "from_rest"].any()
    assert e.loc[e["edge"] == 0, "from_rest"].all()                 # the first edge starts at rest
    by = check.move_bias_by_arrival()
    assert by.loc["from rest", "edges"] == 4 and by.loc["from rest", "observed"] == pytest.approx(0.75)
    assert by.loc["driving", "edges"] == 3 and by.loc["driving", "observed"] == 1.0


def test_failures_by_path_bin_count_attempts_failures_and_their_expectation():
    poses = np.array([[0, 0, 0], [0, 0, math.pi / 4], [0.127, 0.127, math.pi / 4],
                      [0.254, 0.254, math.pi / 4]])
    probs = np.array([0.9, 0.95, 0.99])
    rows = [{"check_id": i, "poses": poses, "edge_probabilities": probs, "arrived": ok,
             "edge_reached": 2 if ok else reached, "excluded": False, "outcome": "arrived" if ok else "stuck",
             "predicted": float(np.prod(probs)), "min_edge_probability": 0.9, "length_m": 0.36}
            for i, (ok, reached) in enumerate([(True, 2), (False, 1), (False, 0), (True, 2)])]
    t = PlanCheck(pd.DataFrame(rows), {}).failures_by_path_bin().set_index("edge")
    assert (t["bin_low"] == 0.8).all() and (t["bin_high"] == 0.9).all()   # 0.846: one bin
    assert t.loc["turn", "attempted"] == 4 and t.loc["turn", "failed"] == 1
    assert t.loc["turn", "expected_failures"] == pytest.approx(4 * 0.1)
    assert t.loc["move from rest", "attempted"] == 3 and t.loc["move from rest", "failed"] == 1
    assert t.loc["move from rest", "expected_failures"] == pytest.approx(3 * 0.05)
    assert t.loc["move driving", "attempted"] == 2 and t.loc["move driving", "failed"] == 0
    assert t["failed"].sum() == 2


def test_path_exponent_recovers_correlated_edges_and_scores_out_of_sample():
    """Paths whose arrival rate is their product to the power 0.8 (edges that succeed together) give
    back an exponent near 0.8, fitted on the other group's paths."""
    import pandas as pd

    from travlib.plan import PlanCheck, fit_path_exponent

    rng = np.random.default_rng(3)
    n = 4000
    predicted = rng.uniform(0.01, 1.0, n)
    arrived = rng.random(n) < predicted ** 0.8
    assert fit_path_exponent(predicted, arrived) == pytest.approx(0.8, abs=0.05)
    results = pd.DataFrame({"check_id": [f"c{i}" for i in range(n)], "excluded": False,
                            "predicted": predicted, "arrived": arrived, "length_m": 5.0,
                            "map": np.where(np.arange(n) < n // 2, "a", "b")})
    check = PlanCheck(results, {})
    out = check.path_exponent_predictions(by="map")
    assert set(out.attrs["exponents"]) == {"a", "b"}
    assert all(abs(a - 0.8) < 0.08 for a in out.attrs["exponents"].values())
    assert check.arrival_ece(predictor=out) < check.arrival_ece()
    assert len(check.calibration_by_length(predictor=out)) > 0
