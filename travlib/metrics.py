"""Scores of predicted probabilities: ACC, AUC, bootstrap intervals over runs, calibration,
proportions (numpy; scikit-learn for the AUC). Used by the classifiers (:mod:`travlib.classify`,
which re-exports them) and by the plan checks (:mod:`travlib.plan`).

* :func:`score`: ACC (threshold 0.5) and AUC (scikit-learn) with 95 % intervals from a
  bootstrap **over runs** (whole runs are resampled with replacement: the samples of a run
  are consecutive, strongly correlated poses, so resampling samples would give intervals
  far too narrow), plus the expected calibration error. A set with a single class has
  ``auc = None`` and an ``auc_note`` saying why.
* :func:`expected_calibration_error`, :func:`reliability_curve`: equal-width bins of the
  predicted P(positive); ECE = sum over bins of (bin share) x |observed positive rate -
  mean prediction|.
* :func:`fit_temperature`: temperature scaling (Guo et al., 2017) of a two-logit network,
  ``p = softmax(z / T)[1] = sigmoid((z1 - z0) / T)``, ``T`` minimising the log loss.
* :func:`fit_temperature_bias`: Platt scaling written as a temperature and a bias,
  ``p = sigmoid(margin / T + b)``: the bias moves the class prior, which a temperature alone
  cannot (a model trained on a 50/50 view, calibrated on the natural class mix).
* :func:`shift_prior`: Bayes' rule for a change of class prior, ``logit p' = logit p +
  logit(to) - logit(from)``.
* :func:`wilson_interval`: the Wilson score interval of a proportion (plan checks' arrival rates).
"""

from __future__ import annotations

import numpy as np

#: Bins of the reliability diagram and of the ECE.
N_BINS = 10


def _rng(rng):
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def accuracy(y: np.ndarray, p: np.ndarray, weights: np.ndarray | None = None) -> float:
    """Fraction of samples whose thresholded prediction ``p > 0.5`` equals the label."""
    hit = (np.asarray(p) > 0.5) == np.asarray(y, dtype=bool)
    return float(np.average(hit, weights=weights)) if len(hit) else float("nan")


def auc(y: np.ndarray, p: np.ndarray, weights: np.ndarray | None = None) -> float | None:
    """Area under the ROC curve (scikit-learn); ``None`` when ``y`` holds a single class."""
    from sklearn.metrics import roc_auc_score

    y = np.asarray(y, dtype=bool)
    present = y if weights is None else y[np.asarray(weights) > 0]
    if present.all() or not present.any():
        return None
    return float(roc_auc_score(y, p, sample_weight=weights))


def probability_bin(p, n_bins: int = N_BINS) -> np.ndarray:
    """Index of the equal-width bin of ``[0, 1]`` each probability falls in (1 in the last bin), the
    bins of :func:`reliability_curve`."""
    return np.clip((np.asarray(p, dtype=np.float64) * n_bins).astype(int), 0, n_bins - 1)


def reliability_curve(y: np.ndarray, p: np.ndarray, n_bins: int = N_BINS,
                      weights: np.ndarray | None = None) -> dict:
    """Per equal-width bin of ``p``: mean prediction, observed positive rate and weight (count)."""
    y = np.asarray(y, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    w = np.ones_like(p) if weights is None else np.asarray(weights, dtype=np.float64)
    b = probability_bin(p, n_bins)
    count = np.bincount(b, weights=w, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_p = np.bincount(b, weights=w * p, minlength=n_bins) / count
        rate = np.bincount(b, weights=w * y, minlength=n_bins) / count
    return {"edges": np.linspace(0, 1, n_bins + 1), "mean_predicted": mean_p, "positive_rate": rate,
            "count": count}


def expected_calibration_error(y: np.ndarray, p: np.ndarray, n_bins: int = N_BINS,
                               weights: np.ndarray | None = None) -> float:
    """ECE of P(positive) over ``n_bins`` equal-width bins."""
    c = reliability_curve(y, p, n_bins, weights)
    total = c["count"].sum()
    if total <= 0:
        return float("nan")
    ok = c["count"] > 0
    return float(np.sum(c["count"][ok] * np.abs(c["positive_rate"][ok] - c["mean_predicted"][ok])) / total)


def single_class_note(y: np.ndarray) -> str | None:
    """Why the AUC is undefined (``None`` when both classes are present)."""
    y = np.asarray(y, dtype=bool)
    if len(y) == 0:
        return "no samples"
    if y.all() or not y.any():
        return f"every sample is {'positive' if y.all() else 'negative'}: ROC AUC needs both classes"
    return None


class RankedAUC:
    """AUC of fixed scores under changing sample weights, in O(N) per weighting.

    The scores are sorted once; for weights ``w`` the AUC is the Mann-Whitney statistic
    ``sum_pos w_i (W_neg below p_i + W_neg tied / 2) / (W_pos W_neg)``, which equals
    scikit-learn's weighted ``roc_auc_score``. Used by the bootstrap, where the weights are
    the number of times each sample's run was drawn.
    """

    def __init__(self, y: np.ndarray, p: np.ndarray) -> None:
        p = np.asarray(p, dtype=np.float64)
        self.order = np.argsort(p, kind="mergesort")
        ps = p[self.order]
        self.pos = np.asarray(y, dtype=np.float64)[self.order]
        self.tie = np.concatenate([[0], np.cumsum(ps[1:] != ps[:-1])]) if len(ps) else np.zeros(0, dtype=int)
        self.n_tie = int(self.tie[-1]) + 1 if len(ps) else 0

    def __call__(self, w: np.ndarray | None = None) -> float | None:
        w = np.ones(len(self.order)) if w is None else np.asarray(w, dtype=np.float64)[self.order]
        wp = np.bincount(self.tie, w * self.pos, self.n_tie)
        wn = np.bincount(self.tie, w * (1.0 - self.pos), self.n_tie)
        n_pos, n_neg = wp.sum(), wn.sum()
        if n_pos <= 0 or n_neg <= 0:
            return None
        below = np.cumsum(wn) - wn
        return float(np.sum(wp * (below + 0.5 * wn)) / (n_pos * n_neg))


def _interval(values: list[float], level: float):
    if not values:
        return None
    a = (1 - level) / 2
    lo, hi = np.quantile(values, [a, 1 - a])
    return [float(lo), float(hi)]


def bootstrap_ci(y, p, groups, metric, n_boot: int = 1000, level: float = 0.95, rng=None):
    """Percentile interval of ``metric`` under a bootstrap of whole groups (runs).

    Each replicate draws as many groups as there are, with replacement; a sample's weight is
    the number of times its group was drawn. ``metric`` is ``"acc"``, ``"auc"`` or a function
    ``metric(y, p, weights) -> float | None``. Replicates where the metric is undefined (one
    class only) are skipped. Returns ``[lo, hi]`` or ``None`` (no defined replicate, or
    ``n_boot < 1``: no interval asked for).
    """
    if int(n_boot) < 1:
        return None
    rng = _rng(rng)
    y = np.asarray(y, dtype=bool)
    _, inverse = np.unique(np.asarray(groups), return_inverse=True)
    n_groups = int(inverse.max()) + 1 if len(inverse) else 0
    if n_groups == 0:
        return None
    if metric == "acc":  # per-group sums: O(groups) per replicate
        hits = np.bincount(inverse, (np.asarray(p) > 0.5) == y, n_groups)
        sizes = np.bincount(inverse, minlength=n_groups).astype(np.float64)
        draws = np.stack([np.bincount(rng.integers(0, n_groups, n_groups), minlength=n_groups)
                          for _ in range(int(n_boot))])
        return _interval(list((draws @ hits) / (draws @ sizes)), level)
    if metric == "auc":
        ranked = RankedAUC(y, p)
        metric = lambda _y, _p, w: ranked(w)  # noqa: E731
    values = []
    for _ in range(int(n_boot)):
        draws = np.bincount(rng.integers(0, n_groups, n_groups), minlength=n_groups)
        v = metric(y, p, draws[inverse].astype(np.float64))
        if v is not None and np.isfinite(v):
            values.append(v)
    return _interval(values, level)


def score(y, p, groups, n_boot: int = 1000, rng=None) -> dict:
    """``n, runs, positive_fraction, acc, auc, acc_ci, auc_ci, ece``; ``auc_note`` when AUC is undefined."""
    rng = _rng(rng)
    y = np.asarray(y, dtype=bool)
    p = np.asarray(p, dtype=np.float64)
    empty = len(y) == 0
    out = {"n": int(len(y)), "runs": 0 if empty else int(len(np.unique(np.asarray(groups)))),
           "positive_fraction": None if empty else float(y.mean()),
           "acc": None if empty else accuracy(y, p), "auc": auc(y, p),
           "acc_ci": None if empty else bootstrap_ci(y, p, groups, "acc", n_boot, rng=rng),
           "auc_ci": None, "ece": None if empty else expected_calibration_error(y, p)}
    note = single_class_note(y)
    if note is None:
        out["auc_ci"] = bootstrap_ci(y, p, groups, "auc", n_boot, rng=rng)
    else:
        out["auc_note"] = note
    return out


def fit_temperature(margin: np.ndarray, y: np.ndarray, weights: np.ndarray | None = None,
                    bounds=(0.05, 20.0)) -> float:
    """The temperature ``T`` minimising the log loss of ``sigmoid(margin / T)`` (``margin = z1 - z0``).

    Returns 1.0 when ``y`` holds a single class (nothing to calibrate against).
    """
    from scipy.optimize import minimize_scalar

    m = np.asarray(margin, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    if single_class_note(y) is not None:
        return 1.0
    w = np.ones_like(m) if weights is None else np.asarray(weights, dtype=np.float64)
    s = np.where(y, 1.0, -1.0)

    def nll(log_t: float) -> float:
        return float(np.sum(w * np.logaddexp(0.0, -s * m / np.exp(log_t))) / w.sum())

    res = minimize_scalar(nll, bounds=np.log(bounds), method="bounded", options={"xatol": 1e-4})
    return float(np.exp(res.x))


def fit_temperature_bias(margin: np.ndarray, y: np.ndarray, weights: np.ndarray | None = None,
                         bounds=(1e-3, 1e3)) -> tuple[float, float]:
    """``(T, b)`` minimising the log loss of ``sigmoid(margin / T + b)`` (Platt scaling).

    As in Platt (1999) the targets are ``(N+ + 1) / (N+ + 2)`` for positives and ``1 / (N- + 2)``
    for negatives instead of 1 and 0, so a separable validation set does not drive ``T`` to 0
    (it changes nothing measurable on thousands of samples). The loss is convex in
    ``(1 / T, b)``; it is minimised with ``1 / T`` kept within ``1 / bounds``. Returns
    ``(1.0, 0.0)`` when ``y`` holds a single class (nothing to calibrate against).
    """
    from scipy.optimize import minimize

    m = np.asarray(margin, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    if single_class_note(y) is not None:
        return 1.0, 0.0
    w = np.ones_like(m) if weights is None else np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    target = np.where(y, (n_pos + 1.0) / (n_pos + 2.0), 1.0 / (n_neg + 2.0))

    def loss(params):
        a, b = params
        z = a * m + b
        # cross-entropy against the targets: t softplus(-z) + (1 - t) softplus(z); d/dz = sigmoid(z) - t
        value = np.sum(w * (target * np.logaddexp(0.0, -z) + (1.0 - target) * np.logaddexp(0.0, z)))
        g = w * (sigmoid(z) - target)
        return float(value), np.array([np.sum(g * m), np.sum(g)])

    lo, hi = sorted((1.0 / bounds[1], 1.0 / bounds[0]))
    res = minimize(loss, np.array([np.clip(1.0, lo, hi), 0.0]), jac=True, method="L-BFGS-B",
                   bounds=[(lo, hi), (None, None)], options={"ftol": 1e-14, "gtol": 1e-10, "maxiter": 500})
    a, b = res.x
    return float(1.0 / a), float(b)


def logit(p: np.ndarray) -> np.ndarray:
    """``log(p / (1 - p))`` in float64 (infinite at 0 and 1)."""
    p = np.asarray(p, dtype=np.float64)
    with np.errstate(divide="ignore"):
        return np.log(p) - np.log1p(-p)


def sigmoid(z: np.ndarray) -> np.ndarray:
    """``1 / (1 + exp(-z))`` in float64, without overflow warnings."""
    z = np.asarray(z, dtype=np.float64)
    return np.exp(-np.logaddexp(0.0, -z))


def shift_prior(p: np.ndarray, from_positive: float, to_positive: float) -> np.ndarray:
    """Probabilities calibrated for a positive-class prior ``from_positive`` moved to ``to_positive``.

    Bayes' rule with the class-conditional distributions unchanged: the log odds move by
    ``logit(to_positive) - logit(from_positive)``. ``shift_prior(p, 0.5, pi)`` is what a model
    trained on a balanced view should say where a fraction ``pi`` of the samples is positive.
    """
    shift = float(logit(to_positive) - logit(from_positive))
    return sigmoid(logit(p) + shift)


def wilson_interval(k, n, z: float = 1.96) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of a proportion ``k / n`` (arrays; NaN where ``n = 0``)."""
    k, n = np.asarray(k, dtype=np.float64), np.asarray(n, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        den = 1 + z**2 / n
        centre = (p + z**2 / (2 * n)) / den
        half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / den
        lo, hi = np.clip(centre - half, 0, 1), np.clip(centre + half, 0, 1)
        return np.fmin(lo, p), np.fmax(hi, p)              # p itself inside, whatever the rounding
