"""The Bars test: bars found on the map, head-on and one-wheel poses, simulated outcomes beside P."""

from __future__ import annotations

import numpy as np
import pytest

from travlib.classify import bars_test, find_bars
from travlib.classify._bars import bars_cases
from travlib.sources import read_heightmap


@pytest.fixture(scope="module")
def bars_map():
    return read_heightmap("bars")


def test_finds_the_bars_and_places_the_robot(bars_map):
    bars = find_bars(bars_map)
    assert sorted({b.height_m for b in bars}) == pytest.approx([0.03, 0.06, 0.12], abs=0.002)
    assert all(0.15 < b.y1_m - b.y0_m < 0.2 for b in bars)
    cases = bars_cases(bars_map)
    assert set(cases["case"]) == {"head-on", "one wheel"} and set(cases["direction"]) == {"+y", "-y"}
    one = cases[cases["case"] == "one wheel"]
    # the robot's centre line is on a free end of a bar segment
    assert len(one) > 0 and all(np.isclose(x, [b.x0_m for b in bars] + [b.x1_m for b in bars]).any()
                                for x in one["x_m"])
    short = bars_cases(bars_map, both_directions=False, longest_only=True)
    assert len(short) == 6 and set(short["direction"]) == {"+y"}


class Constant:
    """A stand-in traversability model: the same P for every patch."""

    def predict_proba(self, patches):
        return np.full(len(patches), 0.3)


def test_bars_test_simulates_each_case(bars_map):
    from travlib.sim import RunConfig

    res = bars_test(Constant(), bars_map, RunConfig(max_duration_s=12.0), both_directions=False,
                    longest_only=True)
    assert len(res) == 6 and np.allclose(res["p_contact"], 0.3) and np.allclose(res["p_min"], 0.3)
    head_on = res[res["case"] == "head-on"].set_index("height_m")["crossed"]
    assert head_on.iloc[0] and not res[res["height_m"] > 0.1]["crossed"].any()  # 3 cm: across; 12 cm: never
