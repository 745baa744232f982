"""Planning semantics: arrival samples, the monotone map to the move probability, turn patches' frame."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from travlib.classify import apply_planning_calibration, arrival_mask, move_proba
from travlib.classify._planning import fit_planning_calibration, planning_card
from travlib.errors import ModelError


def samples(progress_by_run: dict) -> pd.DataFrame:
    rows = [{"run_id": r, "pose_index": i, "progress_m": p} for r, ps in progress_by_run.items()
            for i, p in enumerate(ps)]
    return pd.DataFrame(rows)


def test_arrivals_are_run_starts_and_poses_after_a_driven_second():
    # lag 2 samples (T = 1 s at 2 Hz); run 0 drives, then stops; run 1 is stuck from the start
    s = samples({0: [0.2, 0.2, 0.2, 0.05, 0.0, 0.0, 0.0], 1: [0.0, 0.0, 0.0, 0.0]})
    got = arrival_mask(s, horizon_s=1.0, threshold_m=0.12, sample_rate_hz=2.0)
    assert got.tolist() == [True, False, True, True, True, False, False, True, False, False, False]
    shuffled = s.sample(frac=1.0, random_state=0)           # order does not matter
    assert np.array_equal(arrival_mask(shuffled, 1.0, 0.12, 2.0), got[shuffled.index.to_numpy()])
    with pytest.raises(ModelError, match="shorter than a sample"):
        arrival_mask(s, 0.1, 0.12, 2.0)


def test_monotone_map_with_laplace_blocks():
    rng = np.random.default_rng(0)
    p = rng.random(20_000)
    y = rng.random(20_000) < np.sqrt(p)                       # the true rate is sqrt(p): above p
    kp, kq = fit_planning_calibration(p, y)
    assert np.all(np.diff(kp) > 0) and np.all(np.diff(kq) >= 0)
    assert 0 < kq[0] and kq[-1] < 1                           # no edge is certain
    q = apply_planning_calibration({"knots_p": kp, "knots_q": kq}, np.array([0.25, 0.81, np.nan]))
    assert q[:2] == pytest.approx([0.5, 0.9], abs=0.04) and np.isnan(q[2])
    card = planning_card(p, y, ["t/a"])
    assert card["ece_after"] < card["ece_before"] and card["n"] == 20_000 and card["fitted_on"] == ["t/a"]
    with pytest.raises(ModelError, match="both classes"):
        fit_planning_calibration(p[:50], y[:50])


def test_move_proba_without_a_planning_entry_is_the_probability():
    class M:
        card = {}
    assert move_proba(M(), [0.3, 0.9]).tolist() == [0.3, 0.9]
    M.card = {"planning": {"knots_p": [0.0, 1.0], "knots_q": [0.5, 0.99]}}
    assert move_proba(M(), [0.0, 1.0]).tolist() == pytest.approx([0.5, 0.99])


def test_turn_patches_read_in_the_frame_of_a_ccw_turn(tmp_path):
    from travlib.sim.dataset import Dataset

    patches = np.arange(3 * 4 * 4, dtype=np.float16).reshape(3, 4, 4)
    s = pd.DataFrame({"mode": ["turn_ccw", "turn_cw", "straight"], "label": [True, False, True]})
    ds = Dataset(tmp_path, {"name": "x"}, s, patches)
    out = ds.model_patches([0, 1, 2])
    assert np.array_equal(out[0], patches[0]) and np.array_equal(out[2], patches[2])
    assert np.array_equal(out[1], patches[1, ::-1, :])       # rows (across the heading) reversed
    assert ds.mirrored.tolist() == [False, True, False]


def test_relief_is_zero_on_any_plane_and_measures_what_sits_on_it():
    from travlib.classify import patch_relief_m, smooth_relief_m

    u = np.arange(60) * 0.02
    uu, vv = np.meshgrid(u, u)
    planes = np.stack([np.zeros((60, 60)), 0.3 * uu - 0.2 * vv + 5.0])      # flat, and a 17 deg slope
    assert patch_relief_m(planes) == pytest.approx([0.0, 0.0], abs=1e-9)
    bumpy = planes[1] + 0.01 * np.sin(2 * np.pi * uu / 0.3)                  # a 1 cm ripple on the slope
    assert patch_relief_m(bumpy[None])[0] == pytest.approx(0.01 / np.sqrt(2), rel=0.05)
    corner = planes[0].copy()
    corner[:5, :5] = 1.0                                                     # outside the inscribed disc
    assert patch_relief_m(corner[None])[0] == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(patch_relief_m(np.full((1, 60, 60), np.nan))[0])
    assert smooth_relief_m() == pytest.approx(0.1 * 0.085)                   # a tenth of the P3-AT's tyre
    with pytest.raises(ModelError, match=r"\(n, m, m\)"):
        patch_relief_m(np.zeros((3, 60)))


def test_smooth_patches_get_their_own_map_within_its_support():
    rng = np.random.default_rng(1)
    n = 4000
    p = rng.uniform(0.0, 1.0, n)
    relief = np.where(rng.random(n) < 0.3, 0.002, 0.05)
    rough = relief > 0.01
    y = np.where(rough, rng.random(n) < 0.99 * p, rng.random(n) < 0.9995)   # smooth: all but ~never fail
    smooth_p = np.where(rough, p, 0.6 + 0.4 * p)                             # smooth samples: p >= 0.6
    card = planning_card(smooth_p, y, ["t/a"], relief_m=relief, smooth_relief_m=0.0085)
    sm = card["smooth"]
    assert sm["n"] == int((~rough).sum()) and sm["p_min"] == pytest.approx(smooth_p[~rough].min())
    q = apply_planning_calibration(card, [0.95, 0.95, 0.3, 0.95], [0.002, 0.05, 0.002, np.nan])
    assert q[0] > 0.995 > q[1]                                  # smooth above the main map at the same p
    main_only = apply_planning_calibration(card, [0.3, 0.95])
    assert q[2] == pytest.approx(main_only[0])                  # below the smooth support: the main map
    assert q[3] == pytest.approx(main_only[1])                  # unknown relief: the main map
    assert card["ece_after"] < card["ece_before"]
    few = planning_card(smooth_p[:150], y[:150], ["t/a"], relief_m=relief[:150], smooth_relief_m=0.0085)
    assert "smooth" not in few                                  # too few of one stratum: one map


def test_starts_from_rest_get_their_own_map_and_smooth_ground_keeps_its_own():
    rng = np.random.default_rng(2)
    n = 6000
    p = rng.uniform(0.0, 1.0, n)
    rest = rng.random(n) < 0.1
    relief = np.where(rng.random(n) < 0.2, 0.002, 0.05)
    y = np.where(relief < 0.01, rng.random(n) < 0.9995, rng.random(n) < np.where(rest, 0.8 * p, p))
    p = np.where(relief < 0.01, 0.6 + 0.4 * p, p)
    card = planning_card(p, y, ["t/a"], relief_m=relief, smooth_relief_m=0.0085, from_rest=rest)
    fr = card["from_rest"]
    assert fr["n"] == int((rest & (relief > 0.01)).sum())        # smooth starts stay in the smooth map
    q_drive, q_rest = (apply_planning_calibration(card, [0.5, 0.9, 0.95], [0.05, 0.05, 0.002], from_rest=r)
                       for r in (False, True))
    assert q_rest[0] < q_drive[0] - 0.05 and q_rest[1] < q_drive[1] - 0.1   # rough ground: lower from rest
    assert q_rest[2] == pytest.approx(q_drive[2]) and q_rest[2] > 0.995    # a plane: smooth map either way
    assert fr["ece_after"] < 0.1
    mixed = apply_planning_calibration(card, [0.9, 0.9], [0.05, 0.05], from_rest=np.array([False, True]))
    assert mixed == pytest.approx([q_drive[1], q_rest[1]])
    few = planning_card(p, y, ["t/a"], from_rest=rest & (np.arange(n) < 400))
    assert "from_rest" not in few                               # too few starts: one map for both
    old = planning_card(p, y, ["t/a"])
    assert "from_rest" not in old and apply_planning_calibration(old, [0.9], from_rest=True) == \
        pytest.approx(apply_planning_calibration(old, [0.9]))


def test_the_ground_ahead_is_the_robots_footprint_and_one_edge_not_what_lies_behind():
    from travlib.classify import ahead_region_m, ahead_relief_m, patch_relief_m
    from travlib.classify._planning import AHEAD_INSET_M
    from travlib.mapping import FeasibilityConfig
    from travlib.patches import PatchConfig, patch_axes_m
    from travlib.sim.robots import get_robot

    robot = get_robot("p3at")
    rear, front, half_width = ahead_region_m(robot)
    assert rear == pytest.approx(-robot.length_m / 2 + AHEAD_INSET_M)
    assert front == pytest.approx(robot.length_m / 2 + robot.scaled.plan_spacing_m)
    assert half_width == pytest.approx(robot.width_m / 2 - AHEAD_INSET_M)
    assert AHEAD_INSET_M == FeasibilityConfig().edge_m              # the belly's inset, one rule
    uu, vv = np.meshgrid(patch_axes_m(PatchConfig()), patch_axes_m(PatchConfig()))
    wall_behind = np.where(uu < -robot.length_m / 2, 0.4, 0.0)
    hole_beside = np.where(np.abs(vv) > robot.width_m / 2 + 0.01, -0.3, 0.0)
    wall_far = np.where(uu > front + 0.03, 0.4, 0.0)
    slope = 0.2 * uu - 0.1 * vv
    step_ahead = np.where(uu > robot.length_m / 2 + 0.05, 0.08, 0.0)
    rock_under = np.where(np.hypot(uu - 0.1, vv) < 0.06, 0.1, 0.0)       # under its belly
    patches = np.stack([wall_behind, hole_beside, wall_far, slope, step_ahead, rock_under])
    ahead = ahead_relief_m(patches, robot)
    assert ahead[:4] == pytest.approx(0.0, abs=1e-9)                # nothing it drives over
    assert (ahead[4:] > 0.0085).all()                               # a step it drives onto, a rock under it
    assert (patch_relief_m(patches[[0, 1, 2]]) > 0.05).all()        # the disc sees all of them
    nan = wall_behind.copy()
    nan[30, 35] = np.nan
    assert np.isnan(ahead_relief_m(nan[None], robot)[0])
    relief, tilt = ahead_relief_m(np.concatenate([patches, nan[None]]), robot, return_tilt=True)
    assert relief[:-1] == pytest.approx(ahead, abs=1e-12)                      # the same relief
    assert tilt[:3] == pytest.approx(0.0, abs=1e-9)                            # flat ground ahead
    assert tilt[3] == pytest.approx(np.degrees(np.arctan(np.hypot(0.2, 0.1))), abs=1e-6)   # the plane's tilt
    assert np.isnan(tilt[-1])


def _arrivals_with_starts(seed: int, n: int = 8000):
    """``(rng, p, rest, relief, ahead)`` of ``n`` synthetic arrival samples, none smooth, a fifth of them
    starts from rest, 30 % with clear ground ahead; ``rng`` to draw their labels with."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.0, 1.0, n)
    rest = rng.random(n) < 0.2
    relief = np.full(n, 0.05)
    ahead = np.where(rng.random(n) < 0.3, 0.002, 0.05)
    return rng, p, rest, relief, ahead


def test_clear_ground_ahead_must_be_gentle_and_then_holds_at_every_p():
    from travlib.classify import stratum_mask
    from travlib.classify._planning import AHEAD_TILT_MAX_DEG

    rng, p, rest, relief, ahead = _arrivals_with_starts(4)
    n = len(p)
    tilt = np.where(rng.random(n) < 0.7, 3.0, 20.0)
    gentle = rest & (ahead < 0.01) & (tilt <= AHEAD_TILT_MAX_DEG)
    # clear and gentle: the robot drives off whatever P; clear and steep: P matters, as it does off the clear
    y = np.where(gentle, rng.random(n) < 0.99, rng.random(n) < np.where(rest, 0.8 * p, p))
    card = planning_card(p, y, ["t/a"], relief_m=relief, smooth_relief_m=0.0085, from_rest=rest,
                         ahead_relief_m=ahead, ahead_tilt_deg=tilt)
    ca = card["clear_ahead"]
    assert ca["n"] == int(gentle.sum()) and card["from_rest"]["n"] == int((rest & ~gentle).sum())
    assert ca["tilt_max_deg"] == AHEAD_TILT_MAX_DEG and ca["p_min"] == 0.0
    assert ca["p_min_fitted"] == pytest.approx(p[gentle].min()) and "gentle" in ca["population"]
    args = dict(from_rest=True, ahead_relief_m=[0.002, 0.002, 0.002])
    q = apply_planning_calibration(card, [0.01, 0.01, 0.6], [0.05] * 3, ahead_tilt_deg=[3.0, 20.0, np.nan],
                                   **args)
    assert q[0] > 0.97                                   # a wall behind, P 0.01: clear, gentle ground ahead
    rest_map = apply_planning_calibration(card, [0.01, 0.6], [0.05] * 2, from_rest=True)
    assert q[1:] == pytest.approx(rest_map)              # steep, or tilt unknown: the from_rest map
    assert apply_planning_calibration(card, [0.01], [0.05], **{**args, "ahead_relief_m": [0.002]}) == \
        pytest.approx(rest_map[0])                       # no tilt given: a tilt card's stratum does not apply
    old = planning_card(p, y, ["t/a"], relief_m=relief, smooth_relief_m=0.0085, from_rest=rest,
                        ahead_relief_m=ahead)            # a card of procedure 7: no tilt, p_min as fitted
    assert "tilt_max_deg" not in old["clear_ahead"] and old["clear_ahead"]["p_min"] > 0.0
    # the rule the maps apply, public for a reader's table (chapter 8)
    assert list(stratum_mask(ca, [0.01, 0.01, 0.5], [0.002, 0.002, 0.05], [3.0, 20.0, 3.0])) == \
        [True, False, False]
    assert not stratum_mask(ca, [0.5], [0.002]).any()       # a tilt stratum without the tilt: never


def test_starts_from_rest_with_clear_ground_ahead_get_their_own_map():
    rng, p, rest, relief, ahead = _arrivals_with_starts(3)
    n = len(p)
    clear = rest & (ahead < 0.01)
    y = np.where(clear, rng.random(n) < 0.995, rng.random(n) < np.where(rest, 0.8 * p, p))
    card = planning_card(p, y, ["t/a"], relief_m=relief, smooth_relief_m=0.0085, from_rest=rest,
                         ahead_relief_m=ahead)
    ca, fr = card["clear_ahead"], card["from_rest"]
    assert ca["n"] == int(clear.sum()) and fr["n"] == int((rest & ~clear).sum())
    assert ca["p_min"] == pytest.approx(p[clear].min()) and "clear ahead" in fr["population"]
    q = apply_planning_calibration(card, [0.3, 0.3, 0.3], [0.05] * 3, from_rest=np.array([True, True, False]),
                                   ahead_relief_m=[0.002, 0.05, 0.002])
    assert q[0] > 0.98 > 0.5 > q[1]                                 # clear ahead from rest: it drives away
    assert q[2] == pytest.approx(apply_planning_calibration(card, [0.3])[0])   # driving: the main map
    without = apply_planning_calibration(card, [0.3], [0.05], from_rest=True)
    assert without == pytest.approx(q[1])                           # relief ahead unknown: the from_rest map
    assert card["clear_ahead"]["ece_after"] < 0.05
    few = planning_card(p, y, ["t/a"], relief_m=relief, smooth_relief_m=0.0085, from_rest=rest,
                        ahead_relief_m=np.where(np.arange(n) < 300, ahead, 0.05))
    assert "clear_ahead" not in few and few["from_rest"]["n"] == int(rest.sum())
    keep = np.flatnonzero(clear)[:70]                               # one block (min_block 50) is enough
    one = planning_card(p, y, ["t/a"], relief_m=relief, smooth_relief_m=0.0085, from_rest=rest,
                        ahead_relief_m=np.where(np.isin(np.arange(n), keep), ahead, 0.05))
    assert one["clear_ahead"]["n"] == 70 and one["from_rest"]["n"] == int(rest.sum()) - 70
