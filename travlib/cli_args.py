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
    """``--resolution M --height-range M``: the scale of a PNG (or ``.npy``) heightmap."""
    parser.add_argument("--resolution", type=float, metavar="M", default=None,
                        help="metres per pixel of a PNG or .npy heightmap")
    parser.add_argument("--height-range", type=float, metavar="M", default=None,
                        help="metres of the largest gray value of a PNG heightmap")


def heightmap_from_args(source: str, args: argparse.Namespace):
    """Read ``source`` (registered name, GeoTIFF, PNG or .npy) with the scale flags of ``args``."""
    from .sources import read_heightmap

    return read_heightmap(source, resolution_m=args.resolution, height_range_m=args.height_range)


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
