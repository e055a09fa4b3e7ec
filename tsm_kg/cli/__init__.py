"""Command lines ``tsm-kg`` and ``tsm-ask``: parse arguments, call one library function, print.

Each sub-command group lives in its own module of this package and exposes
``register(subparsers)``; each command sets ``func`` to a function of the
parsed arguments that returns an exit code. Modules are imported on start,
so they import heavy libraries (torch, rdflib, OpenCV) only inside the
command functions.

Every :class:`~tsm_kg.errors.TsmError`, and every bad option (the parser is
:class:`tsm_kg.cli.args.Parser`), ends the program with its message on one
line of stderr and exit status 2, never a traceback. SIGTERM unwinds like
Ctrl-C, so temporary outputs are removed and worker processes stopped
(exit status 143).
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from collections.abc import Callable, Sequence

from tsm_kg.cli.args import Parser, one_line
from tsm_kg.errors import TsmError

#: The longest error line printed (characters).
MAX_MESSAGE = 2000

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
    "inputs",
)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="tsm-kg",
        description="Build, inspect, query and serve Topological Scene Maps.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(f"tsm_kg.cli.{name}").register(sub)
    return parser


class Terminated(BaseException):
    """SIGTERM arrived: unwind (temporaries removed, workers stopped), then exit 143."""


def _terminate(signum: int, frame: object) -> None:
    raise Terminated()


def run(func: Callable[[], int], prog: str) -> int:
    """Run ``func``, turning user errors into one line on stderr and exit 2."""
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return func()
    except TsmError as exc:
        message = one_line(str(exc))
        if len(message) > MAX_MESSAGE:  # a value from a hostile file can be long: the start names the place
            message = message[: MAX_MESSAGE - 3] + "..."
        print(f"{prog}: error: {message}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{prog}: error: out of memory (an input too large for this machine's memory limit)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print(f"{prog}: terminated", file=sys.stderr)
        return 143
    except BrokenPipeError:
        return 0
    except SystemExit as exc:  # a command's own option check (parser.error): one line already printed
        return exc.code if isinstance(exc.code, int) else 2
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tsm-kg``."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a bad option (one line printed) or --help
        return exc.code if isinstance(exc.code, int) else 0
    return run(lambda: args.func(args), "tsm-kg")


def ask_main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tsm-ask``."""
    from tsm_kg.cli import ask

    return ask.main(argv)


