"""Computing a :class:`~travlib.travmap.TraversabilityMap`: :func:`dense_map` (the type and its file are
:mod:`travlib.travmap`'s)."""

from __future__ import annotations

import time

import numpy as np

from ..classify import ahead_region_m, move_proba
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
from ._feasible import feasible_poses
from ._poses import heading_yaws, lattice_yaws
from ._relief import ahead_relief_map, relief_map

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


def mirrored_turn_map(heightmap: Heightmap, turn_model, orientations: int, x_m, y_m, **kwargs) -> np.ndarray:
    """``(Kt, R, C)`` P(a clockwise turn succeeds) of a turn model that predicts counter-clockwise turns.

    A clockwise turn at ``(x, y)`` facing ``yaw`` is a counter-clockwise turn on the terrain
    mirrored across ``y = H / 2`` (rows reversed) at ``(x, H - y)`` facing ``-yaw``
    (:meth:`~travlib.sim.dataset.Dataset.model_patches`): the model runs on the mirrored heightmap
    at the mirrored cells, and heading ``k`` reads the mirrored map's heading ``-k``. The patch is
    sampled on the mirrored map's own lattice, so its pose may differ from the exact mirror by
    up to one patch pixel (0.02 m).
    """
    height = heightmap.heights_m.shape[0] * heightmap.resolution_m
    mirror = Heightmap(np.ascontiguousarray(heightmap.heights_m[::-1]), heightmap.resolution_m,
                       name=f"{heightmap.name}-mirrored")
    y_mirror = height - np.asarray(y_m, dtype=np.float64)[::-1]
    kwargs.setdefault("desc", "turnability (clockwise)")
    ccw, _ = oriented_maps(mirror, turn_model, orientations, x_m, y_mirror, **kwargs)
    back = (-np.arange(orientations)) % orientations
    return np.ascontiguousarray(ccw[back][:, ::-1, :])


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
    blank = np.full((kt, len(y_m), len(x_m)), np.nan, np.float32)
    turn_ccw = turn_cw = blank
    if turn is not None:
        if not np.isclose(float(turn.patch.pixel_m), float(model.patch.pixel_m)):
            raise MappingError(f"the turnability model reads {turn.patch.pixel_m:g} m pixels, the "
                               f"traversability model {model.patch.pixel_m:g} m")
        turn_ccw, _ = oriented_maps(heightmap, turn, kt, x_m, y_m, method=method, tile_px=tile_px,
                                    scheduler=scheduler, threads=threads, progress=progress,
                                    desc="turnability")
        turn_cw = turn_ccw
        if (getattr(turn, "card", None) or {}).get("turn_frame") == "ccw":
            turn_cw = mirrored_turn_map(heightmap, turn, kt, x_m, y_m, method=method, tile_px=tile_px,
                                        scheduler=scheduler, threads=threads, progress=progress)
    turn_oriented = (0.5 * (turn_ccw + turn_cw)).astype(np.float32)
    turn_prob = turn_oriented.mean(axis=0).astype(np.float32)
    planning = (getattr(model, "card", None) or {}).get("planning") or {}
    smooth, from_rest, clear = planning.get("smooth"), planning.get("from_rest"), planning.get("clear_ahead")
    robot = getattr(model, "robot_spec", None) or model.robot   # a model of a robot file's robot has its spec
    relief = relief_map(heightmap, x_m, y_m, 0.5 * float(model.patch.side_m))[None] if smooth else None
    ahead, tilt = (ahead_relief_map(heightmap, x_m, y_m, heading_yaws(k), ahead_region_m(robot),
                                    return_tilt=True) if clear and from_rest else (None, None))
    move = move_proba(model, prob, relief).astype(np.float32)
    move_rest = (move_proba(model, prob, relief, from_rest=True, ahead_relief_m=ahead,
                            ahead_tilt_deg=tilt).astype(np.float32) if from_rest else None)
    pose_ok = np.stack([feasible_poses(heightmap, *np.meshgrid(x_m, y_m), yaw, robot)
                        for yaw in heading_yaws(kt)])
    seconds = time.perf_counter() - t0
    from ..cache import library_version
    from ..ros import PLACE_KEYS

    where = {k: heightmap.meta[k] for k in PLACE_KEYS if k in heightmap.meta}   # a bag's grid map
    meta = {"heightmap": {"name": heightmap.name, "shape": list(heightmap.shape),
                          "resolution_m": heightmap.resolution_m, "source": heightmap.meta.get("source"),
                          **where},
            "stride_m": float(stride_m), "method": how, "tile_px": int(tile_px),
            "seconds": round(seconds, 4), "seconds_traversability": round(seconds_trav, 4),
            "pose_rule": "nearest half-point of the heading's lattice (travlib.mapping._poses)",
            "turn_rule": f"turn_prob = mean of turn_prob_oriented over {kt} headings; turn_prob_oriented = "
                         "mean of turn_prob_ccw and turn_prob_cw",
            "turn_directions": "ccw: the turn model on the patch; cw: on the mirrored patch (the model's "
                               "turn_frame is ccw)" if turn_cw is not turn_ccw else
                               "the turn model does not tell the directions apart: "
                               "turn_prob_cw = turn_prob_ccw",
            "move_rule": ("move_prob = the model's planning map (card 'planning') of prob" +
                          (", its smooth map where the cell's relief (travlib.mapping.relief_map over the "
                           "patch's inscribed disc) is at most the card's relief_max_m" if smooth else "") +
                          ("; move_prob_rest = the same with the card's from_rest map (a move started at "
                           "rest)" if from_rest else "") +
                          (", its clear_ahead map where the relief ahead (travlib.mapping.ahead_relief_map "
                           "over travlib.classify.ahead_region_m at the cell's heading) is at most the "
                           "card's relief_max_m" + (" and the tilt of its plane at most the card's "
                                                    "tilt_max_deg" if "tilt_max_deg" in clear else "")
                           if ahead is not None else ""))
                         if planning else "move_prob = prob (the "
                         "model's card has no planning map)",
            "pose_rule_feasible": "pose_ok: travlib.mapping.feasible_poses at the cell centre, robot "
                                  f"{model.robot!r}",
            "travlib_version": library_version()}
    return TraversabilityMap(prob=prob, yaw_rad=heading_yaws(k), x_m=x_m, y_m=y_m, turn_prob=turn_prob,
                             cards={"model": _card(model), "turn_model": _card(turn)},
                             lattice_yaw_rad=lattice_yaws(k), pixel_m=float(model.patch.pixel_m),
                             turn_prob_oriented=turn_oriented, turn_yaw_rad=heading_yaws(kt),
                             turn_lattice_yaw_rad=lattice_yaws(kt), meta=meta, move_prob=move,
                             turn_prob_ccw=turn_ccw, turn_prob_cw=turn_cw, pose_ok=pose_ok,
                             move_prob_rest=move_rest,
                             elevation_m=heightmap.height_at(*np.meshgrid(x_m, y_m)).astype(np.float32))
