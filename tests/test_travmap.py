"""travlib.travmap: the one traversability-map type and file, written by mapping, read by the planner."""

from __future__ import annotations

import numpy as np
import pytest

from travlib.errors import TravlibError
from travlib.travmap import TraversabilityMap, lattice_yaws, read_map


def small_map(k=8, r=3, c=4, name="m") -> TraversabilityMap:
    prob = np.linspace(0, 1, k * r * c, dtype=np.float32).reshape(k, r, c)
    prob[0, 0, 0] = np.nan
    return TraversabilityMap(prob, 2 * np.pi * np.arange(k) / k, (np.arange(c) + 0.5) * 0.1,
                             (np.arange(r) + 0.5) * 0.1, np.full((r, c), 0.5, np.float32), name=name)


def test_round_trip_and_defaults(tmp_path):
    m = small_map()
    assert np.allclose(m.lattice_yaw_rad, lattice_yaws(8)) and m.stride_m == pytest.approx(0.1)
    back = read_map(m.save(tmp_path / "x.npz"))
    for key in ("prob", "yaw_rad", "x_m", "y_m", "turn_prob", "lattice_yaw_rad"):
        np.testing.assert_array_equal(getattr(back, key), getattr(m, key))
    assert back.name == "x" and back.meta["format"] == "travlib-traversability-map"
    assert np.isnan(back.min_prob()[0, 0]) and back.known_fraction == pytest.approx(11 / 12)


def test_crop_keeps_what_the_planner_reads():
    m = small_map()
    c = m.crop((0.1, 0.3), (0.0, 0.2))
    assert c.prob.shape == (8, 2, 2) and np.allclose(c.x_m, [0.15, 0.25]) and np.allclose(c.y_m, [0.05, 0.15])
    np.testing.assert_array_equal(c.prob, m.prob[:, 0:2, 1:3])


def test_files_that_are_not_maps(tmp_path):
    np.savez(tmp_path / "a.npz", a=np.zeros(3))
    (tmp_path / "b.npz").write_bytes(b"hello")
    np.savez(tmp_path / "c.npz", prob=np.zeros((2, 3, 4)), yaw_rad=np.zeros(2), x_m=np.zeros(5),
             y_m=np.zeros(3), turn_prob=np.zeros((3, 4)))
    for name, message in (("a.npz", "missing prob"), ("b.npz", "not a traversability map"),
                          ("c.npz", "inconsistent map arrays"), ("none.npz", "no such traversability map")):
        with pytest.raises(TravlibError, match=message):
            read_map(tmp_path / name)


def test_planning_prob_at_reads_the_move_from_rest_where_asked():
    from dataclasses import replace

    import numpy as np

    from travlib.travmap import TraversabilityMap

    prob = np.full((8, 3, 3), 0.5, np.float32)
    tmap = TraversabilityMap(prob, 2 * np.pi * np.arange(8) / 8, np.arange(3) * 0.1, np.arange(3) * 0.1,
                             np.full((3, 3), 0.9, np.float32), move_prob=np.full_like(prob, 0.99),
                             move_prob_rest=np.full_like(prob, 0.9))
    got = tmap.planning_prob_at([0.1, 0.1, 5.0], [0.1, 0.1, 0.1], [0.0, 0.0, 0.0],
                                from_rest=[False, True, True])
    assert got[0] == np.float32(0.99) and got[1] == np.float32(0.9) and np.isnan(got[2])
    assert tmap.planning_prob_at(0.1, 0.1, 0.0, from_rest=True) == np.float32(0.9)
    plain = replace(tmap, move_prob_rest=None)
    assert plain.planning_prob_at(0.1, 0.1, 0.0, from_rest=True) == np.float32(0.99)
