"""Starts from rest on the held-out terrains: the population of the planning card's from-rest strata."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from travlib.classify._data import PatchSet
from travlib.classify._planning import fit_planning
from travlib.classify._rest_starts import held_out_terrains, rest_start_rows, rest_starts_spec
from travlib.errors import ModelError
from travlib.sim.dataset import DatasetSpec, cached_dataset, dataset_spec, spec_terrains
from travlib.sim.dataset._spec import cache_key


def test_starts_are_drawn_on_the_held_out_terrains_only_half_backed_and_last_t_plus_a_second():
    spec = dataset_spec("training")
    names = [t.name for t in spec_terrains(spec)]
    groups = [f"training/{names[2]}", f"training/{names[0]}", "evaluation/other"]
    assert held_out_terrains(spec, groups) == [0, 2]
    rest = rest_starts_spec(spec, groups, n_per_terrain=6)
    assert {s.terrain_index for s in rest.starts} == {0, 2}
    per = [sum(s.terrain_index == k for s in rest.starts) for k in (0, 2)]
    assert all(3 <= n <= 6 for n in per)   # 3 random, up to 3 backed (a try without an obstacle drops)
    assert {s.mode for s in rest.starts} == {"straight"}
    assert {s.duration_s for s in rest.starts} == {spec.labels.horizon_s + 1.0}
    assert rest.run == spec.run and rest.labels == spec.labels and rest.patch == spec.patch
    assert rest.n_runs == len(rest.starts) and rest.name == "training_rest_starts"
    again = rest_starts_spec(spec, groups, n_per_terrain=6)
    assert cache_key(again) == cache_key(rest)        # seeded: the same starts, the same cache entry
    assert cache_key(rest_starts_spec(spec, groups, n_per_terrain=6, seed=12)) != cache_key(rest)
    with pytest.raises(ModelError, match="not terrains of dataset"):
        held_out_terrains(spec, ["training/no-such-terrain"])
    with pytest.raises(ModelError, match="drawn straight-run dataset"):
        rest_starts_spec(dataset_spec("training_turn"), groups)


class _Stub:
    """A traversability model that rates every patch 0.7 (the fit only needs ``predict_proba``)."""

    def __init__(self, spec):
        self.robot_spec, self.patch = spec.robot_spec, spec.patch

    def predict_proba(self, x):
        return np.full(len(x), 0.7)


def test_the_starts_join_the_held_out_first_poses_in_the_maps_of_moves_from_rest():
    spec = DatasetSpec(name="training", source="training", n_runs=6, n_terrains=2, seed=3)
    ds = cached_dataset(spec, workers=1, progress=False)
    names = [t.name for t in spec_terrains(spec)]
    groups = [f"training/{n}" for n in names]
    split = SimpleNamespace(label_kind="traversable", val_groups=groups,
                            val_natural=PatchSet([ds], np.zeros(len(ds), np.int64), np.arange(len(ds))))
    if ds.labels.all() or not ds.labels.any():
        pytest.skip("the smoke runs gave one class")
    starts = cached_dataset(rest_starts_spec(spec, groups, n_per_terrain=4), workers=1, progress=False)
    rows = rest_start_rows(starts)
    assert 0 < len(rows) <= len(starts.runs()) and np.all(starts.samples["pose_index"].to_numpy()[rows] == 0)
    model = _Stub(spec)
    without = fit_planning(model, split)
    with_starts = fit_planning(model, split, rest_starts=starts)
    assert without is not None and "rest_starts" not in without
    extra = with_starts["rest_starts"]
    assert extra["n"] == len(rows) and extra["config_hash"] == starts.spec_hash
    assert extra["positive_fraction"] == pytest.approx(starts.labels[rows].mean())
    assert with_starts["n"] == without["n"] + len(rows) and with_starts["n_arrivals"] == without["n"]
    strata = [k for k in ("from_rest", "clear_ahead") if k in with_starts]
    if strata:   # the main map (driving arrivals) does not see them
        assert with_starts["knots_q"] == without["knots_q"]
        assert sum(with_starts[k]["n"] for k in strata) >= sum(
            without.get(k, {}).get("n", 0) for k in strata)
    else:        # too few starts from rest for a stratum of their own: they join the main map, as a run's do
        assert "from_rest" not in without
