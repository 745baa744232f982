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
from .cli_args import add_heightmap_source_args, heightmap_from_args
from .errors import TravlibError

#: Modules whose ``register(subparsers)`` adds commands, in ``--help`` order.
COMMAND_MODULES = ["travlib.cli", "travlib.sim.cli", "travlib.recorded.cli", "travlib.classify.cli",
                   "travlib.mapping.cli", "travlib.plan.cli", "travlib.ros.cli"]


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
    from .ros import PLACE_KEYS

    info.update({k: hm.meta[k] for k in PLACE_KEYS if k in hm.meta})   # where a bag's grid map lies
    print(json.dumps(info) if args.json else "\n".join(f"{k}: {v}" for k, v in info.items()))
    return 0


def _cmd_maps(args: argparse.Namespace) -> int:
    from .maps import MAPS

    for m in MAPS.values():
        print(f"{m.name:20s} {m.resolution_m:.4f} m/px  range {m.height_range_m:g} m  {m.description}")
    return 0


def _fmt_bytes(n: float) -> str:
    if n < 1000:
        return f"{n:.0f} B"
    for unit in ("KB", "MB"):
        n /= 1000
        if n < 1000:
            return f"{n:.1f} {unit}"
    return f"{n / 1000:.1f} GB"


def _fmt_age(seconds: float) -> str:
    for unit, s in (("d", 86400), ("h", 3600), ("min", 60)):
        if seconds >= s:
            return f"{seconds / s:.0f} {unit} ago"
    return "just now"


def _cache_entries(args: argparse.Namespace):
    from .cache import cache_root, list_entries

    root = cache_root()
    entries = list_entries(root)
    if args.kind:
        known = sorted({e.kind for e in entries})
        for k in args.kind:
            if k not in known:
                raise TravlibError(f"no cache kind {k!r} in {root} (there are: {', '.join(known) or 'none'})")
        entries = [e for e in entries if e.kind in args.kind]
    return root, entries


def _cmd_cache_list(args: argparse.Namespace) -> int:
    import time

    root, entries = _cache_entries(args)
    now = time.time()
    if args.json:
        print(json.dumps({"root": str(root), "total_bytes": sum(e.size_bytes for e in entries),
                          "entries": [{"kind": e.kind, "key": e.key, "size_bytes": e.size_bytes,
                                       "last_used_unix_s": round(e.last_used_unix_s, 3),
                                       "complete": e.complete, "what": e.what} for e in entries]}))
        return 0
    print(f"{root}")
    for e in entries:
        print(f"  {e.kind:20s} {e.key:24s} {_fmt_bytes(e.size_bytes):>9s}  "
              f"{_fmt_age(now - e.last_used_unix_s):>12s}  {e.what}")
    kinds = sorted({e.kind for e in entries})
    for k in kinds:
        sub = [e for e in entries if e.kind == k]
        print(f"{k}: {len(sub)} entries, {_fmt_bytes(sum(e.size_bytes for e in sub))}")
    print(f"total: {len(entries)} entries, {_fmt_bytes(sum(e.size_bytes for e in entries))}")
    return 0


def _cmd_cache_prune(args: argparse.Namespace) -> int:
    from .cache import remove_entry, select_prunable

    if args.unused_days is None and args.max_size_gb is None:
        raise TravlibError("say what to prune: --unused-days D and/or --max-size GB")
    _, entries = _cache_entries(args)
    chosen = select_prunable(
        entries, unused_for_s=None if args.unused_days is None else args.unused_days * 86400.0,
        max_total_bytes=None if args.max_size_gb is None else int(args.max_size_gb * 1e9))
    verb = "would remove" if args.dry_run else "removed"
    for e in chosen:
        if not args.dry_run:
            remove_entry(e)
        print(f"{verb} {e.kind}/{e.key} ({_fmt_bytes(e.size_bytes)}) {e.what}")
    freed = sum(e.size_bytes for e in chosen)
    print(f"{verb} {len(chosen)} of {len(entries)} entries, {_fmt_bytes(freed)}; "
          f"{_fmt_bytes(sum(e.size_bytes for e in entries) - freed)} left", file=sys.stderr)
    return 0


def _cmd_serve_book(args: argparse.Namespace) -> int:
    from .viewer import serve_book

    return serve_book(args.dir, port=args.port, viewer_port=args.viewer_port)


def register(subparsers) -> None:
    """Add the foundation commands: ``terrain``, ``info``, ``maps``, ``cache``, ``serve-book``."""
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
    p.add_argument("source", help="registered map name, .tif, .png, .npy or a ROS bag (.bag, .mcap, "
                                  "rosbag2 folder)")
    add_heightmap_source_args(p)
    p.add_argument("--json", action="store_true", help="print one line of JSON")
    p.set_defaults(func=_cmd_info)

    p = subparsers.add_parser("maps", help="list the registered real maps")
    p.set_defaults(func=_cmd_maps)

    p = subparsers.add_parser("cache", help="list or prune the cache of datasets, models and maps",
                              description="The cache ($TRAVLIB_CACHE, else ~/.cache/travlib) holds every "
                                          "dataset, model and map built, keyed by its config hash; an entry "
                                          "deleted is built again when next needed.")
    kind = argparse.ArgumentParser(add_help=False)
    kind.add_argument("--kind", action="append", metavar="KIND",
                      help="only entries of this kind (dataset, model, traversability_maps, ...); repeatable")
    csub = p.add_subparsers(title="actions", metavar="ACTION")
    c = csub.add_parser("list", parents=[kind], help="every entry with its size, last use and description")
    c.add_argument("--json", action="store_true", help="print one line of JSON")
    c.set_defaults(func=_cmd_cache_list)
    c = csub.add_parser("prune", parents=[kind],
                        help="delete entries by age or down to a size, least recently used first",
                        description="Delete entries not used for D days and/or least recently used "
                                    "entries until the cache is at most GB. Do not prune while a "
                                    "build runs: its partial entry may be among them.")
    c.add_argument("--unused-days", type=float, metavar="D", help="delete entries not used for D days")
    c.add_argument("--max-size-gb", "--max-size", type=float, metavar="GB",
                   help="then delete the least recently used entries until the rest total at most GB")
    c.add_argument("--dry-run", action="store_true", help="print what would be deleted, delete nothing")
    c.set_defaults(func=_cmd_cache_prune)
    p.set_defaults(func=_cmd_cache_list, kind=None, json=False)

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


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--origin -15.2,-15.2`` as ``--origin=-15.2,-15.2``: argparse takes a value that starts with
    ``-`` and is not a plain number (a comma list of coordinates) for an option; no option of travlib
    starts with ``-`` and a digit, so such a token after a long option is its value."""
    import re

    out: list[str] = []
    for token in argv:
        if (out and out[-1].startswith("--") and "=" not in out[-1] and re.match(r"^-\.?\d", token)
                and "," in token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_negative_values(sys.argv[1:] if argv is None else list(argv)))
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
    except BrokenPipeError:
        # the reader went away (``travlib cache list | head``): stop quietly, as Unix tools do
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
