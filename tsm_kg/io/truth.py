"""Ground-truth files: the simulator's ``truth.json`` that ``tsm-kg evaluate`` reads (docs/evaluate.md).

A truth file is a JSON object with a ``rooms`` object (id -> ``label``,
``position``, optional ``rects``), and optionally ``doors`` (id -> ``a``,
``b``, ``position``, ``rooms``), ``edges``, ``routes``, ``objects`` (a list of
``id``, ``label``, ``room``, ``center``, ``size``) and ``relations``. This
module reads and checks it; :class:`DoorRecord` is its door, as the scorers
take it.

Examples
--------
>>> DoorRecord((0.0, 0.0), (0.0, 1.0)).midpoint
(0.0, 0.5)
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tsm_kg.errors import FormatError
from tsm_kg.io.files import read_json
from tsm_kg.model import Point2

__all__ = ["DoorRecord", "read_truth", "check_truth", "door_records"]


@dataclass(frozen=True)
class DoorRecord:
    """A door for scoring: jambs in metres and, optionally, the ids of its two rooms.

    The rooms are label ids of a label image (``int``) when a segmentation is
    scored, room ids (``str``) when a truth file's doors are.
    """

    a: Point2
    b: Point2
    rooms: tuple[Any, Any] | None = None

    @property
    def midpoint(self) -> Point2:
        return ((self.a[0] + self.b[0]) / 2, (self.a[1] + self.b[1]) / 2)


def check_truth(data: Any, source: str = "truth.json") -> dict[str, Any]:
    """Return ``data`` if it has the shape of a truth file, else raise :class:`FormatError` naming the field."""
    if not isinstance(data, dict) or not isinstance(data.get("rooms"), dict):
        raise FormatError(f"{source}: a truth file is a JSON object with a 'rooms' object (docs/evaluate.md)")
    for rid, room in data["rooms"].items():
        if not isinstance(room, dict) or not _is_point(room.get("position"), 2):
            raise FormatError(f"{source}: rooms.{rid}: needs a 'position' [x, y]")
    doors = data.get("doors", {})
    if not isinstance(doors, dict):
        raise FormatError(f"{source}: 'doors' is not an object")
    for did, door in doors.items():
        if not isinstance(door, dict) or not _is_point(door.get("position"), 2):
            raise FormatError(f"{source}: doors.{did}: needs a 'position' [x, y]")
    objects = data.get("objects", [])
    if not isinstance(objects, list):
        raise FormatError(f"{source}: 'objects' is not a list")
    for i, obj in enumerate(objects):
        if not isinstance(obj, dict) or not isinstance(obj.get("label"), str) or not _is_point(obj.get("center"), 3):
            raise FormatError(f"{source}: objects[{i}]: needs a 'label' and a 'center' [x, y, z]")
    return data


def read_truth(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a truth JSON file; raise :class:`FormatError` naming the file if it is unusable."""
    p = Path(path)
    return check_truth(read_json(p, "truth file", missing="no such truth file"), str(p))


def door_records(truth: Mapping[str, Any]) -> dict[str, DoorRecord]:
    """The truth's doors by id; a door without jambs has both at its position."""
    out = {}
    for did, d in truth.get("doors", {}).items():
        pos = tuple(d["position"])
        rooms = d.get("rooms")
        out[did] = DoorRecord(tuple(d.get("a", pos)), tuple(d.get("b", pos)),
                              tuple(rooms) if isinstance(rooms, list) and len(rooms) == 2 else None)
    return out


def _is_point(value: Any, n: int) -> bool:
    return isinstance(value, list) and len(value) == n and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
