"""The traversability map: one type and one file, written by the mapping stage and read by the planner.

A :class:`TraversabilityMap` holds the oriented probabilities of a heightmap's cells (numpy
only; it knows nothing of models or planners): :mod:`travlib.mapping` computes and writes it,
:mod:`travlib.plan` reads and plans on it. The file is one ``.npz`` read with
``allow_pickle=False``:

=====================  ===============  ==============================================
key                    shape, dtype     meaning
=====================  ===============  ==============================================
``prob``               (K, R, C) f4     P(traversable) along ``yaw_rad[k]``; NaN unknown
``yaw_rad``            (K,) f8          headings ``2 pi k / K`` [rad, CCW from +x]
``x_m``, ``y_m``       (C,), (R,) f8    cell centres [m] in the heightmap's frame
``turn_prob``          (R, C) f4        P(turning in place by 45 degrees succeeds)
``move_prob``          (K, R, C) f4     P(a planned move along ``yaw_rad[k]`` succeeds) (optional)
``move_prob_rest``     (K, R, C) f4     the same for a move started at rest (optional)
``cards``              JSON text        ``{"model": card, "turn_model": card}`` (optional)
``lattice_yaw_rad``    (K,) f8          the pose lattice's angle per heading (optional)
``pixel_m``            ()               the lattice's spacing [m] (optional, 0.02)
``turn_prob_oriented`` (Kt, R, C) f4    P(turnable) facing ``turn_yaw_rad[k]`` (optional)
``turn_yaw_rad``,      (Kt,) f8         its headings and lattice angles (optional)
``turn_lattice_yaw_rad``
``turn_prob_ccw``,     (Kt, R, C) f4    P(turning counter-clockwise / clockwise by 45 degrees
``turn_prob_cw``                        succeeds) facing ``turn_yaw_rad[k]`` (optional)
``pose_ok``            (Kt, R, C) bool  the robot's body fits at the cell's pose facing
                                        ``turn_yaw_rad[k]`` (optional)
``elevation_m``        (R, C) f4        the heightmap's height at the cell centre [m] (optional)
``meta``               JSON text        heightmap, method, timing, versions, format (optional)
=====================  ===============  ==============================================

``prob`` is the paper's per-patch label (the robot advances ``d`` within ``T``, on the natural mix of
every pose of the training runs); ``move_prob`` is the same model's output with *planning semantics*
(the robot arrives at the pose driving, or at rest after a turn: :mod:`travlib.classify._planning`),
what the planner multiplies. A map without it (older files, models without a ``planning`` card entry)
plans on ``prob``. ``move_prob_rest`` is the move probability of a robot that starts the move at rest
(the path's start, or after a turn in place: the card's ``planning["from_rest"]`` map); a map without
it plans every move as if the robot were driving.

Where a cell's patch is taken: the pose of cell ``(r, c)`` at heading ``k`` is the half-point
of the square lattice of angle ``lattice_yaw_rad[k]`` and spacing ``pixel_m`` nearest to the
cell's centre (:func:`cell_poses`), so that the mapping stage can share the network's
convolutions between neighbouring cells (:mod:`travlib.mapping`).
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import TravlibError

#: Format tag and version of map files.
FORMAT = "travlib-traversability-map"
FORMAT_VERSION = 1

#: Keys every map file has.
MAP_KEYS = ("prob", "yaw_rad", "x_m", "y_m", "turn_prob")


def lattice_yaws(orientations: int) -> np.ndarray:
    """The lattice angle ``beta_k`` [rad] of every heading: ``yaw_k`` modulo a quarter turn."""
    return 0.5 * np.pi * ((4 * np.arange(orientations)) % orientations) / orientations


def lattice_index(x_m, y_m, beta_rad: float, pixel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Integer lattice coordinates ``(i, j)`` of the half-point nearest to each ``(x, y)``."""
    c, s = np.cos(beta_rad), np.sin(beta_rad)
    x = np.asarray(x_m, np.float64)
    y = np.asarray(y_m, np.float64)
    i = np.floor((c * x + s * y) / pixel_m).astype(np.int64)
    j = np.floor((-s * x + c * y) / pixel_m).astype(np.int64)
    return i, j


def lattice_point_m(a, b, beta_rad: float, pixel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """World coordinates [m] of lattice coordinates ``(a, b)`` (half-points: ``i + 0.5``)."""
    c, s = np.cos(beta_rad), np.sin(beta_rad)
    a = np.asarray(a, np.float64) * pixel_m
    b = np.asarray(b, np.float64) * pixel_m
    return c * a - s * b, s * a + c * b


def cell_poses(x_m, y_m, beta_rad: float, pixel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The poses ``(X, Y)`` [m] (each ``(R, C)``) of the cells with centres ``x_m (C,)``, ``y_m (R,)``.

    ``beta_rad`` is the heading's lattice angle (``TraversabilityMap.lattice_yaw_rad[k]``);
    the heading itself is ``yaw_rad[k]``.
    """
    xx, yy = np.meshgrid(np.asarray(x_m, np.float64), np.asarray(y_m, np.float64))
    i, j = lattice_index(xx, yy, beta_rad, pixel_m)
    return lattice_point_m(i + 0.5, j + 0.5, beta_rad, pixel_m)


@dataclass(frozen=True, eq=False)
class TraversabilityMap:
    """Dense oriented traversability (and turnability) of a heightmap (module docstring).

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
    lattice_yaw_rad : numpy.ndarray or None
        ``(K,)`` lattice angle of each heading (the pose rule, :func:`cell_poses`);
        ``None``: :func:`lattice_yaws`.
    pixel_m : float
        Lattice (patch pixel) spacing [m].
    turn_prob_oriented : numpy.ndarray or None
        ``(Kt, R, C)`` P(turnable) with the robot facing ``turn_yaw_rad[k]`` (the paper's
        rule for a planner's rotation edge: the patch oriented along the node).
    turn_yaw_rad, turn_lattice_yaw_rad : numpy.ndarray or None
        ``(Kt,)`` headings and lattice angles of the turnability map.
    meta : dict
        Heightmap, method, timing, versions.
    name : str
        A label (a file's stem, a heightmap's name).
    move_prob : numpy.ndarray or None
        ``(K, R, C)`` float32, P(a planned move along ``yaw_rad[k]`` from the cell's pose succeeds):
        planning semantics (module docstring); ``None``: plan on ``prob``.
    turn_prob_ccw, turn_prob_cw : numpy.ndarray or None
        ``(Kt, R, C)`` float32, P(a turn in place by +45 / -45 degrees succeeds) facing
        ``turn_yaw_rad[k]``. A direction-aware turn model gives the clockwise one from the mirrored
        terrain (:func:`travlib.mapping.dense_map`); a model that does not know the direction gives
        the same array for both. ``None``: the planner uses ``turn_prob_oriented`` for both.
    pose_ok : numpy.ndarray or None
        ``(Kt, R, C)`` bool, the robot's footprint fits the terrain at the cell's centre facing
        ``turn_yaw_rad[k]`` (:func:`travlib.mapping.feasible_poses`); the planner drops the poses
        where it does not. ``None``: not tested.
    move_prob_rest : numpy.ndarray or None
        ``(K, R, C)`` float32, like ``move_prob`` for a move the robot starts at rest (after a turn in
        place, or at the path's start); ``None``: the planner uses ``move_prob`` for those too.
    elevation_m : numpy.ndarray or None
        ``(R, C)`` float32, the heightmap's height at the cell centre [m] (bilinear; NaN unknown), for
        exports that carry an elevation layer (:mod:`travlib.ros`). ``None``: not kept.
    """

    prob: np.ndarray
    yaw_rad: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    turn_prob: np.ndarray
    cards: dict = field(default_factory=dict)
    lattice_yaw_rad: np.ndarray | None = None
    pixel_m: float = 0.02
    turn_prob_oriented: np.ndarray | None = None
    turn_yaw_rad: np.ndarray | None = None
    turn_lattice_yaw_rad: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    name: str = ""
    move_prob: np.ndarray | None = None
    turn_prob_ccw: np.ndarray | None = None
    turn_prob_cw: np.ndarray | None = None
    pose_ok: np.ndarray | None = None
    move_prob_rest: np.ndarray | None = None
    elevation_m: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.lattice_yaw_rad is None:
            object.__setattr__(self, "lattice_yaw_rad", lattice_yaws(int(np.shape(self.prob)[0])))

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

    @property
    def planning_prob(self) -> np.ndarray:
        """``(K, R, C)`` what the planner multiplies: ``move_prob`` if the map has it, else ``prob``."""
        return self.prob if self.move_prob is None else self.move_prob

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

    def planning_prob_at(self, x_m, y_m, yaw_rad, from_rest=False) -> np.ndarray:
        """Like :meth:`prob_at`, of what the planner multiplies (:attr:`planning_prob`); where ``from_rest``
        (bool, broadcast against the points), the move from rest (``move_prob_rest``) if the map has it."""
        r, c, inside = self.cell_index(x_m, y_m)
        k = self.heading_index(yaw_rad)
        p = self.planning_prob[k, r, c].astype(np.float64)
        if self.move_prob_rest is not None and np.any(from_rest):
            p = np.where(from_rest, self.move_prob_rest[k, r, c].astype(np.float64), p)
        return np.where(inside, p, np.nan)

    def crop(self, x_range_m: tuple[float, float], y_range_m: tuple[float, float]) -> TraversabilityMap:
        """The part of the map whose cell centres fall in the given ranges [m]."""
        xs, ys = np.asarray(self.x_m), np.asarray(self.y_m)
        c0, c1 = np.searchsorted(xs, x_range_m[0]), np.searchsorted(xs, x_range_m[1], side="right")
        r0, r1 = np.searchsorted(ys, y_range_m[0]), np.searchsorted(ys, y_range_m[1], side="right")
        oriented = self.turn_prob_oriented
        return TraversabilityMap(
            self.prob[:, r0:r1, c0:c1], self.yaw_rad, self.x_m[c0:c1], self.y_m[r0:r1],
            self.turn_prob[r0:r1, c0:c1], self.cards, self.lattice_yaw_rad, self.pixel_m,
            None if oriented is None else oriented[:, r0:r1, c0:c1], self.turn_yaw_rad,
            self.turn_lattice_yaw_rad, dict(self.meta), f"{self.name}-crop",
            *(None if a is None else a[:, r0:r1, c0:c1]
              for a in (self.move_prob, self.turn_prob_ccw, self.turn_prob_cw, self.pose_ok,
                        self.move_prob_rest)),
            None if self.elevation_m is None else self.elevation_m[r0:r1, c0:c1])

    # ------------------------------------------------------------ file
    def save(self, path) -> Path:
        """Write the map as ``.npz`` (keys: module docstring), atomically."""
        from .cache import atomic_write

        path = Path(path)
        meta = {**self.meta, "format": FORMAT, "format_version": FORMAT_VERSION}
        arrays = dict(prob=self.prob, yaw_rad=self.yaw_rad, x_m=self.x_m, y_m=self.y_m,
                      turn_prob=self.turn_prob, cards=np.array(json.dumps(self.cards, default=str)),
                      lattice_yaw_rad=self.lattice_yaw_rad, pixel_m=np.array(self.pixel_m),
                      meta=np.array(json.dumps(meta, default=str)))
        if self.turn_prob_oriented is not None:
            arrays.update(turn_prob_oriented=self.turn_prob_oriented, turn_yaw_rad=self.turn_yaw_rad,
                          turn_lattice_yaw_rad=self.turn_lattice_yaw_rad)
        for key in ("move_prob", "turn_prob_ccw", "turn_prob_cw", "pose_ok", "move_prob_rest", "elevation_m"):
            if getattr(self, key) is not None:
                arrays[key] = getattr(self, key)
        try:
            with atomic_write(path) as fh:
                np.savez_compressed(fh, **arrays)
        except OSError as exc:
            raise TravlibError(f"cannot write {path}: {exc.strerror or exc}") from None
        return path

    def __repr__(self) -> str:
        return (f"TraversabilityMap({self.meta.get('heightmap', {}).get('name', self.name or '?')!r}, "
                f"{self.orientations} headings x {self.shape[0]} x {self.shape[1]} cells of "
                f"{self.stride_m:g} m, known {self.known_fraction:.0%})")


def _json(value, default):
    try:
        return json.loads(str(value))
    except (ValueError, TypeError):
        return default


def read_map(path) -> TraversabilityMap:
    """Read a map file (module docstring) and check it.

    Raises
    ------
    TravlibError
        A missing file, not an ``.npz``, missing keys, another format, inconsistent shapes, or
        fewer than 2 x 2 cells.
    """
    path = Path(path)
    if not path.is_file():
        raise TravlibError(f"no such traversability map file: {path}")
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise TravlibError(f"{path} is not a traversability map (.npz): {exc}") from None
    missing = [k for k in MAP_KEYS if k not in data]
    if missing:
        raise TravlibError(f"{path} is not a traversability map (missing {', '.join(missing)})")
    meta = _json(data["meta"], {}) if "meta" in data else {}
    if meta.get("format", FORMAT) != FORMAT or int(meta.get("format_version", 1)) > FORMAT_VERSION:
        raise TravlibError(f"{path}: map format {meta.get('format')}/{meta.get('format_version')}, "
                           f"this travlib reads {FORMAT}/{FORMAT_VERSION}")
    prob, turn = data["prob"], data["turn_prob"]
    if prob.ndim != 3 or turn.shape != prob.shape[1:] or data["yaw_rad"].shape != prob.shape[:1] \
            or data["x_m"].shape != prob.shape[2:] or data["y_m"].shape != prob.shape[1:2]:
        raise TravlibError(f"{path}: inconsistent map arrays (prob {prob.shape}, turn_prob {turn.shape}, "
                           f"yaw_rad {data['yaw_rad'].shape}, x_m {data['x_m'].shape}, "
                           f"y_m {data['y_m'].shape})")
    for key in ("move_prob", "move_prob_rest"):
        if key in data and data[key].shape != prob.shape:
            raise TravlibError(f"{path}: {key} {data[key].shape} does not match prob {prob.shape}")
    for key in ("turn_prob_ccw", "turn_prob_cw", "pose_ok"):
        if key in data and (data[key].ndim != 3 or data[key].shape[1:] != prob.shape[1:]):
            raise TravlibError(f"{path}: {key} {data[key].shape} does not match the map's cells "
                               f"{prob.shape[1:]}")
    if "elevation_m" in data and data["elevation_m"].shape != prob.shape[1:]:
        raise TravlibError(f"{path}: elevation_m {data['elevation_m'].shape} does not match the map's cells "
                           f"{prob.shape[1:]}")
    if min(prob.shape[1:]) < 2:
        raise TravlibError(f"{path}: a map needs at least 2 x 2 cells, has {prob.shape[1:]}")
    return TraversabilityMap(
        prob=prob, yaw_rad=data["yaw_rad"], x_m=data["x_m"], y_m=data["y_m"], turn_prob=turn,
        cards=_json(data["cards"], {}) if "cards" in data else {},
        lattice_yaw_rad=data.get("lattice_yaw_rad"), pixel_m=float(data.get("pixel_m", 0.02)),
        turn_prob_oriented=data.get("turn_prob_oriented"), turn_yaw_rad=data.get("turn_yaw_rad"),
        turn_lattice_yaw_rad=data.get("turn_lattice_yaw_rad"), meta=meta, name=path.stem,
        move_prob=data.get("move_prob"), turn_prob_ccw=data.get("turn_prob_ccw"),
        turn_prob_cw=data.get("turn_prob_cw"), pose_ok=data.get("pose_ok"),
        move_prob_rest=data.get("move_prob_rest"), elevation_m=data.get("elevation_m"))
