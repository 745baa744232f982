"""A traversability map in the formats ROS stacks read: map_server maps, costmap_2d values, a
ROS 2 bag of ``grid_map_msgs/GridMap`` + ``nav_msgs/OccupancyGrid``, a multi-band GeoTIFF.

Probability to cell value (each a documented rule, tested against an independent reader)
-----------------------------------------------------------------------------------------
``P`` is a cell's P(traversable) (``prob``: the minimum over headings, or one heading).

* **occupancy** (``nav_msgs/OccupancyGrid``, map_server): ``round(100 (1 - P))``, unknown -1.
* **nav2 map_server image** (``--to nav2``): in ``raw`` mode (the default) the pixel *is* that
  occupancy (0-100) and unknown is 255, which map_server's raw mode reads back exactly; in
  ``trinary`` mode pixels are 0 (occupied: ``1 - P > occupied_thresh``), 254 (free:
  ``1 - P < free_thresh``) or, for unknown cells and those in between, the gray whose occupancy is
  halfway between the thresholds (140 for 0.25 / 0.65: map_saver's 205 would read back as free
  under the thresholds it writes, 0.25); in
  ``scale`` mode a PNG with alpha: gray ``round(255 P)``, transparent where unknown.
  ``costmap_2d``'s static layer turns occupancy into cost: with ``trinary_costmap: false`` it
  keeps the grades, with the default ``true`` only free / lethal / unknown.
* **costmap_2d cost** (``--to costmap``): 255 unknown (``NO_INFORMATION``), 254 lethal
  (``LETHAL_OBSTACLE``) where ``P <= lethal_prob``, else ``round(252 (1 - P) / (1 - lethal_prob))``,
  0 (free) at ``P = 1`` rising to 252 at the lethal threshold; 253 (inscribed) is left to the
  inflation layer.

Frames: :mod:`travlib.ros._gridmap`. The map's origin in the ROS frame is, in this order, the one
given, the one its heightmap came with (a bag's ``origin_m``), a GeoTIFF heightmap's lower-left
corner, else ``(0, 0)``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import TravlibError
from ._gridmap import GridFrame

#: Export targets of ``travlib export --to``.
TARGETS = ("nav2", "costmap", "bag", "geotiff")
#: map_server's image modes.
NAV2_MODES = ("raw", "trinary", "scale")
#: costmap_2d's special costs.
FREE, INSCRIBED, LETHAL, NO_INFORMATION = 0, 253, 254, 255


class ExportError(TravlibError):
    """A map that cannot be exported as asked (bad heading, bad output path, bad parameter)."""


def occupancy_percent(prob: np.ndarray) -> np.ndarray:
    """int8 occupancy 0-100 of P(traversable) (module docstring); NaN -> -1."""
    p = np.asarray(prob, np.float64)
    occ = np.where(np.isfinite(p), np.rint(100.0 * (1.0 - np.clip(p, 0.0, 1.0))), -1)
    return occ.astype(np.int8)


def costmap_cost(prob: np.ndarray, lethal_prob: float = 0.05) -> np.ndarray:
    """uint8 costmap_2d cost of P(traversable) (module docstring)."""
    if not 0.0 <= lethal_prob < 1.0:
        raise ExportError(f"lethal probability must be in [0, 1), got {lethal_prob}")
    p = np.clip(np.asarray(prob, np.float64), 0.0, 1.0)
    graded = np.rint(252.0 * (1.0 - p) / (1.0 - lethal_prob))
    cost = np.where(p <= lethal_prob, LETHAL, np.minimum(graded, 252))
    cost = np.where(np.isfinite(np.asarray(prob, np.float64)), cost, NO_INFORMATION)
    return cost.astype(np.uint8)


def _heightmap_corner(tmap, origin_m: Sequence[float] | None) -> tuple[tuple[float, float], object]:
    """``((x, y), crs)``: where the lower-left corner of ``tmap``'s heightmap lies (module docstring's
    order) and, for a GeoTIFF heightmap, its coordinate system (else ``None``)."""
    hm_meta = tmap.meta.get("heightmap", {}) or {}
    if origin_m is not None:
        return (float(origin_m[0]), float(origin_m[1])), None
    if hm_meta.get("origin_m") is not None:
        return (float(hm_meta["origin_m"][0]), float(hm_meta["origin_m"][1])), None
    from ..io import source_georeference

    geo = source_georeference(hm_meta["source"]) if hm_meta.get("source") else None
    return ((geo[0], geo[1]), geo[2]) if geo is not None else ((0.0, 0.0), None)


def map_frame(tmap, frame_id: str | None = None, origin_m: Sequence[float] | None = None) -> GridFrame:
    """Where ``tmap``'s cells lie in the ROS frame ``frame_id`` (default: the frame its heightmap came
    in, a bag's, else ``map``); ``origin_m``: its heightmap's lower-left corner there (default: module
    docstring)."""
    hm_meta = tmap.meta.get("heightmap", {}) or {}
    frame_id = frame_id or hm_meta.get("frame_id") or "map"
    origin_m, _ = _heightmap_corner(tmap, origin_m)
    s = float(tmap.stride_m)
    x0 = round(float(origin_m[0]) + float(tmap.x_m[0]) - s / 2, 9)   # to the nm: no 1.9999999999999998
    y0 = round(float(origin_m[1]) + float(tmap.y_m[0]) - s / 2, 9)
    stamp = int(hm_meta.get("stamp_ns") or 0)
    return GridFrame(frame_id=frame_id, origin_m=(x0, y0), resolution_m=s, shape=tuple(tmap.shape),
                     stamp_ns=stamp)


def heading_layer_name(yaw_rad: float) -> str:
    """The layer name of a heading: ``traversability_yaw_011.25`` (degrees, CCW from +x)."""
    return f"traversability_yaw_{np.degrees(yaw_rad) % 360:06.2f}"


def select_headings(tmap, headings_deg: Sequence[float] | None) -> list[int]:
    """Indices of the map's headings named in degrees (within 0.01 degrees); ``None``: none."""
    if headings_deg is None:
        return []
    have = np.degrees(np.asarray(tmap.yaw_rad, np.float64)) % 360
    out = []
    for d in headings_deg:
        gap = np.abs((have - float(d) % 360 + 180) % 360 - 180)
        k = int(np.argmin(gap))
        if gap[k] > 0.01:
            raise ExportError(f"the map has no heading {d:g} deg (its {len(have)} headings: "
                              f"{', '.join(f'{h:g}' for h in have[:8])}{', ...' if len(have) > 8 else ''})")
        out.append(k)
    return out


def _layers(tmap, headings: Sequence[int]) -> dict[str, np.ndarray]:
    """``{name: [r, c]}``: the minimum over headings, then the headings of indices ``headings``."""
    layers = {"traversability_min": tmap.min_prob()}
    for k in headings:
        layers[heading_layer_name(tmap.yaw_rad[k])] = tmap.prob[k]
    return layers


def _write_pgm(path: Path, image: np.ndarray) -> None:
    """Binary PGM (P5), 8 bits; ``image`` row 0 at the top."""
    img = np.ascontiguousarray(image, np.uint8)
    with open(path, "wb") as fh:
        fh.write(f"P5\n{img.shape[1]} {img.shape[0]}\n255\n".encode("ascii"))
        fh.write(img.tobytes())


def _yaml_text(fields: dict) -> str:
    """YAML of flat ``fields`` (numbers, strings, lists of numbers) in map_server's style."""
    lines = []
    for key, value in fields.items():
        if isinstance(value, (list, tuple)):
            lines.append(f"{key}: [{', '.join(repr(float(v)) for v in value)}]")
        elif isinstance(value, str):
            lines.append(f"{key}: {json.dumps(value)}")
        else:
            lines.append(f"{key}: {value!r}")
    return "\n".join(lines) + "\n"


def _prepare_dir(out: Path) -> Path:
    if out.exists() and not out.is_dir():
        raise ExportError(f"--out {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExportError(f"cannot create {out}: {exc.strerror or exc}") from None
    return out


def export_nav2(tmap, out: Path, frame: GridFrame, headings: list[int], mode: str = "raw",
                occupied_thresh: float = 0.65, free_thresh: float = 0.25) -> list[Path]:
    """map_server maps (image + YAML) of the minimum over headings and of ``headings``."""
    if mode not in NAV2_MODES:
        raise ExportError(f"unknown map_server mode {mode!r} (use {', '.join(NAV2_MODES)})")
    if not 0.0 <= free_thresh < occupied_thresh <= 1.0:
        raise ExportError(f"need 0 <= free_thresh < occupied_thresh <= 1, got {free_thresh}, "
                          f"{occupied_thresh}")
    from PIL import Image

    out = _prepare_dir(out)
    written = []
    for name, prob in _layers(tmap, headings).items():
        occ = occupancy_percent(prob)
        if mode == "raw":
            img, suffix = np.where(occ < 0, 255, occ).astype(np.uint8), ".pgm"
        elif mode == "trinary":
            o = occ.astype(np.float64) / 100.0
            middle = int(round(255 * (1 - (free_thresh + occupied_thresh) / 2)))   # unknown
            graded = np.where(o > occupied_thresh, 0, np.where(o < free_thresh, 254, middle))
            img = np.where(occ < 0, middle, graded)
            suffix = ".pgm"
        else:
            p = np.asarray(prob, np.float64)
            gray = np.where(np.isfinite(p), np.rint(255 * np.clip(p, 0, 1)), 128).astype(np.uint8)
            alpha = np.where(np.isfinite(p), 255, 0).astype(np.uint8)
            img, suffix = np.stack([gray, alpha], axis=-1), ".png"
        image_path = out / f"{name}{suffix}"
        top_first = np.flipud(img)
        if suffix == ".pgm":
            _write_pgm(image_path, top_first)
        else:
            Image.fromarray(np.ascontiguousarray(top_first), mode="LA").save(image_path)
        yaml_path = out / f"{name}.yaml"
        yaml_path.write_text(_yaml_text({
            "image": image_path.name, "mode": mode, "resolution": frame.resolution_m,
            "origin": [frame.origin_m[0], frame.origin_m[1], 0.0], "negate": 0,
            "occupied_thresh": occupied_thresh, "free_thresh": free_thresh}))
        written += [image_path, yaml_path]
    return written


def export_costmap(tmap, out: Path, frame: GridFrame, headings: list[int],
                   lethal_prob: float = 0.05) -> list[Path]:
    """costmap_2d cost images (8-bit PGM of the costs themselves, row 0 at the top) + YAML."""
    out = _prepare_dir(out)
    written = []
    for name, prob in _layers(tmap, headings).items():
        cost = costmap_cost(prob, lethal_prob)
        image_path = out / f"{name}_cost.pgm"
        _write_pgm(image_path, np.flipud(cost))
        yaml_path = out / f"{name}_cost.yaml"
        yaml_path.write_text(_yaml_text({
            "image": image_path.name, "encoding": "costmap_2d", "resolution": frame.resolution_m,
            "origin": [frame.origin_m[0], frame.origin_m[1], 0.0], "frame_id": frame.frame_id,
            "free": FREE, "lethal": LETHAL, "no_information": NO_INFORMATION, "lethal_prob": lethal_prob,
            "cost_rule": f"255 unknown; 254 where P <= {lethal_prob:g}; else round(252 (1 - P) / "
                         f"(1 - {lethal_prob:g})); P = P(traversable) of {name}"}))
        written += [image_path, yaml_path]
    return written


def export_bag(tmap, out: Path, frame: GridFrame, headings: list[int], topic: str = "/traversability",
               elevation: np.ndarray | None = None) -> list[Path]:
    """A ROS 2 bag (``.mcap`` file, or a rosbag2 folder) with one ``grid_map_msgs/GridMap`` on
    ``topic`` (layers ``elevation`` if known, ``traversability_min``, one per heading of ``headings``,
    ``turnability``) and the minimum's ``nav_msgs/OccupancyGrid`` on ``topic + '/occupancy'``."""
    from ._bag import gridmap_message, occupancy_grid_message, write_bag
    from ._types import GRID_MAP, OCCUPANCY_GRID

    if out.suffix.lower() == ".bag":
        raise ExportError("--to bag writes ROS 2 bags: give FILE.mcap or a folder")
    layers = {}
    if elevation is not None:
        layers["elevation"] = elevation
    layers.update(_layers(tmap, headings))
    layers["turnability"] = tmap.turn_prob
    grid = gridmap_message(layers, frame, ros_version=2)
    occ = occupancy_grid_message(occupancy_percent(tmap.min_prob()), frame, ros_version=2)
    stamp = frame.stamp_ns
    try:
        write_bag(out, [(topic, GRID_MAP, stamp, grid), (f"{topic.rstrip('/')}/occupancy", OCCUPANCY_GRID,
                                                          stamp, occ)])
    except OSError as exc:
        raise ExportError(f"cannot write {out}: {exc.strerror or exc}") from None
    return [out]


def export_map(tmap, to: str, out, *, headings_deg: Sequence[float] | None = None,
               frame_id: str | None = None, origin_m: Sequence[float] | None = None, mode: str = "raw",
               lethal_prob: float = 0.05,
               topic: str = "/traversability", elevation: np.ndarray | None = None) -> dict:
    """Export ``tmap`` to ``to`` (one of :data:`TARGETS`) at ``out``; a summary dict.

    ``headings_deg``: headings to write beside the minimum (nav2, costmap: none by default;
    bag, geotiff: all by default). ``elevation``: heights [m] at the map's cells for the bag's
    ``elevation`` layer (default: the map's own ``elevation_m``, when it has one).
    """
    if to not in TARGETS:
        raise ExportError(f"unknown export target {to!r} (use {', '.join(TARGETS)})")
    t0 = time.perf_counter()
    out = Path(str(out))
    corner, crs = _heightmap_corner(tmap, origin_m)
    frame = map_frame(tmap, frame_id, corner)
    if headings_deg is not None:
        ks = select_headings(tmap, headings_deg)
    else:
        ks = list(range(tmap.orientations)) if to in ("bag", "geotiff") else []
    if to == "nav2":
        files = export_nav2(tmap, out, frame, ks, mode=mode)
    elif to == "costmap":
        files = export_costmap(tmap, out, frame, ks, lethal_prob=lethal_prob)
    elif to == "bag":
        elev = elevation if elevation is not None else tmap.elevation_m
        files = export_bag(tmap, out, frame, ks, topic=topic, elevation=elev)
    else:
        from ..io import save_map_geotiff

        if out.suffix.lower() not in (".tif", ".tiff"):
            raise ExportError(f"--to geotiff needs --out FILE.tif, got {out}")
        # a GeoTIFF heightmap's coordinate system is kept with its corner
        files = [save_map_geotiff(tmap, out, *corner, crs=crs, headings=ks, error=ExportError)]
    return {"to": to, "out": str(out), "files": [str(f) for f in files], "frame_id": frame.frame_id,
            "origin_m": [round(v, 6) for v in frame.origin_m], "resolution_m": frame.resolution_m,
            "cells": [int(v) for v in frame.shape],
            "headings_deg": [round(float(np.degrees(tmap.yaw_rad[k])), 4) for k in ks],
            "seconds": round(time.perf_counter() - t0, 3)}
