"""What travlib asks of a robot follows from the robot (RobotScale, SCALE_RULES), and the P3-AT's
figures (and the hashes of its datasets) stay the paper's."""

from __future__ import annotations

import dataclasses
import math

import pytest

from travlib.config import config_hash
from travlib.errors import TravlibError
from travlib.patches import PatchConfig
from travlib.robot_spec import HUSKY, P3AT, SCALE_RULES, RobotScale
from travlib.sim import RunConfig, get_robot, load_robot_file
from travlib.sim.dataset import dataset_spec
from travlib.sim.labels import LabelConfig


def test_the_p3at_gets_the_papers_numbers():
    s = P3AT.scaled
    assert (s.patch_px, s.patch_side_m, s.drive_speed_mps) == (60, 1.2, 0.15)
    assert (s.horizon_s, s.threshold_m) == (1.0, 0.12)
    assert (s.edge_margin_m, s.start_max_spread_m, s.stop_site_radius_m, s.plan_spacing_m) == (0.85, 0.15,
                                                                                             0.25, 0.18)
    assert set(SCALE_RULES) == {f.name for f in dataclasses.fields(RobotScale)}
    cfg = RunConfig()
    assert (cfg.speed_mps, cfg.edge_margin_m, cfg.start_max_spread_m) == (0.15, 0.85, 0.15)
    assert LabelConfig() == LabelConfig(horizon_s=1.0, threshold_m=0.12, stop_site_radius_m=0.25)


def test_the_p3at_datasets_keep_their_hashes():
    """Adding the scale changed no P3-AT config: the caches and the shipped cards still match."""
    from travlib.profiles import get_profile

    paper = get_profile("paper")
    assert config_hash(dataset_spec("training", paper)) == "3065b7cc0247b18d"
    assert config_hash(dataset_spec("evaluation", paper)) == "f1ad0dc2bc935459"
    assert config_hash(RunConfig()) == config_hash(RunConfig(speed_mps=0.15, edge_margin_m=0.85,
                                                             start_max_spread_m=0.15))
    assert "scale" not in P3AT.to_dict()


def test_a_larger_robot_is_asked_in_proportion():
    big = dataclasses.replace(P3AT, name="big", length_m=1.0)
    s = big.scaled
    assert s.patch_side_m == pytest.approx(2.4) and s.drive_speed_mps == pytest.approx(0.3)
    assert s.horizon_s == 1.0 and s.threshold_m == pytest.approx(0.24)
    assert s.edge_margin_m == pytest.approx(math.ceil(100 * 2.4 / math.sqrt(2)) / 100)
    assert s.plan_spacing_m == pytest.approx(0.36)
    # whole millimetre pixels
    assert round(HUSKY.scaled.patch_side_m / HUSKY.scaled.patch_px * 1000, 9) % 1 == 0
    assert PatchConfig.for_robot(big).side_m == s.patch_side_m


def test_a_robot_file_sets_its_scale(tmp_path):
    path = tmp_path / "slow.toml"
    path.write_text('base = "p3at"\nname = "slow"\n[scale]\ndrive_speed_mps = 0.1\npatch_side_m = 1.5\n')
    spec, _ = load_robot_file(path)
    s = spec.scaled
    assert s.drive_speed_mps == 0.1 and s.patch_side_m == 1.5
    assert s.horizon_s == pytest.approx(1.5) and s.threshold_m == pytest.approx(0.12)   # T and d follow speed
    assert RunConfig(robot=spec).speed_mps == 0.1 and spec.differences(P3AT)[-1] == "scale"
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "p3at"\n[scale]\nwheels = 3\n')
    with pytest.raises(TravlibError, match="unknown \\[scale\\] keys wheels"):
        load_robot_file(bad)
    with pytest.raises(TravlibError, match="patch_side_m must be a positive number"):
        RobotScale(patch_side_m=-1.0)


def test_configs_move_to_another_robot():
    cfg = RunConfig(max_duration_s=5.0)
    moved = cfg.with_robot("husky")
    assert moved.speed_mps == HUSKY.scaled.drive_speed_mps
    assert moved.edge_margin_m == HUSKY.scaled.edge_margin_m
    assert moved.max_duration_s == 5.0
    given = RunConfig(speed_mps=0.1).with_robot("husky")
    assert given.speed_mps == 0.1                                   # a value the user set is kept
    with pytest.raises(TravlibError, match="below 1.655 m"):
        RunConfig(robot="husky", edge_margin_m=0.85)
    spec = dataset_spec("evaluation", robot="husky")
    assert spec.patch == PatchConfig.for_robot(HUSKY) and spec.labels == LabelConfig.for_robot(HUSKY)
    assert spec.run.speed_mps == HUSKY.scaled.drive_speed_mps
    moved = dataclasses.replace(dataset_spec("evaluation"), robot="husky")   # what `--robot husky` does
    assert moved.patch == spec.patch and moved.labels == spec.labels and moved.run == spec.run
    assert config_hash(moved) != config_hash(dataset_spec("evaluation"))


def test_the_planning_grid_and_the_follower_follow_the_maps_robot():
    from travlib.plan import FollowConfig, GraphConfig

    class _Map:
        cards = {"model": {"robot": "husky"}}

    assert GraphConfig().spacing_for(_Map()) == HUSKY.scaled.plan_spacing_m
    assert GraphConfig().spacing_for(None) == 0.18 and GraphConfig(spacing_m=0.2).spacing_for(_Map()) == 0.2
    f = FollowConfig().for_robot(HUSKY)
    assert f.speed_mps == f.turn_speed_mps == HUSKY.scaled.drive_speed_mps
    p = FollowConfig().for_robot(get_robot("p3at"))
    assert (p.speed_mps, p.lookahead_m, p.goal_tolerance_m, p.max_offtrack_m) == (0.15, 0.3, 0.2, 0.6)


def test_the_readme_robot_file_with_a_scale_table_loads(tmp_path):
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = next(b for b in re.findall(r"```toml\n(.*?)```", text, flags=re.S) if "[scale]" in b)
    (tmp_path / "light.toml").write_text(block)
    spec, physics = load_robot_file(tmp_path / "light.toml")
    assert spec.scaled.drive_speed_mps == 0.12 and physics == {"ground_roughness_m": 0.003}
    assert RunConfig(robot=spec).speed_mps == 0.12
