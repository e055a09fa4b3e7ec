"""``tsm-kg evaluate``: a build against ground truth (docs/evaluate.md).

::

    tsm-kg evaluate OUT --truth TRUTH.json [--frames FRAMES.json] [--json] [--radius M]

OUT is a build folder (``tsm.json`` and, for the split, ``report.json``) or
a ``tsm.json``; TRUTH is a truth file such as the simulator's
``truth.json``; FRAMES, for the split of an exploration video, a JSON
file with ``frame_rooms`` (the simulator's ``exploration_truth.json``). Without ``--json`` it prints one line per figure group.

Examples
--------
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers()
>>> register(sub)
>>> p.parse_args(["evaluate", "out", "--truth", "t.json", "--json"]).json
True
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from tsm_kg.cli.args import number

_metres = number(float, minimum=0.0, strict=True, unit="metres")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help="score a build against ground truth (objects, relations, doors, edges, routes, split)",
        description="Score a built TSM against a truth file: object precision/recall (same label, centre "
        "within --radius, one to one), duplicates, relation precision/recall per predicate, door-to-room "
        "links, edge behaviours and distances, route exactness, room labels and split accuracy per frame.",
    )
    p.add_argument("out", type=Path, metavar="OUT", help="build folder or tsm.json")
    p.add_argument("--truth", type=Path, required=True, metavar="TRUTH", help="truth JSON (e.g. the simulator's truth.json)")
    p.add_argument("--frames", type=Path, default=None, metavar="FRAMES",
                   help="JSON with the true room of every video frame ('frame_rooms', e.g. exploration_truth.json)")
    p.add_argument("--radius", type=_metres, default=0.5, metavar="M", help="object match radius in metres (default 0.5)")
    p.add_argument("--json", action="store_true", help="print the whole evaluation as one JSON object")
    p.set_defaults(func=_evaluate)


def _evaluate(args: argparse.Namespace) -> int:
    from tsm_kg.evaluate import evaluate_dir, summary_lines

    scores = evaluate_dir(args.out, args.truth, frames=args.frames, radius=args.radius)
    if args.json:
        print(json.dumps(scores, indent=1, sort_keys=False))
    else:
        print("\n".join(summary_lines(scores)))
    return 0
