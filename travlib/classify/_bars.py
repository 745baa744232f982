"""The paper's Bars test in simulation: predicted traversability of each bar, head-on and with one wheel
on it, against what the simulated robot does from the same poses.

The ``bars`` map is a floor with bars of 3, 6 and 12 cm along x, each split into a long and a
short segment by a gap narrower than the robot's track. :func:`find_bars` finds the segments
(connected cells higher than the floor, inside the wall frame). :func:`bars_cases` places the
robot square to each segment, driving across it (``+y`` and ``-y``), either **head-on** (at the
segment's middle: both wheel sides climb it) or with **one wheel** side on it (the robot's
centre line on the segment's end: one side's wheels on the bar, the other beside it).
:func:`bars_test` then, for each case:

* predicts P(traversable) with the model on the patches along the straight line from the start
  to past the bar (every 2 cm): ``p_contact`` where the robot's front reaches the bar, and
  ``p_min``, the smallest along the line;
* simulates the run (:func:`travlib.sim.simulate_run`, ``RunConfig()`` defaults: 20 s straight)
  and reports whether the robot got across (``crossed``: its centre beyond the far edge plus
  half its length), and the traversability labels of the simulated poses near the bar.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Cells this much above the floor belong to a bar [m]; above ``WALL_M`` to the frame.
BAR_MIN_M = 0.005
WALL_M = 0.5

#: Distance from the robot's front to the bar's near edge at the start of a case [m].
START_GAP_M = 0.25


@dataclass(frozen=True)
class Bar:
    """One bar segment: ``x0_m..x1_m`` along the bar, ``y0_m..y1_m`` across it, its height."""

    x0_m: float
    x1_m: float
    y0_m: float
    y1_m: float
    height_m: float


def find_bars(hm) -> list[Bar]:
    """The bar segments of a bars heightmap, by height, then position."""
    from scipy import ndimage

    z = np.nan_to_num(hm.heights_m, nan=WALL_M + 1)
    floor = float(np.median(z))
    mask = (z > floor + BAR_MIN_M) & (z < floor + WALL_M)
    lab, _ = ndimage.label(mask)
    res = hm.resolution_m
    bars = []
    for i, sl in enumerate(ndimage.find_objects(lab), start=1):
        if sl is None or (lab[sl] == i).sum() < 10:
            continue
        ys, xs = sl
        bars.append(Bar(x0_m=xs.start * res, x1_m=xs.stop * res, y0_m=ys.start * res, y1_m=ys.stop * res,
                        height_m=round(float(z[sl][lab[sl] == i].max() - floor), 4)))
    return sorted(bars, key=lambda b: (b.height_m, b.y0_m, b.x0_m))


def _on_bar(hm, x_m: float, bar: Bar) -> bool:
    """Whether a wheel line at ``x_m`` crosses the bar (heights sampled across it)."""
    ix = int(np.floor(x_m / hm.resolution_m))
    iy0, iy1 = int(bar.y0_m / hm.resolution_m), int(bar.y1_m / hm.resolution_m)
    if not 0 <= ix < hm.shape[1]:
        return False
    col = np.nan_to_num(hm.heights_m[iy0:iy1, ix], nan=0.0)
    return bool((col > float(np.median(hm.heights_m)) + BAR_MIN_M).any())


def bars_cases(hm, robot=None, both_directions: bool = True, longest_only: bool = False):
    """Start poses of the test for ``robot`` (a name or spec; default: the default robot; its length
    places the start, its track the one-wheel cases): one row per (bar, case, direction), pandas
    DataFrame.

    ``longest_only`` keeps the longest segment of each height (a shorter test).
    """
    import pandas as pd

    from ..robot_spec import DEFAULT_ROBOT
    from ..sim.robots import get_robot

    spec = get_robot(robot if robot is not None else DEFAULT_ROBOT)
    robot_length_m, track_m = spec.length_m, spec.track_width_m

    bars = find_bars(hm)
    if longest_only:
        bars = [max((b for b in bars if b.height_m == h), key=lambda b: b.x1_m - b.x0_m)
                for h in sorted({b.height_m for b in bars})]
    rows = []
    for b, bar in enumerate(bars):
        xs = [("head-on", 0.5 * (bar.x0_m + bar.x1_m))]
        for x_end in (bar.x0_m, bar.x1_m):  # one wheel side on the bar, the other beside it
            if _on_bar(hm, x_end - track_m / 2, bar) != _on_bar(hm, x_end + track_m / 2, bar):
                xs.append(("one wheel", x_end))
        for case, x in xs:
            for direction in ((+1, -1) if both_directions else (+1,)):
                near = bar.y0_m if direction > 0 else bar.y1_m
                far = bar.y1_m if direction > 0 else bar.y0_m
                rows.append({"bar": b, "height_m": bar.height_m, "depth_m": round(bar.y1_m - bar.y0_m, 3),
                             "case": case, "direction": "+y" if direction > 0 else "-y", "x_m": x,
                             "y0_m": near - direction * (START_GAP_M + robot_length_m / 2),
                             "yaw_rad": np.pi / 2 if direction > 0 else -np.pi / 2,
                             "near_m": near, "far_m": far, "sign": direction})
    return pd.DataFrame(rows)


def bars_test(model, hm=None, config=None, both_directions: bool = True, longest_only: bool = False,
              step_m: float = 0.02, progress: bool = False):
    """The Bars test (module docstring): one row per case with ``p_contact, p_min, crossed, ...``.

    Parameters
    ----------
    model : travlib.classify.Model
        A traversability model.
    hm : Heightmap, optional
        The bars map (default: the registered ``bars``).
    config : travlib.sim.RunConfig, optional
        Simulation settings (default ``RunConfig()``).
    both_directions, longest_only : bool
        Which cases (:func:`bars_cases`).
    """
    from tqdm import tqdm

    from ..patches import extract_patches
    from ..sim import RunConfig, StartPose, get_robot, simulate_run
    from ..sim.labels import traversability_labels
    from ..sources import read_heightmap

    hm = read_heightmap("bars") if hm is None else hm
    config = config or RunConfig()
    spec = get_robot(config.robot)
    half = spec.length_m / 2
    cases = bars_cases(hm, spec, both_directions, longest_only)
    out = []
    rows = list(cases.iterrows())
    for _, c in tqdm(rows, desc="bars test", unit="run", disable=None if progress else True):
        s = c["sign"]
        end = c["far_m"] + s * (half + 0.05)
        y_line = np.arange(c["y0_m"], end, s * step_m)
        patches, valid = extract_patches(hm, np.full(len(y_line), c["x_m"]), y_line, np.full(len(y_line),
                                         c["yaw_rad"]))
        p_line = np.full(len(y_line), np.nan)
        p_line[valid] = model.predict_proba(patches[valid])
        contact = int(np.argmin(np.abs(y_line - (c["near_m"] - s * half))))
        run = simulate_run(hm, StartPose(c["x_m"], c["y0_m"], c["yaw_rad"]), config)
        poses = run.poses
        reach = s * (poses["y_m"].to_numpy() - c["far_m"])
        _, labels = traversability_labels(poses)
        near = np.abs(poses["y_m"].to_numpy() - (c["near_m"] - s * half)) < 0.1  # front near the bar's edge
        out.append({**{k: c[k] for k in ("bar", "height_m", "depth_m", "case", "direction", "x_m")},
                    "p_contact": float(p_line[contact]), "p_min": float(np.nanmin(p_line)),
                    "crossed": bool(np.any(reach > half)), "end_reason": run.end_reason,
                    "label_at_contact": float(labels[near].mean()) if near.any() else float("nan"),
                    "progress_m": float(s * (poses["y_m"].iloc[-1] - c["y0_m"]))})
    import pandas as pd

    return pd.DataFrame(out)
