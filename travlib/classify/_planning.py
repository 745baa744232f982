"""Edge probabilities with planning semantics: the probability that a move of a plan succeeds.

Why
    The paper's label asks, of *every* pose of a 20 s run, whether the robot advances ``d`` within
    ``T``. A robot stopped at an obstacle keeps pushing and gives a negative every 1/20 s; a run's
    start is a transient; the calibration (:mod:`travlib.classify._calibration`) matches the
    natural mix of those poses. A planner multiplies edge probabilities along a path and asks
    something else: given that the robot *arrives* at the source pose the way a plan brings it
    there, does it cover the edge ahead? A planned robot arrives either driving (it covered the
    previous edge) or at rest after a turn in place; it never arrives already stuck.

Arrival poses (:func:`arrival_mask`)
    A sample is an *arrival* pose when the robot advanced more than ``d`` along its heading over
    the ``T`` before it (it was driving, the previous edge succeeded) or it is the first pose of
    its run (at rest, the robot's state after a turn in place). Stopped-before samples, the
    persistent negatives of a stuck robot, are not arrivals. On the paper-profile synthetic
    evaluation data 40 % of the samples are arrivals, 85 % of those traversable; of the others
    7 %.

The move probability (:func:`fit_planning_calibration`, :func:`apply_planning_calibration`)
    ``q = g(p)``, with ``p`` the model's calibrated P(traversable) and ``g`` a monotone map fitted
    by isotonic regression of the label of the arrival samples of the held-out terrains (the
    validation split, never the evaluation data) on ``p``. ``g`` is stored as knots
    ``(p_i, q_i)`` and applied by linear interpolation (constant beyond the end knots). Each
    block of the isotonic fit gets the Laplace estimate ``(k + 1) / (n + 2)`` of its ``k`` successes
    in ``n`` samples, so that no edge is certain (``q < 1``) and a block of few samples is pulled
    towards 1/2. The label is the robot's (``d`` within ``T``): an edge of the planning graph is
    1.5 ``d`` long (the robot's ``plan_spacing_m``; 0.18 m, 1.2 s of driving for the P3-AT), the same scale.

Smooth ground (:func:`patch_relief_m`, :func:`smooth_relief_m`)
    The network rates flat ground and some patches that stop a driving robot (a fall into a hole
    at the patch's edge, a slow descent) alike, near its top: one monotone map of ``p`` gives both
    the success rate of their mix (0.995 per move on the paper-profile held-out terrains), and a
    7 m path of 39 such moves 0.82 where the robot always arrives. The patch's *relief*, the RMS
    deviation of the heights in its inscribed disc (radius: half the patch side) from their
    least-squares plane, tells them apart: a patch is *smooth* when its relief is at most a tenth
    of the robot's wheel radius (:data:`SMOOTH_RELIEF_WHEEL_FRACTION`; 8.5 mm for the P3-AT), a
    plane, tilted or not, with nothing on it that a wheel has to climb. Smooth arrival samples
    get their own monotone map (``card["planning"]["smooth"]``), the others the main one; a smooth
    patch whose ``p`` is below every smooth sample the map was fitted on falls back to the main
    map (a steep plane the network distrusts is not made safe by a stratum that never saw one).
    Measured at the paper profile: 5,153 smooth held-out arrival samples, 1 failure; on the
    synthetic evaluation (not fitted on) 10,502 smooth arrival samples succeed 99.80 % of the
    time (the map says 99.94 %; the failures are two runs, a slow climb and a start from rest), the
    rest of the top block (P > 0.96, not smooth) 99.3 %. A map of relief is
    :func:`travlib.mapping.relief_map`; the disc makes it one number per cell for every heading.

Starts from rest (:func:`rest_mask`, ``card["planning"]["from_rest"]``)
    A plan's robot starts a move at rest twice: at the path's start and after every turn in place.
    From rest the robot first accelerates, and the label's ``T`` leaves it less slack: on the
    held-out terrains a run's first pose (at rest) succeeds less often than a driving arrival of the
    same ``p``, and a map fitted on both (one first pose per run against up to 400 driving samples)
    rates starts from rest as if driving. The first poses of the held-out runs (that are not smooth)
    get their own monotone map, ``card["planning"]["from_rest"]``; the main map is fitted on the
    driving arrivals. One first pose per run is few (188 at the paper profile for the P3-AT), and a
    planner's at-rest poses are not a run's random spawn (a turn next to an obstacle leaves the obstacle
    behind the robot): :func:`fit_planning` with ``rest_starts`` adds a population of starts from rest
    simulated on the same held-out terrains, half random and half backed against an obstacle
    (:mod:`travlib.classify._rest_starts`; ``tools/ship_models.py --refit-planning --rest-starts N``),
    to these strata. Measured for the P3-AT, and not shipped: better on spawns, worse on the moves from rest
    of executed plans (the tool's docstring; a planned robot at rest has just turned in place).
    :func:`apply_planning_calibration` with ``from_rest=True`` (the map's
    ``move_prob_rest``) applies it; the planning graph (:mod:`travlib.plan._graph`) gives a move out
    of a pose reached by a rotation (or the start) that probability. A smooth patch keeps the
    smooth map either way (a plane is left from rest as surely as driving: the smooth stratum holds
    both kinds).

Clear ground ahead of a start from rest (:func:`ahead_relief_m`, ``card["planning"]["clear_ahead"]``)
    A planned robot that has just turned away from an obstacle starts its move with the obstacle
    right behind it (a wall against its rear), a pose the training runs, which start at random
    poses and drive forward, hardly ever hold: the network sees the wall in the patch's rear half
    and says 0.34 where the robot simply drives away. A move from rest covers only the ground under
    the robot and one edge ahead (the label's ``d`` within ``T`` too: at most ``v T`` of travel);
    what lies behind its rear or beside it cannot stop it. :func:`ahead_region_m` is that ground,
    from the robot's rear to one planning edge past its front, across its width, both less
    :data:`AHEAD_INSET_M` (terrain touching its faces is not ground it drives over; the feasibility
    test's inset), and its *relief ahead* the RMS deviation of those heights from their plane. A
    start from rest whose disc is not smooth but whose ground ahead is (relief ahead at most the
    smooth threshold) gets its own monotone map, fitted on the held-out runs' first poses of that
    kind; the other starts from rest keep the ``from_rest`` map, now fitted on them alone. Whether a
    pose's body fits there at all is :func:`travlib.mapping.feasible_poses`, not this map. A map of the
    relief ahead is :func:`travlib.mapping.ahead_relief_map` (one rectangle per heading).

    A plane may be steep, and there ``p`` matters: of the clear-ahead starts the shipped CNN rates below
    0.6 on the synthetic evaluation terrains, those on planes tilted 11 to 27 degrees drove off 3 times
    in 11. Clear ground ahead is therefore also *gentle* (cards from training procedure 8): the plane
    of the ground ahead tilted at most :data:`AHEAD_TILT_MAX_DEG` (10 degrees). On clear, gentle ground
    ahead what is left of the patch lies behind or beside the robot, which a move from rest does not
    drive over: the network's low ``p`` there is the obstacle behind (a wall against the rear), not a
    reason to fail, and the ``clear_ahead`` map applies at every ``p`` (its ``p_min`` is 0; the smooth
    stratum keeps its ``p_min``: a smooth disc says nothing of the tilt). Measured on the synthetic
    evaluation terrains, never fitted on (``benchmarks/backed_starts.py``): 325 starts from rest, backed
    against an obstacle or random, clear and gentle ahead: 98.5 % drove off, 11 of the 12 the CNN rates
    below 0.6; clear but steeper: 44, 79.5 %.

Card (``card["planning"]``)
    ``method``, ``population``, ``label``, ``n`` (arrival samples), ``positive_fraction``,
    ``knots_p``, ``knots_q`` (the main map: fitted on the samples that are not smooth when a
    ``smooth`` entry exists, on all otherwise), ``ece_before`` / ``ece_after`` (of ``p`` and of
    ``q`` on the arrival samples it was fitted on), ``fitted_on`` (held-out groups); ``smooth``:
    ``relief_max_m``, ``relief_rule``, ``n``, ``positive_fraction``, ``p_min`` (the lowest ``p``
    the smooth map applies to), ``knots_p``, ``knots_q``; ``from_rest`` (when at least ``2 *
    min_block`` first poses of both classes are not smooth): ``population``, ``n``,
    ``positive_fraction``, ``knots_p``, ``knots_q``, ``ece_after``; ``clear_ahead`` (when at least
    ``min_block`` of those starts are clear ahead, one block of its map, and ``2 * min_block`` are
    not): ``population``, ``relief_max_m``, ``relief_rule``, ``n``, ``positive_fraction``, ``p_min``,
    ``knots_p``, ``knots_q``, ``ece_after``, and from training procedure 8 ``tilt_max_deg``,
    ``tilt_rule`` and ``p_min_fitted`` (``p_min`` is then 0); ``rest_starts`` (when fitted with a population
    of starts from rest): ``population``, ``dataset``, ``config_hash``, ``n``, ``positive_fraction``, and
    ``n_arrivals`` the held-out arrival samples (``n`` then counts both).
    Without ``from_rest`` the main map is fitted on every arrival that is not smooth, starts included
    (cards before training procedure 6); without ``clear_ahead`` every start from rest that is not
    smooth gets the ``from_rest`` map.
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from ..metrics import expected_calibration_error

__all__ = ["AHEAD_INSET_M", "AHEAD_TILT_MAX_DEG", "PLANNING_METHOD", "SMOOTH_RELIEF_WHEEL_FRACTION",
           "ahead_mask", "ahead_region_m", "ahead_relief_m", "apply_planning_calibration", "arrival_flags",
           "arrival_mask", "dataset_arrivals", "fit_planning", "fit_planning_calibration", "move_proba",
           "patch_relief_m", "planning_card", "rest_mask", "smooth_relief_m", "stratum_mask"]

PLANNING_METHOD = ("isotonic regression of the label of arrival samples (moving over the previous T, or "
                   "at the start of their run) of the held-out terrains on the calibrated P; Laplace "
                   "estimate per block; linear between knots; smooth patches (relief at most a tenth of the "
                   "wheel radius) mapped on their own; starts from rest (a run's first pose) mapped on "
                   "their own, those with clear ground ahead (relief over the footprint and one edge ahead "
                   "at most the same, its plane gentle) apart")

#: A patch is smooth when its relief (:func:`patch_relief_m`) is at most this fraction of the robot's wheel
#: radius (module docstring).
SMOOTH_RELIEF_WHEEL_FRACTION = 0.1

#: The region ahead of a move from rest (:func:`ahead_region_m`) stops this far inside the robot's rear and
#: sides [m]: terrain touching its faces (a wall against its rear) is not ground it drives over; the
#: belly's inset of :class:`travlib.mapping.FeasibilityConfig`.
AHEAD_INSET_M = 0.03

#: The ground ahead of a start from rest is *gentle* when the plane fitted to it (:func:`ahead_relief_m`
#: with ``return_tilt``) is tilted at most this much [deg]: a robot at rest leaves clear, gentle ground
#: whatever lies behind or beside it (module docstring, "Clear ground ahead"), so the ``clear_ahead`` map
#: applies there at every ``p``.
AHEAD_TILT_MAX_DEG = 10.0


def smooth_relief_m(robot=None) -> float:
    """The relief [m] at or below which a patch is smooth for ``robot`` (a :class:`~travlib.sim.RobotSpec`
    or a registered robot's name; default: the simulation's): :data:`SMOOTH_RELIEF_WHEEL_FRACTION` of its
    wheel radius."""
    from ..sim import RunConfig
    from ..sim.robots import get_robot

    robot = robot if hasattr(robot, "wheel_radius_m") else get_robot(robot or RunConfig.robot)
    return SMOOTH_RELIEF_WHEEL_FRACTION * float(robot.wheel_radius_m)


def _plane_design(mask: np.ndarray) -> np.ndarray:
    """``(n, 3)`` design of planes ``a + b u + c v`` over the pixels of ``mask`` (a patch-shaped bool array),
    in their order; ``u``, ``v`` in pixels from the patch's centre."""
    u = np.arange(mask.shape[1]) - (mask.shape[1] - 1) / 2.0
    v = np.arange(mask.shape[0]) - (mask.shape[0] - 1) / 2.0
    uu, vv = np.meshgrid(u, v)
    return np.stack([np.ones(int(mask.sum())), uu[mask], vv[mask]], axis=1)


def _disc_mask(side_px: int) -> np.ndarray:
    """The inscribed disc of a ``side_px`` square patch (bool mask)."""
    u = np.arange(side_px) - (side_px - 1) / 2.0
    uu, vv = np.meshgrid(u, u)
    return uu ** 2 + vv ** 2 <= (side_px / 2.0) ** 2


def _masked_relief_m(patches, mask: np.ndarray, batch: int, pixel_m: float | None = None):
    """RMS deviation of each patch's heights under ``mask`` from their least-squares plane [m]; NaN where
    the mask holds an unknown height. With ``pixel_m`` (the patch's pixel side [m]) the pair ``(relief,
    tilt_deg)``, ``tilt_deg`` the plane's angle to the horizontal [deg]."""
    patches = np.asarray(patches)
    if patches.ndim != 3 or patches.shape[1:] != mask.shape:
        raise ModelError(f"patches must be (n, {mask.shape[0]}, {mask.shape[1]}), got shape {patches.shape}")
    design = _plane_design(mask)
    pinv = np.linalg.pinv(design)
    proj = design @ pinv                     # the projection onto planes
    # the plane's slopes along u and v [m/m]: rows 1 and 2 of the pseudo-inverse, per metre
    slope_rows = None if pixel_m is None else pinv[1:] / float(pixel_m)
    out = np.empty(len(patches))
    tilt = np.empty(len(patches))
    for a in range(0, len(patches), batch):
        h = patches[a:a + batch][:, mask].astype(np.float64)
        h -= h.mean(axis=1, keepdims=True)  # NaN stays NaN: an unknown height makes the relief unknown
        res = h - h @ proj.T
        out[a:a + batch] = np.sqrt(np.mean(res * res, axis=1))
        if slope_rows is not None:
            slope = h @ slope_rows.T
            tilt[a:a + batch] = np.degrees(np.arctan(np.hypot(slope[:, 0], slope[:, 1])))
    return out if slope_rows is None else (out, tilt)


def patch_relief_m(patches, *, batch: int = 8192) -> np.ndarray:
    """Relief of each patch ``(n, m, m)`` [m]: the RMS deviation of the heights in its inscribed disc
    (radius ``m / 2`` pixels) from their least-squares plane (module docstring); NaN where the disc
    holds an unknown height."""
    patches = np.asarray(patches)
    if patches.ndim != 3 or patches.shape[1] != patches.shape[2]:
        raise ModelError(f"patches must be (n, m, m), got shape {patches.shape}")
    return _masked_relief_m(patches, _disc_mask(patches.shape[1]), batch)


def ahead_region_m(robot=None) -> tuple[float, float, float]:
    """``(u_rear, u_front, half_width)`` [m] of the ground a move from rest drives over, in the robot's
    frame (``u`` forward from its centre): from its rear, less :data:`AHEAD_INSET_M`, to its front plus
    one planning edge (the scale's ``plan_spacing_m``), across its width less the inset on each side
    (module docstring). ``robot``: a :class:`~travlib.robot_spec.RobotSpec` or a registered robot's name
    (default: the simulation's)."""
    from ..sim import RunConfig
    from ..sim.robots import get_robot

    robot = robot if hasattr(robot, "length_m") else get_robot(robot or RunConfig.robot)
    half_length, half_width = 0.5 * float(robot.length_m), 0.5 * float(robot.width_m)
    return (-half_length + AHEAD_INSET_M, half_length + float(robot.scaled.plan_spacing_m),
            half_width - AHEAD_INSET_M)


def ahead_mask(patch, region_m: tuple[float, float, float]) -> np.ndarray:
    """The pixels of a patch (a :class:`~travlib.patches.PatchConfig`) whose centres lie in the robot-frame
    rectangle ``region_m`` (:func:`ahead_region_m`); :class:`ModelError` when it leaves the patch."""
    from ..patches import patch_axes_m

    rear, front, half_width = region_m
    if front > 0.5 * float(patch.side_m) or -rear > 0.5 * float(patch.side_m) or half_width <= 0:
        raise ModelError(f"the region ahead {region_m} m does not fit a {float(patch.side_m):g} m patch")
    axis = patch_axes_m(patch)
    uu, vv = np.meshgrid(axis, axis)
    return (uu >= rear) & (uu <= front) & (np.abs(vv) <= half_width)


def ahead_relief_m(patches, robot=None, patch=None, *, batch: int = 8192, return_tilt: bool = False):
    """Relief ahead of each patch's robot [m]: the RMS deviation from their least-squares plane of the
    heights of the patch's pixels in :func:`ahead_region_m` (module docstring, "Starts from rest");
    NaN where one is unknown. ``patch``: the patches' :class:`~travlib.patches.PatchConfig` (default: the
    robot's). With ``return_tilt``: the pair ``(relief_m, tilt_deg)``, ``tilt_deg`` the angle of that
    plane to the horizontal [deg] (the ground ahead of a start is gentle when it is at most
    :data:`AHEAD_TILT_MAX_DEG`)."""
    from ..patches import PatchConfig
    from ..sim import RunConfig
    from ..sim.robots import get_robot

    robot = robot if hasattr(robot, "length_m") else get_robot(robot or RunConfig.robot)
    patch = patch or PatchConfig.for_robot(robot)
    return _masked_relief_m(patches, ahead_mask(patch, ahead_region_m(robot)), batch,
                            float(patch.pixel_m) if return_tilt else None)


def arrival_mask(samples, horizon_s: float, threshold_m: float, sample_rate_hz: float) -> np.ndarray:
    """Whether each sample (a dataset's ``samples`` table) is an arrival pose (module docstring).

    A sample is an arrival when the sample ``T`` earlier in the same run has ``progress_m > d``
    (the robot covered ``d`` over the last ``T``), or when it is its run's first pose.
    """
    lag = int(round(horizon_s * sample_rate_hz))
    if lag < 1:
        raise ModelError(f"horizon {horizon_s} s at {sample_rate_hz} Hz is shorter than a sample")
    run = samples["run_id"].to_numpy()
    pose = samples["pose_index"].to_numpy(np.int64)
    progress = samples["progress_m"].to_numpy(np.float64)
    width = int(pose.max()) + 1 if len(pose) else 1
    key = run.astype(np.int64) * width + pose
    order = np.argsort(key, kind="stable")
    want = key - lag
    pos = np.searchsorted(key[order], want)
    pos = np.minimum(pos, len(key) - 1)
    found = (key[order][pos] == want) & (pose >= lag) if len(key) else np.zeros(0, bool)
    before = np.where(found, progress[order][pos], np.nan)
    with np.errstate(invalid="ignore"):
        return (pose == 0) | (before > threshold_m)


def rest_mask(samples) -> np.ndarray:
    """Whether each sample (a dataset's ``samples`` table) is its run's first pose: the robot at rest,
    as after a turn in place (module docstring)."""
    return samples["pose_index"].to_numpy(np.int64) == 0


def _blocks(p: np.ndarray, fitted: np.ndarray, y: np.ndarray):
    """``(p_lo, p_hi, k, n)`` of each block of constant fitted value (``p`` sorted)."""
    cut = np.flatnonzero(np.diff(fitted) != 0) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [len(p)]])
    k = np.add.reduceat(y.astype(np.float64), starts)
    return p[starts], p[ends - 1], k, ends - starts


def fit_planning_calibration(p, y, *, min_block: int = 50,
                             one_class: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Knots ``(knots_p, knots_q)`` of the monotone map from ``p`` to the success rate of ``y`` (module
    docstring).

    A block of the isotonic fit with fewer than ``min_block`` samples absorbs the next one (the top
    block joins the one below), so that every knot rests on some data: at least ``2 * min_block``
    samples of both classes. ``one_class``: a relief stratum's map, for which ``min_block`` samples (one
    block) suffice and a single class is allowed (one block, its Laplace estimate; the smooth stratum,
    whose arrivals may all succeed).
    """
    from sklearn.isotonic import IsotonicRegression

    p = np.asarray(p, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    ok = np.isfinite(p)
    p, y = p[ok], y[ok]
    need = min_block if one_class else 2 * min_block
    if len(p) < need or (not one_class and (y.all() or not y.any())):
        raise ModelError(f"a planning calibration needs at least {need} arrival samples"
                         f"{'' if one_class else ' of both classes'}, got {len(p)} "
                         f"({int(y.sum())} traversable)")
    order = np.argsort(p, kind="stable")
    p, y = p[order], y[order]
    fitted = IsotonicRegression(increasing=True, out_of_bounds="clip").fit_transform(p, y.astype(float))
    merged: list[list[float]] = []  # [p_lo, p_hi, k, n]
    for block in zip(*_blocks(p, fitted, y), strict=True):
        if merged and merged[-1][3] < min_block:  # a block too small to rest on absorbs the next one
            merged[-1] = [merged[-1][0], block[1], merged[-1][2] + block[2], merged[-1][3] + block[3]]
        else:
            merged.append(list(block))
    if len(merged) > 1 and merged[-1][3] < min_block:  # the top block: into the one below
        last = merged.pop()
        merged[-1] = [merged[-1][0], last[1], merged[-1][2] + last[2], merged[-1][3] + last[3]]
    lo, hi, k, n = (np.asarray(c, dtype=np.float64) for c in zip(*merged, strict=True))
    q = np.maximum.accumulate((k + 1.0) / (n + 2.0))  # the smoothing must not break monotony
    centre = 0.5 * (lo + hi)
    return centre, q


def apply_planning_calibration(planning: dict, p, relief_m=None, *, from_rest=False,
                               ahead_relief_m=None, ahead_tilt_deg=None) -> np.ndarray:
    """The move probability of calibrated P ``p`` by a card's ``planning`` entry (NaN stays NaN).

    ``relief_m`` (broadcast against ``p``; :func:`patch_relief_m`): where the entry has a ``smooth``
    map, patches of relief at most its ``relief_max_m`` and ``p`` at least its ``p_min`` use it. Without
    ``relief_m`` every patch gets the main map (the map of the patches that are not smooth; for the
    shipped CNN below the smooth map wherever both apply, so leaving the relief out is conservative).
    ``from_rest`` (bool, broadcast against ``p``): the move starts at rest (module docstring); where the
    entry has a ``from_rest`` map it replaces the main one there (the smooth map still wins).
    ``ahead_relief_m`` (broadcast against ``p``; :func:`ahead_relief_m`): where the entry has a
    ``clear_ahead`` map, moves from rest whose ground ahead is clear (relief at most its
    ``relief_max_m``, ``p`` at least its ``p_min``) use it (the smooth map still wins); when the map has a
    ``tilt_max_deg`` (cards from training procedure 8) the plane ahead must be tilted at most that much
    as well (``ahead_tilt_deg``, broadcast against ``p``; without it the map does not apply).
    """
    p = np.asarray(p, dtype=np.float64)
    out = _knots(planning, p)
    rest = planning.get("from_rest")
    if rest and np.any(from_rest):
        out = np.where(np.broadcast_to(np.asarray(from_rest, dtype=bool), p.shape), _knots(rest, p), out)
    clear = planning.get("clear_ahead")
    if clear and ahead_relief_m is not None and np.any(from_rest):
        use = np.broadcast_to(np.asarray(from_rest, dtype=bool), p.shape) & stratum_mask(
            clear, p, ahead_relief_m, ahead_tilt_deg)
        out = np.where(use, _knots(clear, p), out)
    smooth = planning.get("smooth")
    if smooth and relief_m is not None:
        out = np.where(stratum_mask(smooth, p, relief_m), _knots(smooth, p), out)
    return np.where(np.isfinite(p), out, np.nan)


def _knots(entry: dict, p: np.ndarray) -> np.ndarray:
    """A map's ``(knots_p, knots_q)`` at ``p``, linear between knots."""
    return np.interp(p, np.asarray(entry["knots_p"], float), np.asarray(entry["knots_q"], float))


def stratum_mask(entry: dict, p, relief_m, tilt_deg=None) -> np.ndarray:
    """Where a relief stratum's map (a card's ``planning["smooth"]`` or ``planning["clear_ahead"]``)
    applies: relief at most its ``relief_max_m``, ``p`` at least its ``p_min`` and, for a stratum with a
    ``tilt_max_deg``, ``tilt_deg`` at most that (without ``tilt_deg``: never); NaN relief or tilt: never.
    ``relief_m`` and ``tilt_deg`` broadcast against ``p``."""
    p = np.asarray(p, dtype=np.float64)
    relief = np.broadcast_to(np.asarray(relief_m, dtype=np.float64), p.shape)
    with np.errstate(invalid="ignore"):
        use = (relief <= float(entry["relief_max_m"])) & (p >= float(entry["p_min"]))
    if "tilt_max_deg" in entry:
        use = use & (False if tilt_deg is None else _below(tilt_deg, float(entry["tilt_max_deg"])))
    return use


def planning_card(p, y, fitted_on, *, relief_m=None, smooth_relief_m: float | None = None,
                  from_rest=None, ahead_relief_m=None, ahead_tilt_deg=None, min_block: int = 50,
                  rest_population: str = "first pose of each held-out run (at rest)") -> dict:
    """The card's ``planning`` entry (module docstring) fitted on the calibrated ``p`` and labels ``y`` of
    arrival samples; with their ``relief_m`` and the robot's ``smooth_relief_m`` (:func:`smooth_relief_m`),
    a ``smooth`` map when at least ``2 * min_block`` samples are smooth; with ``from_rest`` (bool: which
    arrivals are their run's first pose, :func:`rest_mask`), a ``from_rest`` map when at least ``2 *
    min_block`` of them, of both classes, are not smooth; with their ``ahead_relief_m`` as well
    (:func:`ahead_relief_m`), a ``clear_ahead`` map of the starts from rest, not smooth, whose ground
    ahead is clear (relief at most ``smooth_relief_m``), when at least ``min_block`` are (one block of
    its map: a one-class stratum like ``smooth``) and ``2 * min_block`` are not, of both classes (the
    ``from_rest`` map is then fitted on those). With their ``ahead_tilt_deg`` too, clear ground ahead must
    also be gentle (tilted at most :data:`AHEAD_TILT_MAX_DEG`), and the map applies at every ``p``
    (``p_min`` 0; the lowest ``p`` it was fitted on is ``p_min_fitted``). ``rest_population`` names the starts
    from rest in those strata's ``population``."""
    p = np.asarray(p, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    smooth = np.zeros(len(p), dtype=bool)
    if relief_m is not None and smooth_relief_m is not None:
        smooth = _below(relief_m, smooth_relief_m) & np.isfinite(p)
        if smooth.sum() < 2 * min_block or (~smooth).sum() < 2 * min_block:
            smooth[:] = False
    rest = np.zeros(len(p), dtype=bool) if from_rest is None else np.asarray(from_rest, dtype=bool) & ~smooth
    clear = np.zeros(len(p), dtype=bool)
    if ahead_relief_m is not None and smooth_relief_m is not None:
        clear = rest & _below(ahead_relief_m, smooth_relief_m) & np.isfinite(p)
        if ahead_tilt_deg is not None:
            clear &= _below(ahead_tilt_deg, AHEAD_TILT_MAX_DEG)
        left = rest & ~clear
        if clear.sum() < min_block or left.sum() < 2 * min_block or y[left].all() or not y[left].any():
            clear[:] = False
    rest &= ~clear
    if rest.sum() < 2 * min_block or y[rest].all() or not y[rest].any():
        rest[:] = False
    main = ~smooth & ~rest & ~clear
    knots_p, knots_q = fit_planning_calibration(p[main], y[main], min_block=min_block)
    entry = {"method": PLANNING_METHOD, "population": "arrival samples of the held-out terrains",
             "label": "the paper's: advances more than d within T", "n": int(len(y)),
             "positive_fraction": float(y.mean()), "knots_p": [float(v) for v in knots_p],
             "knots_q": [float(v) for v in knots_q], "fitted_on": list(fitted_on)}
    if smooth.any():
        entry["smooth"] = {"relief_max_m": float(smooth_relief_m),
                           "relief_rule": "RMS deviation of the patch's inscribed disc from its plane at "
                                          f"most {SMOOTH_RELIEF_WHEEL_FRACTION:g} x the wheel radius",
                           **_stratum_entry(p[smooth], y[smooth], min_block)}
    if rest.any():
        rp, rq = fit_planning_calibration(p[rest], y[rest], min_block=min_block)
        entry["from_rest"] = {"population": f"{rest_population}, not smooth" +
                                            (", not clear ahead" if clear.any() else ""),
                              "n": int(rest.sum()), "positive_fraction": float(y[rest].mean()),
                              "knots_p": [float(v) for v in rp], "knots_q": [float(v) for v in rq]}
    if clear.any():
        gentle = ahead_tilt_deg is not None
        entry["clear_ahead"] = {"population": f"{rest_population}, not smooth, "
                                              "clear ahead" + (" and gentle" if gentle else ""),
                                "relief_max_m": float(smooth_relief_m),
                                "relief_rule": "RMS deviation from its plane of the ground from the "
                                               "robot's rear to one planning edge past its front, "
                                               f"{AHEAD_INSET_M:g} m inside its rear and sides "
                                               "(ahead_region_m), at most "
                                               f"{SMOOTH_RELIEF_WHEEL_FRACTION:g} x the wheel radius",
                                **_stratum_entry(p[clear], y[clear], min_block)}
        if gentle:
            entry["clear_ahead"].update(
                tilt_max_deg=AHEAD_TILT_MAX_DEG, p_min_fitted=entry["clear_ahead"]["p_min"], p_min=0.0,
                tilt_rule=f"the plane of that ground tilted at most {AHEAD_TILT_MAX_DEG:g} degrees; the map "
                          "applies at every P (what lies behind or beside a robot at rest on clear, gentle "
                          "ground does not stop it)")
    q = apply_planning_calibration(entry, p, relief_m, from_rest=rest | clear, ahead_relief_m=ahead_relief_m,
                                   ahead_tilt_deg=ahead_tilt_deg)
    entry["ece_before"] = float(expected_calibration_error(y, p))
    entry["ece_after"] = float(expected_calibration_error(y, q))
    for name, where in (("from_rest", rest), ("clear_ahead", clear)):
        if where.any():
            entry[name]["ece_after"] = float(expected_calibration_error(y[where], q[where]))
    return entry


def _below(relief_m, limit_m: float) -> np.ndarray:
    """``relief_m <= limit_m`` (NaN: False)."""
    with np.errstate(invalid="ignore"):
        return np.asarray(relief_m, dtype=np.float64) <= limit_m


def _stratum_entry(p: np.ndarray, y: np.ndarray, min_block: int) -> dict:
    """``n``, ``positive_fraction``, ``p_min`` and the knots of a relief stratum's map (one class allowed)."""
    sp, sq = fit_planning_calibration(p, y, min_block=min_block, one_class=True)
    return {"n": int(len(p)), "positive_fraction": float(y.mean()), "p_min": float(np.min(p)),
            "knots_p": [float(v) for v in sp], "knots_q": [float(v) for v in sq]}


def _label_rule(meta: dict) -> tuple[float, float, float]:
    """``(T, d, sample rate)`` of a dataset's metadata (the label config's defaults where it is silent)."""
    from ..sim.labels import LabelConfig
    from ..sim.run_config import RunConfig

    config = meta.get("config") or {}
    labels, run = config.get("labels") or {}, config.get("run") or {}
    horizon = meta.get("horizon_s", labels.get("horizon_s", LabelConfig.horizon_s))
    threshold = meta.get("threshold_m", labels.get("threshold_m", LabelConfig.threshold_m))
    return float(horizon), float(threshold), float(run.get("sample_rate_hz", RunConfig.sample_rate_hz))


def dataset_arrivals(ds) -> np.ndarray:
    """Whether each sample of a straight-run :class:`~travlib.sim.dataset.Dataset` is an arrival pose
    (:func:`arrival_mask` with the dataset's own ``T``, ``d`` and sample rate)."""
    return arrival_mask(ds.samples, *_label_rule(ds.meta))


def arrival_flags(patchset, *, rest: bool = False):
    """Whether each sample of a :class:`~travlib.classify._data.PatchSet` is an arrival pose
    (:func:`arrival_mask` with each dataset's own ``T``, ``d`` and sample rate); ``None`` when a
    dataset's samples do not say (no ``run_id``, ``pose_index`` or ``progress_m`` column). With
    ``rest``: the pair ``(arrival, first pose of its run)`` (:func:`rest_mask`)."""
    out = np.zeros(len(patchset), dtype=bool)
    first = np.zeros(len(patchset), dtype=bool)
    for i, ds in enumerate(patchset.datasets):
        where = np.flatnonzero(patchset.ds_index == i)
        if len(where) == 0:
            continue
        if not {"run_id", "pose_index", "progress_m"} <= set(ds.samples.columns):
            return None
        out[where] = dataset_arrivals(ds)[patchset.rows[where]]
        first[where] = rest_mask(ds.samples)[patchset.rows[where]]
    return (out, first) if rest else out


def fit_planning(model, split, *, progress: bool = False, rest_starts=None) -> dict | None:
    """The ``planning`` card entry of a fitted traversability ``model``: its calibrated P on the arrival
    samples of ``split.val_natural`` (the held-out terrains), and the map fitted on them.

    ``rest_starts``: a dataset of starts from rest on the same held-out terrains
    (:func:`travlib.classify._rest_starts.rest_starts_spec`); its runs' first poses join the held-out runs'
    first poses in the ``from_rest`` and ``clear_ahead`` strata (and the smooth one where smooth), and the
    entry's ``rest_starts`` says which dataset, how many and how often they drove off.

    ``None`` for a turnability model, a split without 100 held-out arrival samples of both classes, or
    data whose samples do not tell arrivals (:func:`arrival_flags`).
    """
    if split.label_kind != "traversable" or len(split.val_natural) == 0:
        return None
    nat = split.val_natural
    flags = arrival_flags(nat, rest=True)
    if flags is None:
        return None
    flags, first = flags
    sel = np.flatnonzero(flags)
    y = nat.labels[sel]
    if len(sel) < 100 or y.all() or not y.any():
        return None
    robot = getattr(model, "robot_spec", None)
    batches = [(nat.patches, sel)]
    from_rest = [first[sel]]
    ys = [y]
    if rest_starts is not None:
        from ._rest_starts import rest_start_rows

        rows = rest_start_rows(rest_starts)
        batches.append((rest_starts.model_patches, rows))
        from_rest.append(np.ones(len(rows), dtype=bool))
        ys.append(rest_starts.labels[rows])
    p, relief, ahead, tilt = [], [], [], []
    for patches_of, rows in batches:
        for a in range(0, len(rows), 8192):
            x = patches_of(rows[a:a + 8192])
            p.append(model.predict_proba(x))
            relief.append(patch_relief_m(x))
            r, t = ahead_relief_m(x, robot, getattr(model, "patch", None), return_tilt=True)
            ahead.append(r)
            tilt.append(t)
    population = ("first pose of each held-out run (at rest)" if rest_starts is None else
                  "first pose of each held-out run and of each start from rest on those terrains (at rest)")
    entry = planning_card(np.concatenate(p), np.concatenate(ys), split.val_groups,
                          relief_m=np.concatenate(relief), smooth_relief_m=smooth_relief_m(robot),
                          from_rest=np.concatenate(from_rest), ahead_relief_m=np.concatenate(ahead),
                          ahead_tilt_deg=np.concatenate(tilt), rest_population=population)
    if rest_starts is not None:
        extra = ys[1]
        entry["rest_starts"] = {
            "population": "starts from rest simulated on the held-out terrains, half random, half backed "
                          "against an obstacle (travlib.classify._rest_starts); their first poses join the "
                          "held-out runs' in the strata of moves from rest",
            "dataset": str(rest_starts.meta.get("name")), "config_hash": rest_starts.spec_hash,
            "n": int(len(extra)), "positive_fraction": float(extra.mean()) if len(extra) else None}
        entry["n_arrivals"] = int(len(ys[0]))
    return entry


def move_proba(model, p, relief_m=None, *, from_rest=False, ahead_relief_m=None,
               ahead_tilt_deg=None) -> np.ndarray:
    """The move probability (planning semantics) of calibrated P ``p`` of ``model`` (with the patches'
    ``relief_m`` when known, and for moves started at rest with ``from_rest`` and the relief and tilt
    ahead, ``ahead_relief_m`` and ``ahead_tilt_deg``, when known: :func:`apply_planning_calibration`);
    ``p`` itself for a model whose card has no ``planning`` entry."""
    planning = (getattr(model, "card", None) or {}).get("planning")
    if not planning:
        return np.asarray(p, dtype=np.float64)
    return apply_planning_calibration(planning, p, relief_m, from_rest=from_rest,
                                      ahead_relief_m=ahead_relief_m, ahead_tilt_deg=ahead_tilt_deg)
