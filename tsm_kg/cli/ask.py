"""``tsm-ask``: answer questions in plain words about a TSM (FORMATS.md section 7).

::

    tsm-ask [--tsm PATH] [--here ROOM] [--json] [--sparql] [QUESTION ...]

PATH is a build folder, a ``tsm.json`` or a ``tsm.ttl``; without it, the
embedded demo house. Each argument is one question and they are answered in
order; arguments that are all single words (``tsm-ask describe kitchen_1``,
the shell split an unquoted question) form one question. ``--json`` prints
one JSON object per question and line; ``--sparql`` also prints the SPARQL
that ran. With no question, questions are read from an interactive prompt
with history (stdin a terminal) or one per line from stdin.

A bad ``--tsm`` path or a ``--here`` that names no room is one line on
stderr and exit status 2; every question, understood or not, exits 0.

Examples
--------
>>> build_parser().parse_args(["--here", "kitchen_1", "where is the tv"]).here
'kitchen_1'
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

PROG = "tsm-ask"
PROMPT = "tsm> "
QUIT_WORDS = frozenset({"quit", "exit", "bye", "q"})


def demo_map_path() -> Path:
    """The embedded demo house, ``tsm_kg/data/demo_tsm.json`` (found without importing tsm_kg.sim)."""
    from tsm_kg.resources import package_file

    return package_file("demo_tsm.json")


def history_path() -> Path:
    """Where the interactive prompt keeps its history: ``$XDG_STATE_HOME/tsm-kg/ask_history``."""
    state = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(state) / "tsm-kg" / "ask_history"


def build_parser() -> argparse.ArgumentParser:
    from tsm_kg.cli.args import Parser

    parser = Parser(
        prog=PROG,
        description="Answer questions in plain words about a Topological Scene Map.",
        epilog='Example: tsm-ask --here living_room_1 "how do I get to bedroom 2" "what is on the table"',
    )
    parser.add_argument("--tsm", metavar="PATH", help="build folder, tsm.json or tsm.ttl (default: the demo house)")
    parser.add_argument("--here", metavar="ROOM", help="the current room (id or label): what 'here' means")
    parser.add_argument("--json", action="store_true", help="print one JSON object per question and line")
    parser.add_argument("--sparql", action="store_true", help="also print the SPARQL that ran")
    parser.add_argument(
        "questions",
        nargs="*",
        metavar="QUESTION",
        help="questions, one per argument (all single words: one question); none: a prompt, or stdin lines",
    )
    return parser


def questions_of(args: Sequence[str]) -> list[str]:
    """One question per argument, unless every argument is one word: then they form one question.

    >>> questions_of(["where is the tv", "list rooms"])
    ['where is the tv', 'list rooms']
    >>> questions_of(["describe", "kitchen_1"])
    ['describe kitchen_1']
    """
    if args and all(len(a.split()) <= 1 for a in args):
        return [" ".join(a.strip() for a in args if a.strip())]
    return list(args)


def _print_answer(answer: Any, args: argparse.Namespace, out: TextIO) -> None:
    if args.json:
        print(answer.to_json(), file=out)
        return
    print(answer.answer, file=out)
    if args.sparql and answer.sparql:
        print(answer.sparql.rstrip(), file=out)
        print(file=out)


def _interactive_lines() -> Iterator[str]:
    try:
        import readline
    except ImportError:  # pragma: no cover - Windows without pyreadline
        readline = None  # type: ignore[assignment]
    hist = history_path()
    if readline is not None:
        try:
            readline.read_history_file(hist)
        except OSError:
            pass
    try:
        while True:
            try:
                line = input(PROMPT)
            except EOFError:
                print()
                return
            if line.strip().lower() in QUIT_WORDS:
                return
            yield line
    finally:
        if readline is not None:
            try:
                hist.parent.mkdir(parents=True, exist_ok=True)
                readline.set_history_length(1000)
                readline.write_history_file(hist)
            except OSError:
                pass


def _stdin_lines(stream: TextIO) -> Iterator[str]:
    for line in stream:
        if line.strip():
            yield line.rstrip("\n")


def _answer_all(args: argparse.Namespace) -> int:
    from tsm_kg.api import load
    from tsm_kg.errors import TsmError

    km = load(args.tsm if args.tsm is not None else demo_map_path())
    here = km.answerer().resolve_here(args.here)
    questions: Any = questions_of(args.questions)  # given but blank: answered (as not understood)
    interactive = not questions and sys.stdin.isatty()
    if not questions:
        questions = _interactive_lines() if interactive else _stdin_lines(sys.stdin)
    for q in questions:
        try:
            answer = km.ask(q, here=here)
        except TsmError as exc:
            if not interactive:
                raise
            # a prompt session outlives one failed question
            print(f"{PROG}: error: {' '.join(str(exc).split())}", file=sys.stderr)
            continue
        _print_answer(answer, args, sys.stdout)
        sys.stdout.flush()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tsm-ask``: parse the options, answer the questions, return the exit status."""
    from tsm_kg.cli import run

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # a bad option (one line printed) or --help
        return exc.code if isinstance(exc.code, int) else 0
    return run(lambda: _answer_all(args), PROG)


if __name__ == "__main__":  # python -m tsm_kg.cli.ask
    sys.exit(main())
