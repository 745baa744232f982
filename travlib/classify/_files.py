"""Model files and the shipped models: finding a kind by name, loading, saving.

The kinds (:mod:`travlib.classify._classic`, :mod:`travlib.classify._cnn`) are imported here,
which registers them in :data:`~travlib.classify._base.MODEL_KINDS`; :func:`model_class` and
:func:`make_model` find them by name.

Model file
----------
One ``.npz`` archive (any file name), read with ``allow_pickle=False``, so loading a
file runs no code (no pickle, no ``torch.load``)::

    __travlib_model__   the format tag (``FORMAT``, version ``FORMAT_VERSION``)
    __card__            the model card, JSON text
    <name>              the kind's arrays (network weights, forest nodes, coefficients)

The card describes the model: ``kind``, ``label_kind``, ``robot``, ``patch`` (size,
side, pixel [m]), ``config`` (the kind's config, seed included), ``training``
(datasets with their spec hash, sample counts, class balance, split), ``metrics``,
``calibration``, ``travlib_version`` and library versions. :func:`load_model` refuses
a file that is not a model, of another format version, or (when asked) made for
another robot, patch size or pixel size, with a :class:`ModelError`.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from ..errors import ModelError, TravlibError
from ..patches import PatchConfig
from . import _classic, _cnn  # noqa: F401  (importing the kinds registers them)
from ._base import FORMAT, FORMAT_VERSION, MODEL_KINDS, Model, config_from_dict


def model_class(kind: str) -> type[Model]:
    """The :class:`Model` subclass registered as ``kind``; a clear error for an unknown one."""
    try:
        return MODEL_KINDS[kind]
    except KeyError:
        raise ModelError(f"unknown model kind {kind!r}; choose one of {', '.join(MODEL_KINDS)}") from None


def make_model(kind: str, config=None, **kwargs) -> Model:
    """An untrained model of ``kind`` (its default config unless ``config`` is given)."""
    return model_class(kind)(config, **kwargs)


def _read_archive(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    if not path.is_file():
        raise ModelError(f"no such model file: {path}")
    if not zipfile.is_zipfile(path):
        raise ModelError(f"{path} is not a travlib model file (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = list(npz.files)
            if "__travlib_model__" not in names or "__card__" not in names:
                raise ModelError(f"{path} is not a travlib model file (no model header)")
            tag = str(npz["__travlib_model__"])
            card = json.loads(str(npz["__card__"]))
            arrays = {k: npz[k] for k in names if not k.startswith("__")}
    except ModelError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, json.JSONDecodeError, KeyError) as exc:
        raise ModelError(f"{path} is not a travlib model file ({type(exc).__name__}: {exc})") from None
    if tag != f"{FORMAT}/{FORMAT_VERSION}":
        raise ModelError(f"{path} is a model of format {tag!r}; this travlib reads {FORMAT}/{FORMAT_VERSION}")
    return card, arrays


def load_model(path, *, robot: str | None = None, patch: PatchConfig | dict | None = None,
               label_kind: str | None = None) -> Model:
    """Load a model file of any kind.

    Parameters
    ----------
    path : str or Path
        A file written by :meth:`Model.save`.
    robot, patch, label_kind : optional
        What the caller will use the model for; a mismatch is a :class:`ModelError`.

    Raises
    ------
    ModelError
        The file is missing, is not a travlib model, has another format version, its kind
        is unknown, or it does not fit ``robot`` / ``patch`` / ``label_kind``.
    """
    path = Path(path).expanduser()
    card, arrays = _read_archive(path)
    try:
        cls = model_class(card["kind"])
        config = config_from_dict(cls.config_class, card["config"])
        p = card["patch"]
        model = cls(config, label_kind=card["label_kind"], robot=card["robot"],
                    patch=PatchConfig(size_px=int(p["size_px"]), side_m=float(p["side_m"])))
        model._restore(arrays)
    except ModelError:
        raise
    except (KeyError, TypeError, ValueError, RuntimeError, TravlibError) as exc:
        raise ModelError(f"{path}: a damaged {card.get('kind', '?')} model file ({type(exc).__name__}: "
                         f"{exc})") from None
    model.card = card
    model.check_compatible(robot=robot, patch=patch, label_kind=label_kind, what="the caller")
    return model


def save_model(model: Model, path) -> Path:
    """Write ``model`` to ``path`` (same as :meth:`Model.save`)."""
    return model.save(path)


# ============================================================== shipped models
#: Shipped model files of the default robot (the P3-AT): traversability CNN and turnability CNN. Every
#: shipped robot's are :func:`shipped_file` (``{robot}_cnn.npz``, ``{robot}_turn_cnn.npz``).
SHIPPED_FILES = {"cnn": "p3at_cnn.npz", "turn-cnn": "p3at_turn_cnn.npz"}


def shipped_file(kind: str = "cnn", robot: str | None = None) -> str:
    """File name of the shipped model ``kind`` of ``robot`` (a registered name; default: the default
    robot)."""
    from ..robot_spec import DEFAULT_ROBOT

    if kind not in SHIPPED_FILES:
        raise ModelError(f"no shipped model of kind {kind!r}; shipped kinds: {', '.join(SHIPPED_FILES)}")
    return f"{robot or DEFAULT_ROBOT}_{kind.replace('-', '_')}.npz"


def shipped_robots() -> list[str]:
    """The registered robots this installation ships a traversability model for."""
    from ..robot_spec import ROBOTS

    return [r for r in ROBOTS if shipped_model_path("cnn", r).is_file()]


def shipped_model_path(kind: str = "cnn", robot: str | None = None) -> Path:
    """Where the shipped model ``kind`` of ``robot`` lives inside the package (it may be missing)."""
    from importlib import resources

    return Path(str(resources.files("travlib") / "data" / "models" / shipped_file(kind, robot)))


def shipped_model(kind: str = "cnn", robot: str | None = None) -> Model:
    """A shipped model: ``"cnn"`` (traversability) or ``"turn-cnn"`` (turnability) of ``robot`` (a
    registered name: ``"p3at"``, the default, or ``"husky"``).

    Its card says how it was trained (``model.card["provisional"]`` is ``True`` for a stand-in
    trained on small data). Raises :class:`ModelError` if none is shipped.
    """
    from ..robot_spec import DEFAULT_ROBOT

    robot = robot or DEFAULT_ROBOT
    path = shipped_model_path(kind, robot)
    if not path.is_file():
        have = ", ".join(shipped_robots()) or "none"
        raise ModelError(f"no shipped {kind} model for robot {robot!r} in this installation ({path.name} is "
                         f"missing; robots with shipped models: {have}); train one with `travlib train`")
    return load_model(path)
