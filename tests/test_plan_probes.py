"""Issue 18's probe scenes with the shipped models (:func:`travlib.plan.planning_probes`)."""

import pytest


@pytest.fixture(scope="module")
def probes():
    from travlib.classify import shipped_model
    from travlib.plan import planning_probes

    return planning_probes(shipped_model("cnn"), shipped_model("turn-cnn"), execute=True)


def test_flat_ground_comes_out_as_what_it_is(probes):
    flat = probes["flat"]
    assert flat["path_probability"] >= 0.9 and flat["min_move_prob"] >= 0.995
    assert flat["arrived"]                                      # the simulated robot drives it


def test_a_robot_with_its_rear_against_a_wall_drives_away(probes):
    rows = probes["rear_wall"]
    assert [r["offset_m"] for r in rows] == [0.0, 0.1, 0.3]
    assert rows[0]["prob"] < 0.5                                # the network sees the wall behind it
    for r in rows:
        assert r["pose_ok"] and r["drove_off"]                  # the simulated robot drives off
        assert r["move_prob_rest"] >= 0.9                       # and so does the planner's robot


def test_no_pose_through_the_gap_is_in_the_wall(probes):
    assert probes["gap"]["feasible poses"]["poses_in_wall"] == 0
    assert probes["gap"]["nodes"]["removed"] > 0
