"""A Rerun recording (``.rrd``) of a simulation batch: terrains, labelled trajectories, robots.

Open it with ``rerun recording.rrd``. Layout of the entity tree:

``world/<terrain>``
    one terrain, translated so the terrains of a batch lie side by side on a grid
    (a static :class:`rerun.Transform3D`), holding
``world/<terrain>/mesh``
    the terrain as a :class:`rerun.Mesh3D`, down-sampled to at most
    ``mesh_px`` vertices on a side, vertex colours by height (unknown cells left out);
``world/<terrain>/run_<id>/path``
    the run's trajectory as :class:`rerun.LineStrips3D`, cut into pieces coloured by
    label: green traversable (or turnable), red not, grey unlabelled (the last ``T``
    of a run, invalid patches, excluded runs);
``world/<terrain>/run_<id>/robot``
    for the first ``max_robot_runs`` runs, the robot footprint as a :class:`rerun.Boxes3D`
    moved by a :class:`rerun.Transform3D` on the timeline ``sim_time`` (seconds since
    the start of the run, so all runs play at once), down-sampled to ``pose_rate_hz``;
``world/<terrain>/run_<id>/recorded/path``, ``.../recorded/robot``
    with ``reference`` (a replay: the recorded runs it follows), the recorded trajectory in
    blue and its robot in orange, on the same timeline.

Heights and positions are in metres in the frame of :mod:`travlib.heightmap`
(z up). Only an explicit :class:`rerun.RecordingStream` is used (no global
recording); the file is written next to its destination and renamed on success.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..cache import atomic_path
from ..heightmap import Heightmap
from ..robot_spec import DEFAULT_ROBOT, ROBOTS

__all__ = ["COLORS", "log_batch", "quaternion_xyzw", "terrain_mesh"]

#: RGBA colours of the trajectory pieces.
COLORS = {"positive": (40, 180, 60, 255), "negative": (220, 40, 40, 255), "unlabelled": (150, 150, 150, 255),
          "reference": (40, 110, 230, 255), "reference_robot": (235, 140, 30, 255)}

#: Robot box (length, width, height) [m] drawn when the robot is not given: the default robot's.
DEFAULT_ROBOT_SIZE_M = (ROBOTS[DEFAULT_ROBOT].length_m, ROBOTS[DEFAULT_ROBOT].width_m,
                        ROBOTS[DEFAULT_ROBOT].height_m)


def quaternion_xyzw(roll_rad, pitch_rad, yaw_rad) -> np.ndarray:
    """Quaternions ``(x, y, z, w)`` of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (pybullet's Euler order)."""
    r, p, y = (np.asarray(a, dtype=np.float64) / 2 for a in (roll_rad, pitch_rad, yaw_rad))
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=-1)


def _height_colors(z: np.ndarray) -> np.ndarray:
    """RGBA uint8 colours for heights ``z`` (dark blue-green low to sand/white high)."""
    lo, hi = np.nanmin(z), np.nanmax(z)
    t = np.clip((z - lo) / (hi - lo), 0, 1) if hi > lo else np.zeros_like(z)
    t = np.nan_to_num(t)
    stops = np.array([[30, 60, 120], [50, 130, 80], [190, 170, 110], [245, 245, 240]], dtype=np.float64)
    pos = t * (len(stops) - 1)
    i = np.minimum(pos.astype(int), len(stops) - 2)
    f = (pos - i)[..., None]
    rgb = stops[i] * (1 - f) + stops[i + 1] * f
    return np.concatenate([rgb, np.full(rgb.shape[:-1] + (1,), 255.0)], axis=-1).astype(np.uint8)


def terrain_mesh(heightmap: Heightmap, mesh_px: int = 96) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices ``(V, 3)``, triangles ``(F, 3)`` and vertex colours ``(V, 4)`` of a heightmap.

    The grid is down-sampled by an integer stride so that it has at most ``mesh_px``
    vertices on a side; triangles touching an unknown cell are left out.
    """
    ny, nx = heightmap.shape
    stride = max(1, int(np.ceil(max(ny, nx) / mesh_px)))
    iy = np.arange(0, ny, stride)
    ix = np.arange(0, nx, stride)
    z = heightmap.heights_m[np.ix_(iy, ix)].astype(np.float64)
    xs = (ix + 0.5) * heightmap.resolution_m
    ys = (iy + 0.5) * heightmap.resolution_m
    gx, gy = np.meshgrid(xs, ys)
    verts = np.stack([gx, gy, np.nan_to_num(z)], axis=-1).reshape(-1, 3).astype(np.float32)
    m, n = z.shape
    idx = np.arange(m * n).reshape(m, n)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    tris = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    known = np.isfinite(z).ravel()
    tris = tris[known[tris].all(axis=1)].astype(np.uint32)
    return verts, tris, _height_colors(z).reshape(-1, 4)


def _layout(terrains: list[Heightmap], gap_m: float = 1.0) -> dict[str, tuple[float, float]]:
    """Offsets ``(x, y)`` [m] placing the terrains on a grid, row by row, ``gap_m`` apart."""
    cols = int(np.ceil(np.sqrt(len(terrains)))) or 1
    cell_w = max(hm.width_m for hm in terrains) + gap_m
    cell_h = max(hm.height_m for hm in terrains) + gap_m
    return {hm.name: ((k % cols) * cell_w, (k // cols) * cell_h) for k, hm in enumerate(terrains)}


def _pieces(points: np.ndarray, cls: np.ndarray):
    """Split a polyline into runs of equal class; consecutive pieces share their end point."""
    cuts = np.nonzero(np.diff(cls))[0] + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [len(cls)]])
    for s, e in zip(starts, ends, strict=True):
        yield points[s:min(e + 1, len(points))], int(cls[s])


def log_batch(path: str | Path, terrains: list[Heightmap], trajectories, pose_class=None, *,
              robot_size_m: tuple[float, float, float] = DEFAULT_ROBOT_SIZE_M, mesh_px: int | None = None,
              max_robot_runs: int = 20, pose_rate_hz: float = 5.0, max_path_points: int = 200,
              max_path_runs: int = 2000,
              recording_id: str | None = None, name: str = "travlib simulation", reference=None) -> Path:
    """Write a ``.rrd`` recording of a simulation batch.

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file to write (atomically).
    terrains : list of Heightmap
        The terrains of the batch; trajectories refer to them by ``name``.
    trajectories : pandas.DataFrame
        Poses of all runs: ``run_id, terrain, t_s, x_m, y_m, z_m, roll_rad, pitch_rad,
        yaw_rad`` (the ``trajectories.parquet`` table of a dataset).
    pose_class : array_like, optional
        Per pose (row of ``trajectories``): 1 positive label, 0 negative, -1 unlabelled.
        Default: all unlabelled.
    robot_size_m : (length, width, height)
        Footprint box of the robot [m].
    mesh_px : int, optional
        Largest number of terrain mesh vertices on a side (default: a budget of about
        60k vertices shared by the terrains, 48 to 160 per side).
    max_robot_runs : int
        Runs (the first ones by ``run_id``) whose robot box is animated on ``sim_time``.
    pose_rate_hz : float
        Rate of the animated robot poses [Hz].
    max_path_points : int
        Largest number of points kept per trajectory (evenly sub-sampled; class changes
        are kept at the resolution of the sub-sampling).
    max_path_runs : int
        Runs (the first ones) whose trajectory is drawn.
    recording_id : str, optional
        Rerun recording id (e.g. the dataset's config hash).
    name : str
        Recording name shown in the viewer.
    reference : pandas.DataFrame, optional
        Other poses with the same columns and run ids (a replay's recorded runs), drawn under
        ``run_<id>/recorded`` (module docstring); ``z_m`` NaN is drawn on the terrain.

    Returns
    -------
    Path
        ``path``.
    """
    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = len(trajectories)
    cls = np.full(n, -1, dtype=np.int8) if pose_class is None else np.asarray(pose_class, dtype=np.int8)
    if len(cls) != n:
        raise ValueError(f"pose_class has {len(cls)} entries for {n} poses")
    palette = np.array([COLORS["unlabelled"], COLORS["negative"], COLORS["positive"]], dtype=np.uint8)

    with atomic_path(path) as tmp:
        rec = rr.RecordingStream("travlib", recording_id=recording_id)
        rec.save(str(tmp))
        rec.send_recording_name(name)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        offsets = _layout(terrains) if terrains else {}
        if mesh_px is None:
            mesh_px = int(np.clip(np.sqrt(60_000 / max(1, len(terrains))), 48, 160))
        for hm in terrains:
            ox, oy = offsets[hm.name]
            base = f"world/{hm.name}"
            rec.log(base, rr.Transform3D(translation=[ox, oy, 0.0]), static=True)
            verts, tris, colors = terrain_mesh(hm, mesh_px)
            rec.log(f"{base}/mesh", rr.Mesh3D(vertex_positions=verts, triangle_indices=tris,
                                                vertex_colors=colors), static=True)

        half = np.asarray(robot_size_m, dtype=np.float32) / 2
        by_name = {hm.name: hm for hm in terrains}
        for table, kind in ((trajectories, "simulated"), (reference, "recorded")):
            if table is None or not len(table):
                continue
            run_ids = np.asarray(table["run_id"])
            order = np.argsort(run_ids, kind="stable")
            groups = np.split(order, np.nonzero(np.diff(run_ids[order]))[0] + 1)
            cols = {c: np.array(table[c], dtype=np.float64) for c in
                    ("t_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")}
            terrain_col = np.asarray(table["terrain"]).astype(str)
            if kind == "recorded":
                z = cols["z_m"]
                for name in np.unique(terrain_col):
                    sel = (terrain_col == name) & ~np.isfinite(z)
                    if name in by_name and sel.any():
                        z[sel] = by_name[name].height_at(cols["x_m"][sel], cols["y_m"][sel]) + half[2]
            c_all = cls if kind == "simulated" else np.full(len(table), -1, dtype=np.int8)
            for k, rows in enumerate(groups[:max_path_runs]):
                rid = int(run_ids[rows[0]])
                base = f"world/{terrain_col[rows[0]]}/run_{rid:06d}"
                base += "/recorded" if kind == "recorded" else ""
                pts = np.stack([cols["x_m"][rows], cols["y_m"][rows], np.nan_to_num(cols["z_m"][rows])], -1)
                c = c_all[rows]
                step = max(1, int(np.ceil(len(rows) / max_path_points)))
                keep = np.unique(np.concatenate([np.arange(0, len(rows), step), [len(rows) - 1]]))
                strips, colors = [], []
                for piece, pc in _pieces(pts[keep].astype(np.float32), c[keep]):
                    if len(piece) >= 2:
                        strips.append(piece)
                        colors.append(palette[pc + 1] if kind == "simulated" else COLORS["reference"])
                if strips:
                    rec.log(f"{base}/path", rr.LineStrips3D(strips, colors=colors, radii=0.01), static=True)
                if k < max_robot_runs:
                    t = cols["t_s"][rows]
                    dt = 1.0 / pose_rate_hz
                    sel = np.unique(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, dt)).clip(0, len(t) - 1))
                    r = rows[sel]
                    colour = (70, 110, 200, 255) if kind == "simulated" else COLORS["reference_robot"]
                    rec.log(f"{base}/robot", rr.Boxes3D(half_sizes=[half], centers=[[0, 0, 0]],
                                                        colors=[colour]), static=True)
                    rec.send_columns(
                        f"{base}/robot",
                        indexes=[rr.TimeColumn("sim_time", duration=t[sel] - t[0])],
                        columns=rr.Transform3D.columns(
                            translation=np.stack([cols["x_m"][r], cols["y_m"][r],
                                                  np.nan_to_num(cols["z_m"][r])], -1),
                            quaternion=quaternion_xyzw(cols["roll_rad"][r], cols["pitch_rad"][r],
                                                       cols["yaw_rad"][r])))
        rec.flush()
        rec.disconnect()
    return path
