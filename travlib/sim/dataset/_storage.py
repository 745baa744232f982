"""Writing a dataset folder: chunk files of finished runs and the final files.

Owns the atomic Parquet writes with the spec in their schema metadata, reading back the chunk
files of a resumed generation and assembling the final files from runs ``0 .. K-1``
(``meta.json`` last). The layout and the reading side are :mod:`travlib.sim.dataset._loading`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...cache import atomic_path, atomic_write, describe, write_json
from ...config import config_hash, to_dict
from ...errors import TravlibError
from ...heightmap import Heightmap
from ...patches import extract_patches
from ..run_config import FAILURE_REASONS, turn_window_s
from ._loading import (
    META,
    PATCH_DTYPE,
    PATCHES,
    RECORDING,
    RUN_COLUMNS,
    RUNS,
    SAMPLE_POSE_COLUMNS,
    SAMPLES,
    TRAJECTORIES,
    Dataset,
    load_dataset,
)
from ._records import RunLabels, RunRecord
from ._spec import FORMAT_VERSION, DatasetSpec, terrains_digest

# ============================================================== chunk files


def _file_meta(spec: DatasetSpec) -> dict[str, str]:
    """Parquet schema metadata of every table: the spec, its hash, physics, robot and seed."""
    return {"travlib.spec": json.dumps(to_dict(spec), sort_keys=True), "travlib.spec_hash": config_hash(spec),
            "travlib.physics": json.dumps(to_dict(spec.run.physics), sort_keys=True),
            "travlib.run_config": json.dumps(to_dict(spec.run), sort_keys=True),
            "travlib.robot": spec.robot, "travlib.seed": str(spec.seed)}


def _write_parquet(path: Path, table, meta: dict[str, str]) -> None:
    """Write an Arrow table atomically, zstd-compressed, with ``meta`` in its schema metadata."""
    import pyarrow.parquet as pq

    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           **{k.encode(): v.encode() for k, v in meta.items()}})
    with atomic_write(path) as fh:
        pq.write_table(table, fh, compression="zstd")


def _run_frame(r: RunRecord, spec: DatasetSpec):
    """Poses of one run as an Arrow table, with the run's columns in front."""
    import pyarrow as pa

    poses = r.poses
    n = len(poses)
    cols = {"run_id": pa.array(np.full(n, r.run_id, dtype=np.int64)),
            "terrain": pa.array([r.terrain] * n, type=pa.string()),
            "seed": pa.array(np.full(n, spec.seed, dtype=np.int64)),
            "robot": pa.array([spec.robot] * n, type=pa.string()),
            "mode": pa.array([r.mode] * n, type=pa.string()),
            "end_reason": pa.array([r.end_reason] * n, type=pa.string()),
            "excluded": pa.array(np.full(n, r.excluded, dtype=bool))}
    for c in poses.columns:
        cols[str(c)] = pa.array(np.asarray(poses[c], dtype=np.float64))
    return pa.table(cols)


def write_chunk(folder: Path, results: list[RunRecord], spec: DatasetSpec) -> Path:
    """``runs/runs-AAAAAA-BBBBBB.parquet``: the poses of one task's runs and their summaries."""
    import pyarrow as pa

    summaries = [r.summary() for r in results]
    path = folder / "runs" / f"runs-{results[0].run_id:06d}-{results[-1].run_id:06d}.parquet"
    _write_parquet(path, pa.concat_tables([_run_frame(r, spec) for r in results]),
                   {**_file_meta(spec), "travlib.runs": json.dumps(summaries, sort_keys=True)})
    return path


def read_chunks(folder: Path, spec: DatasetSpec) -> dict[int, RunRecord]:
    """Runs already simulated in ``folder/runs`` (the first copy of a run wins)."""
    import pyarrow.parquet as pq

    done: dict[int, RunRecord] = {}
    runs_dir = folder / "runs"
    if not runs_dir.is_dir():
        return done
    for stale in runs_dir.glob(".*.tmp"):  # left by a killed atomic write
        stale.unlink(missing_ok=True)
    want = config_hash(spec)
    for path in sorted(runs_dir.glob("runs-*.parquet")):
        table = pq.read_table(path)
        meta = table.schema.metadata or {}
        if meta.get(b"travlib.spec_hash", b"").decode() != want:
            raise TravlibError(f"{path} was simulated from another spec; use another folder")
        df = table.to_pandas()
        for s in json.loads(meta[b"travlib.runs"]):
            rid = int(s["run_id"])
            if rid not in done:
                rows = df[df["run_id"] == rid]
                poses = rows.drop(columns=list(RUN_COLUMNS)).reset_index(drop=True)
                done[rid] = RunRecord.from_summary(s, poses)
    return done


# ================================================================ final files
def write_terrains(folder: Path, terrains: list[Heightmap]) -> None:
    """``terrains/<name>.tif`` of each terrain not written yet (what workers and resumed runs read)."""
    from ...io import save_geotiff

    for hm in terrains:
        path = folder / "terrains" / f"{hm.name}.tif"
        if not path.exists():
            save_geotiff(hm, path)




def _run_row(i: int, r: RunRecord, lb: RunLabels) -> dict:
    keep = lb.keep
    return {"run_id": i, "terrain": r.terrain, "mode": r.mode, "x0_m": r.x0_m, "y0_m": r.y0_m,
            "yaw0_rad": r.yaw0_rad, "end_reason": r.end_reason, "excluded": r.excluded,
            "sim_time_s": r.sim_time_s, "n_poses": len(r.poses),
            "n_labelled": int(lb.labelled.sum()),
            "n_invalid_patch": int((lb.labelled & ~lb.valid).sum()), "n_samples": int(keep.sum()),
            "n_positive": lb.positives, "n_stop_sites": lb.stop_sites,
            "source_run": str(r.source_run or "")}


def _samples_table(spec: DatasetSpec, rids, done: dict[int, RunRecord], labels: dict[int, RunLabels]):
    """One row per kept pose of runs ``rids``, in run then time order (the patch order)."""
    import pyarrow as pa

    kind = spec.label_kind
    value_col = "progress_m" if spec.mode == "straight" else "turned_rad"
    cols: dict[str, list] = {c: [] for c in ("run_id", "terrain", "mode", "pose_index", *SAMPLE_POSE_COLUMNS,
                                             "label", kind, value_col, "stop_site")}
    sites = 0                                   # stop sites of the runs before: run-local ids -> dataset ids
    for i in rids:
        r, lb = done[i], labels[i]
        idx = np.nonzero(lb.keep)[0]
        local = lb.site[idx]
        cols["stop_site"].append(np.where(local >= 0, local + sites, -1))
        sites += int(local.max() + 1) if len(local) else 0
        cols["run_id"].append(np.full(len(idx), i, dtype=np.int64))
        cols["terrain"].extend([r.terrain] * len(idx))
        cols["mode"].extend([r.mode] * len(idx))
        cols["pose_index"].append(idx.astype(np.int32))
        for c in SAMPLE_POSE_COLUMNS:
            cols[c].append(r.poses[c].to_numpy(dtype=np.float64)[idx])
        cols["label"].append(lb.label[idx])
        cols[kind].append(lb.label[idx])
        cols[value_col].append(lb.value[idx].astype(np.float64))
    types = {"run_id": pa.int64(), "terrain": pa.string(), "mode": pa.string(), "pose_index": pa.int32(),
             "label": pa.bool_(), kind: pa.bool_(), "stop_site": pa.int64()}
    arrays = {}
    for c, parts in cols.items():
        data = parts if c in ("terrain", "mode") else (np.concatenate(parts) if parts else [])
        arrays[c] = pa.array(data, type=types.get(c, pa.float64()))
    return pa.table(arrays)


def _write_patches(path: Path, samples, spec: DatasetSpec, terrain_of_run) -> None:
    """``patches.npy`` (float16, sample order) written through a memmap, one run at a time."""
    n, m = samples.num_rows, spec.patch.size_px
    with atomic_path(path) as tmp:
        mm = np.lib.format.open_memmap(tmp, mode="w+", dtype=PATCH_DTYPE, shape=(n, m, m))
        if n:
            run = samples.column("run_id").to_numpy()
            x, y, yaw = (samples.column(c).to_numpy() for c in ("x_m", "y_m", "yaw_rad"))
            for rows in np.split(np.arange(n), np.nonzero(np.diff(run))[0] + 1):
                mm[rows[0]:rows[-1] + 1] = extract_patches(terrain_of_run(int(run[rows[0]])), x[rows],
                                                           y[rows], yaw[rows], spec.patch)[0]
        mm.flush()
        del mm


def _counts(run_rows: list[dict], done: dict[int, RunRecord], n_samples: int, n_poses: int) -> dict:
    reasons: dict[str, int] = {}
    excluded: dict[str, int] = {}
    for row in run_rows:
        reasons[row["end_reason"]] = reasons.get(row["end_reason"], 0) + 1
        if row["excluded"]:
            excluded[row["end_reason"]] = excluded.get(row["end_reason"], 0) + 1
    n_pos = int(sum(row["n_positive"] for row in run_rows))
    kept = [row for row in run_rows if not row["excluded"]]
    return {"runs": len(run_rows), "excluded_runs": int(sum(excluded.values())),
            "excluded_by_reason": excluded,
            "end_reasons": reasons, "poses": n_poses, "samples": n_samples, "positives": n_pos,
            "positive_fraction": (n_pos / n_samples) if n_samples else None,
            "negative_fraction": ((n_samples - n_pos) / n_samples) if n_samples else None,
            "balanced_samples": 2 * min(n_pos, n_samples - n_pos),
            "stop_sites": int(sum(row["n_stop_sites"] for row in run_rows)),
            "failures_by_reason": {k: v for k, v in reasons.items() if k in FAILURE_REASONS},
            "unlabelled_poses": int(sum(row["n_poses"] - row["n_labelled"] for row in kept)),
            "invalid_patches": int(sum(row["n_invalid_patch"] for row in run_rows)),
            "simulated_seconds": float(sum(row["sim_time_s"] for row in run_rows)),
            "run_wall_seconds": float(sum(done[row["run_id"]].wall_time_s for row in run_rows)),
            "simulated_runs_total": len(done)}


@dataclass(frozen=True, eq=False)
class FinalFiles:
    """What the final files hold besides the runs (:func:`write_final_files`).

    Attributes
    ----------
    recording : bool
        Write ``recording.rrd``.
    extra_meta : dict, optional
        More keys for ``meta.json`` (a replay's or an import's provenance).
    reference : pandas.DataFrame, optional
        Poses of other runs with the same run ids (the recorded runs a replay follows), drawn in
        the recording too.
    patches : bool
        Write ``patches.npy`` (a replay judged on its trajectories alone needs none).
    """

    recording: bool = True
    extra_meta: dict | None = None
    reference: object = None
    patches: bool = True


def write_final_files(folder: Path, spec: DatasetSpec, terrains: list[Heightmap], done: dict[int, RunRecord],
                      labels: dict[int, RunLabels], k: int, wall_s: float,
                      files: FinalFiles = FinalFiles()) -> Dataset:
    """Assemble the final files from runs ``0 .. k-1``, then write ``meta.json`` (last)."""
    import pyarrow as pa

    by_name = {hm.name: hm for hm in terrains}
    recording, extra_meta, patches = files.recording, files.extra_meta, files.patches
    rids = list(range(k))
    file_meta = _file_meta(spec)
    traj = pa.concat_tables([_run_frame(done[i], spec) for i in rids])
    _write_parquet(folder / TRAJECTORIES, traj, file_meta)
    run_rows = [_run_row(i, done[i], labels[i]) for i in rids]
    _write_parquet(folder / RUNS, pa.Table.from_pylist(run_rows), file_meta)
    samples = _samples_table(spec, rids, done, labels)
    _write_parquet(folder / SAMPLES, samples, file_meta)
    if patches:
        _write_patches(folder / PATCHES, samples, spec, lambda i: by_name[done[i].terrain])
    if recording:
        from ..rerun_log import log_batch

        rb = spec.robot_spec
        pose_class = np.concatenate([np.where(labels[i].keep, labels[i].label.astype(np.int8), -1)
                                     for i in rids])
        log_batch(folder / RECORDING, terrains, traj.to_pandas(), pose_class,
                  robot_size_m=(rb.length_m, rb.width_m, rb.height_m), recording_id=config_hash(spec),
                  name=f"travlib dataset {spec.name}", reference=files.reference)
    terrain_info = [{"name": hm.name, "file": f"terrains/{hm.name}.tif", "resolution_m": hm.resolution_m,
                     "shape_px": list(hm.shape), "family": hm.meta.get("family")} for hm in terrains]
    meta = describe(spec, kind="dataset", format=FORMAT_VERSION, name=spec.name, label_kind=spec.label_kind,
                    terrains_sha256=terrains_digest(terrains),
                    robot=spec.robot, mode=spec.mode, horizon_s=spec.labels.horizon_s,
                    threshold_m=spec.labels.threshold_m, turn_angle_rad=spec.run.turn_angle_rad,
                    turn_window_s=turn_window_s(spec.run),
                    patch={"size_px": spec.patch.size_px, "side_m": spec.patch.side_m,
                           "pixel_m": spec.patch.pixel_m, "dtype": np.dtype(PATCH_DTYPE).name},
                    terrains=terrain_info, resolution_m=sorted({hm.resolution_m for hm in terrains}),
                    counts=_counts(run_rows, done, samples.num_rows, traj.num_rows),
                    wall_seconds=round(wall_s, 3),
                    files=[TRAJECTORIES, RUNS, SAMPLES] + ([PATCHES] if patches else [])
                    + ([RECORDING] if recording else []),
                    **(extra_meta or {}))
    write_json(folder / META, meta)
    return load_dataset(folder, spec)
