"""``travlib import-runs`` on every published straight run of the 8 Gazebo terrains, timed.

Writes each straight run as the CSV file the authors published (their column order, one row per
10 ms of simulated time), from the copy given to the project (``../shared/gazebo/runs``: the
published values, float32) or, without it, from travlib's compact 20 Hz copy
(``travlib/data/gazebo/runs``, rows repeated to 100 Hz so the files are as long as the
published ones). Then runs the command line once per terrain, as a user would::

    travlib import-runs CSV... --heightmap gazebo_<terrain> --format paper-gazebo --out DIR --json

and reports the wall time of each call and of all of them (the issue's target: all the runs of
the 8 terrains in under a minute on 2 cores). Writing the CSVs is not timed.

    python benchmarks/import_runs.py [--source DIR] [--json benchmarks/results/import_runs.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "import_runs.json"
SHARED = ROOT.parent / "shared" / "gazebo" / "runs"
#: The published CSV header (an unnamed row index first).
HEADER = ["", "TIMESTAMP", "I_RIP_X", "I_RIP_Y", "S_RIP_X", "S_RIP_Y", "S_RIP_Z", "I_RCP_X", "I_RCP_Y",
          "S_RCP_X", "S_RCP_Y", "S_RCP_Z", "S_RCO_A", "S_RCO_B", "S_RCO_G", "S_RC_STEER", "S_RC_TLV_X",
          "S_RC_TLV_Y", "S_RC_TLV_Z", "S_RC_TAV_X", "S_RC_TAV_Y", "S_RC_TAV_Z"]


def published_runs(source: Path | None) -> tuple[dict[str, pd.DataFrame], str]:
    """Per terrain, its straight runs in the bundle layout (``csv``, ``row`` and the logged columns)."""
    from travlib.recorded import PAPER_TERRAINS, paper_runs_file

    out = {}
    if source is not None and source.is_dir():
        for t in PAPER_TERRAINS:
            out[t] = pd.read_parquet(source / f"{t}_straight.parquet")
        return out, f"the published values ({source})"
    for t in PAPER_TERRAINS:
        out[t] = compact_as_bundle(pd.read_parquet(paper_runs_file(t, "straight")), t)
    return out, "travlib's compact 20 Hz copy, interpolated to 10 ms rows"


def write_csvs(bundle: pd.DataFrame, folder: Path) -> list[Path]:
    """One CSV per run, in the published column order (columns not in the bundle left empty)."""
    paths = []
    for name, run in bundle.groupby("csv", sort=True):
        run = run.sort_values("row")
        frame = pd.DataFrame({c: run[c].to_numpy(np.float64) if c in run else np.nan for c in HEADER[1:]})
        path = folder / str(name)
        frame.to_csv(path, index=True, index_label="", float_format="%.9g")
        paths.append(path)
    return paths


def compact_as_bundle(compact: pd.DataFrame, terrain: str) -> pd.DataFrame:
    """travlib's compact copy (its frame, 20 Hz) as bundle rows: the Gazebo frame (origin at the map's
    centre), one row per 10 ms (:data:`travlib.recorded.ROW_PERIOD_S`), linearly interpolated."""
    from travlib.maps import load_map
    from travlib.recorded import ROW_PERIOD_S

    hm = load_map(f"gazebo_{terrain}")
    parts = []
    for name, run in compact.groupby("run", sort=True):
        t = run["t_s"].to_numpy(np.float64)
        rows = np.arange(int(round(t[-1] / ROW_PERIOD_S)) + 1)
        at = rows * ROW_PERIOD_S
        parts.append(pd.DataFrame({
            "csv": name, "row": rows, "TIMESTAMP": 2.0 * at,
            "S_RCP_X": np.interp(at, t, run["x_m"]) - hm.width_m / 2,
            "S_RCP_Y": np.interp(at, t, run["y_m"]) - hm.height_m / 2,
            "S_RCP_Z": 0.0,
            **{c: np.interp(at, t, np.unwrap(run[k]) if k == "yaw_rad" else run[k])
               for c, k in (("S_RCO_A", "roll_rad"), ("S_RCO_B", "pitch_rad"), ("S_RCO_G", "yaw_rad"))},
            "S_RC_TLV_X": 0.15, "S_RC_TAV_Z": 0.0}))
    return pd.concat(parts, ignore_index=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", type=Path, default=SHARED,
                    help="folder of <terrain>_straight.parquet bundles")
    ap.add_argument("--json", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    runs, what = published_runs(args.source)
    per_terrain = {}
    total_files = total_rows = 0
    with tempfile.TemporaryDirectory(prefix="travlib-import-bench-") as tmp:
        tmp = Path(tmp)
        for terrain, bundle in runs.items():
            folder = tmp / "csv" / terrain
            folder.mkdir(parents=True)
            paths = write_csvs(bundle, folder)
            total_files += len(paths)
            total_rows += len(bundle)
            cmd = [sys.executable, "-m", "travlib", "import-runs", *map(str, paths), "--heightmap",
                   f"gazebo_{terrain}", "--format", "paper-gazebo", "--out", str(tmp / "out" / terrain),
                   "--json"]
            t0 = time.perf_counter()
            done = subprocess.run(cmd, capture_output=True, text=True,
                                  env={**os.environ, "TQDM_DISABLE": "1"})
            wall = time.perf_counter() - t0
            if done.returncode != 0:
                print(done.stderr, file=sys.stderr)
                raise SystemExit(f"import-runs failed on {terrain} (exit {done.returncode})")
            rep = json.loads(done.stdout)
            per_terrain[terrain] = {"files": len(paths), "rows": int(len(bundle)), "wall_s": round(wall, 2),
                                    "runs": rep.get("runs"), "skipped": rep.get("skipped")}
            print(f"{terrain}: {len(paths)} files, {len(bundle)} rows, {wall:.1f} s", file=sys.stderr)
    total = sum(v["wall_s"] for v in per_terrain.values())
    out = {"source": what, "files": total_files, "rows": total_rows, "wall_s": round(total, 2),
           "target_s": 60.0, "met": total < 60.0, "per_terrain": per_terrain,
           "cpu_count": os.cpu_count(), "load_average": list(os.getloadavg())}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(json.dumps({k: out[k] for k in ("files", "rows", "wall_s", "met")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
