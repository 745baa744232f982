"""The :class:`TraversabilityMap` result, :func:`dense_map` and the map file."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..heightmap import Heightmap
from ._dense import (
    TILE_PX,
    MappingError,
    check_orientations,
    choose_method,
    grid_for,
    per_patch_maps,
    resolve_model,
    shared_maps,
)
from ._poses import cell_poses, heading_yaws, lattice_yaws

#: Format tag and version of map files.
FORMAT = "travlib-traversability-map"
FORMAT_VERSION = 1

#: Headings of the turnability map: the planner's 8 (every 45 degrees).
TURN_ORIENTATIONS = 8

_REQUIRED = ("prob", "yaw_rad", "x_m", "y_m", "turn_prob", "cards")


@dataclass(frozen=True, eq=False)
class TraversabilityMap:
    """Dense oriented traversability (and turnability) of a heightmap; see :mod:`travlib.mapping`.

    Attributes
    ----------
    prob : numpy.ndarray
        ``(K, R, C)`` float32, P(traversable) driving along ``yaw_rad[k]`` from cell
        ``(r, c)``'s pose; NaN where the patch touches unknown terrain or leaves the map.
    yaw_rad : numpy.ndarray
        ``(K,)`` headings ``2 pi k / K`` [rad, CCW from +x].
    x_m, y_m : numpy.ndarray
        ``(C,)`` and ``(R,)`` cell-centre coordinates [m] in the heightmap's frame.
    turn_prob : numpy.ndarray
        ``(R, C)`` float32, P(turning in place by 45 degrees succeeds): the mean of
        ``turn_prob_oriented`` over its headings (NaN if any is unknown).
    cards : dict
        ``{"model": card, "turn_model": card or None}``.
    lattice_yaw_rad : numpy.ndarray
        ``(K,)`` lattice angle of each heading (the pose rule, :func:`cell_poses`).
    pixel_m : float
        Lattice (patch pixel) spacing [m].
    turn_prob_oriented : numpy.ndarray
        ``(Kt, R, C)`` P(turnable) with the robot facing ``turn_yaw_rad[k]`` (the paper's
        rule for a planner's rotation edge: the patch oriented along the node).
    turn_yaw_rad, turn_lattice_yaw_rad : numpy.ndarray
        ``(Kt,)`` headings and lattice angles of the turnability map.
    meta : dict
        Heightmap, method, timing, versions.
    """

    prob: np.ndarray
    yaw_rad: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    turn_prob: np.ndarray
    cards: dict
    lattice_yaw_rad: np.ndarray
    pixel_m: float = 0.02
    turn_prob_oriented: np.ndarray | None = None
    turn_yaw_rad: np.ndarray | None = None
    turn_lattice_yaw_rad: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    # ------------------------------------------------------------ shape
    @property
    def orientations(self) -> int:
        return int(self.prob.shape[0])

    @property
    def shape(self) -> tuple[int, int]:
        """``(R, C)`` cells."""
        return tuple(self.prob.shape[1:])

    @property
    def stride_m(self) -> float:
        """Side of a cell [m]."""
        return float(self.meta.get("stride_m", self.x_m[1] - self.x_m[0] if len(self.x_m) > 1 else 0.0))

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the cells, for ``imshow(origin="lower")``."""
        h = self.stride_m / 2
        return (float(self.x_m[0] - h), float(self.x_m[-1] + h), float(self.y_m[0] - h),
                float(self.y_m[-1] + h))

    def min_prob(self) -> np.ndarray:
        """``(R, C)`` minimum over headings; NaN where any heading is unknown."""
        return self.prob.min(axis=0)

    @property
    def known(self) -> np.ndarray:
        """``(R, C)`` cells known in every heading."""
        return np.isfinite(self.min_prob())

    @property
    def known_fraction(self) -> float:
        """Fraction of cells known in every heading."""
        return float(self.known.mean())

    # ------------------------------------------------------------ lookups
    def poses(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """``(X, Y)`` [m], each ``(R, C)``: where the patches of heading ``k`` are taken."""
        return cell_poses(self.x_m, self.y_m, float(self.lattice_yaw_rad[k]), self.pixel_m)

    def cell_index(self, x_m, y_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(row, col, inside)`` of the cells containing points ``(x, y)`` [m]."""
        s = self.stride_m
        c = np.floor((np.asarray(x_m, float) - (self.x_m[0] - s / 2)) / s).astype(np.int64)
        r = np.floor((np.asarray(y_m, float) - (self.y_m[0] - s / 2)) / s).astype(np.int64)
        inside = (c >= 0) & (c < len(self.x_m)) & (r >= 0) & (r < len(self.y_m))
        return np.clip(r, 0, len(self.y_m) - 1), np.clip(c, 0, len(self.x_m) - 1), inside

    def heading_index(self, yaw_rad) -> np.ndarray:
        """Index of the nearest heading to each ``yaw_rad``."""
        k = self.orientations
        return np.round(np.mod(np.asarray(yaw_rad, float), 2 * np.pi) / (2 * np.pi / k)).astype(np.int64) % k

    def prob_at(self, x_m, y_m, yaw_rad) -> np.ndarray:
        """P(traversable) of the cell containing ``(x, y)`` at the nearest heading (NaN outside)."""
        r, c, inside = self.cell_index(x_m, y_m)
        p = self.prob[self.heading_index(yaw_rad), r, c].astype(np.float64)
        return np.where(inside, p, np.nan)

    # ------------------------------------------------------------ file
    def save(self, path) -> Path:
        """Write the map as ``.npz`` (keys: module docstring of :mod:`travlib.mapping`), atomically."""
        from ..cache import atomic_write

        path = Path(path)
        meta = {**self.meta, "format": FORMAT, "format_version": FORMAT_VERSION}
        arrays = dict(prob=self.prob, yaw_rad=self.yaw_rad, x_m=self.x_m, y_m=self.y_m,
                      turn_prob=self.turn_prob, cards=np.array(json.dumps(self.cards, default=str)),
                      lattice_yaw_rad=self.lattice_yaw_rad, pixel_m=np.array(self.pixel_m),
                      meta=np.array(json.dumps(meta, default=str)))
        if self.turn_prob_oriented is not None:
            arrays.update(turn_prob_oriented=self.turn_prob_oriented, turn_yaw_rad=self.turn_yaw_rad,
                          turn_lattice_yaw_rad=self.turn_lattice_yaw_rad)
        try:
            with atomic_write(path) as fh:
                np.savez_compressed(fh, **arrays)
        except OSError as exc:
            raise MappingError(f"cannot write {path}: {exc.strerror or exc}") from None
        return path

    def __repr__(self) -> str:
        return (f"TraversabilityMap({self.meta.get('heightmap', {}).get('name', '?')!r}, "
                f"{self.orientations} headings x {self.shape[0]} x {self.shape[1]} cells of "
                f"{self.stride_m:g} m, known {self.known_fraction:.0%})")


def load_traversability_map(path) -> TraversabilityMap:
    """Read a map file written by :meth:`TraversabilityMap.save`; :class:`MappingError` if it is not one."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except FileNotFoundError:
        raise MappingError(f"cannot read map {path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise MappingError(f"cannot read map {path}: not a travlib map file ({exc})") from None
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise MappingError(f"{path} is not a travlib map file (missing {', '.join(missing)})")
    meta = json.loads(str(data["meta"])) if "meta" in data else {}
    if meta.get("format", FORMAT) != FORMAT or int(meta.get("format_version", 1)) > FORMAT_VERSION:
        raise MappingError(f"{path}: map format {meta.get('format')}/{meta.get('format_version')}, "
                           f"this travlib reads {FORMAT}/{FORMAT_VERSION}")
    prob = data["prob"]
    k = prob.shape[0] if prob.ndim == 3 else -1
    cells = (len(data["y_m"]), len(data["x_m"]))
    if prob.ndim != 3 or data["yaw_rad"].shape != (k,) or prob.shape[1:] != cells \
            or data["turn_prob"].shape != cells:
        raise MappingError(f"{path}: inconsistent map arrays (prob {prob.shape}, "
                           f"yaw {data['yaw_rad'].shape}, x {data['x_m'].shape}, y {data['y_m'].shape}, "
                           f"turn {data['turn_prob'].shape})")
    return TraversabilityMap(
        prob=prob, yaw_rad=data["yaw_rad"], x_m=data["x_m"], y_m=data["y_m"], turn_prob=data["turn_prob"],
        cards=json.loads(str(data["cards"])),
        lattice_yaw_rad=data.get("lattice_yaw_rad", lattice_yaws(k)),
        pixel_m=float(data.get("pixel_m", 0.02)),
        turn_prob_oriented=data.get("turn_prob_oriented"), turn_yaw_rad=data.get("turn_yaw_rad"),
        turn_lattice_yaw_rad=data.get("turn_lattice_yaw_rad"), meta=meta)


# ------------------------------------------------------------------ computing
def oriented_maps(heightmap: Heightmap, model, orientations: int, x_m, y_m, *, method: str = "auto",
                  tile_px: int = TILE_PX, scheduler=None, threads: int | None = None, progress: bool = False,
                  desc: str = "map"):
    """``(prob (K, R, C) float32, method used)`` of one model on the cells ``x_m, y_m``."""
    from ._engine import SharedCNN

    how = choose_method(model, method)
    pixel_m = float(model.patch.pixel_m)
    if how == "shared":
        engine = SharedCNN(model.net, float(getattr(model, "temperature", 1.0)))
        return shared_maps(heightmap, engine, orientations, x_m, y_m, pixel_m, tile_px=tile_px,
                           scheduler=scheduler, threads=threads, progress=progress, desc=desc), how
    prob = per_patch_maps(heightmap, model, orientations, x_m, y_m, pixel_m, progress=progress, desc=desc)
    return prob, how


def _card(model) -> dict | None:
    if model is None:
        return None
    card = dict(getattr(model, "card", {}) or {})
    card.setdefault("kind", getattr(model, "kind", type(model).__name__))
    return card


def dense_map(heightmap: Heightmap, model=None, turn_model=None, orientations: int = 32,
              stride_m: float = 0.1, *, turn_orientations: int = TURN_ORIENTATIONS, method: str = "auto",
              tile_px: int = TILE_PX, scheduler=None, threads: int | None = None,
              progress: bool = False) -> TraversabilityMap:
    """Dense oriented traversability map of ``heightmap`` (paper, Sec. IV-B).

    Parameters
    ----------
    heightmap : Heightmap
        Any resolution: patches are sampled at the model's 0.02 m per pixel.
    model : model, path or None
        A traversability model (``predict_proba``, ``patch``; CNNs also ``net`` and
        ``temperature``), a model file, or ``None`` for ``shipped_model("cnn")``.
    turn_model : model, path, None or False
        The turnability model (``None``: ``shipped_model("turn-cnn")``; ``False``: no
        turnability, ``turn_prob`` all NaN).
    orientations : int
        Headings ``K``, ``yaw_k = 2 pi k / K``.
    stride_m : float
        Cell side [m]; at least one map pixel and one patch pixel.
    turn_orientations : int
        Headings of the turnability map (the planner's 8).
    method : {"auto", "shared", "per-patch"}
        ``auto``: shared convolutions for an offset-invariant CNN, else per patch.
    tile_px : int
        Lattice image side of a tile [px] (memory per tile grows with its square).
    scheduler : str or distributed.Client, optional
        Run the tiles on this Dask cluster (shared path only).
    threads : int, optional
        Threads of a local run (default: the cores this process may use).
    progress : bool
        A tqdm bar on stderr.

    Raises
    ------
    MappingError
        Bad stride or orientations, or no cell with a fully known patch.
    ModelError
        No shipped model, or a model file that cannot be read.
    """
    k = check_orientations(orientations)
    kt = check_orientations(turn_orientations)
    model = resolve_model(model, "cnn")
    x_m, y_m = grid_for(heightmap, stride_m, float(model.patch.pixel_m))
    if len(x_m) == 0 or len(y_m) == 0:
        raise MappingError(f"stride {stride_m} m leaves no cell on a {heightmap.width_m:g} x "
                           f"{heightmap.height_m:g} m map")
    t0 = time.perf_counter()
    prob, how = oriented_maps(heightmap, model, k, x_m, y_m, method=method, tile_px=tile_px,
                              scheduler=scheduler, threads=threads, progress=progress, desc="traversability")
    seconds_trav = time.perf_counter() - t0
    if not np.isfinite(prob).any():
        raise MappingError(f"no cell of {heightmap.name or 'the heightmap'} ({heightmap.width_m:g} x "
                           f"{heightmap.height_m:g} m, {heightmap.known_fraction:.0%} known) has a fully "
                           f"known {model.patch.side_m:g} m patch: nothing to map")
    turn = None if turn_model is False else resolve_model(turn_model, "turn-cnn")
    if turn is not None:
        if not np.isclose(float(turn.patch.pixel_m), float(model.patch.pixel_m)):
            raise MappingError(f"the turnability model reads {turn.patch.pixel_m:g} m pixels, the "
                               f"traversability model {model.patch.pixel_m:g} m")
        turn_oriented, _ = oriented_maps(heightmap, turn, kt, x_m, y_m, method=method, tile_px=tile_px,
                                         scheduler=scheduler, threads=threads, progress=progress,
                                         desc="turnability")
        turn_prob = turn_oriented.mean(axis=0).astype(np.float32)
    else:
        turn_oriented = np.full((kt, len(y_m), len(x_m)), np.nan, np.float32)
        turn_prob = turn_oriented[0].copy()
    seconds = time.perf_counter() - t0
    from ..cache import library_version

    meta = {"heightmap": {"name": heightmap.name, "shape": list(heightmap.shape),
                          "resolution_m": heightmap.resolution_m, "source": heightmap.meta.get("source")},
            "stride_m": float(stride_m), "method": how, "tile_px": int(tile_px),
            "seconds": round(seconds, 4), "seconds_traversability": round(seconds_trav, 4),
            "pose_rule": "nearest half-point of the heading's lattice (travlib.mapping._poses)",
            "turn_rule": f"turn_prob = mean of turn_prob_oriented over {kt} headings",
            "travlib_version": library_version()}
    return TraversabilityMap(prob=prob, yaw_rad=heading_yaws(k), x_m=x_m, y_m=y_m, turn_prob=turn_prob,
                             cards={"model": _card(model), "turn_model": _card(turn)},
                             lattice_yaw_rad=lattice_yaws(k), pixel_m=float(model.patch.pixel_m),
                             turn_prob_oriented=turn_oriented, turn_yaw_rad=heading_yaws(kt),
                             turn_lattice_yaw_rad=lattice_yaws(kt), meta=meta)
