"""A robot's model on another robot's data: the transfer table of chapter 9 ("Another robot").

A model reads the patch of its own robot (:attr:`RobotScale.patch_side_m
<travlib.robot_spec.RobotScale>`: 1.2 m for the P3-AT, 2.34 m for the Husky), so another robot's
dataset cannot be fed to it as stored. :func:`transfer_predictions` cuts the model's own patch
from the dataset's terrains at each sample's pose (:func:`travlib.patches.extract_patches`, the
patches of :mod:`travlib.sim.dataset`), so the model sees the same terrain the other robot drove,
at its own patch size, and the sample keeps the other robot's label. A sample whose larger patch
would leave its terrain (the other robot's runs keep only its own, smaller patch on the map) has no
prediction and is left out of the scores (``dropped`` says how many).

:func:`transfer_table` scores every model on every dataset this way (a model on its own robot's
data is scored as :func:`~travlib.classify.evaluate` scores it) and says how much AUC each robot's
model loses on the other robot's data against the right model.
"""

from __future__ import annotations

import numpy as np

from ..metrics import score
from ..patches import extract_patches

__all__ = ["transfer_predictions", "transfer_table"]


def transfer_predictions(model, ds, indices=None, batch_size: int = 4096) -> np.ndarray:
    """P(positive) from ``model`` for the samples ``indices`` (default: all) of ``ds`` (any robot's), from
    the model's own patch cut at the sample's pose (module docstring); NaN where that patch leaves the
    terrain (and, for every sample, outside ``indices``). Turn samples
    are read in the frame of their label (a clockwise turn's patch mirrored), as
    :meth:`~travlib.sim.dataset.Dataset.model_patches` reads them."""
    from ..errors import ModelError

    kind = ds.meta.get("label_kind")
    if kind is not None and kind != model.label_kind:
        raise ModelError(f"{model.kind} model predicts {model.label_kind!r}, dataset {ds.meta.get('name')!r} "
                         f"is labelled {kind!r}")
    terrains = ds.terrains()
    samples = ds.samples
    out = np.full(len(samples), np.nan)
    mirrored = ds.mirrored
    names = samples["terrain"].to_numpy()
    x, y, yaw = (samples[c].to_numpy(dtype=np.float64) for c in ("x_m", "y_m", "yaw_rad"))
    wanted = np.zeros(len(samples), bool)
    wanted[np.arange(len(samples)) if indices is None else np.asarray(indices)] = True
    for name in np.unique(names[wanted]):
        rows = np.flatnonzero((names == name) & wanted)
        for a in range(0, len(rows), batch_size):
            r = rows[a:a + batch_size]
            patches, valid = extract_patches(terrains[str(name)], x[r], y[r], yaw[r], model.patch)
            flip = mirrored[r]
            if flip.any():
                patches[flip] = patches[flip, ::-1, :]
            if valid.any():
                out[r[valid]] = model.predict_proba(patches[valid])
    return out


def transfer_table(models: dict, datasets: dict, *, balanced: bool = True, n_boot: int = 200, seed: int = 0):
    """Every model on every dataset: ``models`` and ``datasets`` keyed by robot name.

    Returns a :class:`pandas.DataFrame` indexed by (model robot, data robot) with ``n``, ``dropped``
    (samples of the view whose model patch leaves the terrain), ``acc``, ``auc``, ``auc_ci`` and
    ``auc_loss``: the right model's AUC on that data minus this model's (0 on the diagonal).
    ``balanced``: the class-balanced view of each dataset (Table I's protocol).
    """
    import pandas as pd

    from ._evaluate import evaluate

    rows = {}
    for data_robot, ds in datasets.items():
        idx = ds.indices(balanced=balanced, seed=seed)
        for model_robot, model in models.items():
            if model_robot == data_robot:
                row = evaluate(model, [ds], balanced=balanced, n_boot=n_boot, seed=seed)["datasets"]
                row = dict(next(iter(row.values())), dropped=0)
            else:
                p = transfer_predictions(model, ds, idx)[idx]
                ok = np.isfinite(p)
                groups = ds.samples["run_id"].to_numpy()[idx][ok]
                row = dict(score(ds.labels[idx][ok], p[ok], groups, n_boot=n_boot,
                                 rng=np.random.default_rng(seed)), dropped=int((~ok).sum()))
            keep = ("n", "dropped", "acc", "auc", "auc_ci")
            rows[(model_robot, data_robot)] = {k: row.get(k) for k in keep}
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index = pd.MultiIndex.from_tuples(table.index, names=["model of", "data of"])
    right = {d: table.loc[(d, d), "auc"] for d in datasets if (d, d) in table.index}
    table["auc_loss"] = [right.get(d, np.nan) - a if a is not None else np.nan
                         for (_, d), a in zip(table.index, table["auc"], strict=True)]
    return table
