"""Command-line arguments that several commands share: the heightmap source and its scale, the
robot, and where simulations run; and :func:`stdout_to_stderr` for commands whose C code prints.

The top-level command line (:mod:`travlib.cli`) and the stage command lines
(``travlib.sim.cli``, ``travlib.mapping.cli``, ``travlib.recorded.cli``) import these; nothing
here imports a command.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys


def add_heightmap_source_args(parser: argparse.ArgumentParser) -> None:
    """``--resolution M --height-range M``: the scale of a PNG (or ``.npy``) heightmap;
    ``--topic T --layer L --at-time S``: which grid map of a ROS bag."""
    parser.add_argument("--resolution", type=float, metavar="M", default=None,
                        help="metres per pixel of a PNG or .npy heightmap")
    parser.add_argument("--height-range", type=float, metavar="M", default=None,
                        help="metres of the largest gray value of a PNG heightmap")
    parser.add_argument("--topic", metavar="TOPIC", default=None,
                        help="the grid_map_msgs/GridMap topic of a bag (default: its only one)")
    parser.add_argument("--layer", metavar="LAYER", default=None,
                        help="the grid map layer holding heights (default: elevation)")
    parser.add_argument("--at-time", type=float, metavar="S", default=None,
                        help="the bag's message nearest S seconds after its start, or to the ROS time S "
                             "[s since the epoch] (default: the last message)")


def _bag_args(args: argparse.Namespace) -> dict:
    return {"topic": getattr(args, "topic", None), "layer": getattr(args, "layer", None),
            "at_time_s": getattr(args, "at_time", None)}


def heightmap_from_args(source: str, args: argparse.Namespace):
    """Read ``source`` (registered name, GeoTIFF, PNG, .npy or a bag) with the flags of ``args``."""
    from .sources import read_heightmap

    return read_heightmap(source, resolution_m=args.resolution, height_range_m=args.height_range,
                          **_bag_args(args))


def heightmap_file_from_args(source: str, args: argparse.Namespace) -> str:
    """``source`` as commands that keep a *file* name read it (simulate, import-runs): a bag's grid
    map is written once as a GeoTIFF cache entry (kind ``bag_heightmaps``, keyed by where it came
    from and its heights) and that file is returned; any other source is returned as is (after
    checking that the bag flags were not given for it)."""
    from .ros._bag import is_bag

    if not is_bag(source):
        if any(v is not None for v in _bag_args(args).values()):
            from .errors import HeightmapError

            raise HeightmapError(f"--topic, --layer and --at-time are for bags (.bag, .mcap, .db3 or a "
                                 f"rosbag2 folder), not {source}")
        return source
    import hashlib

    from .cache import cached
    from .io import save_geotiff

    hm = heightmap_from_args(source, args)
    key = {"bag_meta": hm.meta, "resolution_m": hm.resolution_m,
           "heights_sha256": hashlib.sha256(hm.heights_m.tobytes()).hexdigest()}
    folder = cached("bag_heightmaps", key, lambda tmp: save_geotiff(hm, tmp / "heightmap.tif"),
                    heightmap=hm.name)
    return str(folder / "heightmap.tif")


def add_robot_arg(parser: argparse.ArgumentParser, help_text: str | None = None) -> None:
    """``--robot NAME|FILE``: a registered robot or a robot file (:mod:`travlib.sim.robot_files`)."""
    parser.add_argument("--robot", metavar="NAME|FILE", default=None,
                        help=help_text or "the robot: a registered name (default p3at) or a robot file "
                                          "(.toml/.yaml)")


def add_worker_args(parser: argparse.ArgumentParser) -> None:
    """``--workers W --scheduler ADDRESS``: local worker processes, or a Dask distributed scheduler."""
    parser.add_argument("--workers", type=int, metavar="W", default=None,
                        help="local worker processes (default: the profile's)")
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help="run on a Dask distributed scheduler at ADDRESS instead of local processes")


@contextlib.contextmanager
def stdout_to_stderr():
    """Send file descriptor 1 to stderr while working (pybullet's C code prints to stdout),
    so that this command's stdout holds only its own result; worker processes inherit it."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
