"""``tsm-kg evaluate``: a build against ground truth (docs/evaluate.md).

::

    tsm-kg evaluate OUT --truth TRUTH.json [--frames FRAMES.json] [--changes CHANGES.json] [--json] [--radius M]

OUT is a build folder (``tsm.json`` and, for the split, ``report.json``) or
a ``tsm.json``; TRUTH is a truth file such as the simulator's
``truth.json``; FRAMES, for the split of an exploration video, a JSON
file with ``frame_rooms`` (the simulator's ``exploration_truth.json``); CHANGES, for a build
``tsm-kg update`` made, the truth of what changed (the simulator's ``changes.json``): precision
and recall per status (:mod:`tsm_kg.evaluate_changes`). Without ``--json`` it prints one line per
figure group.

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
    p.add_argument("--changes", type=Path, default=None, metavar="CHANGES",
                   help="truth of the changes since the previous visit (e.g. changes.json): scores kept, moved, "
                        "new and absent objects of an updated build")
    p.add_argument("--radius", type=_metres, default=0.5, metavar="M", help="object match radius in metres (default 0.5)")
    p.add_argument("--json", action="store_true", help="print the whole evaluation as one JSON object")
    p.set_defaults(func=_evaluate)


def _evaluate(args: argparse.Namespace) -> int:
    from tsm_kg.evaluate import evaluate_dir, summary_lines

    scores = evaluate_dir(args.out, args.truth, frames=args.frames, radius=args.radius)
    lines = summary_lines(scores)
    if args.changes is not None:
        from tsm_kg import evaluate_changes as ec
        from tsm_kg.io.tsmfile import read_tsm

        scores["changes"] = ec.evaluate_changes(read_tsm(args.out), ec.read_changes(args.changes), radius=args.radius)
        lines += ec.summary_lines(scores["changes"])
    if args.json:
        print(json.dumps(scores, indent=1, sort_keys=False))
    else:
        print("\n".join(lines))
    return 0
