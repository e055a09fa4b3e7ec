"""Topology annotations (FORMATS.md section 2): the rooms and doors a person marks on a map.

The file is YAML::

    map: map.yaml                 # the ROS map YAML, relative to this file
    door_point_spacing: 0.4       # b of paper III-A-1 step 4, metres (optional)
    rooms:
      - id: room_1
        label: kitchen_1          # <category>_<n>
        position: [1.5, 2.0]      # a free cell inside the room
    doors:                        # optional (a map of one room has none)
      - id: door_1
        a: [3.0, 1.2]             # one jamb of the opening
        b: [3.0, 2.0]             # the other jamb
        rooms: [room_1, room_2]   # optional: inferred from the map when omitted

Reading is strict, so that a typo never silently changes a map: every key
is checked (unknown keys are errors too), ids must match
``[A-Za-z][A-Za-z0-9_]*`` and be unique across rooms and doors, labels must
be unique (routes and questions name rooms by label), a door's ``rooms``
must be two distinct annotated rooms, its jambs two distinct points, and
``door_point_spacing`` a number > 0. Every error is an
:class:`~tsm_kg.errors.AnnotationError` whose message starts with the file
and names the key and the room or door.

Examples
--------
>>> import tempfile, pathlib
>>> from tsm_kg.model.annotation import Annotation, RoomSpec, DoorSpec
>>> ann = Annotation("map.yaml", (RoomSpec("room_1", "kitchen_1", (1.5, 2.0)),
...                               RoomSpec("room_2", "hall_1", (4.0, 2.0))),
...                  (DoorSpec("door_1", (3.0, 1.2), (3.0, 2.0), ("room_1", "room_2")),), 0.4)
>>> path = pathlib.Path(tempfile.mkdtemp()) / "topology.yaml"
>>> write(ann, path)
>>> read(path) == ann
True
>>> map_path(path, ann) == path.parent / "map.yaml"
True
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from tsm_kg.errors import AnnotationError, FormatError
from tsm_kg.io.atomic import atomic_write
from tsm_kg.io.files import MAX_COORDINATE, read_yaml, shown
from tsm_kg.model import ID_PATTERN
from tsm_kg.model.annotation import Annotation, DoorSpec, RoomSpec

DEFAULT_SPACING = 0.4
#: Most points a door's point group may have (both sides together, paper III-A-1 step 4): a door
#: of 2 m at b = 0.4 has 4. Past it an AnnotationError names the door and the count.
MAX_DOOR_POINTS = 100_000
_TOP_KEYS = ("map", "door_point_spacing", "rooms", "doors")
_ROOM_KEYS = ("id", "label", "position")
_DOOR_KEYS = ("id", "a", "b", "rooms")


def read(path: str | os.PathLike[str]) -> Annotation:
    """Read a topology annotation file.

    Raises
    ------
    AnnotationError
        The file is missing or not YAML, or a key is missing, unknown or
        has a bad value; the message names the file, the key and the room
        or door.
    """
    p = Path(path)
    data = read_yaml(p, "topology annotation", error=AnnotationError,
                     missing="cannot read topology annotation: no such file")
    return from_dict(data, str(p))


def from_dict(data: Any, source: str = "topology.yaml") -> Annotation:
    """Build an :class:`Annotation` from parsed YAML, checking every key (see module doc)."""
    if not isinstance(data, dict):
        raise AnnotationError(f"{source}: expected a mapping with map, rooms and doors, got {_kind(data)}")
    _no_unknown(source, "top level", data, _TOP_KEYS)
    map_ref = _need(source, "top level", data, "map")
    if not isinstance(map_ref, str) or not map_ref:
        raise AnnotationError(f"{source}: map: expected a file name, got {_kind(map_ref)}")
    spacing = data.get("door_point_spacing", DEFAULT_SPACING)
    if isinstance(spacing, bool) or not isinstance(spacing, (int, float)) or not math.isfinite(spacing):
        raise AnnotationError(f"{source}: door_point_spacing: expected a number, got {_kind(spacing)}")
    if spacing <= 0:
        raise AnnotationError(f"{source}: door_point_spacing: must be > 0, got {spacing!r}")

    raw_rooms = _need(source, "top level", data, "rooms")
    if not isinstance(raw_rooms, list):
        raise AnnotationError(f"{source}: rooms: expected a list of rooms (- id: room_1, label: kitchen_1, "
                              f"position: [x, y]), got {_kind(raw_rooms)}")
    raw_doors = data.get("doors", [])
    if raw_doors is None:
        raw_doors = []
    if not isinstance(raw_doors, list):
        raise AnnotationError(f"{source}: doors: expected a list of doors (- id: door_1, a: [x, y], b: [x, y]), "
                              f"got {_kind(raw_doors)}")

    seen: dict[str, str] = {}  # id -> where it was first defined
    labels: dict[str, str] = {}
    rooms = []
    for i, raw in enumerate(raw_rooms):
        room = _room(source, i, raw)
        _unique(source, f"rooms[{i}]", room.id, seen)
        if room.label in labels:
            raise AnnotationError(
                f"{source}: rooms[{i}] ({room.id}): label: {shown(room.label)} is already the label of {labels[room.label]}"
            )
        labels[room.label] = room.id
        rooms.append(room)
    room_ids = {r.id for r in rooms}
    doors = []
    for i, raw in enumerate(raw_doors):
        door = _door(source, i, raw, room_ids)
        _unique(source, f"doors[{i}]", door.id, seen)
        _check_point_count(source, f"doors[{i}] ({door.id})", door, float(spacing))
        doors.append(door)
    return Annotation(map_ref, tuple(rooms), tuple(doors), float(spacing))


def _room(source: str, i: int, raw: Any) -> RoomSpec:
    where = f"rooms[{i}]"
    if not isinstance(raw, dict):
        raise AnnotationError(f"{source}: {where}: expected a mapping with id, label, position, got {_kind(raw)}")
    room_id = _id(source, where, raw)
    where = f"{where} ({room_id})"
    _no_unknown(source, where, raw, _ROOM_KEYS)
    label = _need(source, where, raw, "label")
    if not isinstance(label, str) or not label.strip():
        raise AnnotationError(f"{source}: {where}: label: expected a non-empty string, got {_kind(label)}")
    position = _point(source, where, "position", _need(source, where, raw, "position"))
    return _build(source, where, RoomSpec, room_id, label, position)


def _door(source: str, i: int, raw: Any, room_ids: set[str]) -> DoorSpec:
    where = f"doors[{i}]"
    if not isinstance(raw, dict):
        raise AnnotationError(f"{source}: {where}: expected a mapping with id, a, b, got {_kind(raw)}")
    door_id = _id(source, where, raw)
    where = f"{where} ({door_id})"
    _no_unknown(source, where, raw, _DOOR_KEYS)
    a = _point(source, where, "a", _need(source, where, raw, "a"))
    b = _point(source, where, "b", _need(source, where, raw, "b"))
    if a == b:
        raise AnnotationError(f"{source}: {where}: a and b are the same point {list(a)}: a door needs two jambs")
    rooms = raw.get("rooms")
    if rooms is not None:
        if not isinstance(rooms, list) or len(rooms) != 2 or not all(isinstance(r, str) for r in rooms):
            raise AnnotationError(f"{source}: {where}: rooms: expected a list of two room ids, got {_kind(rooms)}")
        if rooms[0] == rooms[1]:
            raise AnnotationError(f"{source}: {where}: rooms: a door joins two distinct rooms, got {rooms}")
        for r in rooms:
            if r not in room_ids:
                raise AnnotationError(f"{source}: {where}: rooms: unknown room {shown(r)} (rooms: {', '.join(sorted(room_ids))})")
        rooms = (rooms[0], rooms[1])
    return _build(source, where, DoorSpec, door_id, a, b, rooms)


def door_point_count(a: tuple[float, float], b: tuple[float, float], spacing: float) -> int:
    """How many points the point group of a door from ``a`` to ``b`` gets at ``spacing`` (both sides).

    The same count as :func:`tsm_kg.topology.doors.point_group` gives, found
    without making the points, so that a tiny spacing is refused before it
    costs anything.

    >>> door_point_count((0.0, 0.0), (0.0, 2.0), 0.4)
    4
    >>> door_point_count((0.0, 0.0), (0.0, 0.8), 1e-9)
    800000000
    """
    half = math.hypot(b[0] - a[0], b[1] - a[1]) / 2.0
    per_side = half / spacing * (1.0 + 1e-9)
    if not math.isfinite(per_side) or per_side > 1e18:
        return 2 * 10**18  # a spacing so small the count overflows: past any limit
    return 2 * math.floor(per_side)


def _check_point_count(source: str, where: str, door: DoorSpec, spacing: float) -> None:
    count = door_point_count(door.a, door.b, spacing)
    if count > MAX_DOOR_POINTS:
        raise AnnotationError(f"{source}: {where}: door_point_spacing {spacing!r} m gives {count:,} door points, "
                              f"more than the limit of {MAX_DOOR_POINTS:,} (docs/limits.md)")


def _id(source: str, where: str, raw: dict[str, Any]) -> str:
    value = _need(source, where, raw, "id")
    if not isinstance(value, str) or not ID_PATTERN.match(value):
        raise AnnotationError(f"{source}: {where}: id: {shown(value)} is not a valid id (expected [A-Za-z][A-Za-z0-9_]*)")
    return value


def _point(source: str, where: str, key: str, value: Any) -> tuple[float, float]:
    ok = isinstance(value, list) and len(value) == 2
    ok = ok and all(not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) for v in value)
    if not ok:
        raise AnnotationError(f"{source}: {where}: {key}: expected [x, y] (two finite numbers), got {_kind(value)}")
    if any(abs(v) > MAX_COORDINATE for v in value):
        raise AnnotationError(f"{source}: {where}: {key}: {_kind(value)} lies beyond the limit of "
                              f"{MAX_COORDINATE:g} m from the origin")
    return (float(value[0]), float(value[1]))


def _need(source: str, where: str, raw: dict[str, Any], key: str) -> Any:
    if key not in raw:
        raise AnnotationError(f"{source}: {where}: missing key {shown(key)}")
    return raw[key]


def _no_unknown(source: str, where: str, raw: dict[str, Any], allowed: tuple[str, ...]) -> None:
    for key in raw:
        if key not in allowed:
            raise AnnotationError(f"{source}: {where}: unknown key {shown(key)} (expected {', '.join(allowed)})")


def _unique(source: str, where: str, node_id: str, seen: dict[str, str]) -> None:
    if node_id in seen:
        raise AnnotationError(f"{source}: {where}: duplicate id {shown(node_id)} (already used by {seen[node_id]})")
    seen[node_id] = where


def _build(source: str, where: str, cls: Any, *args: Any) -> Any:
    try:
        return cls(*args)
    except FormatError as exc:
        raise AnnotationError(f"{source}: {where}: {exc}") from None


def _kind(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, dict):
        return "an empty mapping {}" if not value else f"a mapping of {len(value)} key(s)"
    text = repr(value) if not isinstance(value, (list, tuple)) or len(value) <= 10 else f"[... {len(value)} items]"
    return f"{type(value).__name__} {text if len(text) <= 40 else text[:37] + '...'}"


# --------------------------------------------------------------------------- writing


def to_dict(annotation: Annotation) -> dict[str, Any]:
    """The YAML-ready dict of ``annotation`` (the shape :func:`from_dict` reads)."""
    doors = []
    for d in annotation.doors:
        entry: dict[str, Any] = {"id": d.id, "a": [float(d.a[0]), float(d.a[1])], "b": [float(d.b[0]), float(d.b[1])]}
        if d.rooms is not None:
            entry["rooms"] = list(d.rooms)
        doors.append(entry)
    return {
        "map": annotation.map,
        "door_point_spacing": float(annotation.door_point_spacing),
        "rooms": [
            {"id": r.id, "label": r.label, "position": [float(r.position[0]), float(r.position[1])]}
            for r in annotation.rooms
        ],
        "doors": doors,
    }


def dumps(annotation: Annotation) -> str:
    """Return ``annotation`` as YAML text (floats at full precision, so reading it back is exact)."""
    import yaml

    return yaml.safe_dump(to_dict(annotation), sort_keys=False, default_flow_style=None, allow_unicode=True)


def write(annotation: Annotation, path: str | os.PathLike[str]) -> None:
    """Write ``annotation`` to ``path`` atomically; :func:`read` gives it back equal."""
    # Validate by the same rules as reading, so that a written file is always readable.
    from_dict(to_dict(annotation), str(path))
    atomic_write(path, dumps(annotation))


def map_path(annotation_path: str | os.PathLike[str], annotation: Annotation) -> Path:
    """The map YAML an annotation refers to: ``annotation.map`` resolved against the annotation's folder."""
    ref = Path(annotation.map)
    return ref if ref.is_absolute() else Path(annotation_path).parent / ref
