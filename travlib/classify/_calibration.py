"""Calibration of a classifier's probabilities on the validation split, for the class prior it will meet.

Why
    The models train on the class-balanced view (50/50), so their raw probabilities are those of
    a world where half the patches are traversable. The robot (and the planner, which multiplies
    edge probabilities along a path) meets the natural class mix. A temperature rescales the
    log odds but keeps ``P = 0.5`` where it was: it cannot move a prior. A temperature and a
    bias (Platt scaling) can.

Methods (the ``calibration`` field of every calibratable kind's config)
    ``"natural"`` (default)
        ``p = sigmoid(score / T + b)`` with ``T`` and ``b`` minimising the log loss on the
        **natural class mix** of the validation split (every sample of the held-out terrains
        or runs, :attr:`~travlib.classify._data.TrainingSplit.val_natural`).
    ``"balanced-temperature"``
        ``p = sigmoid(score / T)``, ``T`` minimising the log loss on the validation split in the
        training view (balanced): calibrated for a 50/50 prior (the previous default, kept for
        comparison).
    ``"none"``
        The raw probabilities.

``score`` is the kind's log odds before calibration: the CNN's logit margin ``z1 - z0``, the
logistic regression's linear term, the smoothed log odds of the forest's vote fraction.

Card (``card["calibration"]``, :func:`calibration_card`)
    ``method`` (text), ``mode`` (one of :data:`CALIBRATIONS`), ``temperature``, ``bias``,
    ``validation`` (``natural`` / ``balanced``: samples and positive fraction of each view),
    ``ece`` (``natural`` / ``balanced``: ``before`` and ``after``), and ``val_ece_before`` /
    ``val_ece_after`` on the view the calibration was fitted on (natural for ``"none"``).
"""

from __future__ import annotations

import numpy as np

from ._base import ModelError
from ._metrics import accuracy, auc, expected_calibration_error, fit_temperature, fit_temperature_bias

#: Calibration methods (module docstring).
CALIBRATIONS = ("natural", "balanced-temperature", "none")

_METHOD_TEXT = {
    "natural": "temperature and bias (Platt scaling) on the natural class mix of the validation split",
    "balanced-temperature": "temperature scaling on the validation split in the training view (balanced)",
    "none": "none",
}


def check_calibration(name: str, where: str) -> None:
    """Raise :class:`ModelError` unless ``name`` is one of :data:`CALIBRATIONS`."""
    if name not in CALIBRATIONS:
        raise ModelError(f"unknown {where}.calibration {name!r}; choose one of {', '.join(CALIBRATIONS)}")


def _views(split, score_natural: np.ndarray):
    """``{"natural": (score, y, w), "balanced": (score, y, w)}`` of the validation split."""
    nat = split.val_natural
    pos = split.val.locate(nat)
    return {"natural": (np.asarray(score_natural, dtype=np.float64), nat.labels, nat.weights),
            "balanced": (np.asarray(score_natural, dtype=np.float64)[pos], split.val.labels,
                         split.val_balanced_weights())}


def fit_calibration(method: str, split, score_natural: np.ndarray) -> tuple[float, float]:
    """``(T, b)`` of ``method`` from the raw scores of ``split.val_natural``'s samples (in its order)."""
    check_calibration(method, "config")
    if method == "none" or len(split.val_natural) == 0:
        return 1.0, 0.0
    views = _views(split, score_natural)
    if method == "natural":
        return fit_temperature_bias(*views["natural"])
    s, y, w = views["balanced"]
    return fit_temperature(s, y, w), 0.0


def calibration_card(method: str, temperature: float, bias: float, split, p_raw: np.ndarray,
                     p_calibrated: np.ndarray, **extra) -> dict:
    """The card's ``calibration`` entry (module docstring) from the raw and calibrated P of
    ``split.val_natural``'s samples."""
    nat = split.val_natural
    pos = split.val.locate(nat)
    w_bal = split.val_balanced_weights()
    views = {"natural": (slice(None), nat.labels, None), "balanced": (pos, split.val.labels, w_bal)}
    card = {"method": _METHOD_TEXT[method], "mode": method, "temperature": float(temperature),
            "bias": float(bias), "validation": {}, "ece": {}}
    for view, (sel, y, w) in views.items():
        n = len(y)
        card["validation"][view] = {
            "n": n, "positive_fraction": None if n == 0 else float(np.average(y, weights=w))}
        card["ece"][view] = {
            "before": None if n == 0 else expected_calibration_error(y, p_raw[sel], weights=w),
            "after": None if n == 0 else expected_calibration_error(y, p_calibrated[sel], weights=w)}
    fitted = "balanced" if method == "balanced-temperature" else "natural"
    card["val_ece_before"] = card["ece"][fitted]["before"]
    card["val_ece_after"] = card["ece"][fitted]["after"]
    card.update(extra)
    return card


def validation_metrics(split, p_natural: np.ndarray) -> dict:
    """``{"val": ..., "val_natural": ...}``: ``n, positive_fraction, acc, auc`` of the calibrated P on the
    validation split's balanced (training-view) and natural samples."""
    nat = split.val_natural
    pos = split.val.locate(nat)
    out = {}
    for key, (p, y, w) in {"val": (p_natural[pos], split.val.labels, split.val_balanced_weights()),
                           "val_natural": (p_natural, nat.labels, None)}.items():
        empty = len(y) == 0
        out[key] = {"n": len(y), "positive_fraction": None if empty else float(np.average(y, weights=w)),
                    "acc": None if empty else accuracy(y, p, w), "auc": auc(y, p, w)}
    return out
