"""What every command line of the package shares: a one-line-error parser and one number validator.

:class:`Parser` is :class:`argparse.ArgumentParser` whose errors are one line
on stderr, ``tsm-kg: error: argument --jobs: expected a whole number, got 'x'``,
and exit status 2 (argparse prints its usage block first; a script that reads
stderr gets one line here, as for every other error of the package).
Sub-command parsers inherit the class.

:func:`number` makes the ``type=`` of a numeric option: ``number(int, minimum=1)``
for ``--jobs``, ``number(float, minimum=0.0)`` for a radius. The value must
parse, be finite and lie in the range; the message says which rule failed.

Examples
--------
>>> jobs = number(int, minimum=1)
>>> jobs("4")
4
>>> jobs("0")
Traceback (most recent call last):
...
argparse.ArgumentTypeError: expected a whole number >= 1, got '0'
>>> number(float, minimum=0.0, strict=True)("inf")
Traceback (most recent call last):
...
argparse.ArgumentTypeError: expected a finite number > 0, got 'inf'
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from typing import NoReturn

__all__ = ["Parser", "number", "add_force"]


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, ``<program>: error: <message>``, and exit 2."""

    def error(self, message: str) -> NoReturn:
        program = self.prog.split()[0] if self.prog else "tsm-kg"
        self.exit(2, f"{program}: error: {' '.join(message.split())}\n")


def number(kind: type = float, *, minimum: float | None = None, maximum: float | None = None,
           strict: bool = False, unit: str = "") -> Callable[[str], float | int]:
    """A ``type=`` for argparse: text -> ``kind`` (``int`` or ``float``), finite, in range.

    Parameters
    ----------
    kind : {int, float}
        Whole numbers (``"3"``, not ``"3.0"``) or any finite float.
    minimum, maximum : float, optional
        Bounds, inclusive (``minimum`` exclusive with ``strict``).
    strict : bool
        ``minimum`` itself is refused.
    unit : str
        A word for the message (``"metres"``).
    """
    if kind not in (int, float):
        raise ValueError(f"number() makes int or float options, not {kind!r}")
    what = "a whole number" if kind is int else "a finite number"
    rule = ""
    if minimum is not None:
        rule += f" {'>' if strict else '>='} {minimum:g}"
    if maximum is not None:
        rule += f"{' and' if rule else ''} <= {maximum:g}"
    expected = f"expected {what}{rule}{f' ({unit})' if unit else ''}"

    def convert(text: str) -> float | int:
        shown = text if len(text) <= 40 else text[:37] + "..."
        try:
            value: float | int = int(text, 10) if kind is int else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{expected}, got {shown!r}") from None
        if kind is float and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{expected}, got {shown!r}")
        if minimum is not None and (value <= minimum if strict else value < minimum):
            raise argparse.ArgumentTypeError(f"{expected}, got {shown!r}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"{expected}, got {shown!r}")
        return value

    convert.__name__ = f"{kind.__name__}_option"  # argparse names the type in some messages
    return convert


def add_force(p: argparse.ArgumentParser, what: str = "OUT") -> None:
    """The ``--force`` option of a command that writes a folder."""
    p.add_argument("--force", action="store_true",
                   help=f"replace {what} even where a regular file stands or the folder holds other files")


def one_line(message: str) -> str:
    """``message`` on one line (newlines and runs of spaces become one space)."""
    return " ".join(message.split())


def stderr_line(program: str, message: str) -> None:
    print(f"{program}: error: {one_line(message)}", file=sys.stderr)
