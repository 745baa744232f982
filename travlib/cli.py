"""The ``travlib`` command line.

``travlib --help`` lists the commands. Each command module exposes
``register(subparsers)``, which adds a sub-parser whose ``func(args) -> int``
does the work. Any :class:`~travlib.errors.TravlibError` (bad file, bad scale,
unknown name...) is printed as one line ``travlib: error: ...`` with exit
status 2 and no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

from . import __version__
from .errors import TravlibError

#: Modules whose ``register(subparsers)`` adds commands, in ``--help`` order.
COMMAND_MODULES = ["travlib.cli", "travlib.sim.cli", "travlib.classify.cli", "travlib.mapping.cli",
                   "travlib.plan.cli"]


def add_heightmap_source_args(parser: argparse.ArgumentParser) -> None:
    """``--resolution M --height-range M``: the scale of a PNG (or ``.npy``) heightmap."""
    parser.add_argument("--resolution", type=float, metavar="M", default=None,
                        help="metres per pixel of a PNG or .npy heightmap")
    parser.add_argument("--height-range", type=float, metavar="M", default=None,
                        help="metres of the largest gray value of a PNG heightmap")


def heightmap_from_args(source: str, args: argparse.Namespace):
    """Read ``source`` (registered name, GeoTIFF, PNG or .npy) with the scale flags of ``args``."""
    from .io import read_heightmap

    return read_heightmap(source, resolution_m=args.resolution, height_range_m=args.height_range)


# ----------------------------------------------------------------- commands
def _cmd_terrain(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from .io import save_geotiff
    from .terrain import generate_terrain, terrain_set

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    configs = terrain_set(args.set, seed=args.seed)
    for cfg in tqdm(configs, desc=f"terrain {args.set}", unit="map", disable=None, file=sys.stderr):
        hm = generate_terrain(cfg)
        path = save_geotiff(hm, out / f"{hm.name}.tif")
        print(path)
    print(f"wrote {len(configs)} {args.set} terrains to {out}", file=sys.stderr)
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    hm = heightmap_from_args(args.source, args)
    info = {"name": hm.name, "shape_px": list(hm.shape), "resolution_m": hm.resolution_m,
            "width_m": hm.width_m, "height_m": hm.height_m, "relief_m": round(hm.relief_m(), 4),
            "known_fraction": round(hm.known_fraction, 4)}
    print(json.dumps(info) if args.json else "\n".join(f"{k}: {v}" for k, v in info.items()))
    return 0


def _cmd_maps(args: argparse.Namespace) -> int:
    from .maps import REAL_MAPS

    for m in REAL_MAPS.values():
        print(f"{m.name:12s} {m.resolution_m:.4f} m/px  range {m.height_range_m:g} m  {m.description}")
    return 0


def _cmd_serve_book(args: argparse.Namespace) -> int:
    from .viewer import serve_book

    return serve_book(args.dir, port=args.port, viewer_port=args.viewer_port)


def register(subparsers) -> None:
    """Add the foundation commands: ``terrain``, ``info``, ``maps``, ``serve-book``."""
    p = subparsers.add_parser("terrain", help="write a named set of procedural terrains as GeoTIFFs",
                              description="Generate the procedural terrains of a named set and write "
                                          "one GeoTIFF per terrain.")
    p.add_argument("--set", required=True, choices=["training", "evaluation"], help="which named set")
    p.add_argument("--seed", type=int, default=None, help="offset of the set's seeds (default: the book's)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=_cmd_terrain)

    p = subparsers.add_parser("info", help="read a heightmap and print its size and scale",
                              description="Read a heightmap (registered name, GeoTIFF, or PNG/.npy with "
                                          "--resolution and --height-range) and describe it.")
    p.add_argument("source", help="registered map name, .tif, .png or .npy")
    add_heightmap_source_args(p)
    p.add_argument("--json", action="store_true", help="print one line of JSON")
    p.set_defaults(func=_cmd_info)

    p = subparsers.add_parser("maps", help="list the registered real maps")
    p.set_defaults(func=_cmd_maps)

    p = subparsers.add_parser("serve-book", help="serve the built book with a local Rerun web viewer",
                              description="Serve _build/html and the Rerun web viewer bundled with "
                                          "rerun-sdk, so the book's recordings play. Ctrl-C stops.")
    p.add_argument("--dir", default="_build/html", help="the built book (default: _build/html)")
    p.add_argument("--port", type=int, default=8000, help="port of the book (default: 8000)")
    p.add_argument("--viewer-port", type=int, default=9090, help="port of the web viewer (default: 9090)")
    p.set_defaults(func=_cmd_serve_book)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="travlib", description="Learning ground traversability from "
                                     "simulation: terrain, simulation, datasets.")
    parser.add_argument("--version", action="version", version=f"travlib {__version__}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except TravlibError as exc:
        print(f"travlib: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("travlib: interrupted (work written so far is kept)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
