"""Short measurements of what each stage costs on this machine (chapter 7, paper Sec. IV-D).

Every function here runs in seconds, so a book build can measure the machine it
runs on; the long, repeated measurements are the scripts under ``benchmarks/``
whose committed results the chapter shows beside these.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

#: The paper's figures (Sec. IV-D, "Computational cost").
PAPER_COSTS = {
    "terrain_s": "a few milliseconds per map",
    "simulation_x_realtime": (0.1, 1.0, 10.0),  # complex maps (quarry), average, flat areas
    "dataset_s": 24 * 3600.0,  # "about one day" for the 450k training samples
    "dataset_samples": 450_000,
    "training_s": 3600.0,  # "about 1 hour on a single NVidia Tesla K80 GPU"
    # 100 epochs of 100 batches of 150 samples (the paper's code) in that hour
    "training_samples_per_s": 100 * 100 * 150 / 3600.0,
    "inference_ms_per_m2": 350.0,  # 3200 patches on an Intel i7 CPU
    "robot_speed_mps": 0.1,  # in the cost estimate of simulating 1 m^2
    "simulate_m2_s": 320.0,  # 32 one-metre trajectories at 0.1 m/s and 1x real time
    "ratio": 1000.0,  # "almost 1000x"
}


def time_terrains(configs) -> pd.DataFrame:
    """Seconds to generate each terrain config (``travlib.terrain.generate_terrain``)."""
    import pandas as pd

    from ..terrain import generate_terrain

    rows = []
    for cfg in configs:
        t0 = time.perf_counter()
        hm = generate_terrain(cfg)
        rows.append({"terrain": hm.name, "family": cfg.family, "cells": int(np.prod(hm.shape)),
                     "seconds": time.perf_counter() - t0})
    return pd.DataFrame(rows)


def time_simulation(heightmaps: dict, runs: int = 2, duration_s: float = 5.0, rng=0) -> pd.DataFrame:
    """Straight runs of ``duration_s`` from random start poses on each map; robot time / wall time.

    ``x_realtime`` counts the driving time only, over the wall time of the whole run
    (world building and settling included), on one core.
    """
    from dataclasses import replace

    import pandas as pd

    from ..sim import RunConfig, sample_start_pose, simulate_run

    rng = np.random.default_rng(rng)
    config = replace(RunConfig(), max_duration_s=float(duration_s))
    rows = []
    for name, hm in heightmaps.items():
        for _ in range(runs):
            res = simulate_run(hm, sample_start_pose(hm, config, rng), config)
            rows.append({"map": name, "sim_time_s": res.sim_time_s, "wall_time_s": res.wall_time_s,
                         "cpu_time_s": res.cpu_time_s, "end_reason": res.end_reason})
    df = pd.DataFrame(rows)
    df["x_realtime"] = df.sim_time_s / df.wall_time_s
    return df


def dataset_costs(datasets: dict) -> pd.DataFrame:
    """From the datasets' ``meta.json``: samples, simulated and wall time of building each one."""
    import pandas as pd

    rows = []
    for name, ds in datasets.items():
        c = ds.meta.get("counts", {})
        wall = float(ds.meta.get("wall_seconds") or np.nan)
        rows.append({"dataset": name, "samples": int(c.get("samples", len(ds.labels))),
                     "simulated_s": float(c.get("simulated_seconds", np.nan)),
                     "run_wall_s": float(c.get("run_wall_seconds", np.nan)), "build_wall_s": wall})
    df = pd.DataFrame(rows)
    df["x_realtime_per_core"] = df.simulated_s / df.run_wall_s
    df["samples_per_s"] = df.samples / df.build_wall_s
    return df


def training_cost(model) -> dict:
    """Training time and speed from a model's card (its ``history`` of epochs)."""
    hist = model.card.get("history") or []
    train_s = float(sum(h.get("train_s", 0.0) for h in hist))
    speeds = [h["samples_per_s"] for h in hist if h.get("samples_per_s")]
    training = model.card.get("training", {})
    return {"epochs": len(hist), "train_s": train_s,
            "samples_per_s": float(np.median(speeds)) if speeds else float("nan"),
            "training_samples": training.get("samples") or training.get("train_samples"),
            "provisional": bool(model.card.get("provisional", False))}


def time_inference(heightmap, model=None, orientations: int = 32, stride_m: float = 0.1,
                   repeats: int = 2) -> dict:
    """Best of ``repeats`` dense maps of ``heightmap`` (traversability only): ms per evaluated m^2."""
    from ._map import dense_map

    dense_map(heightmap, model, False, 4, max(stride_m, 0.2))  # warm up (compiled kernels, model)
    best = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        tmap = dense_map(heightmap, model, False, orientations, stride_m)
        s = time.perf_counter() - t0
        best = s if best is None else min(best, s)
    patches = int(np.isfinite(tmap.prob).sum())
    m2 = patches / (orientations / stride_m ** 2)
    return {"seconds": best, "patches": patches, "evaluated_m2": m2, "ms_per_m2": 1e3 * best / m2,
            "patches_per_s": patches / best}


def simulate_m2_seconds(x_realtime: float, speed_mps: float, orientations: int = 32,
                        length_m: float = 1.0) -> float:
    """Wall seconds to simulate ``orientations`` trajectories of ``length_m`` at ``speed_mps``."""
    return orientations * length_m / speed_mps / x_realtime


def time_training_steps(batches: int = 20, batch_size: int = 128, threads: int | None = None,
                        seed: int = 0) -> dict:
    """Samples per second of training steps of the paper's CNN (Adadelta, cross-entropy), random patches."""
    import torch

    from ..classify import TraversabilityNet

    old = torch.get_num_threads()
    if threads:
        torch.set_num_threads(threads)
    try:
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            net = TraversabilityNet()
            opt = torch.optim.Adadelta(net.parameters(), lr=1.0, rho=0.95, eps=1e-7)
            x = torch.randn(batch_size, 1, 60, 60) * 0.1
            y = torch.randint(0, 2, (batch_size,))
            loss_fn = torch.nn.CrossEntropyLoss()
            t0 = None
            for b in range(batches + 2):
                if b == 2:  # two warm-up steps
                    t0 = time.perf_counter()
                opt.zero_grad()
                loss_fn(net(x), y).backward()
                opt.step()
            seconds = time.perf_counter() - t0
    finally:
        torch.set_num_threads(old)
    return {"samples_per_s": batches * batch_size / seconds, "batch_size": batch_size, "batches": batches}
