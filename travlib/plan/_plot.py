"""Plots of plans: paths on a map, the length-probability trade-off, reachability, calibration.

Every function takes and returns a matplotlib ``Axes`` (a new figure when ``ax`` is
None) and never calls ``show()``. Maps are drawn top-down with ``origin="lower"`` and
metric axes (frame of :mod:`travlib.heightmap`).
"""

from __future__ import annotations

import numpy as np

#: Colour map of probabilities: red (0) to green (1), as the paper's paths.
PROB_CMAP = "RdYlGn"


def _axes(ax):
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6.5, 6))
    return ax


def _relief(ax, heightmap) -> None:
    """Shaded relief of ``heightmap`` (nothing if None)."""
    if heightmap is not None:
        from ..plot import shaded_relief

        ax.imshow(shaded_relief(heightmap, cmap="gray"), origin="lower", extent=heightmap.extent_m,
                  interpolation="nearest")


def _backdrop(ax, tmap, heightmap=None, alpha: float = 0.55):
    """Shaded relief of ``heightmap`` (if given) under the map's minimum traversability in green."""
    from matplotlib.colors import LinearSegmentedColormap

    _relief(ax, heightmap)
    green = LinearSegmentedColormap.from_list("trav", [(0.5, 0.5, 0.5, 0.0), (0.05, 0.65, 0.1, 1.0)])
    # minimum over the known headings (NaN only where none is known), as the planner sees a cell
    lo = np.fmin.reduce(np.asarray(tmap.prob, dtype=np.float64), axis=0)
    extent = _extent(tmap)
    ax.imshow(np.ma.masked_invalid(lo), origin="lower", extent=extent, cmap=green, vmin=0, vmax=1,
              alpha=alpha, interpolation="nearest")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")


def _extent(tmap) -> tuple[float, float, float, float]:
    x, y = np.asarray(tmap.x_m), np.asarray(tmap.y_m)
    dx, dy = x[1] - x[0], y[1] - y[0]
    return (x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2)


def draw_start_goal(ax, start, goal=None, size_m: float | None = None):
    """The start pose as a blue arrow (``size_m`` long; default 5 % of the axes' width) and (if
    given) the goal as a white square."""
    x, y, yaw = start
    if size_m is None:
        lo, hi = ax.get_xlim()
        size_m = 0.05 * abs(hi - lo)
    ax.annotate("", xy=(x + size_m * np.cos(yaw), y + size_m * np.sin(yaw)), xytext=(x, y),
                arrowprops=dict(arrowstyle="-|>", color="royalblue", lw=2.5))
    ax.plot([x], [y], "o", ms=6, color="royalblue")
    if goal is not None:
        ax.plot([goal[0]], [goal[1]], "s", ms=9, mfc="white", mec="black", mew=1.5)
    return ax


def plot_paths(tmap, paths, ax=None, heightmap=None, start=None, goal=None, labels=None,
               colour_by: str = "path", lw: float = 2.2, colorbar: bool = True):
    """Paths drawn on the map (backdrop: minimum traversability over headings, green).

    Parameters
    ----------
    tmap : map with ``x_m, y_m, prob``
    paths : list of PlannedPath
    heightmap : Heightmap, optional
        Shaded relief under the map.
    start, goal : optional
        ``(x, y, yaw)`` and ``(x, y)`` to mark.
    labels : list of str, optional
        A text label at the end of each path.
    colour_by : {"path", "edge"}
        One colour per path from its probability (the paper's figure), or each edge
        by its own probability.
    """
    import matplotlib as mpl
    from matplotlib.collections import LineCollection

    ax = _axes(ax)
    _backdrop(ax, tmap, heightmap)
    cmap = mpl.colormaps[PROB_CMAP]
    for i, p in enumerate(paths):
        if not p.reachable or len(p.poses) < 2:
            continue
        xy = p.poses[:, :2]
        if colour_by == "edge":
            seg = np.stack([xy[:-1], xy[1:]], axis=1)
            moving = np.any(seg[:, 0] != seg[:, 1], axis=1)
            ax.add_collection(LineCollection(seg[moving], colors=cmap(p.edge_probabilities[moving]), lw=lw))
        else:
            ax.plot(xy[:, 0], xy[:, 1], color="black", lw=lw + 1.4, solid_capstyle="round")
            ax.plot(xy[:, 0], xy[:, 1], color=cmap(p.probability), lw=lw, solid_capstyle="round")
        if labels is not None:                   # staggered along the paths so that labels do not pile up
            at = xy[int((len(xy) - 1) * (i + 1) / (len(paths) + 1))]
            ax.annotate(labels[i], at, fontsize=8, weight="bold",
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", alpha=0.8))
    if start is not None and goal is not None:
        draw_start_goal(ax, start, goal)
    if colorbar:
        sm = mpl.cm.ScalarMappable(cmap=cmap, norm=mpl.colors.Normalize(0, 1))
        ax.figure.colorbar(sm, ax=ax, shrink=0.8, label="path probability" if colour_by == "path"
                           else "edge probability")
    return ax


def plot_tradeoff(paths, ax=None, highlight=None, labels=None):
    """Length vs probability of a Pareto front (probability on a log axis when it spans decades).

    ``highlight`` indexes the paths to draw as large coloured dots (with ``labels``).
    """
    import matplotlib as mpl

    ax = _axes(ax)
    paths = [p for p in paths if p.reachable]
    if not paths:
        ax.text(0.5, 0.5, "goal unreachable", ha="center", transform=ax.transAxes)
        return ax
    length = np.array([p.length_m for p in paths])
    prob = np.array([p.probability for p in paths])
    ax.step(length, prob, where="post", color="0.6", lw=1, zorder=1)
    ax.plot(length, prob, ".", color="0.3", ms=4, zorder=2, label=f"Pareto front ({len(paths)} paths)")
    if highlight is not None:
        cmap = mpl.colormaps[PROB_CMAP]
        for j, i in enumerate(highlight):
            ax.plot(length[i], prob[i], "o", ms=10, mfc=cmap(prob[i]), mec="black", zorder=3)
            if labels is not None:
                ax.annotate(labels[j], (length[i], prob[i]), xytext=(6, -10), textcoords="offset points")
    positive = prob[prob > 0]
    if len(positive) and positive.max() / max(positive.min(), 1e-300) > 1e3:
        ax.set_yscale("log")
    ax.set_xlabel("path length [m]")
    ax.set_ylabel("path probability")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    return ax


def plot_reachability(graph, reach: np.ndarray, ax=None, heightmap=None, start=None,
                      paths=None, goals=None, goal_labels=None, markers=("s", "o", "*")):
    """The reachability map (blue: surely reachable, grey: not) with optional paths and goals."""
    import matplotlib as mpl
    from matplotlib.colors import LinearSegmentedColormap

    ax = _axes(ax)
    _relief(ax, heightmap)
    blue = LinearSegmentedColormap.from_list("reach", [(0.5, 0.5, 0.5, 0.55), (0.1, 0.35, 0.95, 0.8)])
    xs, ys = graph.cell_xy()
    s = graph.spacing_m
    extent = (xs[0] - s / 2, xs[-1] + s / 2, ys[0] - s / 2, ys[-1] + s / 2)
    im = ax.imshow(np.ma.masked_invalid(reach), origin="lower", extent=extent, cmap=blue, vmin=0, vmax=1,
                   interpolation="nearest")
    ax.figure.colorbar(im, ax=ax, shrink=0.8, label="reachability (best path probability)")
    cmap = mpl.colormaps[PROB_CMAP]
    for i, p in enumerate(paths or []):
        if p.reachable:
            ax.plot(p.poses[:, 0], p.poses[:, 1], color="black", lw=3.6)
            name = goal_labels[i] if goal_labels is not None else markers[i % len(markers)]
            ax.plot(p.poses[:, 0], p.poses[:, 1], color=cmap(p.probability), lw=2.2,
                    label=f"{name}: p = {p.probability:.2g}, {p.length_m:.1f} m")
    for i, g in enumerate(goals or []):
        ax.plot([g[0]], [g[1]], markers[i % len(markers)], ms=12, mfc="white", mec="black", mew=1.5)
    if start is not None:
        ax.set_xlim(extent[0], extent[1])
        draw_start_goal(ax, start)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if paths:
        ax.legend(loc="upper right", fontsize=8)
    return ax


def plot_calibration(table, ax=None, min_count: int = 20, tolerance: float = 0.1):
    """Observed arrival rate against mean predicted path probability, per bin, with intervals.

    ``table`` is :func:`travlib.plan.arrival_calibration`'s DataFrame. Bins with fewer than
    ``min_count`` paths are drawn hollow; the band shows the ``tolerance`` around the diagonal.
    """
    ax = _axes(ax)
    ax.fill_between([0, 1], [-tolerance, 1 - tolerance], [tolerance, 1 + tolerance], color="0.9",
                    label=f"within {tolerance}")
    ax.plot([0, 1], [0, 1], "--", color="0.5", lw=1)
    t = table[table["paths"] > 0]
    big = t["paths"] >= min_count
    err = np.stack([t["arrived_rate"] - t["ci_low"], t["ci_high"] - t["arrived_rate"]])
    for mask, style in ((big, dict(mfc="tab:blue")), (~big, dict(mfc="white"))):
        if mask.any():
            ax.errorbar(t["mean_predicted"][mask], t["arrived_rate"][mask], yerr=err[:, mask.to_numpy()],
                        fmt="o", color="tab:blue", mec="tab:blue", capsize=3, **style,
                        label=f"bins with {'>=' if style['mfc'] != 'white' else '<'} {min_count} paths")
    for _, r in t.iterrows():
        ax.annotate(f"{int(r['paths'])}", (r["mean_predicted"], r["arrived_rate"]), xytext=(5, 4),
                    textcoords="offset points", fontsize=7, color="0.3")
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.02, 1.02)
    ax.set_aspect("equal")
    ax.set_xlabel("predicted path probability (bin mean)")
    ax.set_ylabel("observed arrival rate (95 % Wilson interval)")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_graph_window(graph, tmap, centre_m, half_m: float = 1.0, ax=None, heightmap=None,
                      edge_heading: int = 1, patch_side_m: float | None = None):
    """A window of the planning graph (the paper's figure): nodes, the move edges of one
    heading coloured by probability, and the patch that gives one edge its probability.

    The edge drawn in blue starts at the node nearest to ``centre_m``; its patch (``patch_side_m``,
    default: the map's robot's) is centred at that node and oriented along the edge.
    """
    import matplotlib as mpl
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Polygon

    from ._graph import MOVE, STEP_X, STEP_Y

    ax = _axes(ax)
    _backdrop(ax, tmap, heightmap, alpha=0.35)
    cx, cy = centre_m
    xs, ys = graph.cell_xy()
    jx = np.flatnonzero(np.abs(xs - cx) <= half_m)
    jy = np.flatnonzero(np.abs(ys - cy) <= half_m)
    gx, gy = np.meshgrid(xs[jx], ys[jy])
    ok = graph.node_ok[edge_heading][np.ix_(jy, jx)]
    ax.plot(gx[ok], gy[ok], ".", color="black", ms=4, label="nodes (8 headings each)")
    iy, ix = np.meshgrid(jy, jx, indexing="ij")
    n = graph.node_index(edge_heading, iy.ravel(), ix.ravel())
    t = graph.succ[n, MOVE]
    has = t >= 0
    start = graph.poses(n[has])[:, :2]
    end = graph.poses(t[has])[:, :2]
    cmap = mpl.colormaps[PROB_CMAP]
    ax.add_collection(LineCollection(np.stack([start, end], 1), colors=cmap(graph.edge_prob[n[has], MOVE]),
                                     lw=2.0))
    k = int(np.argmin(np.hypot(start[:, 0] - cx, start[:, 1] - cy))) if has.any() else None
    if k is not None:
        (x, y), (ex, ey) = start[k], end[k]
        yaw = np.arctan2(STEP_Y[edge_heading], STEP_X[edge_heading])
        if patch_side_m is None:
            from ..robot_spec import map_robot_spec

            patch_side_m = map_robot_spec(tmap).scaled.patch_side_m
        c, s, h = np.cos(yaw), np.sin(yaw), patch_side_m / 2
        corners = [(x + c * u - s * v, y + s * u + c * v) for u, v in ((-h, -h), (h, -h), (h, h), (-h, h))]
        ax.add_patch(Polygon(corners, closed=True, fc=(0.3, 0.6, 1.0, 0.25), ec="tab:blue", lw=1.5,
                             label=f"{patch_side_m} m patch of the blue edge"))
        ax.annotate("", xy=(ex, ey), xytext=(x, y),
                    arrowprops=dict(arrowstyle="-|>", color="tab:blue", lw=2.5))
        ax.annotate(f"p = {graph.edge_prob[n[has][k], MOVE]:.2f}", (x, y), xytext=(x, y - h - 0.15),
                    color="tab:blue", fontsize=9, ha="center", va="top",
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", alpha=0.85))
    ax.set_xlim(cx - half_m - 0.7, cx + half_m + 0.7)
    ax.set_ylim(cy - half_m - 0.7, cy + half_m + 0.7)
    ax.legend(loc="upper left", fontsize=8)
    return ax


def plot_edge_calibration(edges, ax=None, bins: int = 10):
    """Observed success of attempted edges against their predicted probability, moves and
    turns apart (``edges``: :meth:`travlib.plan.PlanCheck.edge_outcomes`)."""
    from ._analyse import arrival_calibration

    ax = _axes(ax)
    for kind, colour in (("move", "tab:green"), ("turn", "tab:purple")):
        e = edges[edges["kind"] == kind]
        if not len(e):
            continue
        t = arrival_calibration(e["probability"], e["succeeded"], bins=bins)
        t = t[t["paths"] > 0]
        ax.errorbar(t["mean_predicted"], t["arrived_rate"], yerr=[t["arrived_rate"] - t["ci_low"],
                    t["ci_high"] - t["arrived_rate"]], fmt="o", color=colour, capsize=3,
                    label=f"{kind} edges ({len(e)})")
    ax.plot([0, 1], [0, 1], "--", color="0.5", lw=1)
    ax.set(xlim=(0, 1), ylim=(-0.02, 1.02), xlabel="predicted edge probability (bin mean)",
           ylabel="observed success (95 % Wilson interval)")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return ax
