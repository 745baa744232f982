"""The classifier interface and the registry of kinds.

Every classifier is a :class:`Model`: it is built from a frozen config of its kind,
trained with :meth:`Model.fit` on a :class:`~travlib.classify._data.TrainingSplit`,
and answers :meth:`Model.predict_proba` (``(N, 60, 60)`` patches in, ``(N,)`` float64
P(positive class) out). A kind's class registers itself (:func:`register_kind`) in
:data:`MODEL_KINDS`; :mod:`travlib.classify._files` imports the kinds, finds them by name and
reads and writes model files (the format is described there).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import ClassVar

import numpy as np

from ..cache import atomic_write, library_version
from ..config import to_dict
from ..errors import ModelError
from ..patches import PatchConfig

#: Format tag and version of model files.
FORMAT = "travlib-model"
FORMAT_VERSION = 1

#: The patch of every model so far (60 px, 1.2 m, 0.02 m/px).
DEFAULT_PATCH = PatchConfig()

#: A turnability model's card entry ``turn_frame``: it learned from patches in the frame of a
#: counter-clockwise turn (clockwise turns mirrored, :meth:`~travlib.sim.dataset.Dataset.model_patches`),
#: so it predicts a counter-clockwise turn, and a clockwise one from the mirrored patch. A card without
#: it (trained before the directions were told apart) predicts a turn of either direction.
TURN_FRAME = "ccw"

#: The label a model predicts (P of the positive class), by dataset mode.
LABEL_KINDS = ("traversable", "turnable")


class Model:
    """Base class of the classifiers (see the module docstring).

    Attributes
    ----------
    kind : str
        The registry name (``cnn``, ``turn-cnn``, ``hog-rf``, ``geometric``, ``baseline``).
    config : dataclass
        The kind's frozen config (seed included).
    label_kind : str
        ``"traversable"`` or ``"turnable"``: what P(positive class) means.
    robot : str
        The robot the training data was simulated with (``None``: the default robot).
    patch : PatchConfig
        The patch the model reads (60 px, 1.2 m, 0.02 m/px).
    card : dict
        JSON-able description (module docstring); filled by training.
    """

    kind: ClassVar[str] = ""
    config_class: ClassVar[type] = object

    def __init__(self, config=None, *, label_kind: str = "traversable", robot: str | None = None,
                 patch: PatchConfig = DEFAULT_PATCH) -> None:
        self.config = config if config is not None else self.config_class()
        if not isinstance(self.config, self.config_class):
            raise ModelError(f"a {self.kind} model needs a {self.config_class.__name__}, "
                             f"got {type(self.config).__name__}")
        if label_kind not in LABEL_KINDS:
            raise ModelError(f"unknown label kind {label_kind!r}; choose {' or '.join(LABEL_KINDS)}")
        self.label_kind = label_kind
        if robot is None:
            from ..robot_spec import DEFAULT_ROBOT

            robot = DEFAULT_ROBOT
        self.robot = robot
        self._robot_spec = None   # the training data's robot, once known (:attr:`robot_spec`)
        self.patch = patch
        self.card: dict = {}

    # ------------------------------------------------------------ to implement
    def fit(self, split, progress: bool = True) -> Model:
        """Train on ``split`` (a :class:`~travlib.classify._data.TrainingSplit`); returns ``self``."""
        raise NotImplementedError

    def _predict(self, patches: np.ndarray) -> np.ndarray:
        """P(positive) of a float32 batch ``(N, m, m)``."""
        raise NotImplementedError

    def _arrays(self) -> dict[str, np.ndarray]:
        """The arrays that, with the card, rebuild the fitted model."""
        raise NotImplementedError

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        """Set the fitted state from :meth:`_arrays`' output."""
        raise NotImplementedError

    # ----------------------------------------------------------------- public
    @property
    def fitted(self) -> bool:
        return bool(self.card)

    def predict_proba(self, patches, batch_size: int = 4096) -> np.ndarray:
        """P(positive class), ``(N,)`` float64, of ``(N, m, m)`` patches (any float dtype, e.g. a memmap)."""
        return self._apply(lambda b: (self._predict(b),), patches, batch_size, 1)[0]

    def raw_proba(self, patches, batch_size: int = 4096) -> np.ndarray:
        """P(positive class) before calibration (the same as :meth:`predict_proba` for a kind that is not
        calibrated), ``(N,)`` float64."""
        return self._apply(lambda b: (self._predict_raw(b),), patches, batch_size, 1)[0]

    def proba_pair(self, patches, batch_size: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """``(raw_proba, predict_proba)`` of the same patches, computed together (one pass of the model)."""
        return self._apply(self._predict_pair, patches, batch_size, 2)

    def _predict_raw(self, patches: np.ndarray) -> np.ndarray:
        return self._predict(patches)

    def _predict_pair(self, patches: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._predict_raw(patches), self._predict(patches)

    def _apply(self, fn, patches, batch_size: int, n_out: int) -> tuple[np.ndarray, ...]:
        """``fn`` (float32 batch -> ``n_out`` arrays ``(n,)``) over checked batches of ``patches``."""
        if not self.fitted:
            raise ModelError(f"this {self.kind} model is not trained yet")
        patches = np.asarray(patches) if not isinstance(patches, np.ndarray) else patches
        m = int(self.patch.size_px)
        if patches.ndim != 3 or patches.shape[1:] != (m, m):
            raise ModelError(f"{self.kind} model reads ({m}, {m}) patches, got an array of shape "
                             f"{patches.shape}")
        out = tuple(np.empty(len(patches), dtype=np.float64) for _ in range(n_out))
        for a in range(0, len(patches), batch_size):
            batch = np.asarray(patches[a:a + batch_size], dtype=np.float32)
            if not np.isfinite(batch).all():
                raise ModelError("patches contain NaN or infinite heights (unknown terrain); drop them first")
            for o, r in zip(out, fn(batch), strict=True):
                o[a:a + batch_size] = r
        return out

    def adopt_data(self, split) -> None:
        """Take the robot and the patch of the training data (``split``, a
        :class:`~travlib.classify.TrainingSplit`): a model reads the patch its robot's data holds."""
        self.robot, self._robot_spec = split.robot, getattr(split, "robot_spec", None)
        p = getattr(split, "patch", None)
        if p is not None:
            self.patch = p if isinstance(p, PatchConfig) else PatchConfig(size_px=int(p["size_px"]),
                                                                        side_m=float(p["side_m"]))

    def check_compatible(self, *, robot: str | None = None, patch: dict | PatchConfig | None = None,
                         label_kind: str | None = None, what: str = "data") -> None:
        """Raise :class:`ModelError` unless the model fits a robot, patch geometry and label kind."""
        if robot is not None and robot != self.robot:
            raise ModelError(f"{self.kind} model was trained for robot {self.robot!r}, {what} is for "
                             f"{robot!r}")
        if patch is not None:
            p = patch if isinstance(patch, dict) else {"size_px": patch.size_px, "side_m": patch.side_m}
            if int(p["size_px"]) != int(self.patch.size_px):
                raise ModelError(f"{self.kind} model reads {self.patch.size_px} px patches, {what} has "
                                 f"{p['size_px']} px patches")
            pixel = float(p["side_m"]) / int(p["size_px"])
            if not np.isclose(pixel, self.patch.pixel_m, rtol=1e-6):
                raise ModelError(f"{self.kind} model reads patches of {self.patch.pixel_m:g} m/px, "
                                 f"{what} has {pixel:g} m/px")
        if label_kind is not None and label_kind != self.label_kind:
            raise ModelError(f"{self.kind} model predicts {self.label_kind!r}, {what} is labelled "
                             f"{label_kind!r}")

    def check_dataset(self, ds) -> None:
        """:meth:`check_compatible` against a :class:`~travlib.sim.dataset.Dataset`'s metadata."""
        meta = ds.meta
        self.check_compatible(robot=meta.get("robot"), patch=meta.get("patch"),
                              label_kind=meta.get("label_kind"), what=f"dataset {meta.get('name')!r}")

    def save(self, path) -> Path:
        """Write the model file (atomically); returns its path."""
        if not self.fitted:
            raise ModelError(f"this {self.kind} model is not trained yet; nothing to save")
        path = Path(path).expanduser()
        arrays = {k: np.asarray(v, order="C") for k, v in self._arrays().items()}  # 0-d stays 0-d
        clash = {"__travlib_model__", "__card__"} & set(arrays)
        if clash:  # pragma: no cover - a programming error in a kind
            raise ModelError(f"reserved array names {sorted(clash)}")
        with atomic_write(path) as fh:
            np.savez_compressed(fh, __travlib_model__=np.array(f"{FORMAT}/{FORMAT_VERSION}"),
                                __card__=np.array(json.dumps(self.card, sort_keys=True)), **arrays)
        return path

    def __repr__(self) -> str:
        state = "trained" if self.fitted else "untrained"
        extra = " PROVISIONAL" if self.card.get("provisional") else ""
        return f"<{type(self).__name__} {self.kind!r} {self.label_kind} {self.robot} {state}{extra}>"

    @property
    def robot_spec(self):
        """The :class:`~travlib.robot_spec.RobotSpec` of the robot the model was trained for: the spec
        its training data was simulated with (from the split while training, then from the card's
        ``training`` entry: a robot file's robot needs no registry), else the registered robot of its
        name."""
        if self._robot_spec is None:
            from ..robot_spec import robot_of_card
            from ..sim.robots import get_robot

            self._robot_spec = robot_of_card(self.card) or get_robot(self.robot)
        return self._robot_spec

    # ------------------------------------------------------------------ cards
    def _add_planning(self, split, rest_starts=None) -> None:
        """Fit the planning-semantics map of a trained traversability model and put it in the card
        (``card["planning"]``, :mod:`travlib.classify._planning`; ``rest_starts``: a dataset of starts from
        rest on the held-out terrains, :mod:`travlib.classify._rest_starts`); nothing for turnability."""
        from ._planning import fit_planning

        planning = fit_planning(self, split, rest_starts=rest_starts)
        if planning is not None:
            self.card["planning"] = planning

    def move_proba(self, patches, batch_size: int = 4096, *, from_rest=False) -> np.ndarray:
        """P that a planned move from each patch's pose succeeds (planning semantics,
        :func:`travlib.classify.move_proba`): :meth:`predict_proba` mapped by the card's ``planning``
        entry, smooth patches (:func:`travlib.classify.patch_relief_m`) by its smooth map, moves started
        at rest (``from_rest``, bool or per patch) by its ``from_rest`` map, and those whose ground ahead
        is clear (and gentle: :func:`travlib.classify.ahead_relief_m`) by its ``clear_ahead`` map."""
        from ._planning import ahead_relief_m, move_proba, patch_relief_m

        planning = (self.card or {}).get("planning") or {}
        ahead, tilt = (ahead_relief_m(patches, self.robot_spec, self.patch, return_tilt=True)
                       if planning.get("clear_ahead") and np.any(from_rest) else (None, None))
        return move_proba(self, self.predict_proba(patches, batch_size), patch_relief_m(patches),
                          from_rest=from_rest, ahead_relief_m=ahead, ahead_tilt_deg=tilt)

    def _make_card(self, split, metrics: dict, calibration: dict | None = None, history=None,
                   wall_s: float | None = None) -> dict:
        import sklearn
        import torch

        return {"format": FORMAT, "format_version": FORMAT_VERSION, "kind": self.kind,
                "label_kind": self.label_kind, "robot": self.robot,
                "patch": {"size_px": int(self.patch.size_px), "side_m": float(self.patch.side_m),
                          "pixel_m": float(self.patch.pixel_m)},
                "config": to_dict(self.config), "seed": getattr(self.config, "seed", None),
                "training": split.describe(), "metrics": metrics, "calibration": calibration,
                "history": history, "training_wall_s": None if wall_s is None else round(wall_s, 3),
                "travlib_version": library_version(),
                "libraries": {"numpy": np.__version__, "scikit-learn": sklearn.__version__,
                              "torch": torch.__version__},
                "created_unix_s": round(time.time(), 3), "provisional": False,
                **({"turn_frame": TURN_FRAME} if self.label_kind == "turnable" else {})}


# ============================================================== registry
#: Model kinds by name, filled by :func:`register_kind`.
MODEL_KINDS: dict[str, type[Model]] = {}


def register_kind(cls: type[Model]) -> type[Model]:
    """Class decorator: add a :class:`Model` subclass to :data:`MODEL_KINDS` under ``cls.kind``."""
    MODEL_KINDS[cls.kind] = cls
    return cls


# ============================================================== configs
def config_from_dict(cls, data: dict):
    """Rebuild the frozen config ``cls`` from :func:`travlib.config.to_dict` output (nested configs too).

    A nested config is recognised by its field's default value being a dataclass. A config class
    with a static ``upgrade_fields(data) -> data`` translates the fields of older cards first.
    """
    import dataclasses

    from ..config import from_plain_dict

    upgrade = getattr(cls, "upgrade_fields", None)
    data = upgrade(data) if upgrade is not None else data
    values = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        v = data[f.name]
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if isinstance(v, dict) and dataclasses.is_dataclass(default):
            v = config_from_dict(type(default), v)
        elif isinstance(v, list):
            v = tuple(v)
        values[f.name] = v
    return from_plain_dict(cls, {**{k: v for k, v in data.items() if k != "__type__"}, **values})
