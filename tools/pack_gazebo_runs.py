"""Make the compact copy of the paper's published Gazebo runs that travlib ships.

Reads the bundles of ``../shared/gazebo/runs/`` (all the published runs of 8 terrains, as the
authors wrote them: see ``travlib/data/gazebo/README.md``) with travlib's ``paper-gazebo``
reader, keeps every fifth row (20 Hz of simulated time: the dataset's sample rate, so the
labels are the same) and writes them in travlib's recorded-runs table format, in travlib's
frame, to ``travlib/data/gazebo/runs/<terrain>_<straight|turn>.parquet`` (float32, zstd).

    python tools/pack_gazebo_runs.py [--shared ../shared/gazebo]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from travlib.maps import GAZEBO_WORLD_HEIGHTS_M
from travlib.recorded import RecordedRun, read_paper_gazebo, write_table
from travlib.sources import read_heightmap

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--shared", default=str(ROOT.parent / "shared" / "gazebo"), help="the given copy of the runs"
    )
    ap.add_argument("--out", default=str(ROOT / "travlib" / "data" / "gazebo" / "runs"))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for terrain in GAZEBO_WORLD_HEIGHTS_M:
        hm = read_heightmap(f"gazebo_{terrain}")
        for kind in ("straight", "turn"):
            src = Path(args.shared) / "runs" / f"{terrain}_{kind}.parquet"
            if not src.exists():
                continue
            runs, _ = read_paper_gazebo(src, (hm.width_m, hm.height_m))
            packed = []
            for r in runs:
                t = r.poses["t_s"].to_numpy()
                keep = np.isclose(np.round(t / 0.05) * 0.05, t, atol=1e-6)  # rows 0, 5, 10, ... (20 Hz)
                packed.append(
                    RecordedRun(
                        run=r.run,
                        poses=r.poses[keep].reset_index(drop=True),
                        mode=r.mode,
                        source=str(src),
                        turn_rate_radps=r.turn_rate_radps,
                    )
                )
            path = write_table(packed, out / f"{terrain}_{kind}.parquet")
            print(
                f"{path}: {len(packed)} runs, {sum(len(r) for r in packed)} poses, "
                f"{path.stat().st_size / 1e3:.0f} kB"
            )


if __name__ == "__main__":
    main()
