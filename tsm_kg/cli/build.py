"""``tsm-kg build CONFIG -o OUT``: a recording and its topology in, ``tsm.json``, ``tsm.ttl``, ``report.json`` out."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tsm_kg.cli.args import add_force, number


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "build",
        help="build a TSM from a build configuration (per-room sequences or one exploration video)",
        description="Read a build configuration (FORMATS.md 5), build the topological map, split the "
        "exploration video by room if there is one, build every room's scene graph (rooms in parallel), "
        "label unnamed rooms from their objects, and write tsm.json, tsm.ttl and report.json to OUT "
        "atomically (a failed build leaves an earlier OUT as it was).",
    )
    p.add_argument("config", type=Path, metavar="CONFIG", help="build configuration YAML")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="OUT", help="output folder")
    p.add_argument("--jobs", type=number(int, minimum=1), default=None, metavar="N",
                   help="rooms processed at once (default: the number of cores)")
    p.add_argument("--drop-door-frames", action="store_true",
                   help="exploration mode: leave frames inside door zones out of every room")
    p.add_argument("--quiet", action="store_true", help="no progress bars; print only the output folder")
    add_force(p)
    p.set_defaults(func=_build)


def _build(args: argparse.Namespace) -> int:
    from tsm_kg.build import build

    result = build(args.config, args.out, jobs=args.jobs, quiet=args.quiet,
                   door_frames="drop" if args.drop_door_frames else "side", force=args.force)
    for warning in result.warnings:
        print(f"tsm-kg: warning: {warning}", file=sys.stderr)
    print(result.out_dir if args.quiet else result.format())
    return 0
