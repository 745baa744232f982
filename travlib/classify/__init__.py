"""Traversability and turnability classifiers (paper, Sec. III-C): models, training, evaluation.

Public API
----------
Models (one interface, chosen by name in :data:`MODEL_KINDS`)
    ``cnn`` (:class:`CNNModel`, the paper's CNN :class:`TraversabilityNet`), ``turn-cnn``
    (the same on turn-in-place data), ``hog-rf`` (HOG + random forest, the paper's FB),
    ``geometric`` (slope, step, roughness + logistic regression), ``baseline`` (majority
    class). :func:`make_model`, :func:`train_model`, ``model.fit(split)``,
    ``model.predict_proba(patches)``, :func:`save_model` / ``model.save``,
    :func:`load_model`, :func:`shipped_model`; :class:`ModelError` for bad files and
    mismatches. ``model.raw_proba`` (before calibration), ``model.proba_pair``.
Calibration
    :data:`CALIBRATIONS` (``"natural"``, the default: temperature and bias fitted on the natural
    class mix of the validation split; ``"balanced-temperature"``; ``"none"``), see
    :mod:`travlib.classify._calibration`; :func:`fit_temperature_bias`, :func:`shift_prior`.
Planning semantics
    :func:`move_proba` (P that a move of a plan succeeds, from the calibrated P and the card's
    ``planning`` entry), :func:`fit_planning`, :func:`arrival_mask` (the samples a planned robot can
    be in: driving, or at rest after a turn), :func:`patch_relief_m` and :func:`smooth_relief_m` (smooth
    patches get their own map), :func:`rest_mask` (a run's first pose: starts from rest get their own
    map too), :func:`ahead_relief_m` and :func:`ahead_region_m` (starts from rest whose ground ahead is
    clear, and gentle: :data:`AHEAD_TILT_MAX_DEG`, get theirs), :func:`stratum_mask` (where a stratum's map
    applies), see :mod:`travlib.classify._planning`.
Data
    :class:`SplitConfig`, :func:`make_split` (balance, validation held out by terrain or
    run), :func:`resolve_dataset`.
Evaluation
    :func:`evaluate` (ACC, AUC with bootstrap intervals over runs, ECE, per dataset),
    :func:`calibration_table` (ECE and mean P before and after calibration, natural and balanced),
    :func:`calibration_alternatives` (every calibration method of the models' cards),
    :func:`check_targets` / :func:`missed_targets` (the issue's targets, and the evidence behind
    each miss), :func:`compare_models` (two models' AUCs and whether their intervals separate),
    :data:`PAPER_TABLE_I`, :data:`PAPER_TURNABILITY`, :func:`bars_test` (the Bars test in
    simulation), :func:`train_suite` (every model of chapter 5); the metrics of
    :mod:`travlib.metrics` (:func:`score`, :func:`expected_calibration_error`,
    :func:`reliability_curve`, :func:`fit_temperature`).
Plots
    :func:`plot_training_curves`, :func:`plot_roc`, :func:`plot_reliability`,
    :func:`plot_patch_gallery`, :func:`plot_bars_test` (take and return Axes).
Features
    :func:`hog_features` / :class:`HogConfig`, :func:`geometric_features` /
    :data:`GEOMETRIC_FEATURES`.

Imports: :mod:`travlib.sim` (datasets and their specs, the Bars test's runs), :mod:`travlib.metrics`
and the modules below the stages (patches, sources, cache, config, profiles, plot, errors); never
mapping, plan or recorded, which use it.
"""

from .._lazy import lazy_face

# Names are imported on first use (PEP 562): the command line's parser (travlib --help) and
# the stages that need one name do not load torch and scikit-learn for the others. MODEL_KINDS
# comes through _files, which imports (and so registers) every kind.
_EXPORTS = {
    "..errors": ("ModelError",),
    "..metrics": ("accuracy", "auc", "bootstrap_ci", "expected_calibration_error", "fit_temperature",
                  "fit_temperature_bias", "logit", "reliability_curve", "score", "shift_prior", "sigmoid"),
    "._bars": ("bars_cases", "bars_test", "find_bars"),
    "._base": ("Model",),
    "._calibration": ("CALIBRATIONS",),
    "._classic": ("BaselineConfig", "BaselineModel", "GeometricConfig", "GeometricModel",
                  "HogForestConfig", "HogForestModel"),
    "._cnn": ("CNNConfig", "CNNModel", "TurnCNNConfig", "TurnCNNModel"),
    "._data": ("SplitConfig", "TrainingSplit", "make_split", "resolve_dataset"),
    "._evaluate": ("PAPER_TABLE_I", "PAPER_TURNABILITY", "TABLE_I_DATASETS", "calibration_alternatives",
                   "calibration_table", "check_targets", "compare_models", "evaluate", "evaluation_table",
                   "missed_targets", "pooled_scores", "predict_dataset", "table_i"),
    "._features": ("GEOMETRIC_FEATURES", "GeometryConfig", "HogConfig", "describe_patches",
                   "geometric_features", "hog_features"),
    "._transfer": ("transfer_predictions", "transfer_table"),
    "._files": ("MODEL_KINDS", "SHIPPED_FILES", "load_model", "make_model", "model_class", "save_model",
                "shipped_file", "shipped_model", "shipped_model_path", "shipped_robots"),
    "._net": ("TraversabilityNet",),
    "._planning": ("AHEAD_TILT_MAX_DEG", "ahead_region_m", "ahead_relief_m", "apply_planning_calibration",
                   "arrival_flags", "arrival_mask", "dataset_arrivals", "fit_planning", "move_proba",
                   "patch_relief_m", "rest_mask", "smooth_relief_m", "stratum_mask"),
    "._plot": ("plot_bars_test", "plot_patch_gallery", "plot_reliability", "plot_roc",
               "plot_training_curves"),
    "._train": ("FEATURE_MODEL_SAMPLES", "SUITE", "train_model", "train_suite", "training_config"),
}
__getattr__, __dir__, __all__ = lazy_face(__name__, _EXPORTS, globals())
