"""Speed of dense oriented maps: shared convolutions against the per-patch path, on a real map.

Measures, in one run on this machine:

* ``shared``: :func:`travlib.mapping.dense_map` (the default path: per tile and
  heading lattice, the convolutions once over the lattice image, fc1 as one
  GEMM per batch of windows) on a crop of a registered real map, 32 headings at
  0.1 m stride, traversability only, ``--repeats`` times;
* ``per_patch``: the straightforward batched path, every patch extracted with
  :func:`travlib.patches.extract_patches` and fed to the model's PyTorch
  ``predict_proba`` in batches of 4096 (the same poses), on a smaller crop;
* their agreement on the smaller crop (max |difference| of probabilities);
* the turnability map (8 headings) on the crop;
* with ``--large``: a 100 m x 100 m map at 0.02 m/px (25 million cells; the
  quarry mirrored into a 5000 x 5000 grid) mapped in a child process under
  ``/usr/bin/time -v``, for its wall time and peak resident memory.

Figures are milliseconds per square metre of *evaluated* map: ``seconds *
3200 / patches`` (the paper's 3,200 patches per square metre at 0.1 m and 32
headings took 350 ms on an i7), where ``patches`` counts the known
(cell, heading) entries; the CPU time of the process and the load average
before and after are recorded, since other work on the machine slows a run.

Usage::

    python benchmarks/dense_maps.py                       # ~1 minute on 2 cores
    python benchmarks/dense_maps.py --large --json benchmarks/results/dense_maps.json

A script, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import time

import numpy as np

PAPER_MS_PER_M2 = 350.0  # Intel i7 CPU, 3200 patches (0.1 m stride, 32 headings)
TARGET_MS_PER_M2 = 35.0


def _crop(name: str, side_m: float):
    from travlib.maps import load_map

    hm = load_map(name)
    n = int(round(side_m / hm.resolution_m))
    r0 = (hm.shape[0] - n) // 2
    c0 = (hm.shape[1] - n) // 2
    return hm.with_heights(hm.heights_m[r0:r0 + n, c0:c0 + n], name=f"{name}_crop{side_m:g}m")


def _cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:  # pragma: no cover
        pass
    return platform.processor() or "unknown"


def _timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def _figures(seconds: float, cpu_s: float, prob: np.ndarray, stride_m: float, orientations: int) -> dict:
    patches = int(np.isfinite(prob).sum())
    per_m2 = patches / (orientations / stride_m ** 2)  # evaluated square metres
    return {"seconds": round(seconds, 4), "cpu_seconds": round(cpu_s, 4), "patches": patches,
            "patches_per_s": round(patches / seconds, 1), "evaluated_m2": round(per_m2, 3),
            "ms_per_m2": round(1e3 * seconds / per_m2, 3), "cpu_ms_per_m2": round(1e3 * cpu_s / per_m2, 3)}


def run(args) -> dict:
    import torch

    from travlib.classify import shipped_model
    from travlib.mapping import dense_map, oriented_maps

    model = shipped_model("cnn")
    turn = shipped_model("turn-cnn")
    hm = _crop(args.map, args.side_m)
    small = _crop(args.map, args.reference_side_m)
    k, s = args.orientations, args.stride_m
    load_before = os.getloadavg()
    dense_map(small, model, False, k, s)  # compile / warm up
    shared = []
    for _ in range(args.repeats):
        tmap, wall, cpu = _timed(lambda: dense_map(hm, model, False, k, s))
        shared.append(_figures(wall, cpu, tmap.prob, s, k))
    (turn_prob, _), wall, cpu = _timed(lambda: oriented_maps(hm, turn, 8, tmap.x_m, tmap.y_m))
    turn_fig = _figures(wall, cpu, turn_prob, s, 8)
    ref, wall, cpu = _timed(lambda: dense_map(small, model, False, k, s, method="per-patch"))
    per_patch = _figures(wall, cpu, ref.prob, s, k)
    fast = dense_map(small, model, False, k, s)
    known = np.isfinite(ref.prob)
    agreement = {"same_unknown_cells": bool(np.array_equal(known, np.isfinite(fast.prob))),
                 "max_abs_diff": float(np.abs(fast.prob[known] - ref.prob[known]).max())}
    load_after = os.getloadavg()
    ms = [f["ms_per_m2"] for f in shared]
    result = {
        "machine": {"cpu": _cpu_name(), "cores": len(os.sched_getaffinity(0)),
                    "torch_threads": torch.get_num_threads(),
                    "load_average_before": [round(v, 2) for v in load_before],
                    "load_average_after": [round(v, 2) for v in load_after],
                    "python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__},
        "map": {"name": hm.name, "shape": list(hm.shape), "resolution_m": hm.resolution_m,
                "reference_crop": small.name, "orientations": k, "stride_m": s,
                "model": {"kind": model.kind, "provisional": bool(model.card.get("provisional", False))}},
        "shared": {"runs": shared, "best_ms_per_m2": min(ms), "median_ms_per_m2": float(np.median(ms)),
                   "best_cpu_ms_per_m2": min(f["cpu_ms_per_m2"] for f in shared)},
        "turnability_8_headings": turn_fig,
        "per_patch": per_patch,
        "speedup_vs_per_patch": round(per_patch["ms_per_m2"] / min(ms), 1),
        "agreement_on_reference_crop": agreement,
        "paper_ms_per_m2": PAPER_MS_PER_M2, "target_ms_per_m2": TARGET_MS_PER_M2,
        "target_met": bool(min(ms) <= TARGET_MS_PER_M2),
    }
    if args.large:
        result["large_map"] = large_map()
    return result


def large_map() -> dict:
    """Map a 100 m x 100 m, 2 cm map in a child process under ``/usr/bin/time -v``."""
    load = os.getloadavg()
    cmd = ["/usr/bin/time", "-v", sys.executable, __file__, "--large-child"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"large-map child failed:\n{proc.stderr[-3000:]}")
    return parse_large(proc.stdout, proc.stderr, load)


def parse_large(stdout: str, stderr: str, load_before) -> dict:
    """The child's JSON line plus the peak memory and CPU share reported by ``/usr/bin/time -v``."""
    child = json.loads(stdout.strip().splitlines()[-1])
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", stderr).group(1))
    cpu = re.search(r"Percent of CPU this job got: (\d+)%", stderr)
    user = re.search(r"User time \(seconds\): ([\d.]+)", stderr)
    gb = rss_kb / 1024 ** 2
    child.update(peak_rss_gb=round(gb, 3), limit_gb=4.0, within_limit=gb <= 4.0,
                 cpu_percent=int(cpu.group(1)) if cpu else None,
                 user_cpu_s=float(user.group(1)) if user else None,
                 load_average_before=[round(v, 2) for v in load_before],
                 measured_unix_s=round(time.time()))
    return child


def large_child() -> dict:
    from travlib import Heightmap
    from travlib.mapping import dense_map
    from travlib.maps import load_map

    q = load_map("quarry").heights_m
    tile = np.block([[q, q[:, ::-1]], [q[::-1], q[::-1, ::-1]]])  # mirrored: continuous at the seams
    reps = -(-5000 // tile.shape[0])
    z = np.tile(tile, (reps, reps))[:5000, :5000]
    hm = Heightmap(z, 0.02, name="quarry_mirrored_100m")
    del q, tile, z
    t0 = time.perf_counter()
    tmap = dense_map(hm, None, None, 32, 0.1)
    seconds = time.perf_counter() - t0
    return {"shape": list(hm.shape), "resolution_m": 0.02, "cells_in": int(hm.shape[0] * hm.shape[1]),
            "map_cells": int(tmap.shape[0] * tmap.shape[1]), "orientations": 32, "turn_orientations": 8,
            "seconds": round(seconds, 2), "seconds_traversability": tmap.meta["seconds_traversability"],
            "known_fraction": round(tmap.known_fraction, 4),
            "ms_per_m2_with_turnability": round(1e3 * seconds / (100.0 * 100.0), 2)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--map", default="quarry", help="registered real map (default: quarry)")
    p.add_argument("--side-m", type=float, default=16.0, help="side of the timed crop [m]")
    p.add_argument("--reference-side-m", type=float, default=4.0, help="side of the per-patch crop [m]")
    p.add_argument("--orientations", type=int, default=32)
    p.add_argument("--stride-m", type=float, default=0.1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--large", action="store_true", help="also the 100 m x 100 m memory run (minutes)")
    p.add_argument("--large-only", action="store_true",
                   help="only the 100 m x 100 m run, merged into the --json file")
    p.add_argument("--large-child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--json", metavar="PATH", help="write the results here")
    args = p.parse_args(argv)
    if args.large_child:
        print(json.dumps(large_child()))
        return 0
    from pathlib import Path

    previous = json.loads(Path(args.json).read_text()) if args.json and Path(args.json).exists() else {}
    if args.large_only:
        result = {**previous, "large_map": large_map()}
    else:
        result = run(args)
        if "large_map" not in result and "large_map" in previous:
            result["large_map"] = previous["large_map"]  # kept from its own (earlier) run, dated inside
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
