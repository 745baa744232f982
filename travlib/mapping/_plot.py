"""Drawing and exporting traversability maps: overlays on shaded relief, PNG and GeoTIFF."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..heightmap import Heightmap
from ._dense import MappingError

#: Overlay colours: traversable (opacity = probability) and unknown.
GREEN = (0.10, 0.65, 0.15)
UNKNOWN = (0.55, 0.75, 0.95)


def relief_grey(hm: Heightmap, vert_exag: float = 2.0, max_px: int = 2000) -> np.ndarray:
    """Grey hill shading RGBA of ``hm`` lit from the north-west (unknown cells light grey).

    Maps larger than ``max_px`` a side are decimated first (a figure shows no more).
    """
    from matplotlib.colors import LightSource

    step = max(1, -(-max(hm.shape) // max_px))
    z = np.asarray(hm.heights_m[::step, ::step], np.float64)
    known = np.isfinite(z)
    filled = np.where(known, z, np.nanmin(z))
    res = hm.resolution_m * step
    shade = LightSource(azdeg=315, altdeg=45).hillshade(filled, vert_exag=vert_exag, dx=res, dy=res)
    grey = np.where(known, 0.3 + 0.6 * shade, 0.85)
    rgba = np.ones(z.shape + (4,))
    rgba[..., :3] = grey[..., None]
    return rgba


def overlay_rgba(prob: np.ndarray, max_alpha: float = 0.85) -> np.ndarray:
    """RGBA ``(R, C, 4)`` overlay: green with opacity ``max_alpha * prob``, unknown (NaN) pale blue."""
    p = np.asarray(prob, np.float64)
    rgba = np.zeros(p.shape + (4,))
    known = np.isfinite(p)
    rgba[..., :3] = GREEN
    rgba[..., 3] = np.where(known, max_alpha * np.clip(np.nan_to_num(p), 0, 1), 0.0)
    rgba[~known] = (*UNKNOWN, 0.6)
    return rgba


def plot_traversability(tmap, heightmap: Heightmap | None = None, heading: int | None = None, ax=None,
                        title: str | None = None, legend: bool = True,
                        robot_m: tuple[float, float] | None = None):
    """Draw P(traversable) over the (grey, shaded) relief: green opacity = probability.

    Parameters
    ----------
    tmap : TraversabilityMap
    heightmap : Heightmap, optional
        The relief to draw under the overlay (none: a white background).
    heading : int, optional
        Index into ``tmap.yaw_rad`` (an arrow shows it); ``None``: the minimum over headings.
    robot_m : (length, width), optional
        Draw a robot footprint of this size [m] in the lower left corner, for scale.
    """
    from matplotlib.patches import Patch, Rectangle

    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(5.5, 5))
    if heightmap is not None:
        ax.imshow(relief_grey(heightmap), origin="lower", extent=heightmap.extent_m, interpolation="nearest")
    prob = tmap.min_prob() if heading is None else tmap.prob[heading]
    ax.imshow(overlay_rgba(prob), origin="lower", extent=tmap.extent_m, interpolation="nearest")
    x0, x1, y0, y1 = heightmap.extent_m if heightmap is not None else tmap.extent_m
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    span = max(x1 - x0, y1 - y0)
    if heading is not None:
        yaw = float(tmap.yaw_rad[heading])
        L = 0.12 * span
        cx, cy = x1 - 0.12 * span, y1 - 0.12 * span
        ax.annotate("", xy=(cx + 0.5 * L * np.cos(yaw), cy + 0.5 * L * np.sin(yaw)),
                    xytext=(cx - 0.5 * L * np.cos(yaw), cy - 0.5 * L * np.sin(yaw)),
                    arrowprops=dict(arrowstyle="-|>", color="orange", lw=3, mutation_scale=20))
    if robot_m is not None:
        ln, wd = robot_m
        ax.add_patch(Rectangle((x0 + 0.04 * span, y0 + 0.04 * span), ln, wd, color="red", lw=0))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title is None:
        title = (f"min over {tmap.orientations} headings" if heading is None
                 else f"heading {np.degrees(tmap.yaw_rad[heading]):.0f} deg")
    ax.set_title(title)
    if legend:
        ax.legend(handles=[Patch(color=GREEN, label="traversable (opacity = P)"),
                           Patch(color=UNKNOWN, alpha=0.6, label="unknown")],
                  loc="lower right", fontsize=7, framealpha=0.85)
    return ax


def save_png(tmap, path, heightmap: Heightmap | None = None, dpi: int = 150) -> Path:
    """Write the minimum-over-headings overlay as a PNG, atomically."""
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, no global figure state

    from ..cache import atomic_path

    path = Path(path)
    fig = Figure(figsize=(6.5, 6))
    ax = fig.add_subplot()
    try:
        plot_traversability(tmap, heightmap, ax=ax,
                            title=f"{tmap.meta.get('heightmap', {}).get('name', '')}: P(traversable), "
                                  f"min over {tmap.orientations} headings")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format="png")
    except OSError as exc:
        raise MappingError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def save_geotiff(tmap, path, left_m: float = 0.0, bottom_m: float = 0.0, crs=None,
                 headings=None) -> Path:
    """:func:`travlib.io.save_map_geotiff` (bands, frame: there); a failure is a :class:`MappingError`."""
    from ..io import save_map_geotiff

    return save_map_geotiff(tmap, path, left_m, bottom_m, crs, headings, error=MappingError)
