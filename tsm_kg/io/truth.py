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

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tsm_kg.errors import FormatError
from tsm_kg.io.files import MAX_COORDINATE, read_json
from tsm_kg.model import Point2

__all__ = ["DoorRecord", "read_truth", "check_truth", "check_report", "check_frame_rooms", "door_records"]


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
    """Return ``data`` if it has the shape of a truth file, else raise :class:`FormatError` naming the field.

    Every field the scorers read is checked here, type and range, so that
    scoring a hostile file fails with this message rather than deep inside.

    Examples
    --------
    >>> check_truth({"rooms": {"r1": {"label": "kitchen_1", "position": [1, 2]}}})["rooms"]["r1"]["label"]
    'kitchen_1'
    >>> check_truth({"rooms": {"r1": {"label": "kitchen_1", "position": [1, 2]}}, "routes": [{"source": "r1"}]})
    Traceback (most recent call last):
    ...
    tsm_kg.errors.FormatError: truth.json: routes[0]: needs 'target' (a string)
    """
    if not isinstance(data, dict) or not isinstance(data.get("rooms"), dict):
        raise FormatError(f"{source}: a truth file is a JSON object with a 'rooms' object (docs/evaluate.md)")
    for rid, room in data["rooms"].items():
        where = f"rooms.{_short(rid)}"
        if not isinstance(room, dict) or not _is_point(room.get("position"), 2):
            raise FormatError(f"{source}: {where}: needs a 'position' [x, y]")
        _need_str(source, where, room, "label")
        rects = room.get("rects", [])
        if not isinstance(rects, list) or not all(_is_point(r, 4) for r in rects):
            raise FormatError(f"{source}: {where}: 'rects' must be a list of [x0, y0, x1, y1]")
        align = room.get("align")
        if align is not None and not (isinstance(align, list) and len(align) == 4 and all(_is_point(r, 4) for r in align)):
            raise FormatError(f"{source}: {where}: 'align' must be a 4x4 matrix")
    doors = data.get("doors", {})
    if not isinstance(doors, dict):
        raise FormatError(f"{source}: 'doors' is not an object")
    for did, door in doors.items():
        where = f"doors.{_short(did)}"
        if not isinstance(door, dict) or not _is_point(door.get("position"), 2):
            raise FormatError(f"{source}: {where}: needs a 'position' [x, y]")
        for key in ("a", "b"):
            if key in door and not _is_point(door[key], 2):
                raise FormatError(f"{source}: {where}: '{key}' must be [x, y]")
        rooms = door.get("rooms")
        if rooms is not None and not (isinstance(rooms, list) and len(rooms) == 2 and all(isinstance(r, str) for r in rooms)):
            raise FormatError(f"{source}: {where}: 'rooms' must be two room ids")
    for i, obj in enumerate(_list(source, data, "objects")):
        if not isinstance(obj, dict) or not isinstance(obj.get("label"), str) or not _is_point(obj.get("center"), 3):
            raise FormatError(f"{source}: objects[{i}]: needs a 'label' and a 'center' [x, y, z]")
        _need_str(source, f"objects[{i}]", obj, "id")
        if obj.get("room") is not None and not isinstance(obj["room"], str):
            raise FormatError(f"{source}: objects[{i}]: 'room' must be a room id")
    for i, rel in enumerate(_list(source, data, "relations")):
        for key in ("subject", "predicate", "object"):
            _need_str(source, f"relations[{i}]", rel, key)
    predicates = data.get("predicates")
    if predicates is not None and not (isinstance(predicates, list) and all(isinstance(p, str) for p in predicates)):
        raise FormatError(f"{source}: 'predicates' must be a list of names")
    for i, edge in enumerate(_list(source, data, "edges")):
        for key in ("source", "target", "behavior", "room"):
            _need_str(source, f"edges[{i}]", edge, key)
        if "distance" in edge and not _is_number(edge["distance"]):
            raise FormatError(f"{source}: edges[{i}]: 'distance' must be a number")
    for i, route in enumerate(_list(source, data, "routes")):
        for key in ("source", "target"):
            _need_str(source, f"routes[{i}]", route, key)
        nodes = route.get("nodes")
        if not isinstance(nodes, list) or not all(isinstance(n, str) for n in nodes):
            raise FormatError(f"{source}: routes[{i}]: 'nodes' must be a list of node ids")
    if "frame_rooms" in data:
        check_frame_rooms(data["frame_rooms"], source)
    return data


def check_frame_rooms(value: Any, source: str) -> list[Any]:
    """A ``frame_rooms`` list: the true room id (or null) of every video frame."""
    if not isinstance(value, list) or not all(v is None or isinstance(v, str) for v in value):
        raise FormatError(f"{source}: 'frame_rooms' must be a list of room ids or nulls, one per frame")
    return value


#: The largest frame index a report's ``frame_ranges`` may name (10^7 frames: 3.8 days of video at 30 fps).
MAX_FRAME_INDEX = 10_000_000


def check_report(data: Any, source: str = "report.json") -> dict[str, Any]:
    """Return a build's ``report.json`` if the parts the scorers read have their shape (FORMATS.md 6)."""
    if not isinstance(data, dict) or not isinstance(data.get("rooms", {}), dict):
        raise FormatError(f"{source}: a build report is a JSON object with a 'rooms' object (FORMATS.md 6)")
    for rid, info in data.get("rooms", {}).items():
        if info is None:
            continue
        if not isinstance(info, dict):
            raise FormatError(f"{source}: rooms.{_short(rid)}: expected an object")
        ranges = info.get("frame_ranges", [])
        ok = isinstance(ranges, list) and all(
            isinstance(r, list) and len(r) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in r)
            and 0 <= r[0] <= r[1] <= MAX_FRAME_INDEX for r in ranges)
        if not ok:
            raise FormatError(f"{source}: rooms.{_short(rid)}.frame_ranges: expected [first, last] frame indices "
                              f"with 0 <= first <= last <= {MAX_FRAME_INDEX:,}")
    return data


def _list(source: str, data: dict[str, Any], key: str) -> list[Any]:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise FormatError(f"{source}: '{key}' is not a list")
    return value


def _need_str(source: str, where: str, obj: Any, key: str) -> None:
    if not isinstance(obj, dict) or not isinstance(obj.get(key), str):
        raise FormatError(f"{source}: {where}: needs '{key}' (a string)")


def _short(key: Any) -> str:
    text = str(key)
    return text if len(text) <= 40 else text[:37] + "..."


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


def _is_number(value: Any) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            and abs(value) <= MAX_COORDINATE)


def _is_point(value: Any, n: int) -> bool:
    return isinstance(value, list) and len(value) == n and all(_is_number(v) for v in value)
