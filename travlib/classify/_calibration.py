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
        natural samples of the validation split (every sample of the held-out terrains or
        runs, :attr:`~travlib.classify._data.TrainingSplit.val_natural`), their two classes
        weighted so that the positive fraction is that of **all** the training data's samples
        (:attr:`~travlib.classify._data.TrainingSplit.natural_positive_fraction`). The held-out
        terrains are needed for the shape of the calibration (the network is over-confident on
        the terrains it trained on), but they are a few terrains, whose own class mix is a
        noisy estimate of the prior: on the default profile's data, 4 held-out terrains were
        50 % traversable, all 30 training terrains 57 % and the 10 evaluation terrains 56 %.
        The class labels of all training samples estimate it better (no model output is
        involved, so using the training terrains costs nothing).
    ``"natural-validation"``
        The same without the weights: the held-out samples' own class mix.
    ``"balanced-temperature"``
        ``p = sigmoid(score / T)``, ``T`` minimising the log loss on the validation split in the
        training view (balanced): calibrated for a 50/50 prior (the previous default, kept for
        comparison).
    ``"none"``
        The raw probabilities.

``score`` is the kind's log odds before calibration: the CNN's logit margin ``z1 - z0``, the
logistic regression's linear term, the smoothed log odds of the forest's vote fraction.

Card (``card["calibration"]``, :func:`calibrate`)
    ``method`` (text), ``mode`` (one of :data:`CALIBRATIONS`), ``temperature``, ``bias``,
    ``validation`` (``natural`` / ``balanced``: samples and positive fraction of each view),
    ``training_positive_fraction`` (of all the training datasets' samples: the prior of ``"natural"``),
    ``ece`` (``natural`` / ``balanced``: ``before`` and ``after``), ``alternatives`` (``T``,
    ``b`` and the ECE after calibration of every method, fitted on the same samples, for
    comparison), and ``val_ece_before`` / ``val_ece_after`` on the view the calibration was
    fitted on (natural for ``"none"``).
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from ..metrics import (
    accuracy,
    auc,
    expected_calibration_error,
    fit_temperature,
    fit_temperature_bias,
    sigmoid,
)
from ._data import prior_weights

#: Calibration methods (module docstring).
CALIBRATIONS = ("natural", "natural-validation", "balanced-temperature", "none")

_METHOD_TEXT = {
    "natural": "temperature and bias (Platt scaling) on every sample of the validation split, its classes "
               "weighted to the natural class mix of all training samples",
    "natural-validation": "temperature and bias (Platt scaling) on every sample of the validation split "
                          "(its own class mix)",
    "balanced-temperature": "temperature scaling on the validation split in the training view (balanced)",
    "none": "none",
}


def check_calibration(name: str, where: str) -> None:
    """Raise :class:`ModelError` unless ``name`` is one of :data:`CALIBRATIONS`."""
    if name not in CALIBRATIONS:
        raise ModelError(f"unknown {where}.calibration {name!r}; choose one of {', '.join(CALIBRATIONS)}")


def _views(split) -> dict:
    """``{"natural": (sel, y, w), "balanced": (sel, y, w)}``: positions in ``split.val_natural`` (the order
    of the scores), labels and weights (``None``: unit) of the validation split's two views."""
    return {"natural": (slice(None), split.val_natural.labels, None),
            "balanced": (split.val_in_natural, split.val.labels, split.val_balanced_weights())}


def fit_calibration(method: str, split, score_natural: np.ndarray) -> tuple[float, float]:
    """``(T, b)`` of ``method`` from the raw scores of ``split.val_natural``'s samples (in its order)."""
    check_calibration(method, "config")
    if method == "none" or len(split.val_natural) == 0:
        return 1.0, 0.0
    score = np.asarray(score_natural, dtype=np.float64)
    if method == "balanced-temperature":
        sel, y, w = _views(split)["balanced"]
        return fit_temperature(score[sel], y, w), 0.0
    y = split.val_natural.labels
    w = prior_weights(y, split.natural_positive_fraction) if method == "natural" else None
    return fit_temperature_bias(score, y, w)


def apply_calibration(temperature: float, bias: float, score: np.ndarray, p_raw: np.ndarray | None = None):
    """``sigmoid(score / T + b)``; ``p_raw`` itself (when given) for the identity ``T = 1, b = 0``."""
    if p_raw is not None and temperature == 1.0 and bias == 0.0:
        return np.asarray(p_raw, dtype=np.float64)
    return sigmoid(np.asarray(score, dtype=np.float64) / temperature + bias)


def calibrate(method: str, split, score: np.ndarray | None, p_raw: np.ndarray | None = None):
    """Fit the calibration ``method`` on the validation split and describe it for the card.

    ``score`` are the raw log odds of ``split.val_natural``'s samples (``None`` for a kind that is not
    calibrated: ``method`` must then be ``"none"``), ``p_raw`` their raw P (default ``sigmoid(score)``).
    Returns ``(T, b, p, card)``: the fitted temperature and bias, the calibrated P of
    ``val_natural`` and the card's ``calibration`` entry (module docstring), whose ``alternatives``
    give ``T``, ``b`` and the ECE after each method of :data:`CALIBRATIONS` on the same validation
    samples (for comparison; ``None`` when ``score`` is).
    """
    check_calibration(method, "config")
    if p_raw is None:
        p_raw = sigmoid(score)
    views = _views(split)

    def ece(p):
        return {v: None if len(y) == 0 else expected_calibration_error(y, p[sel], weights=w)
                for v, (sel, y, w) in views.items()}

    alternatives = None
    if score is not None:
        alternatives = {}
        for m in CALIBRATIONS:
            t, b = fit_calibration(m, split, score)
            q = apply_calibration(t, b, score, p_raw)
            alternatives[m] = {"temperature": t, "bias": b, "ece_after": ece(q)}
    elif method != "none":
        raise ModelError(f"calibration {method!r} needs the model's raw scores")
    t, b = (alternatives[method]["temperature"], alternatives[method]["bias"]) if alternatives else (1.0, 0.0)
    p = apply_calibration(t, b, score, p_raw) if score is not None else np.asarray(p_raw, dtype=np.float64)
    before, after = ece(p_raw), ece(p)
    card = {"method": _METHOD_TEXT[method], "mode": method, "temperature": float(t), "bias": float(b),
            "validation": {v: {"n": len(y), "positive_fraction": None if len(y) == 0
                               else float(np.average(y, weights=w))} for v, (_, y, w) in views.items()},
            "training_positive_fraction": split.natural_positive_fraction,
            "ece": {v: {"before": before[v], "after": after[v]} for v in views},
            "alternatives": alternatives}
    fitted = "balanced" if method == "balanced-temperature" else "natural"
    card["val_ece_before"], card["val_ece_after"] = before[fitted], after[fitted]
    return t, b, p, card


def validation_metrics(split, p_natural: np.ndarray) -> dict:
    """``{"val": ..., "val_natural": ...}``: ``n, positive_fraction, acc, auc`` of the calibrated P on the
    validation split's balanced (training-view) and natural samples."""
    views = _views(split)
    out = {}
    for key, view in (("val", "balanced"), ("val_natural", "natural")):
        sel, y, w = views[view]
        p = p_natural[sel]
        empty = len(y) == 0
        out[key] = {"n": len(y), "positive_fraction": None if empty else float(np.average(y, weights=w)),
                    "acc": None if empty else accuracy(y, p, w), "auc": auc(y, p, w)}
    return out
