"""What changed between two versions of a map: ``tsm-kg diff OLD NEW`` (FORMATS.md 10).

An object is *visible* in a map when it is listed there and its status is
not ``absent``. Objects are followed by id (an update keeps ids, also when
an object moves to another room):

- **added**: visible in NEW, and not in OLD or absent there;
- **removed**: visible in OLD, and not in NEW or absent there;
- **moved**: visible in both, in another room or more than ``tolerance``
  metres (0.3) from where OLD had it.

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room, SceneGraph, SceneObject
>>> cup, tv = SceneObject("cup_1", "cup", (1.0, 1.0, 0.8)), SceneObject("tv_1", "tv", (5.0, 1.0, 1.0))
>>> def house(kitchen, hall):
...     rooms = {"room_1": Room("room_1", "kitchen_1", (1.0, 1.0), SceneGraph(kitchen)),
...              "room_2": Room("room_2", "hall_1", (5.0, 1.0), SceneGraph(hall))}
...     return TSM(TopoMap(rooms, {}))
>>> old = house((cup,), (tv,))
>>> new = house((), (tv, SceneObject("cup_1", "cup", (5.5, 1.0, 0.8))))
>>> d = diff(old, new)
>>> [(m["object"], m["from_room"], m["to_room"]) for m in d.moved], d.added, d.removed
([('cup_1', 'room_1', 'room_2')], [], [])
>>> print(d.sentences(old, new)[0])
moved: the cup (cup_1) from kitchen_1 (room_1) to hall_1 (room_2), 4.50 m
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from tsm_kg.model import TSM, ObjectStatus, SceneObject

__all__ = ["Diff", "diff", "latest_changes", "DEFAULT_TOLERANCE"]

#: Metres an object may shift between two versions and still count as in place.
DEFAULT_TOLERANCE = 0.3


@dataclass
class Diff:
    """The changes from one map to another, as the lists of ``tsm-kg diff --json`` (FORMATS.md 10)."""

    moved: list[dict[str, Any]] = field(default_factory=list)
    added: list[dict[str, Any]] = field(default_factory=list)
    removed: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> dict[str, list[dict[str, Any]]]:
        return {"moved": self.moved, "added": self.added, "removed": self.removed}

    def __bool__(self) -> bool:
        return bool(self.moved or self.added or self.removed)

    def sentences(self, old: TSM, new: TSM) -> list[str]:
        """One English line per change (what ``tsm-kg diff`` prints without ``--json``)."""

        def room(tsm: TSM, rid: str) -> str:
            return f"{tsm.rooms[rid].label} ({rid})" if rid in tsm.rooms else rid

        def at(p: list[float]) -> str:
            return "(" + ", ".join(f"{v:.2f}" for v in p) + ")"

        lines = []
        for m in self.moved:
            where = (f"within {room(new, m['to_room'])}" if m["from_room"] == m["to_room"] else
                     f"from {room(old, m['from_room'])} to {room(new, m['to_room'])}")
            lines.append(f"moved: the {m['label']} ({m['object']}) {where}, {math.dist(m['from'], m['to']):.2f} m")
        for a in self.added:
            lines.append(f"added: a {a['label']} ({a['object']}) in {room(new, a['room'])} at {at(a['position'])}")
        for r in self.removed:
            lines.append(f"removed: the {r['label']} ({r['object']}) from {room(old, r['room'])} at {at(r['position'])}")
        return lines or ["no changes"]


def _visible(tsm: TSM) -> dict[str, tuple[str, SceneObject]]:
    return {o.id: (room.id, o) for room in tsm.rooms.values() for o in room.scene_graph.objects
            if o.status is not ObjectStatus.ABSENT}


def diff(old: TSM, new: TSM, *, tolerance: float = DEFAULT_TOLERANCE) -> Diff:
    """The objects that moved, were added and were removed from ``old`` to ``new``, each list in id order."""
    a, b = _visible(old), _visible(new)
    out = Diff()
    for oid in sorted(set(a) & set(b)):
        (ra, oa), (rb, ob) = a[oid], b[oid]
        if ra != rb or math.dist(oa.position, ob.position) > tolerance:
            out.moved.append({"object": oid, "label": ob.label, "from_room": ra, "to_room": rb,
                              "from": list(oa.position), "to": list(ob.position)})
    for oid in sorted(set(b) - set(a)):
        room, o = b[oid]
        out.added.append({"object": oid, "label": o.label, "room": room, "position": list(o.position)})
    for oid in sorted(set(a) - set(b)):
        room, o = a[oid]
        out.removed.append({"object": oid, "label": o.label, "room": room, "position": list(o.position)})
    return out


def latest_changes(tsm: TSM, *, tolerance: float = DEFAULT_TOLERANCE) -> Diff:
    """The changes the latest recording of each room found, read from one map's own history.

    The same rule as ``queries/changes.rq`` with no ``?since`` (its answers and these lists are compared in
    the tests), for the pictures and the report page, which draw without a store: a *move* is two
    consecutive sightings in different rooms or more than ``tolerance`` apart, the later one at the latest
    recording of the room that lists the object now; an *addition* an object first seen then, after its
    room's first recording; a *removal* an absent object. A map never updated has none.

    >>> from tsm_kg.model import TSM, TopoMap, Room, SceneGraph, SceneObject, Sighting
    >>> cup = SceneObject("cup_1", "cup", (5.5, 1.0, 0.8), status="moved",
    ...                   sightings=(Sighting(0.0, "room_1", (1.0, 1.0, 0.8)), Sighting(9.0, "room_2", (5.5, 1.0, 0.8))))
    >>> tv = SceneObject("tv_1", "tv", (5.0, 1.0, 1.0), sightings=(Sighting(0.0, "room_2", (5.0, 1.0, 1.0)),))
    >>> m = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 1.0)),
    ...                  "room_2": Room("room_2", "hall_1", (5.0, 1.0), SceneGraph((cup, tv)))}, {}))
    >>> [(c["object"], c["from_room"], c["to_room"]) for c in latest_changes(m).moved], latest_changes(m).added
    ([('cup_1', 'room_1', 'room_2')], [])
    """
    first: dict[str, float] = {}
    latest: dict[str, float] = {}
    for room in tsm.rooms.values():
        for o in room.scene_graph.objects:
            for sg in o.sightings:
                first[sg.room] = min(first.get(sg.room, sg.time), sg.time)
                latest[sg.room] = max(latest.get(sg.room, sg.time), sg.time)
    out = Diff()
    for room in tsm.rooms.values():
        if room.id not in latest:
            continue
        for o in room.scene_graph.objects:
            if o.status is ObjectStatus.ABSENT:
                out.removed.append({"object": o.id, "label": o.label, "room": room.id, "position": list(o.position)})
                continue
            for a, b in zip(o.sightings, o.sightings[1:]):
                if b.time >= latest[room.id] and (a.room != b.room or math.dist(a.position[:2], b.position[:2]) > tolerance):
                    out.moved.append({"object": o.id, "label": o.label, "from_room": a.room, "to_room": room.id,
                                      "from": list(a.position), "to": list(b.position)})
            if o.first_seen is not None and o.first_seen > first[room.id] and o.first_seen >= latest[room.id]:
                out.added.append({"object": o.id, "label": o.label, "room": room.id, "position": list(o.position)})
    for lst in (out.moved, out.added, out.removed):
        lst.sort(key=lambda c: c["object"])
    return out
