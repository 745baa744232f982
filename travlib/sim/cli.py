"""The ``travlib simulate`` command: simulate runs, label them and write a dataset folder.

::

    travlib simulate --set training|evaluation|MAPNAME|FILE [--resolution M --height-range M]
                     [--runs N | --samples N] [--turn] [--seed S] [--robot NAME|FILE] [--workers W]
                     [--scheduler ADDRESS] --out DIR [--json]

``--set`` names a procedural terrain set, a real dataset (``quarry``, ``sullens``,
``gravelpit`` = gravelpit1 + gravelpit5, ``eth_asl``, ``slope``, ``bars``), any
registered map, or a heightmap file. Without ``--runs`` or ``--samples`` the
dataset has the size of the current profile (:func:`travlib.sim.dataset.dataset_spec`).
The folder layout is described in :mod:`travlib.sim.dataset`; running the same
command again on an interrupted folder resumes it. ``--json`` prints one line:
``runs, excluded_runs, samples, traversable_fraction`` (the positive fraction:
turnable for ``--turn``), ``non_traversable_fraction``, ``balanced_samples``,
``stop_sites``, ``excluded_by_reason`` (physics failures), ``failures_by_reason``
(flips and falls, which are kept), ``simulated_seconds, wall_seconds`` and a few more.
``--samples N`` (and the profile's size) is the size of the class-balanced view.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

from ..cli_args import stdout_to_stderr
from ..errors import TravlibError


def spec_from_args(args: argparse.Namespace):
    """The :class:`~travlib.sim.dataset.DatasetSpec` a ``simulate`` command line asks for."""
    from ..maps import registered_map
    from ..profiles import current_profile
    from .dataset import DATASET_SEEDS, MAP_GROUPS, TERRAIN_SETS, DatasetSpec, dataset_spec

    if args.runs is not None and args.samples is not None:
        raise TravlibError("give --runs or --samples, not both")
    size = {}
    if args.runs is not None:
        size = {"n_runs": args.runs, "target_samples": None}
    elif args.samples is not None:
        size = {"n_runs": None, "target_samples": args.samples}
    from ..cli_args import heightmap_file_from_args

    name = heightmap_file_from_args(args.set, args)   # a bag's grid map: a GeoTIFF in the cache
    registered = (name in DATASET_SEEDS or registered_map(name) is not None or name in MAP_GROUPS
                  or name in TERRAIN_SETS)
    if registered and (args.resolution is not None or args.height_range is not None):
        raise TravlibError(f"{name} has a known scale; --resolution and --height-range are for files")
    if name in DATASET_SEEDS:
        spec = dataset_spec(f"{name}_turn" if args.turn else name)
        spec = replace(spec, **size) if size else spec
    else:
        source = name
        if not registered:
            path = Path(name).expanduser()
            if not path.exists():
                raise TravlibError(f"no such file, terrain set or registered map: {name!r}")
            source = str(path.resolve())
        spec = DatasetSpec(name=Path(args.set).stem + ("_turn" if args.turn else ""), source=source,
                           mode="turn" if args.turn else "straight",
                           resolution_m=args.resolution, height_range_m=args.height_range,
                           **(size or {"target_samples": current_profile().real_samples}))
    changes = {}
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.terrains is not None:
        if not set(spec.sources) & set(TERRAIN_SETS):
            raise TravlibError("--terrains applies to the training and evaluation sets only")
        changes["n_terrains"] = args.terrains
    run_changes = {}
    if args.max_duration is not None:
        run_changes["max_duration_s"] = args.max_duration
    if args.stuck_exit:
        run_changes["stuck_exit"] = True
    if getattr(args, "robot", None) is not None:
        from .robot_check import robot_arg

        robot, physics = robot_arg(args.robot)
        changes["robot"] = robot
        if physics:
            run_changes["physics"] = replace(spec.run.physics, **physics)
    if run_changes:
        changes["run"] = replace(spec.run, **run_changes)
    return replace(spec, **changes) if changes else spec


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .dataset import generate_dataset

    t0 = time.perf_counter()
    if args.workers is not None and args.workers < 1:
        raise TravlibError(f"--workers must be at least 1, got {args.workers}")
    spec = spec_from_args(args)
    with stdout_to_stderr():
        ds = generate_dataset(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                              progress=not args.json, recording=not args.no_recording)
    c = ds.meta["counts"]
    out = {"runs": c["runs"], "excluded_runs": c["excluded_runs"], "samples": c["samples"],
           "traversable_fraction": c["positive_fraction"], "non_traversable_fraction": c["negative_fraction"],
           "balanced_samples": c["balanced_samples"], "stop_sites": c["stop_sites"],
           "failures_by_reason": c["failures_by_reason"],
           "simulated_seconds": round(c["simulated_seconds"], 3),
           "wall_seconds": round(time.perf_counter() - t0, 3), "label_kind": ds.meta["label_kind"],
           "excluded_by_reason": c["excluded_by_reason"], "end_reasons": c["end_reasons"],
           "name": ds.meta["name"], "config_hash": ds.meta["config_hash"], "out": str(ds.folder)}
    if args.json:
        print(json.dumps(out, sort_keys=True))
    else:
        frac = out["traversable_fraction"]
        print(f"{out['out']}: {out['samples']} samples from {out['runs']} runs "
              f"({out['excluded_runs']} excluded), {out['label_kind']} "
              f"{'-' if frac is None else f'{frac:.1%}'}, {out['simulated_seconds']:.0f} s simulated "
              f"in {out['wall_seconds']:.1f} s")
    return 0


def register(subparsers) -> None:
    """Add the ``simulate`` command."""
    from ..cli_args import add_heightmap_source_args, add_robot_arg, add_worker_args

    p = subparsers.add_parser(
        "simulate", help="simulate the robot, label the runs and write a dataset",
        description="Simulate runs of the robot on a terrain set, a real map or a heightmap file; label "
                    "them (traversability, or turnability with --turn) and write trajectories, samples, "
                    "patches and a Rerun recording to --out. Running it again on an interrupted folder "
                    "resumes it.")
    p.add_argument("--set", required=True, metavar="SET",
                   help="training, evaluation, a real dataset (quarry, sullens, gravelpit, eth_asl, slope, "
                        "bars), a registered map, or a heightmap file")
    add_heightmap_source_args(p)
    size = p.add_mutually_exclusive_group()
    size.add_argument("--runs", type=int, metavar="N", default=None, help="number of runs")
    size.add_argument("--samples", type=int, metavar="N", default=None,
                      help="simulate until the class-balanced view has this many samples "
                           "(default: the profile's size)")
    p.add_argument("--turn", action="store_true", help="turn-in-place runs labelled by turnability")
    p.add_argument("--seed", type=int, default=None, help="seed of the runs (default: the dataset's)")
    p.add_argument("--terrains", type=int, metavar="N", default=None,
                   help="use the first N terrains of the set (default: the profile's)")
    p.add_argument("--max-duration", type=float, metavar="S", default=None,
                   help="length of a straight run [s of simulated time] (default: the paper's 20 s)")
    p.add_argument("--stuck-exit", action="store_true",
                   help="end a straight run once the robot is stuck (off: the paper's fixed-length runs)")
    add_robot_arg(p)
    add_worker_args(p)
    p.add_argument("--out", required=True, metavar="DIR", help="dataset folder")
    p.add_argument("--no-recording", action="store_true", help="do not write recording.rrd")
    p.add_argument("--json", action="store_true", help="print one line of JSON (no progress bar)")
    p.set_defaults(func=_cmd_simulate)
