"""Edge probabilities with planning semantics: the probability that a move of a plan succeeds.

Why
    The paper's label asks, of *every* pose of a 20 s run, whether the robot advances ``d`` within
    ``T``. A robot stopped at an obstacle keeps pushing and gives a negative every 1/20 s; a run's
    start is a transient; the calibration (:mod:`travlib.classify._calibration`) matches the
    natural mix of those poses. A planner multiplies edge probabilities along a path and asks
    something else: given that the robot *arrives* at the source pose the way a plan brings it
    there, does it cover the edge ahead? A planned robot arrives either driving (it covered the
    previous edge) or at rest after a turn in place; it never arrives already stuck.

Arrival poses (:func:`arrival_mask`)
    A sample is an *arrival* pose when the robot advanced more than ``d`` along its heading over
    the ``T`` before it (it was driving, the previous edge succeeded) or it is the first pose of
    its run (at rest, the robot's state after a turn in place). Stopped-before samples, the
    persistent negatives of a stuck robot, are not arrivals. On the paper-profile synthetic
    evaluation data 40 % of the samples are arrivals, 85 % of those traversable; of the others
    7 %.

The move probability (:func:`fit_planning_calibration`, :func:`apply_planning_calibration`)
    ``q = g(p)``, with ``p`` the model's calibrated P(traversable) and ``g`` a monotone map fitted
    by isotonic regression of the label of the arrival samples of the held-out terrains (the
    validation split, never the evaluation data) on ``p``. ``g`` is stored as knots
    ``(p_i, q_i)`` and applied by linear interpolation (constant beyond the end knots). Each
    block of the isotonic fit gets the Laplace estimate ``(k + 1) / (n + 2)`` of its ``k`` successes
    in ``n`` samples, so that no edge is certain (``q < 1``) and a block of few samples is pulled
    towards 1/2. The label is the paper's (``d`` within ``T``): an edge of the planning graph is
    0.18 m, 1.2 s of driving, the same scale.

Card (``card["planning"]``)
    ``method``, ``population``, ``label``, ``n`` (arrival samples), ``positive_fraction``,
    ``knots_p``, ``knots_q``, ``ece_before`` / ``ece_after`` (of ``p`` and of ``q`` on the arrival
    samples it was fitted on), ``fitted_on`` (held-out groups).
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from ..metrics import expected_calibration_error

__all__ = ["PLANNING_METHOD", "apply_planning_calibration", "arrival_flags", "arrival_mask",
           "dataset_arrivals", "fit_planning", "fit_planning_calibration", "move_proba", "planning_card"]

PLANNING_METHOD = ("isotonic regression of the label of arrival samples (moving over the previous T, or "
                   "at the start of their run) of the held-out terrains on the calibrated P; Laplace "
                   "estimate per block; linear between knots")


def arrival_mask(samples, horizon_s: float, threshold_m: float, sample_rate_hz: float) -> np.ndarray:
    """Whether each sample (a dataset's ``samples`` table) is an arrival pose (module docstring).

    A sample is an arrival when the sample ``T`` earlier in the same run has ``progress_m > d``
    (the robot covered ``d`` over the last ``T``), or when it is its run's first pose.
    """
    lag = int(round(horizon_s * sample_rate_hz))
    if lag < 1:
        raise ModelError(f"horizon {horizon_s} s at {sample_rate_hz} Hz is shorter than a sample")
    run = samples["run_id"].to_numpy()
    pose = samples["pose_index"].to_numpy(np.int64)
    progress = samples["progress_m"].to_numpy(np.float64)
    width = int(pose.max()) + 1 if len(pose) else 1
    key = run.astype(np.int64) * width + pose
    order = np.argsort(key, kind="stable")
    want = key - lag
    pos = np.searchsorted(key[order], want)
    pos = np.minimum(pos, len(key) - 1)
    found = (key[order][pos] == want) & (pose >= lag) if len(key) else np.zeros(0, bool)
    before = np.where(found, progress[order][pos], np.nan)
    with np.errstate(invalid="ignore"):
        return (pose == 0) | (before > threshold_m)


def _blocks(p: np.ndarray, fitted: np.ndarray, y: np.ndarray):
    """``(p_lo, p_hi, k, n)`` of each block of constant fitted value (``p`` sorted)."""
    cut = np.flatnonzero(np.diff(fitted) != 0) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [len(p)]])
    k = np.add.reduceat(y.astype(np.float64), starts)
    return p[starts], p[ends - 1], k, ends - starts


def fit_planning_calibration(p, y, *, min_block: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Knots ``(knots_p, knots_q)`` of the monotone map from ``p`` to the success rate of ``y`` (module
    docstring).

    A block of the isotonic fit with fewer than ``min_block`` samples absorbs the next one (the top
    block joins the one below), so that every knot rests on some data.
    """
    from sklearn.isotonic import IsotonicRegression

    p = np.asarray(p, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    ok = np.isfinite(p)
    p, y = p[ok], y[ok]
    if len(p) < 2 * min_block or y.all() or not y.any():
        raise ModelError(f"a planning calibration needs at least {2 * min_block} arrival samples of both "
                         f"classes, got {len(p)} ({int(y.sum())} traversable)")
    order = np.argsort(p, kind="stable")
    p, y = p[order], y[order]
    fitted = IsotonicRegression(increasing=True, out_of_bounds="clip").fit_transform(p, y.astype(float))
    merged: list[list[float]] = []  # [p_lo, p_hi, k, n]
    for block in zip(*_blocks(p, fitted, y), strict=True):
        if merged and merged[-1][3] < min_block:  # a block too small to rest on absorbs the next one
            merged[-1] = [merged[-1][0], block[1], merged[-1][2] + block[2], merged[-1][3] + block[3]]
        else:
            merged.append(list(block))
    if len(merged) > 1 and merged[-1][3] < min_block:  # the top block: into the one below
        last = merged.pop()
        merged[-1] = [merged[-1][0], last[1], merged[-1][2] + last[2], merged[-1][3] + last[3]]
    lo, hi, k, n = (np.asarray(c, dtype=np.float64) for c in zip(*merged, strict=True))
    q = np.maximum.accumulate((k + 1.0) / (n + 2.0))  # the smoothing must not break monotony
    centre = 0.5 * (lo + hi)
    return centre, q


def apply_planning_calibration(planning: dict, p) -> np.ndarray:
    """The move probability ``g(p)`` of a card's ``planning`` entry (NaN stays NaN)."""
    p = np.asarray(p, dtype=np.float64)
    out = np.interp(p, np.asarray(planning["knots_p"], float), np.asarray(planning["knots_q"], float))
    return np.where(np.isfinite(p), out, np.nan)


def planning_card(p, y, fitted_on, *, min_block: int = 50) -> dict:
    """The card's ``planning`` entry (module docstring) fitted on the calibrated ``p`` and labels ``y`` of
    arrival samples."""
    knots_p, knots_q = fit_planning_calibration(p, y, min_block=min_block)
    p = np.asarray(p, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    entry = {"method": PLANNING_METHOD, "population": "arrival samples of the held-out terrains",
             "label": "the paper's: advances more than d within T", "n": int(len(y)),
             "positive_fraction": float(y.mean()), "knots_p": [float(v) for v in knots_p],
             "knots_q": [float(v) for v in knots_q], "fitted_on": list(fitted_on)}
    q = apply_planning_calibration(entry, p)
    entry["ece_before"] = float(expected_calibration_error(y, p))
    entry["ece_after"] = float(expected_calibration_error(y, q))
    return entry


def _label_rule(meta: dict) -> tuple[float, float, float]:
    """``(T, d, sample rate)`` of a dataset's metadata (the label config's defaults where it is silent)."""
    from ..sim.labels import LabelConfig
    from ..sim.run_config import RunConfig

    config = meta.get("config") or {}
    labels, run = config.get("labels") or {}, config.get("run") or {}
    horizon = meta.get("horizon_s", labels.get("horizon_s", LabelConfig.horizon_s))
    threshold = meta.get("threshold_m", labels.get("threshold_m", LabelConfig.threshold_m))
    return float(horizon), float(threshold), float(run.get("sample_rate_hz", RunConfig.sample_rate_hz))


def dataset_arrivals(ds) -> np.ndarray:
    """Whether each sample of a straight-run :class:`~travlib.sim.dataset.Dataset` is an arrival pose
    (:func:`arrival_mask` with the dataset's own ``T``, ``d`` and sample rate)."""
    return arrival_mask(ds.samples, *_label_rule(ds.meta))


def arrival_flags(patchset) -> np.ndarray | None:
    """Whether each sample of a :class:`~travlib.classify._data.PatchSet` is an arrival pose
    (:func:`arrival_mask` with each dataset's own ``T``, ``d`` and sample rate); ``None`` when a
    dataset's samples do not say (no ``run_id``, ``pose_index`` or ``progress_m`` column)."""
    out = np.zeros(len(patchset), dtype=bool)
    for i, ds in enumerate(patchset.datasets):
        where = np.flatnonzero(patchset.ds_index == i)
        if len(where) == 0:
            continue
        if not {"run_id", "pose_index", "progress_m"} <= set(ds.samples.columns):
            return None
        out[where] = dataset_arrivals(ds)[patchset.rows[where]]
    return out


def fit_planning(model, split, *, progress: bool = False) -> dict | None:
    """The ``planning`` card entry of a fitted traversability ``model``: its calibrated P on the arrival
    samples of ``split.val_natural`` (the held-out terrains), and the map fitted on them.

    ``None`` for a turnability model, a split without 100 held-out arrival samples of both classes, or
    data whose samples do not tell arrivals (:func:`arrival_flags`).
    """
    if split.label_kind != "traversable" or len(split.val_natural) == 0:
        return None
    nat = split.val_natural
    flags = arrival_flags(nat)
    if flags is None:
        return None
    sel = np.flatnonzero(flags)
    y = nat.labels[sel]
    if len(sel) < 100 or y.all() or not y.any():
        return None
    p = np.concatenate([model.predict_proba(nat.patches(sel[a:a + 8192])) for a in range(0, len(sel), 8192)])
    return planning_card(p, y, split.val_groups)


def move_proba(model, p) -> np.ndarray:
    """The move probability (planning semantics) of calibrated P ``p`` of ``model``; ``p`` itself for a
    model whose card has no ``planning`` entry."""
    planning = (getattr(model, "card", None) or {}).get("planning")
    return np.asarray(p, dtype=np.float64) if not planning else apply_planning_calibration(planning, p)
