"""Exploration logs (FORMATS.md section 3): where the robot was at which video time.

A CSV file with a header row ``t,x,y`` and optionally ``yaw`` (columns in
any order, extra whitespace ignored)::

    t,x,y,yaw
    0.0,2.00,2.00,0.0
    2.0,2.40,2.00,0.0

``t`` is the video timestamp (seconds) of the pose ``(x, y)`` in the map
frame, recorded every *n* seconds. Rows must have strictly increasing
``t``. Every error is a :class:`~tsm_kg.errors.SequenceError` naming the
file, the line and the column.

Examples
--------
>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "log.csv"
>>> write(ExplorationLog((0.0, 2.0), (1.0, 1.4), (2.0, 2.0)), p)
>>> read(p)
ExplorationLog(t=(0.0, 2.0), x=(1.0, 1.4), y=(2.0, 2.0), yaw=None)
>>> _ = p.write_text("t,x,y\\n0,1,2\\n1,1,oops\\n")
>>> read(p)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
tsm_kg.errors.SequenceError: .../log.csv: line 3, column y: 'oops' is not a number
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from tsm_kg.errors import SequenceError
from tsm_kg.io.atomic import atomic_write
from tsm_kg.io.files import MAX_COORDINATE, read_text, shown
from tsm_kg.model.scene import MAX_TIME as _MODEL_MAX_TIME

__all__ = ["ExplorationLog", "read", "write", "dumps"]

#: Largest timestamp (s) a log may hold: the model's bound for times (9999-12-31 in seconds since 1970).
#: Logs written from ROS bags (``tsm-kg import-bag``) carry seconds since 1970, about 1.7e9 now.
MAX_TIME = _MODEL_MAX_TIME
_REQUIRED = ("t", "x", "y")
_OPTIONAL = ("yaw",)


@dataclass(frozen=True)
class ExplorationLog:
    """Logged poses: timestamps ``t`` (s), positions ``x``, ``y`` (m, map frame), optional ``yaw`` (rad)."""

    t: tuple[float, ...]
    x: tuple[float, ...]
    y: tuple[float, ...]
    yaw: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        if len(self.x) != n or len(self.y) != n or (self.yaw is not None and len(self.yaw) != n):
            raise ValueError(f"exploration log columns differ in length: t {n}, x {len(self.x)}, y {len(self.y)}")

    def __len__(self) -> int:
        return len(self.t)

    def positions(self) -> list[tuple[float, float]]:
        """The logged positions ``(x, y)`` in order."""
        return list(zip(self.x, self.y))


def read(path: str | os.PathLike[str]) -> ExplorationLog:
    """Read an exploration log CSV.

    Raises
    ------
    SequenceError
        The file is missing or empty, the header lacks ``t``, ``x`` or ``y``
        or has an unknown column, a cell is not a finite number, a row has
        the wrong number of cells, or ``t`` does not increase.
    """
    p = Path(path)
    text = read_text(p, "exploration log", error=SequenceError, missing="exploration log not found")
    # rows are parsed one at a time: the floats are kept, the text cells are not
    reader = csv.reader(io.StringIO(text))
    try:
        # the line number of a row is its index + 1 (csv keeps blank lines as empty rows)
        numbered = ((i + 1, row) for i, row in enumerate(reader) if any(cell.strip() for cell in row))
        first = next(numbered, None)
        if first is None:
            raise SequenceError(f"{p}: empty file, expected a header 't,x,y' (optionally ',yaw')")
        return _parse(p, first, numbered)
    except csv.Error as exc:
        raise SequenceError(f"{p}: line {reader.line_num}: not valid CSV: {exc}") from None


def _parse(p: Path, first: tuple[int, list[str]], numbered: Iterator[tuple[int, list[str]]]) -> ExplorationLog:
    head_line, head = first
    header = [h.strip().lower() for h in head]
    if len(header) > 8:
        raise SequenceError(f"{p}: line {head_line}: header has {len(header)} columns (expected t,x,y[,yaw])")
    for name in _REQUIRED:
        if name not in header:
            raise SequenceError(f"{p}: line {head_line}: header {shown(header)} lacks column {name!r} (expected t,x,y[,yaw])")
    unknown = [h for h in header if h not in _REQUIRED + _OPTIONAL]
    if unknown or len(set(header)) != len(header):
        what = f"unknown column(s) {shown(unknown)}" if unknown else "a repeated column"
        raise SequenceError(f"{p}: line {head_line}: header {shown(header)} has {what} (expected t,x,y[,yaw])")
    cols: dict[str, list[float]] = {h: [] for h in header}
    for line, row in numbered:
        if len(row) != len(header):
            raise SequenceError(f"{p}: line {line}: {len(row)} cells, the header has {len(header)}")
        for name, cell in zip(header, row):
            try:
                value = float(cell)
            except ValueError:
                raise SequenceError(f"{p}: line {line}, column {name}: {_short(cell)} is not a number") from None
            if not math.isfinite(value):
                raise SequenceError(f"{p}: line {line}, column {name}: {_short(cell)} is not finite")
            if abs(value) > (MAX_TIME if name == "t" else MAX_COORDINATE):
                limit = f"{MAX_TIME:g} s" if name == "t" else f"{MAX_COORDINATE:g} m"
                raise SequenceError(f"{p}: line {line}, column {name}: {_short(cell)} is beyond the limit of {limit}")
            cols[name].append(value)
        t = cols["t"]
        if len(t) >= 2 and not t[-1] > t[-2]:
            raise SequenceError(f"{p}: line {line}, column t: {t[-1]!r} does not follow {t[-2]!r} "
                                f"(timestamps must increase)")
    if not cols["t"]:
        raise SequenceError(f"{p}: no rows after the header")
    yaw = tuple(cols["yaw"]) if "yaw" in cols else None
    return ExplorationLog(tuple(cols["t"]), tuple(cols["x"]), tuple(cols["y"]), yaw)


def _short(cell: str) -> str:
    text = repr(cell.strip())
    return text if len(text) <= 40 else text[:37] + "..."


def dumps(log: ExplorationLog) -> str:
    """The CSV text of ``log`` (``repr`` of each float, so reading it back is exact)."""
    header = "t,x,y" + (",yaw" if log.yaw is not None else "")
    lines = [header]
    for k in range(len(log)):
        cells = [log.t[k], log.x[k], log.y[k]] + ([log.yaw[k]] if log.yaw is not None else [])
        lines.append(",".join(repr(float(c)) for c in cells))
    return "\n".join(lines) + "\n"


def write(log: ExplorationLog, path: str | os.PathLike[str]) -> None:
    """Write ``log`` as CSV to ``path`` (atomically)."""
    atomic_write(path, dumps(log))
