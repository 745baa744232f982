"""The ``travlib import-runs``, ``travlib replay`` and ``travlib fit-robot`` commands.

::

    travlib import-runs FILES... --heightmap HM [--resolution M --height-range M]
                        [--format travlib|paper-gazebo] [--fit-height | --height-scale S] [--start-s S]
                        [--robot NAME|FILE] --out DIR [--json]
    travlib replay DIR [DIR...] --out DIR2 [--start-s 2] [--robot NAME|FILE] [--workers W]
                   [--scheduler ADDRESS] [--json]
    travlib fit-robot DIR... --out ROBOT.toml [--params torque,friction,...] [--holdout T1,T2]
                      [--robot NAME|FILE] [--rounds N] [--workers W] [--scheduler ADDRESS] [--json]

``import-runs`` labels recorded runs and writes a dataset folder (:mod:`travlib.recorded`);
``replay`` drives travlib's robot from each recorded run's pose at ``--start-s`` and compares
(``--json``: ``runs, rated, skipped_by_reason, run_agreement, label_agreement,
non_traversable_fraction {recorded, simulated}, disagreements {recorded_stopped_simulated_moving,
recorded_moving_simulated_stopped}, mean_final_distance_m, per_terrain``); ``fit-robot``
searches the robot's parameters on some terrains and checks them on the others
(:mod:`travlib.recorded._fit`). Bad input is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse

from ..errors import TravlibError
from ..sim.robot_check import robot_arg


def _cmd_import(args: argparse.Namespace) -> int:
    from ._import import dumps, import_runs

    robot, _ = robot_arg(args.robot)
    from ..cli_args import heightmap_file_from_args

    rep = import_runs(
        args.files,
        heightmap_file_from_args(args.heightmap, args),   # a bag's grid map: a GeoTIFF in the cache
        args.out,
        fmt=args.format,
        resolution_m=args.resolution,
        height_range_m=args.height_range,
        fit_height=args.fit_height,
        height_scale=args.height_scale,
        start_s=args.start_s,
        robot=robot,
        recording=not args.no_recording,
    )
    d = rep.to_dict()
    if args.json:
        print(dumps(d))
        return 0
    frac = d["non_traversable_fraction"]
    h = d["height"]
    print(
        f"{d['out']}: {d['samples']} samples from {d['runs']} runs ({d['skipped']} skipped), "
        f"{d['label_kind']} {'-' if frac is None else f'{1 - frac:.1%}'}; "
        f"heights x{h['scale']:g} ({h['source']})"
    )
    for reason, n in d["skipped_by_reason"].items():
        print(f"  skipped {n}: {reason}")
    if "note" in h:
        print(f"  {h['note']}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from ._import import dumps
    from ._replay import replay

    robot, physics = robot_arg(args.robot)
    if args.workers is not None and args.workers < 1:
        raise TravlibError(f"--workers must be at least 1, got {args.workers}")
    from ..cli_args import stdout_to_stderr

    with stdout_to_stderr():
        rep = replay(
            args.dirs,
            args.out,
            start_s=args.start_s,
            robot=robot,
            physics=physics,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.json,
            recording=not args.no_recording,
        )
    d = rep.to_dict()
    if args.json:
        print(dumps(d))
        return 0
    nt = d["non_traversable_fraction"]
    print(
        f"{d['out']}: {d['rated']} of {d['runs']} runs replayed; "
        f"run outcome agrees on {d['run_agreement']:.1%}, "
        f"labels on {d['label_agreement']:.1%}; non-traversable {nt['recorded']:.3f} recorded, "
        f"{nt['simulated']:.3f} simulated"
    )
    for t, v in d["per_terrain"].items():
        print(
            f"  {t:22s} {v['rated']:4d} runs  outcome {v['run_agreement']:.3f}  "
            f"labels {v['label_agreement']:.3f}  "
            f"non-traversable {v['non_traversable_fraction']['recorded']:.3f} / "
            f"{v['non_traversable_fraction']['simulated']:.3f}"
        )
    for reason, n in d["skipped_by_reason"].items():
        print(f"  skipped {n}: {reason}")
    return 0


def _cmd_fit(args: argparse.Namespace) -> int:
    from ._fit import DEFAULT_PARAMS, fit_robot, write_fit
    from ._import import dumps

    robot, physics = robot_arg(args.robot)
    params = tuple(p.strip() for p in args.params.split(",") if p.strip()) if args.params else DEFAULT_PARAMS
    holdout = [h.strip() for h in args.holdout.split(",") if h.strip()] if args.holdout else None
    if not str(args.out).endswith(".toml"):
        raise TravlibError(f"--out is a robot file ending in .toml, not {args.out}")
    from ..cli_args import stdout_to_stderr

    with stdout_to_stderr():
        res = fit_robot(
            args.dirs,
            robot=robot,
            physics=physics,
            params=params,
            holdout=holdout,
            rounds=args.rounds,
            start_s=args.start_s,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=not args.json,
        )
    from ..sim.robots import ROBOTS

    base = robot.name if robot.name in ROBOTS and ROBOTS[robot.name] == robot else None
    write_fit(res, args.out, base=base)
    d = res.to_dict()
    d.pop("history")
    d["out"] = str(args.out)
    if args.json:
        print(dumps(d))
        return 0
    for split in ("train", "holdout"):
        b, a = res.before[split], res.after[split]
        print(
            f"{split:8s} run agreement {b['run_agreement']:.3f} -> {a['run_agreement']:.3f}, labels "
            f"{b['label_agreement']:.3f} -> {a['label_agreement']:.3f}, "
            f"score {b['score']:.3f} -> {a['score']:.3f}"
        )
    print(f"changed: {res.changed or 'nothing'}; wrote {args.out}")
    return 0


def register(subparsers) -> None:
    """Add ``import-runs``, ``replay`` and ``fit-robot``."""
    from ..cli_args import add_heightmap_source_args, add_robot_arg, add_worker_args

    p = subparsers.add_parser(
        "import-runs",
        help="label recorded runs (a log or another simulator) as a dataset",
        description="Read recorded runs (travlib's table: run, t_s, x_m, y_m, z_m, roll_rad, "
        "pitch_rad, yaw_rad; or the paper's published Gazebo CSVs), label them "
        "with travlib's labeller on the heightmap they were driven on and write "
        "a dataset folder as simulate does.",
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="CSV or Parquet files of recorded runs")
    p.add_argument("--heightmap", required=True, metavar="HM",
                   help="registered map, GeoTIFF, PNG, .npy or a bag")
    add_heightmap_source_args(p)
    p.add_argument(
        "--format",
        default="travlib",
        metavar="FORMAT",
        help="format of the files: travlib (default) or paper-gazebo (the authors' published CSVs)",
    )
    h = p.add_mutually_exclusive_group()
    h.add_argument(
        "--fit-height", action="store_true", help="fit the heightmap's height scale to the logged z"
    )
    h.add_argument(
        "--height-scale",
        type=float,
        metavar="S",
        default=None,
        help="multiply the heightmap's heights by S (a scale fitted on other runs)",
    )
    p.add_argument(
        "--start-s",
        type=float,
        metavar="S",
        default=None,
        help="drop the first S seconds of every run (default: 2 s for paper-gazebo, else 0)",
    )
    add_robot_arg(p)
    p.add_argument("--out", required=True, metavar="DIR", help="dataset folder")
    p.add_argument("--no-recording", action="store_true", help="do not write recording.rrd")
    p.add_argument("--json", action="store_true", help="print one line of JSON")
    p.set_defaults(func=_cmd_import)

    p = subparsers.add_parser(
        "replay",
        help="drive travlib's robot from each recorded run's pose and compare",
        description="Replay the runs of datasets made by import-runs with travlib's robot, "
        "from each recorded pose at --start-s for the rest of its duration; write "
        "the simulated runs as a dataset (both trajectories in its recording) "
        "with replay.json.",
    )
    p.add_argument("dirs", nargs="+", metavar="DIR", help="datasets of recorded runs")
    p.add_argument("--out", required=True, metavar="DIR2", help="dataset folder of the simulated runs")
    p.add_argument(
        "--start-s", type=float, metavar="S", default=2.0, help="start time in the recorded run [s]"
    )
    add_robot_arg(p)
    add_worker_args(p)
    p.add_argument("--no-recording", action="store_true", help="do not write recording.rrd")
    p.add_argument("--json", action="store_true", help="print one line of JSON (no progress bar)")
    p.set_defaults(func=_cmd_replay)

    p = subparsers.add_parser(
        "fit-robot",
        help="fit the robot's stop-deciding parameters to recorded runs",
        description="Search torque, tyre friction, lateral friction, wheel shape, contact "
        "model, ground texture and heightfield resolution for the values whose "
        "replays agree best with recorded runs of some terrains, and report the "
        "agreement on the held-out terrains before and after.",
    )
    p.add_argument("dirs", nargs="+", metavar="DIR", help="datasets of recorded runs (one terrain each)")
    p.add_argument("--out", required=True, metavar="ROBOT.toml", help="the fitted robot file")
    p.add_argument(
        "--params",
        default=None,
        help="comma-separated: torque,friction,lateral,wheel,contact,roughness,heightfield "
        "(default: all but heightfield)",
    )
    p.add_argument(
        "--holdout", default=None, metavar="T1,T2", help="terrains to hold out (default: every second)"
    )
    add_robot_arg(p, "the robot to start from (registered name or robot file)")
    p.add_argument("--rounds", type=int, default=2, help="rounds of coordinate descent (default 2)")
    p.add_argument(
        "--start-s", type=float, metavar="S", default=2.0, help="start time in the recorded run [s]"
    )
    add_worker_args(p)
    p.add_argument("--json", action="store_true", help="print one line of JSON (no progress bar)")
    p.set_defaults(func=_cmd_fit)
