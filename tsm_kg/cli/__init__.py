"""Command lines ``tsm-kg`` and ``tsm-ask``: parse arguments, call one library function, print.

Each sub-command group lives in its own module of this package and exposes
``register(subparsers)``; each command sets ``func`` to a function of the
parsed arguments that returns an exit code. Modules are imported on start,
so they import heavy libraries (torch, rdflib, OpenCV) only inside the
command functions.

Every :class:`~tsm_kg.errors.TsmError` ends the program with its message on
one line of stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

from tsm_kg.errors import TsmError

#: Sub-command modules of ``tsm-kg``, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "topology",
    "demo",
    "perception",
    "server",
    "kg",
    "evaluate",
    "sim",
    "build",
    "living",
    "sgg",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tsm-kg",
        description="Build, inspect, query and serve Topological Scene Maps.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(f"tsm_kg.cli.{name}").register(sub)
    return parser


def run(func: Callable[[], int], prog: str) -> int:
    """Run ``func``, turning user errors into one line on stderr and exit 2."""
    try:
        return func()
    except TsmError as exc:
        print(f"{prog}: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


def _one_line(message: str) -> str:
    return " ".join(message.split())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tsm-kg``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    return run(lambda: args.func(args), "tsm-kg")


def ask_main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tsm-ask``."""
    from tsm_kg.cli import ask

    return ask.main(argv)


