"""Plots of classifiers: training curves, ROC curves, reliability diagrams, Bars test, patch galleries.

Every function takes an optional matplotlib ``Axes`` (or an array of them) and returns it; none
calls ``show()``.
"""

from __future__ import annotations

import numpy as np

from ..metrics import N_BINS, reliability_curve


def _axes(ax, n: int = 1, figsize=(5, 4)):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax
    fig, axes = plt.subplots(1, n, figsize=(figsize[0] * n, figsize[1]), constrained_layout=True)
    return axes


def plot_training_curves(histories: dict, axes=None):
    """Training and validation loss (left) and validation AUC (right) per epoch, one line per model.

    ``histories`` maps a name to a model card's ``history`` (list of per-epoch dicts).
    """
    axes = _axes(axes, 2)
    for i, (name, hist) in enumerate(histories.items()):
        ep = [h["epoch"] for h in hist]
        c = f"C{i}"
        axes[0].plot(ep, [h["train_loss"] for h in hist], "-", color=c, label=f"{name} train")
        if hist and "val_loss" in hist[0]:
            axes[0].plot(ep, [h["val_loss"] for h in hist], "--", color=c, label=f"{name} validation")
            axes[1].plot(ep, [np.nan if h["val_auc"] is None else h["val_auc"] for h in hist], "o-", color=c,
                         label=name)
    axes[0].set(xlabel="epoch", ylabel="cross-entropy", title="loss")
    axes[1].set(xlabel="epoch", ylabel="AUC", title="validation AUC (held-out terrains)")
    for a in axes:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    return axes


def plot_roc(y, p, ax=None, label: str | None = None, **kw):
    """ROC curve of scores ``p`` for labels ``y`` (nothing drawn for a single class)."""
    from sklearn.metrics import roc_curve

    ax = _axes(ax)
    y = np.asarray(y, dtype=bool)
    if y.any() and not y.all():
        fpr, tpr, _ = roc_curve(y, p)
        ax.plot(fpr, tpr, label=label, **kw)
    ax.plot([0, 1], [0, 1], ":", color="0.6", lw=0.8)
    ax.set(xlabel="false positive rate", ylabel="true positive rate", xlim=(0, 1), ylim=(0, 1))
    ax.set_aspect("equal")
    return ax


def plot_reliability(y, p, ax=None, label: str | None = None, n_bins: int = N_BINS, **kw):
    """Reliability diagram: observed positive rate against the mean prediction, per bin of ``p``."""
    ax = _axes(ax)
    c = reliability_curve(y, p, n_bins)
    ok = c["count"] > 0
    kw = {"marker": "o", "ls": "-", **kw}
    ax.plot(c["mean_predicted"][ok], c["positive_rate"][ok], label=label, **kw)
    ax.plot([0, 1], [0, 1], ":", color="0.5", lw=0.8)
    ax.set(xlabel="predicted P(positive)", ylabel="observed positive fraction", xlim=(0, 1), ylim=(0, 1))
    ax.set_aspect("equal")
    return ax


def plot_patch_gallery(patches, titles=None, axes=None, ncols: int = 6, vmax_m: float = 0.3):
    """Patches side by side (robot at the centre facing right), heights relative to the robot."""
    import matplotlib.pyplot as plt

    from ..plot import plot_patch

    n = len(patches)
    if axes is None:
        rows = max(1, int(np.ceil(n / ncols)))
        _, axes = plt.subplots(rows, ncols, figsize=(2.2 * ncols, 2.3 * rows), constrained_layout=True)
    flat = np.atleast_1d(axes).ravel()
    for i, a in enumerate(flat):
        if i >= n:
            a.axis("off")
            continue
        plot_patch(np.asarray(patches[i], dtype=np.float32), ax=a, vmax_m=vmax_m,
                   title=None if titles is None else titles[i])
        a.set(xticks=[], yticks=[])
    return axes


def plot_bars_test(result, ax=None):
    """Predicted P at contact against the simulated outcome, per bar height and case."""
    ax = _axes(ax, figsize=(6, 4))
    for j, (case, g) in enumerate(result.groupby("case", sort=False)):
        x = g["height_m"].to_numpy() * 100 + (j - 0.5) * 0.6
        ax.scatter(x, g["p_contact"], marker="o" if case == "head-on" else "s", s=50,
                   c=np.where(g["crossed"], "tab:green", "tab:red"), edgecolors="k", label=case)
    ax.set(xlabel="bar height [cm]", ylabel="predicted P(traversable) at the bar", ylim=(-0.03, 1.03),
           title="Bars test: green = the simulated robot got across")
    ax.axhline(0.5, color="0.6", lw=0.8, ls=":")
    ax.legend(fontsize=8)
    return ax
