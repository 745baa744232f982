"""Training a model of a named kind on named datasets, through the cache.

:func:`train_model` resolves the datasets (folders or named datasets of the profile),
splits them (:func:`~travlib.classify._data.make_split`), fits the model and stores it in
the cache entry ``$TRAVLIB_CACHE/model/<hash>/model.npz``, keyed by the kind, its config
(seed included) and the datasets' spec and terrain hashes: a second call (a second book
build) loads the stored model instead of training again.
"""

from __future__ import annotations

from pathlib import Path

from ..cache import cached
from ._base import FORMAT_VERSION, Model
from ._data import check_same_kind, make_split, resolve_dataset
from ._files import load_model, make_model

MODEL_FILE = "model.npz"

#: Version of the training procedure, in the cache key: raised when training or calibration changes what
#: a config produces (3: calibration for the natural class mix of the training data, fitted on every
#: sample of the held-out groups; cards with both validation views; 4: the planning-semantics map of
#: traversability models in ``card["planning"]``, turn patches in the frame of a counter-clockwise turn;
#: 5: the planning map's own map of smooth patches, ``card["planning"]["smooth"]``; 6: its own map of
#: starts from rest, ``card["planning"]["from_rest"]``; 7: its own map of starts from rest with clear
#: ground ahead, ``card["planning"]["clear_ahead"]``; 8: that ground gentle too, its plane tilted at most
#: ``AHEAD_TILT_MAX_DEG``, and the map then applies at every P).
PROCEDURE_VERSION = 8


def datasets_key(datasets) -> list[dict]:
    """What identifies training data in a cache key: each dataset's name, spec hash, terrains and size."""
    return [{"name": ds.meta["name"], "config_hash": ds.meta["config_hash"],
             "terrains_sha256": ds.meta.get("terrains_sha256"), "samples": len(ds)} for ds in datasets]


#: Most training samples of the feature-based kinds, by profile (a seeded subset of the training split;
#: a profile or kind not listed trains on all). A 10-tree forest on 324 HOG features and a logistic
#: regression on 12 geometric features gain little beyond these, and HOG costs about 0.3 ms a patch.
FEATURE_MODEL_SAMPLES = {"default": {"hog-rf": 40_000, "geometric": 20_000}}

#: torch threads of the CNN kinds by profile (others: the config's 2). The smoke profile's few small
#: batches gain nothing from a second thread and lose much when the other core is busy (measured on 2
#: shared cores under load: 2,280 training samples/s with 1 thread, 670 with 2).
CNN_THREADS = {"smoke": 1}

#: Validation samples scored per epoch by profile (early stopping reads them; the default's 5k
#: are cheap, the paper profile's larger set makes the noisy validation loss steadier).
CNN_VAL_SAMPLES = {"paper": 20_000}


def training_config(kind: str, profile=None, **changes):
    """The default config of ``kind`` at the scale of ``profile`` (default: the current one).

    CNN kinds take their epochs from the profile (``cnn_epochs``, ``cnn_samples_per_epoch``;
    the turn-in-place datasets are small, so ``turn-cnn`` makes full passes, at most 5 times
    ``cnn_epochs`` and at most its config's ``max_epochs``; :data:`CNN_THREADS`); ``hog-rf`` and
    ``geometric`` train on at most :data:`FEATURE_MODEL_SAMPLES` samples of the profile (all at
    the paper profile, as the paper's FB); ``changes`` override fields of the config.
    """
    from dataclasses import replace

    from ..profiles import current_profile
    from ._cnn import CNNConfig
    from ._files import model_class

    p = profile or current_profile()
    cfg = model_class(kind).config_class()
    if isinstance(cfg, CNNConfig):
        if kind == "turn-cnn":  # full passes over a small dataset (one sample per run)
            cfg = replace(cfg, max_epochs=min(5 * p.cnn_epochs, cfg.max_epochs))
        else:
            cfg = replace(cfg, max_epochs=p.cnn_epochs, samples_per_epoch=p.cnn_samples_per_epoch)
        if p.name in CNN_THREADS:
            cfg = replace(cfg, threads=CNN_THREADS[p.name])
        if p.name in CNN_VAL_SAMPLES:
            cfg = replace(cfg, val_samples=CNN_VAL_SAMPLES[p.name])
    cap = FEATURE_MODEL_SAMPLES.get(p.name, {}).get(kind)
    if cap is not None:
        cfg = replace(cfg, max_train_samples=cap)
    return replace(cfg, **changes) if changes else cfg


def train_model(kind: str, datasets, config=None, *, progress: bool = True, cache: bool = True) -> Model:
    """Train (or load from the cache) a model of ``kind`` on ``datasets``.

    Parameters
    ----------
    kind : str
        A name of :data:`~travlib.classify.MODEL_KINDS`.
    datasets : Dataset, str, Path or a list of them
        Datasets, dataset folders or named datasets of the current profile.
    config : optional
        The kind's config (default: :func:`training_config` of the current profile).
    progress : bool
        Progress bars (tqdm, on stderr when it is a terminal) and per-epoch lines.
    cache : bool
        Use the cache (default); ``False`` always trains and stores nothing.
    """
    if not isinstance(datasets, (list, tuple)):
        datasets = [datasets]
    datasets = [resolve_dataset(d, progress=progress) for d in datasets]
    check_same_kind(datasets)
    config = training_config(kind) if config is None else config
    model = make_model(kind, config, label_kind=datasets[0].meta["label_kind"])

    def build(folder: Path) -> None:
        model.fit(make_split(datasets, model.config.split), progress=progress)
        model.save(folder / MODEL_FILE)

    if not cache:
        model.fit(make_split(datasets, model.config.split), progress=progress)
        return model
    key = {"kind": kind, "format": FORMAT_VERSION, "procedure": PROCEDURE_VERSION, "config": model.config,
           "datasets": datasets_key(datasets)}
    folder = cached("model", key, build, model_kind=kind)
    return load_model(folder / MODEL_FILE)


#: The models of chapter 5 and Table I: display name -> (kind, config changes).
SUITE = {"CNN": ("cnn", {}), "CNN (paper net)": ("cnn", {"offset_invariant": False, "optimizer": "adadelta"}),
         "FB": ("hog-rf", {}),
         "GEO": ("geometric", {}), "BL": ("baseline", {})}


def train_suite(training, training_turn=None, profile=None, progress: bool = False) -> tuple[dict, dict]:
    """Train (or load from the cache) every model of :data:`SUITE` on ``training``, and ``turn CNN`` on
    ``training_turn``: returns ``(models, seconds)`` with each model's training wall time (from its
    card: the time it took when it was trained, not the cache look-up)."""
    models, seconds = {}, {}
    jobs = [(name, kind, changes, training) for name, (kind, changes) in SUITE.items()]
    if training_turn is not None:
        jobs.append(("turn CNN", "turn-cnn", {}, training_turn))
    for name, kind, changes, data in jobs:
        cfg = training_config(kind, profile, **changes)
        models[name] = train_model(kind, [data], cfg, progress=progress)
        seconds[name] = float(models[name].card.get("training_wall_s") or 0.0)
    return models, seconds
