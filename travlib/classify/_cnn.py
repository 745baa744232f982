"""The paper's CNN as a travlib model: early stopping, calibration; kinds ``cnn`` and ``turn-cnn``.

Training (:meth:`CNNModel.fit`, the loop in :mod:`travlib.classify._cnn_train`)
    Mini-batches of float32 patches gathered from the datasets' float16 memmaps; the
    categorical cross-entropy of the paper (weighted per class when the split's balance is
    ``"weights"``); the paper's Adadelta (Keras' defaults of 2017: ``lr = 1.0``,
    ``rho = 0.95``, ``eps = 1e-7``) with ``optimizer="adadelta"``, or Adam (the default). After each epoch
    the validation split (whole terrains or runs, see :mod:`travlib.classify._data`) is
    scored; training stops after ``patience`` epochs without a lower validation loss and
    keeps the best epoch's weights. A tqdm bar per epoch shows the running loss.
    ``torch.set_num_threads(threads)`` during training (restored after).

    The paper trained "for 100 epochs"; its public code defines an epoch as 100 batches
    of 150 random samples (15k samples), so its 50 to 100 epochs are 0.75 to 1.5 million
    samples seen, a few passes over the 450k training samples.

Calibration (``CNNConfig.calibration``, :mod:`travlib.classify._calibration`)
    Default ``"natural"``: ``P = sigmoid(margin / T + b)``, ``margin = z1 - z0`` of the trained
    network, with ``T`` and ``b`` minimising the log loss on every sample of the held-out
    validation terrains (or runs), their classes weighted to the natural class mix of all
    training samples: the probabilities of the class mix the robot meets, not of the 50/50
    view the network trained on (``"natural-validation"``: the held-out samples' own mix). The
    bias is folded into the network, ``net.fc2.bias[1] += b * T``, so the agreed contract holds:
    ``predict_proba(x) == softmax(net(x) / temperature)[:, 1]`` (the dense-map engine relies on
    it and on ``net.conv1_weight()``). ``logit_shift`` is the amount added (``b * T`` as
    float32 stores it); :meth:`CNNModel.raw_proba` subtracts it to give the network's
    uncalibrated output. ``"balanced-temperature"``: the temperature alone, fitted on the
    balanced validation view (calibrated for a 50/50 prior); ``"none"``. The card records
    the method, ``T``, ``b``, the validation class mix, and the ECE before and after on the
    natural and on the balanced validation view.

Determinism
    The weights are initialised from ``seed`` (inside :func:`torch.random.fork_rng`, so
    the global torch RNG is left alone) and batches are drawn from
    ``numpy.random.default_rng(seed)``: the same data and config give the same model on
    the same machine and thread count.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError, require_positive
from ..metrics import sigmoid
from ._base import Model, register_kind
from ._calibration import calibrate, check_calibration, validation_metrics
from ._cnn_train import AUGMENTATIONS, INFERENCE_BATCH, augment, net_logits, patchset_logits, train_network
from ._data import SplitConfig
from ._net import INPUT_PX, TraversabilityNet

__all__ = ["AUGMENTATIONS", "INITS", "OPTIMIZERS", "CNNConfig", "CNNModel", "TurnCNNConfig", "TurnCNNModel",
           "augment"]

OPTIMIZERS = ("adadelta", "adam")
INITS = ("keras", "torch")


@dataclass(frozen=True)
class CNNConfig:
    """How the CNN is built and trained.

    Attributes
    ----------
    offset_invariant : bool
        Zero-sum first-layer kernels (default; the dense-map engine relies on it). ``False``
        is exactly the paper's network.
    optimizer : {"adam", "adadelta"}
        Adam (default) or the paper's Adadelta. Measured on the paper profile's datasets
        of the previous physics settings (40 Hz, half-resolution heightfield; 450k balanced
        training samples, early stopping with patience 12): the zero-sum
        network reaches a synthetic-evaluation AUC of 0.964 with Adam against 0.953 with
        Adadelta, and the paper's unconstrained network 0.963 with Adadelta: the zero-sum
        constraint costs nothing once the optimiser is Adam.
    lr : float, optional
        Learning rate (default: 1.0 for Adadelta, 1e-3 for Adam).
    init : {"keras", "torch"}
        Initial weights: Keras' defaults, as in the paper (Glorot-uniform weights, zero
        biases), or PyTorch's (Kaiming-uniform).
    batch_size : int
    max_epochs : int
    samples_per_epoch : int, optional
        Samples drawn per epoch (default: one pass over the training split).
    patience : int
        Epochs without a lower validation loss before stopping (12: the validation loss of
        held-out terrains is noisy from epoch to epoch; 4 stopped the paper-profile
        training after a third of the data, at an AUC of 0.934).
    val_samples : int, optional
        Score each epoch on at most this many validation samples (a fixed seeded subset; the
        calibration and the card's metrics use all of them).
    threads : int
        torch threads while training.
    calibration : {"natural", "natural-validation", "balanced-temperature", "none"}
        How the probabilities are calibrated on the validation split (module docstring).
    split : SplitConfig
        Class balance and validation split.
    augment : tuple of str
        Label-preserving symmetries applied at random to each training patch (each with
        probability 1/2, drawn from the seeded generator): ``"mirror"``, the patch mirrored
        across the robot's heading axis (the robot is left-right symmetric; for a turn in
        place the mirror swaps the direction, so a turn model that uses it cannot tell the two
        apart); ``"rot180"``, the patch rotated by 180 degrees
        (exact for turns in place of a front-back symmetric robot, wrong for driving
        straight). Default: none (the paper's). Measured at the paper profile (previous physics
        settings): the traversability
        CNN with ``("mirror",)`` stopped early after 18 epochs at a synthetic-evaluation AUC of
        0.951, against 0.964 without; the turn CNN uses ``("rot180",)`` (:class:`TurnCNNConfig`).
    seed : int
    """

    offset_invariant: bool = True
    optimizer: str = "adam"
    lr: float | None = None
    init: str = "keras"
    batch_size: int = 128
    max_epochs: int = 20
    samples_per_epoch: int | None = None
    patience: int = 12
    val_samples: int | None = 5_000
    threads: int = 2
    calibration: str = "natural"
    split: SplitConfig = field(default_factory=SplitConfig)
    augment: tuple = ()
    seed: int = 0

    @staticmethod
    def upgrade_fields(data: dict) -> dict:
        """Fields of an older model card in today's terms (``calibrate: bool`` was temperature scaling on
        the balanced validation view)."""
        if "calibrate" in data:
            data = dict(data)
            data.setdefault("calibration", "balanced-temperature" if data.pop("calibrate") else "none")
        return data

    def __post_init__(self) -> None:
        check_calibration(self.calibration, type(self).__name__)
        if self.optimizer not in OPTIMIZERS:
            raise ModelError(f"unknown optimizer {self.optimizer!r}; choose {' or '.join(OPTIMIZERS)}")
        if self.init not in INITS:
            raise ModelError(f"unknown init {self.init!r}; choose {' or '.join(INITS)}")
        object.__setattr__(self, "augment", tuple(self.augment))
        unknown = sorted(set(self.augment) - set(AUGMENTATIONS))
        if unknown:
            raise ModelError(f"unknown augmentation {', '.join(unknown)}; "
                             f"choose from {', '.join(AUGMENTATIONS)}")
        for name in ("batch_size", "max_epochs", "patience", "threads"):
            if int(getattr(self, name)) < 1:
                raise ModelError(f"CNNConfig.{name} must be at least 1, got {getattr(self, name)}")


@register_kind
class CNNModel(Model):
    """The paper's CNN (:class:`~travlib.classify.TraversabilityNet`) for traversability.

    Attributes
    ----------
    net : TraversabilityNet
        In eval mode, CPU, float32.
    temperature : float
        ``predict_proba == softmax(net(x) / temperature)[:, 1]``.
    logit_shift : float
        What calibration added to ``net.fc2.bias[1]`` (``b * T``; 0 without a bias).
    """

    kind = "cnn"
    config_class = CNNConfig
    required_label = "traversable"

    def __init__(self, config=None, **kwargs) -> None:
        kwargs.setdefault("label_kind", self.required_label)
        super().__init__(config, **kwargs)
        if self.label_kind != self.required_label:
            other = "turn-cnn" if self.kind == "cnn" else "cnn"
            raise ModelError(f"a {self.kind} model predicts {self.required_label!r}, not {self.label_kind!r} "
                             f"(for {self.label_kind!r} data use kind {other})")
        self.net = TraversabilityNet(offset_invariant=self.config.offset_invariant).eval()
        self.temperature = 1.0
        self.logit_shift = 0.0

    # ----------------------------------------------------------- prediction
    def logits(self, patches: np.ndarray, batch_size: int = INFERENCE_BATCH) -> np.ndarray:
        """Raw logits ``(N, 2)`` float32 (before the temperature) of float patches ``(N, m, m)``."""
        return net_logits(self.net, patches, batch_size)

    def raw_margins(self, patches: np.ndarray) -> np.ndarray:
        """The trained network's log odds ``z1 - z0`` before calibration (folded bias taken off), float64."""
        z = self.logits(patches).astype(np.float64)
        return z[:, 1] - z[:, 0] - self.logit_shift

    def _predict_raw(self, patches: np.ndarray) -> np.ndarray:
        return sigmoid(self.raw_margins(patches))

    def _predict_pair(self, patches: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # the calibrated half equals predict_proba up to float32 rounding
        m = self.raw_margins(patches)
        return sigmoid(m), sigmoid((m + self.logit_shift) / self.temperature)

    def _predict(self, patches: np.ndarray, chunk: int = INFERENCE_BATCH) -> np.ndarray:
        import torch

        out = np.empty(len(patches), dtype=np.float64)
        with torch.inference_mode():  # small chunks: activations stay in cache (INFERENCE_BATCH)
            for a in range(0, len(patches), chunk):
                z = self.net(torch.from_numpy(patches[a:a + chunk])[:, None])
                out[a:a + chunk] = torch.softmax(z / self.temperature, dim=1)[:, 1].double().numpy()
        return out

    # ------------------------------------------------------------- training
    def _set_logits(self, patchset, batch_size: int = 2048) -> np.ndarray:
        return patchset_logits(self.net, patchset, batch_size)

    def fit(self, split, progress: bool = True, on_epoch=None) -> CNNModel:
        """Train on ``split`` (module docstring); returns ``self``.

        ``on_epoch(epoch, net, row)``, if given, is called after each epoch with the network (eval
        mode) and the epoch's history row; returning ``True`` stops training (benchmarks).
        """
        if split.label_kind != self.label_kind:
            raise ModelError(f"a {self.kind} model learns {self.label_kind!r} labels; the training data is "
                             f"labelled {split.label_kind!r}" + (" (use kind turn-cnn)" if self.kind == "cnn"
                                                                 else " (use kind cnn)"))
        cfg = self.config
        self.adopt_data(split)
        if int(self.patch.size_px) != INPUT_PX:
            raise ModelError(f"the CNN reads {INPUT_PX} px patches; the training data has "
                             f"{self.patch.size_px} px (set the robot's [scale] patch_px to {INPUT_PX})")
        t0 = time.perf_counter()
        trained = train_network(cfg, split, self.kind, progress=progress, on_epoch=on_epoch)
        best, history, best_loss = trained.state, trained.history, trained.best_loss
        net = TraversabilityNet(offset_invariant=cfg.offset_invariant)  # contiguous weights, as after loading
        net.load_state_dict({k: v.contiguous() for k, v in best.items()})
        self.net = net.eval()
        self.temperature, self.logit_shift = 1.0, 0.0
        metrics, calibration = {}, None
        nat = split.val_natural
        if len(nat):
            z = self._set_logits(nat)
            margin = (z[:, 1] - z[:, 0]).astype(np.float64)
            t, b, p, calibration = calibrate(cfg.calibration, split, margin)
            check = self._fold(t, b, nat.patches(np.arange(min(len(nat), 512))), margin)
            calibration["fold"] = {"parameter": "net.fc2.bias[1]", "added": self.logit_shift,
                                   "max_abs_difference": check}
            metrics = validation_metrics(split, p)
            metrics["val"].update(loss=best_loss, best_epoch=int(np.argmin([h.get("val_loss", np.inf)
                                                                            for h in history]) + 1))
        self.card = self._make_card(split, metrics, calibration, history, time.perf_counter() - t0)
        self._add_planning(split)
        return self

    def _fold(self, temperature: float, bias: float, patches: np.ndarray, margin: np.ndarray) -> float:
        """Set ``temperature`` and fold ``bias`` into ``net.fc2.bias[1]`` (module docstring); returns the
        largest difference between ``predict_proba`` and ``sigmoid(margin / T + b)`` on ``patches`` (the
        first samples of ``margin``), float32 rounding."""
        import torch

        with torch.no_grad():
            old = float(self.net.fc2.bias[1])
            self.net.fc2.bias[1] += float(bias) * float(temperature)
            self.logit_shift = float(self.net.fc2.bias[1]) - old  # exactly what float32 added
        self.temperature = float(temperature)
        p = self._predict(np.ascontiguousarray(patches, dtype=np.float32))
        return float(np.max(np.abs(p - sigmoid(margin[:len(p)] / temperature + bias)), initial=0.0))

    # ---------------------------------------------------------------- files
    def _arrays(self) -> dict[str, np.ndarray]:
        arrays = {f"net.{k}": v.detach().cpu().numpy() for k, v in self.net.state_dict().items()}
        arrays["temperature"] = np.array(self.temperature, dtype=np.float64)
        arrays["logit_shift"] = np.array(self.logit_shift, dtype=np.float64)
        return arrays

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        import torch

        state = {k[4:]: torch.from_numpy(np.array(v)) for k, v in arrays.items() if k.startswith("net.")}
        self.net.load_state_dict(state, strict=True)
        self.net.eval()
        self.temperature = float(arrays["temperature"])
        self.logit_shift = float(arrays["logit_shift"]) if "logit_shift" in arrays else 0.0
        require_positive(self.temperature, "temperature", error=ModelError)


@dataclass(frozen=True)
class TurnCNNConfig(CNNConfig):
    """:class:`CNNConfig` with defaults for the small turn-in-place datasets (one sample per run).

    A turn dataset has one sample per run (2,947 at the paper profile), so the defaults use all
    of them and the symmetry that keeps a turn's direction: class weights instead of the balanced
    view (which would drop half the samples), and the patch rotated by 180 degrees at random
    (:data:`AUGMENTATIONS`). The patches come in the frame of a counter-clockwise turn (clockwise
    turns mirrored, :meth:`~travlib.sim.dataset.Dataset.model_patches`), so the model learns one
    direction from both; the mirror augmentation of the models before would swap the direction
    and teach it that both are the same (they are not: from the same pose the two directions
    agree on 72 % of 360 poses, ``benchmarks/turn_mirror.py``). Adam's step is 3e-4: on the
    paper profile's 20,000 runs, chosen on the validation terrains' AUC (0.802 at its best epoch,
    12; Adam's default 1e-3 stopped at epoch 4 with 0.789; batches of 128 at 1e-3: 0.791).

    Before the directions were told apart, measured at the paper profile on the datasets of the
    previous physics
    settings (synthetic-evaluation / Quarry AUC on the natural mix): balanced view, no
    augmentation, patience 6 0.633 / 0.539; class weights
    0.753 / 0.554; class weights and both symmetries 0.777 / 0.578 (a random forest on the patch
    averaged to 15 x 15 cells: 0.80 / 0.60, so the CNN is not far from what these few samples
    allow). The shipped turn CNN, these defaults on today's datasets: 0.758 / 0.617.
    """

    batch_size: int = 32
    max_epochs: int = 40
    patience: int = 12
    lr: float | None = 3e-4
    split: SplitConfig = field(default_factory=lambda: SplitConfig(balance="weights"))
    augment: tuple = ("rot180",)


@register_kind
class TurnCNNModel(CNNModel):
    """The same CNN pipeline on the turn-in-place datasets: P(turn by 45 degrees in place succeeds)."""

    kind = "turn-cnn"
    config_class = TurnCNNConfig
    required_label = "turnable"

    def __init__(self, config=None, **kwargs) -> None:
        if type(config) is CNNConfig:  # a plain CNN config: same fields, keep its values
            from dataclasses import fields

            config = TurnCNNConfig(**{f.name: getattr(config, f.name) for f in fields(CNNConfig)})
        super().__init__(config, **kwargs)
