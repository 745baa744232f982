"""The classifiers beside the CNN: HOG + random forest (the paper's FB), geometry + logistic regression (GEO),
and the majority baseline (BL).

All three are fitted with scikit-learn and stored as plain arrays (no pickle): the forest as its
trees' node arrays, evaluated by :func:`_forest_proba` exactly as scikit-learn does (float32
features, ``x <= threshold`` goes left, leaf class fractions averaged over trees); the
logistic regression as its standardisation and coefficients. Prediction always runs through
these arrays, so a saved and reloaded model gives identical probabilities.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ._base import Model, ModelError, register_kind
from ._data import SplitConfig
from ._features import GeometryConfig, HogConfig, geometric_features, hog_features
from ._metrics import accuracy, auc, expected_calibration_error


def _class_weight(split) -> str | None:
    return "balanced" if split.config.balance == "weights" else None


def _fit_card(model: Model, split, t0: float) -> dict:
    """Card with validation metrics of a fitted non-CNN model."""
    metrics, calibration = {}, None
    val = split.val
    if len(val):
        p = _batched(model._predict, val)
        metrics = {"val": {"n": len(val), "acc": accuracy(val.labels, p), "auc": auc(val.labels, p)}}
        calibration = {"method": "none",
                       "val_ece": expected_calibration_error(val.labels, p, weights=val.weights)}
    return model._make_card(split, metrics, calibration, None, time.perf_counter() - t0)


def _adopt(model: Model, split) -> None:
    model.label_kind = split.label_kind
    model.robot = split.robot


def _batched(fn, patchset, batch: int = 8192) -> np.ndarray:
    n = len(patchset)
    parts = [fn(patchset.patches(np.arange(a, min(a + batch, n)))) for a in range(0, n, batch)]
    return np.concatenate(parts) if parts else np.zeros((0,))


# =================================================================== HOG + RF
@dataclass(frozen=True)
class HogForestConfig:
    """HOG descriptor + random forest (the paper: 10 trees).

    Attributes
    ----------
    hog : HogConfig
    n_trees : int
    min_samples_leaf : int
    n_jobs : int
        Processes of the forest's fit.
    split : SplitConfig
    seed : int
    """

    hog: HogConfig = field(default_factory=HogConfig)
    n_trees: int = 10
    min_samples_leaf: int = 1
    n_jobs: int = 2
    split: SplitConfig = field(default_factory=SplitConfig)
    seed: int = 0


def _forest_proba(x: np.ndarray, trees: list[dict]) -> np.ndarray:
    """P(class 1) of features ``x`` averaged over trees given as node arrays."""
    x = np.asarray(x, dtype=np.float32)
    rows = np.arange(len(x))
    total = np.zeros(len(x), dtype=np.float64)
    for t in trees:
        node = np.zeros(len(x), dtype=np.int64)
        active = t["left"][node] >= 0
        while active.any():
            a = rows[active]
            nd = node[a]
            go_left = x[a, t["feature"][nd]] <= t["threshold"][nd]
            node[a] = np.where(go_left, t["left"][nd], t["right"][nd])
            active[a] = t["left"][node[a]] >= 0
        total += t["p1"][node]
    return total / max(len(trees), 1)


@register_kind
class HogForestModel(Model):
    """FB: HOG features (:func:`~travlib.classify.hog_features`) classified by a random forest."""

    kind = "hog-rf"
    config_class = HogForestConfig

    def __init__(self, config=None, **kwargs) -> None:
        super().__init__(config, **kwargs)
        self.trees: list[dict] = []

    def fit(self, split, progress: bool = True) -> HogForestModel:
        from sklearn.ensemble import RandomForestClassifier

        t0 = time.perf_counter()
        _adopt(self, split)
        cfg = self.config
        x = _batched(lambda p: hog_features(p, cfg.hog), split.train)
        y = split.train.labels
        forest = RandomForestClassifier(n_estimators=cfg.n_trees, min_samples_leaf=cfg.min_samples_leaf,
                                        class_weight=_class_weight(split), n_jobs=cfg.n_jobs,
                                        random_state=cfg.seed)
        forest.fit(x, y)
        classes = [bool(c) for c in forest.classes_]
        pos = classes.index(True) if True in classes else None
        self.trees = []
        for est in forest.estimators_:
            t = est.tree_
            v = t.value[:, 0, :]
            frac = v / np.maximum(v.sum(axis=1, keepdims=True), 1e-300)
            self.trees.append({"left": t.children_left.astype(np.int64),
                               "right": t.children_right.astype(np.int64),
                               "feature": np.maximum(t.feature, 0).astype(np.int64),
                               "threshold": t.threshold.astype(np.float64),
                               "p1": frac[:, pos] if pos is not None else np.zeros(len(v))})
        self.card = _fit_card(self, split, t0)
        self.card["features"] = {"name": "hog", "n_features": int(x.shape[1])}
        return self

    def _predict(self, patches: np.ndarray) -> np.ndarray:
        return _forest_proba(hog_features(patches, self.config.hog), self.trees)

    def _arrays(self) -> dict[str, np.ndarray]:
        out = {"n_trees": np.array(len(self.trees))}
        for i, t in enumerate(self.trees):
            out.update({f"tree{i}.{k}": v for k, v in t.items()})
        return out

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self.trees = [{k: arrays[f"tree{i}.{k}"] for k in ("left", "right", "feature", "threshold", "p1")}
                      for i in range(int(arrays["n_trees"]))]


# ============================================================ geometry + LR
@dataclass(frozen=True)
class GeometricConfig:
    """Geometric features (:func:`~travlib.classify.geometric_features`) + logistic regression.

    Attributes
    ----------
    geometry : GeometryConfig
    C : float
        Inverse L2 regularisation of the logistic regression.
    split : SplitConfig
    seed : int
    """

    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    C: float = 1.0
    split: SplitConfig = field(default_factory=SplitConfig)
    seed: int = 0


@register_kind
class GeometricModel(Model):
    """GEO: slope, step height and roughness under and ahead of the robot, by logistic regression."""

    kind = "geometric"
    config_class = GeometricConfig

    def __init__(self, config=None, **kwargs) -> None:
        super().__init__(config, **kwargs)
        self.mean = self.scale = self.coef = None
        self.intercept = 0.0

    def features(self, patches: np.ndarray) -> np.ndarray:
        return geometric_features(patches, self.config.geometry, self.patch)

    def fit(self, split, progress: bool = True) -> GeometricModel:
        from sklearn.linear_model import LogisticRegression

        t0 = time.perf_counter()
        _adopt(self, split)
        x = _batched(self.features, split.train)
        y = split.train.labels
        self.mean = x.mean(axis=0)
        self.scale = np.where(x.std(axis=0) > 1e-12, x.std(axis=0), 1.0)
        if y.all() or not y.any():
            self.coef = np.zeros(x.shape[1])
            self.intercept = 30.0 if y.all() else -30.0
        else:
            lr = LogisticRegression(C=self.config.C, class_weight=_class_weight(split), max_iter=2000)
            lr.fit((x - self.mean) / self.scale, y)
            sign = 1.0 if lr.classes_[1] else -1.0
            self.coef = sign * lr.coef_[0].astype(np.float64)
            self.intercept = float(sign * lr.intercept_[0])
        self.card = _fit_card(self, split, t0)
        from ._features import GEOMETRIC_FEATURES

        self.card["features"] = {"name": "geometric", "columns": list(GEOMETRIC_FEATURES),
                                 "coefficients_standardised": [float(c) for c in self.coef]}
        return self

    def _predict(self, patches: np.ndarray) -> np.ndarray:
        z = ((self.features(patches) - self.mean) / self.scale) @ self.coef + self.intercept
        return 1.0 / (1.0 + np.exp(-z))

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"mean": self.mean, "scale": self.scale, "coef": self.coef,
                "intercept": np.array(self.intercept)}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self.mean, self.scale, self.coef = arrays["mean"], arrays["scale"], arrays["coef"]
        self.intercept = float(arrays["intercept"])


# ================================================================= baseline
@dataclass(frozen=True)
class BaselineConfig:
    """The majority baseline: scikit-learn's ``DummyClassifier(strategy="most_frequent")``.

    Its split defaults to the natural class mix (``balance="none"``): on a balanced view the
    most frequent class would be a tie.
    """

    split: SplitConfig = field(default_factory=lambda: SplitConfig(balance="none"))
    seed: int = 0


@register_kind
class BaselineModel(Model):
    """BL: always the most frequent class of the training set (P = 1 or 0)."""

    kind = "baseline"
    config_class = BaselineConfig

    def __init__(self, config=None, **kwargs) -> None:
        super().__init__(config, **kwargs)
        self.p_positive = 0.5

    def fit(self, split, progress: bool = True) -> BaselineModel:
        from sklearn.dummy import DummyClassifier

        t0 = time.perf_counter()
        _adopt(self, split)
        y = split.train.labels
        if len(y) == 0:
            raise ModelError("the training split is empty")
        dummy = DummyClassifier(strategy="most_frequent").fit(np.zeros((len(y), 1)), y)
        proba = dummy.predict_proba(np.zeros((1, 1)))[0]
        self.p_positive = float(proba[list(dummy.classes_).index(True)]) if True in dummy.classes_ else 0.0
        self.card = _fit_card(self, split, t0)
        return self

    def _predict(self, patches: np.ndarray) -> np.ndarray:
        return np.full(len(patches), self.p_positive, dtype=np.float64)

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"p_positive": np.array(self.p_positive)}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self.p_positive = float(arrays["p_positive"])
