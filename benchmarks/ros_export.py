"""Speed of the ROS exports (issue target: Quarry at 32 headings in under 10 s), and of reading a
grid map bag back.

Measures, in one run on this machine, on the Quarry map (32 headings, 0.1 m; the cached
``real_map``, built first if missing and not timed):

* ``travlib export --to nav2`` (the minimum and all 32 headings: 33 PGM + YAML pairs), ``costmap``
  (the same as costs), ``bag`` (one ``.mcap`` with a GridMap of 35 layers and an OccupancyGrid) and
  ``geotiff`` (34 bands), each through :func:`travlib.ros.export_map`, best and mean of
  ``--repeats``;
* the command itself (``python -m travlib export``, start-up and reading the ``.npz`` included) for
  ``nav2`` and ``bag`` with every heading;
* reading Quarry's heights back from a GridMap bag (1600 x 1600 cells, circular-buffer start not
  zero) with :func:`travlib.ros.read_gridmap`.

Usage::

    python benchmarks/ros_export.py --json benchmarks/results/ros_export.json   # ~1 minute

A script, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from dense_maps import _cpu_name  # the same machine description as the mapping benchmark

TARGET_S = 10.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="quarry", help="registered real map (default: quarry)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", metavar="FILE", default=None, help="write the results here")
    args = ap.parse_args(argv)

    import travlib
    from travlib.mapping import real_map
    from travlib.ros import GRID_MAP, GridFrame, export_map, gridmap_message, read_gridmap, write_bag

    t0 = time.perf_counter()
    tmap, hm = real_map(args.map, 32, 0.1)
    build_s = time.perf_counter() - t0
    elevation = hm.height_at(*np.meshgrid(tmap.x_m, tmap.y_m)).astype(np.float32)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for to, out in (("nav2", "nav2"), ("costmap", "costmap"), ("bag", "q.mcap"), ("geotiff", "q.tif")):
            times, info = [], None
            for rep in range(args.repeats):
                target = tmp / f"{rep}_{out}"
                t = time.perf_counter()
                info = export_map(tmap, to, target, headings_deg=list(np.degrees(tmap.yaw_rad)),
                                  elevation=elevation)
                times.append(time.perf_counter() - t)
            size = sum(p.stat().st_size for f in info["files"]
                       for p in ([Path(f)] if Path(f).is_file() else Path(f).rglob("*")) if p.is_file())
            results[to] = {"best_s": round(min(times), 3), "mean_s": round(statistics.mean(times), 3),
                           "files": len(info["files"]), "bytes": int(size),
                           "headings": len(info["headings_deg"])}
            print(f"{to:8s} best {min(times):6.2f} s  mean {statistics.mean(times):6.2f} s  "
                  f"{len(info['files'])} files, {size / 1e6:.1f} MB", file=sys.stderr)
        npz = tmap.save(tmp / "quarry.npz")
        for to, out in (("nav2", "cli_nav2"), ("bag", "cli.mcap")):
            t = time.perf_counter()
            proc = subprocess.run([sys.executable, "-m", "travlib", "export", str(npz), "--to", to,
                                   "--out", str(tmp / out), "--headings",
                                   ",".join(f"{d:g}" for d in np.degrees(tmap.yaw_rad)), "--json"],
                                  capture_output=True, text=True, check=True)
            results[to]["command_s"] = round(time.perf_counter() - t, 3)
            results[to]["command_export_s"] = json.loads(proc.stdout)["seconds"]
            print(f"travlib export --to {to}: {results[to]['command_s']:.2f} s with start-up",
                  file=sys.stderr)
        frame = GridFrame("odom", (10.0, -5.0), hm.resolution_m, hm.shape, stamp_ns=1)
        bag = write_bag(tmp / "heights.mcap", [("/elevation_map", GRID_MAP, 1, gridmap_message(
            {"elevation": hm.heights_m}, frame, start_index=(400, 1234)))])
        t = time.perf_counter()
        back = read_gridmap(bag)
        read_s = time.perf_counter() - t
        assert np.array_equal(back.heights_m, hm.heights_m, equal_nan=True)
        print(f"read a {hm.shape[1]} x {hm.shape[0]} grid map bag in {read_s:.2f} s", file=sys.stderr)
    slowest = max(max(r["best_s"], r.get("command_s", 0.0)) for r in results.values())
    report = {"map": args.map, "cells": list(tmap.shape), "orientations": tmap.orientations,
              "exports": results, "read_gridmap_s": round(read_s, 3), "target_s": TARGET_S,
              "met": bool(slowest < TARGET_S), "slowest_best_s": slowest,
              "map_build_or_cache_s": round(build_s, 2), "travlib_version": travlib.__version__,
              "cpu": _cpu_name(), "cores": os.cpu_count(), "load_avg": os.getloadavg()}
    print(json.dumps(report, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
