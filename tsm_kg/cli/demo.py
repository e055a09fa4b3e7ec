"""``tsm-kg demo``: the main job on the embedded demo house (what ``make demo`` runs)."""

from __future__ import annotations

import argparse
from pathlib import Path

from tsm_kg.cli.args import add_force, number


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="build, draw and question the embedded demo house",
                       description="Generate the demo house (cached), build its TSM from its map and RGB-D video, "
                                   "evaluate it against the ground truth, print routes and answers.")
    p.add_argument("-o", "--out", type=Path, default=Path("demo-out"), help="output folder (default: demo-out)")
    p.add_argument("--cache", type=Path, default=None, help="where the generated inputs are cached "
                   "(default: $TSM_KG_CACHE or ~/.cache/tsm-kg)")
    p.add_argument("--mode", choices=("exploration", "rooms", "auto"), default="exploration",
                   help="exploration: one video split at the doors (default); rooms: one sequence per room; "
                        "auto: no annotation at all (automatic topology and room labels)")
    p.add_argument("--jobs", type=number(int, minimum=1), default=None, metavar="N",
                   help="rooms built in parallel (default: the cores)")
    p.add_argument("--update", action="store_true",
                   help="then render the house a day later with seeded changes, update the build with it, score "
                        "the changes and answer the change questions (docs/living.md)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_force(p)
    p.set_defaults(func=_demo)


def _demo(args: argparse.Namespace) -> int:
    from tsm_kg.demo import run_demo

    print(run_demo(args.out, cache=args.cache, progress=not args.quiet, mode=args.mode, jobs=args.jobs,
                   force=args.force, update=args.update).format())
    return 0
