"""Command line of :mod:`travlib.mapping`: ``travlib map``.

``travlib map HEIGHTMAP [--resolution M --height-range M] [--model MODEL]
[--turn-model MODEL | --no-turn] [--orientations 32] [--stride-m 0.1]
[--scheduler ADDRESS] [--robot NAME|FILE] --out FILE.npz [--png FILE] [--geotiff FILE] [--json]``

``--robot`` names the robot the map is for: without ``--model`` / ``--turn-model`` a registered robot's
shipped models are used (``--robot husky``: the Husky's); a model trained for another robot is refused
(one line, exit 2).

Every output is checked for writability before the (long) computation and
written atomically, so a failure leaves no partial file. With ``--json`` one
line ``{"cells", "orientations", "known_fraction", "seconds", "ms_per_m2",
"out", "method", "turn", "turn_directions", "move_prob", "move_prob_rest", "feasible_fraction"}`` is
printed:
``cells`` = rows x columns,
``known_fraction`` = cells known in every heading, ``seconds`` = the whole map
(traversability and turnability), ``ms_per_m2`` = that time per square metre of
the grid (``cells x stride^2``; benchmarks/dense_maps.py reports per square
metre of evaluated patches instead), ``turn_directions`` = ``"ccw+cw"`` when the
turnability model tells the directions apart (``turn_prob_ccw`` from the patch, ``turn_prob_cw``
from the mirrored patch), ``"same"`` when it does not (both keys hold one array), ``null`` without
turnability; ``move_prob`` = ``"planning"`` when the map's move probabilities have planning
semantics (the model card's ``planning`` map), ``"prob"`` when they are the paper's per-patch P;
``move_prob_rest`` = whether the map has the move probabilities of moves started at rest (the card's
``planning["from_rest"]`` map; the planner then tells driving from at-rest poses);
``feasible_fraction`` = the fraction of known cells and turn headings where the robot's body fits
(``pose_ok``). The ``.npz`` has the same keys (:mod:`travlib.travmap`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from ._dense import MappingError, choose_method


def _model_arg(text: str | None, robot: str | None = None):
    """``None`` (shipped), a shipped kind's name (of ``robot``'s shipped models), or a model file."""
    if text is None:
        return None
    from ..classify import shipped_model

    if text in ("cnn", "turn-cnn") and not Path(text).exists():
        return shipped_model(text, robot)
    from ..classify import load_model

    return load_model(text)


def _check_writable(path: Path) -> None:
    """Fail now, not after the computation, if ``path`` cannot be written."""
    if path.is_dir():
        raise MappingError(f"cannot write {path}: it is a directory")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise MappingError(f"cannot write {path}: {exc.strerror or exc}") from None


def _cmd_map(args: argparse.Namespace) -> int:
    from ..cli_args import heightmap_from_args
    from ..io import source_georeference
    from ._dense import resolve_model
    from ._map import dense_map
    from ._plot import save_geotiff, save_png

    outputs = [Path(p) for p in (args.out, args.png, args.geotiff) if p is not None]
    if not args.out.endswith(".npz"):
        raise MappingError(f"--out must be a .npz file, got {args.out}")
    for p in outputs:
        _check_writable(p)
    hm = heightmap_from_args(args.heightmap, args)
    want = shipped_for = None
    if args.robot is not None:   # the models must be this robot's (default: its shipped ones)
        from ..robot_spec import ROBOTS, require_same_robot
        from ..sim.run_config import robot_from_arg

        want, _ = robot_from_arg(args.robot)
        shipped_for = want.name if ROBOTS.get(want.name) == want else None
    model = resolve_model(_model_arg(args.model, shipped_for), "cnn", shipped_for)   # None: the shipped model
    turn = (False if args.no_turn else
            resolve_model(_model_arg(args.turn_model, shipped_for), "turn-cnn", shipped_for))
    if want is not None:
        for m, flag in ((model, "--model"), (turn, "--turn-model")):
            if m is not False:
                require_same_robot(m.robot_spec, want, f"the {m.kind} model ({flag})")
    for m in (model, turn):
        if m is not False and choose_method(m) == "per-patch":
            print(f"travlib: note: the {m.kind} model is not an offset-invariant CNN: evaluating every patch "
                  "one by one (exact, much slower)", file=sys.stderr)
    tmap = dense_map(hm, model, turn, orientations=args.orientations, stride_m=args.stride_m,
                     scheduler=args.scheduler, progress=not args.json)
    if args.png:
        save_png(tmap, args.png, hm)
    if args.geotiff:
        geo = source_georeference(args.heightmap)
        left, bottom, crs = geo if geo is not None else (0.0, 0.0, None)
        save_geotiff(tmap, args.geotiff, left, bottom, crs)
    tmap.save(args.out)
    seconds = float(tmap.meta["seconds"])
    area_m2 = tmap.shape[0] * tmap.shape[1] * tmap.stride_m ** 2
    info = {"cells": int(tmap.shape[0] * tmap.shape[1]), "orientations": tmap.orientations,
            "known_fraction": round(tmap.known_fraction, 4), "seconds": round(seconds, 3),
            "ms_per_m2": round(1e3 * seconds / area_m2, 3), "out": str(args.out),
            "method": tmap.meta["method"],
            "turn": tmap.cards["turn_model"] is not None,
            "turn_directions": None if tmap.cards["turn_model"] is None else
            ("ccw+cw" if tmap.cards["turn_model"].get("turn_frame") == "ccw" else "same"),
            "move_prob": "planning" if (tmap.cards["model"] or {}).get("planning") else "prob",
            "move_prob_rest": tmap.move_prob_rest is not None,
            "feasible_fraction": (round(float(tmap.pose_ok[:, tmap.known].mean()), 4)
                                  if tmap.known.any() else 0.0)}
    if args.json:
        print(json.dumps(info))
    else:
        print(f"{tmap!r}\nwrote {args.out} in {seconds:.1f} s ({info['ms_per_m2']:.1f} ms per m^2, "
              f"{tmap.meta['method']} path)")
    return 0


def register(subparsers) -> None:
    """Add ``map``."""
    from ..cli_args import add_heightmap_source_args

    p = subparsers.add_parser(
        "map", help="dense oriented traversability map of a heightmap",
        description="Evaluate the traversability model densely: one probability per cell of side "
                    "--stride-m and per heading (--orientations), plus turnability; write an .npz "
                    "(and optionally a PNG overlay and a GeoTIFF aligned with the input).")
    p.add_argument("heightmap", help="registered map name, .tif, .png, .npy or a ROS bag of grid maps (.bag, "
                                      ".mcap, rosbag2 folder; --topic, --layer, --at-time)")
    add_heightmap_source_args(p)
    p.add_argument("--model", metavar="MODEL", default=None,
                   help="traversability model file, or 'cnn' (default: the shipped CNN of --robot, "
                        "else the default robot's)")
    p.add_argument("--turn-model", metavar="MODEL", default=None,
                   help="turnability model file, or 'turn-cnn' (default: the shipped turn CNN of --robot, "
                        "else the default robot's)")
    p.add_argument("--no-turn", action="store_true", help="skip turnability (turn_prob all unknown)")
    p.add_argument("--orientations", type=int, default=32, help="headings, 2 pi k / K (default: 32)")
    p.add_argument("--stride-m", type=float, default=0.1, help="cell side [m] (default: 0.1)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the tiles on a Dask distributed scheduler at ADDRESS")
    p.add_argument("--robot", metavar="NAME|FILE", default=None,
                   help="the robot the map is for (a registered name or a robot file): a registered "
                        "robot's shipped models by default; models trained for another robot are refused")
    p.add_argument("--out", required=True, metavar="FILE.npz", help="the map file")
    p.add_argument("--png", metavar="FILE", default=None, help="also draw the min over headings as a PNG")
    p.add_argument("--geotiff", metavar="FILE", default=None,
                   help="also write a GeoTIFF aligned with the input")
    p.add_argument("--json", action="store_true", help="print one line of JSON")
    p.set_defaults(func=_cmd_map)
