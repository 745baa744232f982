"""A Rerun recording of checked plans: terrain, planned paths by edge probability, executed paths.

Open it with ``rerun recording.rrd``. Entity tree (frame of :mod:`travlib.heightmap`, z up):

``world/terrain``
    the heightmap as a mesh (:func:`travlib.sim.rerun_log.terrain_mesh`);
``world/check_<id>/planned``
    the planned path, one segment per move coloured by its edge probability (red 0 to
    green 1), 3 cm above the terrain; rotations in place as points coloured the same way;
``world/check_<id>/executed``
    the executed trajectory, green if the robot arrived, red if not, labelled with the
    predicted probability and the outcome;
``world/check_<id>/goal``
    the goal position;
``world/check_<id>/robot``
    for the first ``max_robot_runs`` checks, the robot's box moving on the timeline
    ``sim_time`` (seconds since the start of each run, so the runs play together).

Only an explicit :class:`rerun.RecordingStream` is used; the file is written next to its
destination and renamed on success.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..cache import atomic_path
from ..sim.rerun_log import COLORS, DEFAULT_ROBOT_SIZE_M, quaternion_xyzw, terrain_mesh


def _prob_colors(p: np.ndarray) -> np.ndarray:
    import matplotlib as mpl

    return (mpl.colormaps["RdYlGn"](np.clip(p, 0, 1)) * 255).astype(np.uint8)


def log_checks(path, heightmap, results, *, mesh_px: int = 160, max_robot_runs: int = 30,
               recording_id: str | None = None, name: str = "travlib plan checks",
               lift_m: float = 0.03) -> Path:
    """Write a ``.rrd`` recording of executed plans (module docstring).

    ``results`` is the table of :func:`travlib.plan.run_plans` (columns ``check_id,
    poses, edge_probabilities, trajectory, arrived, outcome, predicted, goal_x_m, goal_y_m``).
    """
    import rerun as rr

    path = Path(path)
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream("travlib", recording_id=recording_id)
        rec.save(str(tmp))
        rec.send_recording_name(name)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        verts, tris, colors = terrain_mesh(heightmap, mesh_px)
        rec.log("world/terrain", rr.Mesh3D(vertex_positions=verts, triangle_indices=tris,
                                           vertex_colors=colors), static=True)
        half = np.asarray(DEFAULT_ROBOT_SIZE_M, dtype=np.float32) / 2
        for k, r in enumerate(results.itertuples()):
            base = f"world/check_{int(r.check_id):04d}"
            poses, probs = np.asarray(r.poses), np.asarray(r.edge_probabilities)
            z = np.nan_to_num(heightmap.height_at(poses[:, 0], poses[:, 1])) + lift_m
            pts = np.stack([poses[:, 0], poses[:, 1], z], -1).astype(np.float32)
            move = np.any(pts[1:, :2] != pts[:-1, :2], axis=1)
            seg = np.stack([pts[:-1], pts[1:]], axis=1)
            if move.any():
                rec.log(f"{base}/planned", rr.LineStrips3D(seg[move], colors=_prob_colors(probs[move]),
                                                           radii=0.02), static=True)
            if (~move).any():
                rec.log(f"{base}/turns", rr.Points3D(seg[~move, 0], colors=_prob_colors(probs[~move]),
                                                     radii=0.04), static=True)
            gz = float(np.nan_to_num(heightmap.height_at(r.goal_x_m, r.goal_y_m))) + lift_m
            rec.log(f"{base}/goal", rr.Points3D([[r.goal_x_m, r.goal_y_m, gz]], colors=[(255, 255, 255, 255)],
                                                radii=0.06), static=True)
            traj = np.asarray(r.trajectory)
            if len(traj) >= 2:
                colour = COLORS["positive"] if r.arrived else COLORS["negative"]
                label = f"#{int(r.check_id)} p={r.predicted:.2f} {r.outcome}"
                strip = traj[:, 1:4].astype(np.float32)
                rec.log(f"{base}/executed",
                        rr.LineStrips3D([strip], colors=[colour], radii=0.012, labels=[label],
                                        show_labels=False), static=True)  # on hover: 240 labels hide the map
            if k < max_robot_runs and len(traj):
                rec.log(f"{base}/robot", rr.Boxes3D(half_sizes=[half], centers=[[0, 0, 0]],
                                                    colors=[(70, 110, 200, 255)]), static=True)
                rec.send_columns(f"{base}/robot", indexes=[rr.TimeColumn("sim_time", duration=traj[:, 0])],
                                 columns=rr.Transform3D.columns(
                                     translation=traj[:, 1:4],
                                     quaternion=quaternion_xyzw(traj[:, 4], traj[:, 5], traj[:, 6])))
        rec.flush()
        rec.disconnect()
    return path
