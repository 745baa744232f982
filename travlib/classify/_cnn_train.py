"""The CNN's training loop (:func:`train_network`) and what it needs: the seeded initialisation,
the optimiser, the training-time symmetries of a patch and the logits of a patch set.

:class:`~travlib.classify._cnn.CNNModel.fit` calls :func:`train_network` and then calibrates;
this module knows the network and the split, not the model: ``cfg`` below is a
:class:`~travlib.classify.CNNConfig` (read by field; the config's module imports this one).
"""

from __future__ import annotations

import copy
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..metrics import accuracy, auc
from ._net import TraversabilityNet

__all__ = ["AUGMENTATIONS", "TrainedNetwork", "augment", "net_logits", "new_net", "optimizer",
           "patchset_logits", "train_network"]

#: Training-time symmetries of a patch (rows: across the robot, columns: along its heading).
AUGMENTATIONS = ("mirror", "rot180")


def augment(patches: np.ndarray, kinds: tuple, rng: np.random.Generator) -> np.ndarray:
    """``patches`` (n x rows x cols) with each symmetry of ``kinds`` applied to a random half.

    ``"mirror"`` flips the rows (across the heading axis), ``"rot180"`` rows and columns. A
    new array when anything is applied; ``patches`` itself when ``kinds`` is empty.
    """
    if not kinds:
        return patches
    out = np.array(patches, copy=True)
    for kind in kinds:
        pick = rng.random(len(out)) < 0.5
        if kind == "mirror":
            out[pick] = out[pick, ::-1, :]
        elif kind == "rot180":
            out[pick] = out[pick, ::-1, ::-1]
        else:
            raise ModelError(f"unknown augmentation {kind!r}; choose from {', '.join(AUGMENTATIONS)}")
    return out


def new_net(config) -> TraversabilityNet:
    """A freshly initialised network (seeded, without touching the global torch RNG)."""
    import torch

    with torch.random.fork_rng():
        torch.manual_seed(config.seed)
        net = TraversabilityNet(offset_invariant=config.offset_invariant)
        if config.init == "keras":
            for layer in (net.conv1, net.conv2, net.conv3, net.fc1, net.fc2):
                torch.nn.init.xavier_uniform_(layer.weight)
                torch.nn.init.zeros_(layer.bias)
    return net


def optimizer(net, config):
    import torch

    if config.optimizer == "adadelta":
        return torch.optim.Adadelta(net.parameters(), lr=config.lr or 1.0, rho=0.95, eps=1e-7)
    return torch.optim.Adam(net.parameters(), lr=config.lr or 1e-3)


#: Patches per forward pass when a network only predicts: the paper's net on 64 patches keeps its
#: activations (4 MB after the first convolution) in a core's L2 cache; 10,240 patches on 2 cores
#: take 1.5 s in batches of 64 or 128 and 3.3 to 4.4 s in batches of 256 (the same logits to float32
#: rounding; the shipped models' on Quarry's 8,560 patches bit for bit).
INFERENCE_BATCH = 64


def net_logits(net, patches: np.ndarray, batch_size: int = INFERENCE_BATCH) -> np.ndarray:
    """Raw logits ``(N, 2)`` float32 of ``net`` (before any temperature) on float patches ``(N, m, m)``."""
    import torch

    out = np.empty((len(patches), 2), dtype=np.float32)
    with torch.inference_mode():
        for a in range(0, len(patches), batch_size):
            x = torch.from_numpy(np.asarray(patches[a:a + batch_size], dtype=np.float32))[:, None]
            out[a:a + batch_size] = net(x).numpy()
    return out


def patchset_logits(net, patchset, batch_size: int = 2048) -> np.ndarray:
    """:func:`net_logits` of every patch of a :class:`~travlib.classify._data.PatchSet`, read in batches."""
    out = np.empty((len(patchset), 2), dtype=np.float32)
    for a in range(0, len(patchset), batch_size):
        rows = np.arange(a, min(a + batch_size, len(patchset)))
        out[a:a + batch_size] = net_logits(net, patchset.patches(rows))
    return out


@dataclass(frozen=True)
class TrainedNetwork:
    """What :func:`train_network` returns: the best epoch's weights, the per-epoch history rows and
    the best validation loss (inf without a validation split)."""

    state: dict
    history: list
    best_loss: float


def _validation_subset(val, cfg):
    """The validation patches scored after each epoch: all, or ``val_samples`` of them (seeded)."""
    if cfg.val_samples is None or len(val) <= cfg.val_samples:
        return val
    from ._data import PatchSet

    keep = np.sort(np.random.default_rng(cfg.seed).choice(len(val), cfg.val_samples, replace=False))
    return PatchSet(val.datasets, val.ds_index[keep], val.rows[keep], val.weights[keep])


def train_network(cfg, split, name: str, progress: bool = True, on_epoch=None) -> TrainedNetwork:
    """Train a fresh network on ``split`` (:mod:`travlib.classify._cnn`'s docstring: mini-batches,
    weighted cross-entropy, validation after each epoch, early stopping after ``patience`` epochs);
    ``name`` labels the progress bars. ``torch.set_num_threads(cfg.threads)`` while it runs.

    ``on_epoch(epoch, net, row)``, if given, is called after each epoch with the network (eval mode)
    and the epoch's history row; returning ``True`` stops training.
    """
    import torch
    from torch.nn import functional as F
    from tqdm import tqdm

    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.threads)
    try:
        net = new_net(cfg)
        net = net.to(memory_format=torch.channels_last)  # faster CPU convolutions; same numbers
        opt = optimizer(net, cfg)
        rng = np.random.default_rng(cfg.seed)
        train, val = split.train, split.val
        n = len(train)
        if n == 0:
            raise ModelError("the training split is empty")
        per_epoch = int(cfg.samples_per_epoch or n)
        y_all = torch.from_numpy(train.labels.astype(np.int64))
        w_all = torch.from_numpy(train.weights.astype(np.float32))
        history, best, best_loss, stale = [], None, np.inf, 0
        val_epoch = _validation_subset(val, cfg)
        for epoch in range(1, cfg.max_epochs + 1):
            net.train()
            order = rng.permutation(n) if per_epoch >= n else rng.choice(n, per_epoch, replace=False)
            if per_epoch > n:
                order = np.concatenate([order, rng.integers(0, n, per_epoch - n)])
            t_epoch = time.perf_counter()
            total, seen = 0.0, 0
            bar = tqdm(range(0, per_epoch, cfg.batch_size), unit="batch", leave=False, file=sys.stderr,
                       desc=f"{name} epoch {epoch}/{cfg.max_epochs}",
                       disable=None if progress else True)
            for a in bar:
                idx = order[a:a + cfg.batch_size]
                x = torch.from_numpy(augment(train.patches(idx), cfg.augment, rng))[:, None]
                x = x.contiguous(memory_format=torch.channels_last)
                w = w_all[idx]
                loss = (F.cross_entropy(net(x), y_all[idx], reduction="none") * w).sum() / w.sum()
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                total += float(loss.detach()) * len(idx)
                seen += len(idx)
                bar.set_postfix(loss=f"{total / seen:.4f}", refresh=False)
            bar.close()
            net.eval()
            dt = time.perf_counter() - t_epoch
            row = {"epoch": epoch, "train_loss": total / seen, "train_s": round(dt, 3),
                   "samples_per_s": round(seen / max(dt, 1e-9), 1)}
            if len(val):
                z = patchset_logits(net, val_epoch)
                p = torch.softmax(torch.from_numpy(z), 1)[:, 1].double().numpy()
                yv = val_epoch.labels
                val_loss = float(np.average(F.cross_entropy(torch.from_numpy(z), torch.from_numpy(
                    yv.astype(np.int64)), reduction="none").numpy(), weights=val_epoch.weights))
                row.update(val_loss=val_loss, val_acc=accuracy(yv, p), val_auc=auc(yv, p))
                if val_loss < best_loss - 1e-6:
                    best_loss, best, stale = val_loss, copy.deepcopy(net.state_dict()), 0
                else:
                    stale += 1
            else:
                best = copy.deepcopy(net.state_dict())
            history.append(row)
            stop = bool(on_epoch(epoch, net, row)) if on_epoch is not None else False
            if progress:
                print(f"{name} epoch {epoch}: " + ", ".join(
                    f"{k} {v:.4f}" for k, v in row.items() if isinstance(v, float) and k != "train_s"),
                    file=sys.stderr)
            if stop or (len(val) and stale >= cfg.patience):
                break
    finally:
        torch.set_num_threads(threads)
    return TrainedNetwork(state=best, history=history, best_loss=float(best_loss))
