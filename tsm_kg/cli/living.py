"""``tsm-kg update`` and ``tsm-kg diff``: a map that lives (FORMATS.md 10, docs/living.md).

::

    tsm-kg update OUT CONFIG [-o NEW] [--time T] [--topology] [--jobs N] [--quiet]
    tsm-kg diff OLD NEW [--json] [--tolerance M]

Examples
--------
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers()
>>> register(sub)
>>> a = p.parse_args(["update", "out", "visit2.yaml", "--time", "2024-12-16T09:30:00Z"])
>>> a.time, a.new is None
(1734341400.0, True)
>>> p.parse_args(["diff", "a", "b", "--json"]).json
True
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path


def _time(text: str) -> float:
    """Seconds since 1970, or an ISO 8601 date and time (UTC unless it names its zone)."""
    try:
        value = float(text)
    except ValueError:
        from datetime import datetime, timezone

        try:
            when = datetime.fromisoformat(text.replace("Z", "+00:00"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected seconds since 1970 or an ISO date, got {text!r}") from None
        if when.tzinfo is None:
            when = when.replace(tzinfo=timezone.utc)
        value = when.timestamp()
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"expected a time at or after 1970, got {text!r}")
    return value


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def _metres(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected metres, got {text!r}") from None
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite distance >= 0, got {text!r}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    u = sub.add_parser(
        "update",
        help="update a build from a new recording: kept, moved, new and absent objects (FORMATS.md 10)",
        description="Run the perception pipeline on a new recording of the same topology (per-room sequences or "
        "an exploration video, a build configuration as for tsm-kg build), associate its objects with the "
        "build's by the same-node test, find the objects whose places the camera saw empty, and write the "
        "updated build (objects keep their ids, with status, first/last seen and sightings) atomically.",
    )
    u.add_argument("out", type=Path, metavar="OUT", help="the build folder to update")
    u.add_argument("config", type=Path, metavar="CONFIG", help="build configuration YAML of the new recording")
    u.add_argument("-o", "--out", dest="new", type=Path, default=None, metavar="NEW",
                   help="write the updated build here (default: replace OUT)")
    u.add_argument("--time", type=_time, default=None, metavar="T",
                   help="the recording's time: seconds since 1970 or an ISO date (default: its timestamps)")
    u.add_argument("--topology", action="store_true",
                   help="accept a topology that differs from the build's, and take it over")
    u.add_argument("--jobs", type=_positive, default=None, metavar="N",
                   help="rooms processed at once (default: the number of cores)")
    u.add_argument("--drop-door-frames", action="store_true",
                   help="exploration mode: leave frames inside door zones out of every room")
    u.add_argument("--quiet", action="store_true", help="no progress bars; print only the output folder")
    u.set_defaults(func=_update)

    d = sub.add_parser(
        "diff",
        help="the objects that moved, were added or removed between two builds",
        description="Compare two versions of a map (build folders, tsm.json or RDF files): objects followed by "
        "id, moved when in another room or farther than --tolerance, added or removed when listed (and not "
        "absent) in one only. Prints one sentence per change, or with --json the lists of FORMATS.md 10.",
    )
    d.add_argument("old", type=Path, metavar="OLD")
    d.add_argument("new", type=Path, metavar="NEW")
    d.add_argument("--json", action="store_true", help='print {"moved": [...], "added": [...], "removed": [...]}')
    d.add_argument("--tolerance", type=_metres, default=0.3, metavar="M",
                   help="metres an object may shift and still be in place (default 0.3)")
    d.set_defaults(func=_diff)


def _update(args: argparse.Namespace) -> int:
    from tsm_kg.living import update

    run = update(args.out, args.config, args.new, at=args.time, topology=args.topology, jobs=args.jobs,
                 quiet=args.quiet, door_frames="drop" if args.drop_door_frames else "side")
    print(run.out_dir if args.quiet else run.format())
    return 0


def _diff(args: argparse.Namespace) -> int:
    from tsm_kg.changes import diff
    from tsm_kg.io.tsmfile import read_tsm

    old, new = read_tsm(args.old), read_tsm(args.new)
    changes = diff(old, new, tolerance=args.tolerance)
    if args.json:
        print(json.dumps(changes.to_json()))
    else:
        print("\n".join(changes.sentences(old, new)))
    return 0
