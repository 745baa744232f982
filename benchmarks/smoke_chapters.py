"""How long each chapter takes in the smoke profile (target: under 120 s each, alone on the machine).

``tests/test_chapters.py`` executes every chapter in the smoke profile and records its time, but
judges no time: its two test processes share the cores. This script times the chapters the same
way (:func:`test_chapters.execute_chapter`: nbclient, the chapter's own folder), one after the
other in one process, each with an empty cache of its own as in the test.

Usage::

    python benchmarks/smoke_chapters.py --json benchmarks/results/smoke_chapters.json   # ~6 minutes

A script, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
from pathlib import Path

from dense_maps import _cpu_name  # the same machine description as the mapping benchmark

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_chapters import CHAPTERS, execute_chapter  # noqa: E402

TARGET_S = 120.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chapter", action="append", default=None,
                    help="a chapter's file stem (e.g. 04_gazebo); repeat for more (default: all)")
    ap.add_argument("--json", metavar="FILE", default=None, help="write the results here")
    args = ap.parse_args(argv)
    chapters = [c for c in CHAPTERS if args.chapter is None or c.stem in args.chapter]
    if not chapters:
        ap.error(f"no chapter among {', '.join(c.stem for c in CHAPTERS)}")

    os.environ.update(TRAVLIB_PROFILE="smoke", MPLBACKEND="Agg")
    load_before = os.getloadavg()
    seconds = {}
    for chapter in chapters:
        with tempfile.TemporaryDirectory(prefix="travlib-smoke-") as cache:
            os.environ["TRAVLIB_CACHE"] = cache
            _, elapsed_s, _ = execute_chapter(chapter)
        seconds[chapter.stem] = round(elapsed_s, 1)
        print(f"{chapter.stem:20s} {elapsed_s:6.1f} s", flush=True)
    result = {
        "machine": {"cpu": _cpu_name(), "cores": len(os.sched_getaffinity(0)),
                    "load_average_before": [round(v, 2) for v in load_before],
                    "load_average_after": [round(v, 2) for v in os.getloadavg()],
                    "python": platform.python_version()},
        "seconds": seconds,
        "total_s": round(sum(seconds.values()), 1),
        "slowest": max(seconds, key=seconds.get),
        "target_s": TARGET_S,
        "target_met": bool(max(seconds.values()) < TARGET_S),
    }
    print(f"slowest {result['slowest']} {seconds[result['slowest']]} s (target {TARGET_S:g} s), "
          f"all {result['total_s']} s")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
