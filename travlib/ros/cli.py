"""``travlib export``: a traversability map in ROS stacks' formats (:mod:`travlib.ros._export`)."""

from __future__ import annotations

import argparse
import json
import sys


def _cmd_export(args: argparse.Namespace) -> int:
    from ..errors import comma_floats
    from ..travmap import read_map
    from ._export import export_map

    tmap = read_map(args.map)
    if args.to == "bag" and tmap.elevation_m is None:
        print(f"travlib: note: {args.map} keeps no elevation_m (a map made before travlib kept it): the bag "
              "has no elevation layer; make the map again to get one", file=sys.stderr)
    headings = None if args.headings is None else comma_floats(args.headings, "--headings")
    origin = None if args.origin is None else comma_floats(args.origin, "--origin X,Y", 2)
    info = export_map(tmap, args.to, args.out, headings_deg=headings, frame_id=args.frame, origin_m=origin,
                      mode=args.mode, lethal_prob=args.lethal_prob, topic=args.topic)
    if args.json:
        print(json.dumps(info))
    else:
        for f in info["files"]:
            print(f)
        print(f"exported {args.map} to {args.to} in frame {info['frame_id']} (origin {info['origin_m']} m, "
              f"{info['cells'][1]} x {info['cells'][0]} cells of {info['resolution_m']:g} m) in "
              f"{info['seconds']:.2f} s", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    """Add ``export``."""
    from ._export import NAV2_MODES, TARGETS

    p = subparsers.add_parser(
        "export", help="write a traversability map for a ROS stack (nav2, costmap_2d, grid_map bag, GeoTIFF)",
        description="Export a map written by `travlib map`: --to nav2 writes map_server maps (image + YAML) "
                    "of the minimum over headings and of --headings; --to costmap the same as costmap_2d "
                    "costs (0 free, 254 lethal, 255 unknown); --to bag a ROS 2 bag (FILE.mcap or a folder) "
                    "with a grid_map_msgs/GridMap (elevation, traversability_min, one layer per heading, "
                    "turnability) and a nav_msgs/OccupancyGrid; --to geotiff a multi-band GeoTIFF with band "
                    "names. Frames follow REP-103: x forward, yaw counter-clockwise.")
    p.add_argument("map", metavar="MAP.npz", help="a traversability map written by `travlib map`")
    p.add_argument("--to", required=True, choices=TARGETS, help="the format")
    p.add_argument("--out", required=True, metavar="PATH",
                   help="a folder (nav2, costmap), FILE.mcap or a folder (bag), FILE.tif (geotiff)")
    p.add_argument("--headings", metavar="DEG,...", default=None,
                   help="headings to write beside the minimum [deg, CCW from +x] (default: none for nav2 "
                        "and costmap, all for bag and geotiff)")
    p.add_argument("--frame", default=None, metavar="FRAME_ID",
                   help="the ROS frame of the map (default: the frame of the bag its heightmap came from, "
                        "else map)")
    p.add_argument("--origin", metavar="X,Y", default=None,
                   help="the lower-left corner of the map's heightmap in that frame [m] (default: the one "
                        "its heightmap came with, e.g. a bag's, else a GeoTIFF's, else 0,0)")
    p.add_argument("--mode", choices=NAV2_MODES, default="raw",
                   help="map_server image mode for --to nav2 (default: raw, exact occupancy 0-100)")
    p.add_argument("--lethal-prob", type=float, default=0.05, metavar="P",
                   help="--to costmap: P(traversable) at or below which a cell is lethal (default: 0.05)")
    p.add_argument("--topic", default="/traversability", help="--to bag: the grid map topic")
    p.add_argument("--json", action="store_true", help="print one line of JSON")
    p.set_defaults(func=_cmd_export)
