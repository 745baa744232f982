"""Plotting helpers: heightmaps with metric axes, shaded relief, 3-D views.

Every function takes an optional matplotlib ``Axes`` and returns it; none
calls ``show()``. Maps are drawn in travlib's frame (x right, y up,
``origin="lower"``), unknown cells in light grey.
"""

from __future__ import annotations

import numpy as np

from .heightmap import Heightmap


def _axes(ax, projection=None):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax
    fig = plt.figure(figsize=(5, 4.2))
    return fig.add_subplot(projection=projection)


def shaded_relief(hm: Heightmap, cmap="terrain", vert_exag: float = 1.0, vmin=None, vmax=None) -> np.ndarray:
    """RGBA image of ``hm`` coloured by height and lit from the north-west; NaN cells light grey."""
    import matplotlib as mpl
    from matplotlib.colors import LightSource

    z = np.asarray(hm.heights_m, dtype=np.float64)
    known = np.isfinite(z)
    filled = np.where(known, z, np.nanmin(z) if known.any() else 0.0)
    vmin = np.nanmin(z) if vmin is None else vmin
    vmax = np.nanmax(z) if vmax is None else vmax
    if vmax - vmin < 1e-6:
        vmax = vmin + 1e-3
    ls = LightSource(azdeg=315, altdeg=45)
    rgb = ls.shade(filled, cmap=mpl.colormaps[cmap] if isinstance(cmap, str) else cmap, blend_mode="soft",
                   vert_exag=vert_exag, dx=hm.resolution_m, dy=hm.resolution_m, vmin=vmin, vmax=vmax)
    rgb[~known] = (0.85, 0.85, 0.85, 1.0)
    return rgb


def plot_heightmap(hm: Heightmap, ax=None, shade: bool = True, cmap="terrain", colorbar: bool = True,
                   title: str | None = None, vmin=None, vmax=None):
    """Draw ``hm`` with metric axes [m]; shaded relief by default, with a height colour bar [m]."""
    import matplotlib as mpl

    ax = _axes(ax)
    z = hm.heights_m
    vmin = float(np.nanmin(z)) if vmin is None else vmin
    vmax = float(np.nanmax(z)) if vmax is None else vmax
    if shade:
        ax.imshow(shaded_relief(hm, cmap, vmin=vmin, vmax=vmax), origin="lower", extent=hm.extent_m,
                  interpolation="nearest")
    else:
        cm = mpl.colormaps[cmap].copy()
        cm.set_bad((0.85, 0.85, 0.85))
        ax.imshow(z, origin="lower", extent=hm.extent_m, cmap=cm, vmin=vmin, vmax=vmax,
                  interpolation="nearest")
    if colorbar:
        sm = mpl.cm.ScalarMappable(norm=mpl.colors.Normalize(vmin, vmax), cmap=cmap)
        ax.figure.colorbar(sm, ax=ax, shrink=0.8, label="height [m]")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(hm.name if title is None else title)
    return ax


def plot_surface(hm: Heightmap, ax=None, max_cells: int = 128, cmap="terrain", title: str | None = None,
                 elev_deg: float = 35, azim_deg: float = -60):
    """A 3-D surface of ``hm`` (downsampled to at most ``max_cells`` a side), equal x/y scale."""
    ax = _axes(ax, projection="3d")
    step = max(1, int(np.ceil(max(hm.shape) / max_cells)))
    z = hm.heights_m[::step, ::step]
    x, y = np.meshgrid(hm.x_m()[::step], hm.y_m()[::step])
    ax.plot_surface(x, y, np.ma.masked_invalid(z), cmap=cmap, linewidth=0, antialiased=False,
                    rcount=z.shape[0], ccount=z.shape[1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    relief = max(hm.relief_m(), 0.2)
    ax.set_box_aspect((hm.width_m, hm.height_m, max(relief, 0.15 * max(hm.width_m, hm.height_m))))
    ax.view_init(elev_deg, azim_deg)
    ax.set_title(hm.name if title is None else title)
    return ax


def plot_profile(hm: Heightmap, y_m: float, ax=None, label: str | None = None):
    """Heights along the row nearest ``y_m`` [m], against x [m]."""
    ax = _axes(ax)
    iy = int(np.clip(round(y_m / hm.resolution_m - 0.5), 0, hm.shape[0] - 1))
    ax.plot(hm.x_m(), hm.heights_m[iy], label=label or f"{hm.name}, y = {hm.y_m()[iy]:.2f} m")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("height [m]")
    return ax


#: Colours of labelled poses: traversable, non-traversable, unlabelled.
LABEL_COLOURS = {True: "#2ca02c", False: "#d62728", None: "#7f7f7f"}


def _default_scale():
    """The scale (:class:`travlib.robot_spec.RobotScale`) of the robot a plot names none of."""
    from .robot_spec import DEFAULT_ROBOT, ROBOTS

    return ROBOTS[DEFAULT_ROBOT].scaled


def plot_run(poses, progress_m=None, threshold_m: float | None = None, ax=None, lw: float = 2.5,
             start_marker=True):
    """Draw one run's path [m] on ``ax``, each segment coloured by the label of its pose.

    ``progress_m`` (one value per pose, NaN where unlabelled) gives the label
    ``progress_m > threshold_m`` (``None``: the default robot's label ``d``); without it the
    path is drawn in grey.
    """
    from matplotlib.collections import LineCollection

    ax = _axes(ax)
    if threshold_m is None:
        threshold_m = _default_scale().threshold_m
    x = np.asarray(poses["x_m"], dtype=float)
    y = np.asarray(poses["y_m"], dtype=float)
    if len(x) < 2:
        return ax
    if progress_m is None:
        colours = [LABEL_COLOURS[None]] * (len(x) - 1)
    else:
        p = np.asarray(progress_m, dtype=float)
        colours = [LABEL_COLOURS[None] if np.isnan(v) else LABEL_COLOURS[bool(v > threshold_m)]
                   for v in p[:-1]]
    segs = np.stack([np.c_[x[:-1], y[:-1]], np.c_[x[1:], y[1:]]], axis=1)
    ax.add_collection(LineCollection(segs, colors=colours, linewidths=lw, capstyle="round"))
    if start_marker:
        yaw = float(poses["yaw_rad"].iloc[0])
        ax.annotate("", xy=(x[0] + 0.35 * np.cos(yaw), y[0] + 0.35 * np.sin(yaw)), xytext=(x[0], y[0]),
                    arrowprops=dict(arrowstyle="-|>", color="gold", lw=2))
    return ax


def label_legend(ax, loc="upper right"):
    """A legend for :data:`LABEL_COLOURS`."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=LABEL_COLOURS[True], lw=3, label="traversable"),
               Line2D([], [], color=LABEL_COLOURS[False], lw=3, label="non-traversable"),
               Line2D([], [], color=LABEL_COLOURS[None], lw=3, label="no label (last T of a run)"),
               Line2D([], [], color="gold", marker=">", lw=0, label="start pose")]
    ax.legend(handles=handles, loc=loc, fontsize=8, framealpha=0.9)
    return ax


def plot_stop_sites(sites, ax=None, size: float = 40.0, label: str | None = "stop site"):
    """Mark where the robot was stopped: one marker per stop site (a row of
    :meth:`travlib.sim.dataset.Dataset.stop_site_table`: ``x_m, y_m, seconds``), its area growing
    with the time spent there."""
    ax = _axes(ax)
    if len(sites):
        ax.scatter(sites["x_m"], sites["y_m"], s=size * np.sqrt(np.maximum(sites["seconds"], 0.05)),
                   marker="X", color="#d62728", edgecolor="white", linewidth=0.7, zorder=4, label=label)
    return ax


def plot_patch(patch, ax=None, side_m: float | None = None, vmax_m: float | None = None,
               title: str | None = None):
    """Draw a robot-centred patch: forward is to the right, the robot's left is up, centre = 0 m.

    ``side_m``: the patch's side [m] (``None``: the default robot's patch).
    """
    ax = _axes(ax)
    if side_m is None:
        side_m = _default_scale().patch_side_m
    p = np.asarray(patch, dtype=np.float32)
    v = vmax_m if vmax_m is not None else max(float(np.nanmax(np.abs(p))), 0.02)
    h = side_m / 2
    im = ax.imshow(p, origin="lower", extent=(-h, h, -h, h), cmap="RdBu_r", vmin=-v, vmax=v,
                   interpolation="nearest")
    ax.annotate("", xy=(0.3, 0), xytext=(0, 0), arrowprops=dict(arrowstyle="-|>", color="k", lw=1.5))
    if title:
        ax.set_title(title, fontsize=9)
    return im
