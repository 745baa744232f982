"""The hard corner of every terrain family stops the simulated robot (issue: datasets that teach)."""

from __future__ import annotations

import numpy as np
import pytest

from travlib.heightmap import Heightmap
from travlib.sim import FAILURE_REASONS, RunConfig, StartPose, sample_start_pose, simulate_run
from travlib.sim.labels import traversability_labels
from travlib.terrain import SET_FAMILIES, TerrainConfig, generate_terrain


def negative_fraction(result) -> float:
    """Share of the run's labelled poses that are non-traversable."""
    progress, label = traversability_labels(result.poses, failed=result.end_reason in FAILURE_REASONS)
    known = ~np.isnan(progress)
    return float(1 - label[known].mean()) if known.any() else 0.0


@pytest.mark.parametrize("family", SET_FAMILIES)
def test_a_family_at_its_hard_corner_stops_the_robot(family):
    hm = generate_terrain(TerrainConfig(family, seed=0))
    hard = np.zeros(hm.shape, bool)
    hard[-180:, -180:] = True                                 # x, y > 6.5 m: both features near full strength
    rng = np.random.default_rng(0)
    config = RunConfig()
    starts = [sample_start_pose(hm, config, rng, valid_mask=hard) for _ in range(3)]
    fractions = [negative_fraction(simulate_run(hm, start, config)) for start in starts]
    assert max(fractions) >= 0.3 and np.mean(fractions) >= 0.2, fractions


def test_the_easy_corner_is_flat_and_traversable():
    """Driving from flat ground into the easy corner of a mixed map, along x, y and the diagonal.

    The map is padded with 1.2 m of flat ground before its easy corner (a start inside the map must
    keep its patch on the map, ``edge_margin_m``, which puts it 0.85-1.2 m in, where the features
    are already at 5-12 % of full strength: holes 3-7 cm deep, grooves with vertical walls, which
    slow even the 240 Hz reference to the threshold d on some maps). The runs cross the flat
    margin and reach 1.1-1.5 m into the map.
    """
    hm = generate_terrain(TerrainConfig("mixed", seed=0))
    assert np.abs(hm.heights_m[:25, :25]).max() < 1e-6       # x, y < 0.49 m: the ramps are still 0
    pad = 60                                                  # 1.2 m of flat ground before the corner
    padded = Heightmap(np.pad(hm.heights_m, ((pad, 0), (pad, 0))), resolution_m=hm.resolution_m,
                       name="mixed-padded")
    config = RunConfig(max_duration_s=8.0)
    for heading_deg in (0, 45, 90):
        run = simulate_run(padded, StartPose(1.5, 1.5, np.radians(heading_deg)), config)
        assert run.end_reason == "timeout", (heading_deg, run.end_reason)
        assert negative_fraction(run) == 0.0, heading_deg
