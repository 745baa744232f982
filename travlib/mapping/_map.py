"""Computing a :class:`~travlib.travmap.TraversabilityMap`: :func:`dense_map` (the type and its file are
:mod:`travlib.travmap`'s)."""

from __future__ import annotations

import time

import numpy as np

from ..heightmap import Heightmap
from ..travmap import TraversabilityMap, read_map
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
from ._poses import heading_yaws, lattice_yaws

#: Headings of the turnability map: the planner's 8 (every 45 degrees).
TURN_ORIENTATIONS = 8


def load_traversability_map(path) -> TraversabilityMap:
    """Read a map file written by :meth:`TraversabilityMap.save` (:func:`travlib.travmap.read_map`)."""
    return read_map(path)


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
