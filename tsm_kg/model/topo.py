"""The topological layer: room and door nodes joined by directed navigation edges (paper III-A).

Examples
--------
>>> door = Door("door_1", (1.0, 0.5), (1.0, 0.0), (1.0, 1.0), ("room_1", "room_2"), {})
>>> Edge("room_1", "door_1", Behavior.LR, 1.25, "room_1").behavior.value
'LR'
>>> Room("room_1", "kitchen_1", (0.5, 0.5), frame="sequence").frame is CoordinateFrame.SEQUENCE
True
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Union

from tsm_kg.errors import FormatError, UnknownNodeError
from tsm_kg.model._common import FrozenMap, Point2, check_id, check_point, freeze
from tsm_kg.model.frame import CoordinateFrame
from tsm_kg.model.scene import EMPTY_SCENE_GRAPH, SceneGraph


class Behavior(str, Enum):
    """Navigation behaviour of an edge (paper III-A-1)."""

    ER = "ER"  #: enter a room: door -> room
    LR = "LR"  #: leave a room: room -> door
    CR = "CR"  #: cross a room: door -> door of the same room

    @property
    def verb(self) -> str:
        """The word of the human route text: ``leave``, ``enter`` or ``cross``."""
        return {"ER": "enter", "LR": "leave", "CR": "cross"}[self.value]


def category_of(label: str) -> str:
    """Strip a trailing ``_<digits>`` from a label: ``bedroom_2`` -> ``bedroom``.

    >>> category_of("living_room_2"), category_of("hall")
    ('living_room', 'hall')
    """
    head, sep, tail = label.rpartition("_")
    return head if sep and tail.isdigit() and head else label


@dataclass(frozen=True, slots=True)
class Room:
    """A room node: a free position inside the room, a semantic label and its scene graph.

    ``label`` follows ``<category>_<n>`` (``kitchen_1``). ``frame`` says
    which coordinate frame the scene graph's object positions are in: the
    map's (:attr:`CoordinateFrame.MAP`) or the room's own recording's
    (:attr:`CoordinateFrame.SEQUENCE`); the strings ``"map"`` and
    ``"sequence"`` are accepted and stored as the enum.
    ``label_confidence`` is ``None`` for a label a person gave, else the
    confidence of an automatic label.
    """

    id: str
    label: str
    position: Point2
    scene_graph: SceneGraph = EMPTY_SCENE_GRAPH
    frame: CoordinateFrame = CoordinateFrame.MAP
    label_confidence: float | None = None

    def __post_init__(self) -> None:
        check_id(self.id, "room id")
        if not isinstance(self.label, str):  # empty: not named yet (the build labels it from its objects)
            raise FormatError(f"room {self.id} label {self.label!r} is not a string")
        object.__setattr__(self, "position", check_point(self.position, 2, f"room {self.id} position"))
        try:
            object.__setattr__(self, "frame", CoordinateFrame(self.frame))
        except ValueError:
            raise FormatError(f"room {self.id} frame {self.frame!r} is not one of "
                              f"{[f.value for f in CoordinateFrame]}") from None
        if not isinstance(self.scene_graph, SceneGraph):
            raise FormatError(f"room {self.id} scene_graph is not a SceneGraph")
        c = self.label_confidence
        if c is not None and (isinstance(c, bool) or not isinstance(c, (int, float)) or not 0.0 <= c <= 1.0):
            raise FormatError(f"room {self.id} label_confidence {c!r} is not a number in [0, 1]")

    @property
    def category(self) -> str:
        """The label without its trailing ``_<n>``: ``living_room_2`` -> ``living_room``."""
        return category_of(self.label)


@dataclass(frozen=True, slots=True)
class Door:
    """A door node at the midpoint of its jambs ``a`` and ``b`` (paper III-A-1 step 3).

    ``rooms`` are the two rooms the door joins; ``points`` is the door's
    point group (steps 4-5), label -> position, e.g. ``door_2B_2``; it is
    stored read-only.
    """

    id: str
    position: Point2
    a: Point2
    b: Point2
    rooms: tuple[str, str]
    points: Mapping[str, Point2] = field(default_factory=FrozenMap)

    def __post_init__(self) -> None:
        check_id(self.id, "door id")
        for name in ("position", "a", "b"):
            object.__setattr__(self, name, check_point(getattr(self, name), 2, f"door {self.id} {name}"))
        rooms = tuple(self.rooms)
        if len(rooms) != 2 or rooms[0] == rooms[1]:
            raise FormatError(f"door {self.id} must join two distinct rooms, not {list(rooms)}")
        object.__setattr__(self, "rooms", rooms)
        points = {}
        for key, value in dict(self.points).items():
            points[key] = check_point(value, 2, f"door {self.id} point {key!r}")
        object.__setattr__(self, "points", FrozenMap(points))


Node = Union[Room, Door]


@dataclass(frozen=True, slots=True)
class Edge:
    """A directed navigation edge with its behaviour and grid shortest-path length.

    ``room`` is the room the edge leaves (LR), enters (ER) or crosses (CR).
    """

    source: str
    target: str
    behavior: Behavior
    distance: float
    room: str

    def __post_init__(self) -> None:
        if not isinstance(self.behavior, Behavior):
            try:
                object.__setattr__(self, "behavior", Behavior(self.behavior))
            except ValueError:
                raise FormatError(f"edge {self.source}->{self.target} behavior {self.behavior!r} is not one of "
                                  f"ER, LR, CR") from None
        if isinstance(self.distance, bool) or not isinstance(self.distance, (int, float)) or \
                not (math.isfinite(self.distance) and self.distance >= 0):
            raise FormatError(f"edge {self.source}->{self.target} distance {self.distance!r} is not a finite length >= 0")


@dataclass(frozen=True, slots=True)
class TopoMap:
    """The navigation-behaviour topological map: room and door nodes, directed edges.

    ``rooms`` and ``doors`` are stored as read-only mappings, keyed by id.
    """

    rooms: Mapping[str, Room]
    doors: Mapping[str, Door]
    edges: tuple[Edge, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "rooms", freeze(self.rooms))
        object.__setattr__(self, "doors", freeze(self.doors))
        object.__setattr__(self, "edges", tuple(self.edges))
        for key, room in self.rooms.items():
            if not isinstance(room, Room):
                raise FormatError(f"rooms[{key!r}] is not a Room")
            if key != room.id:
                raise FormatError(f"room keyed {key!r} has id {room.id!r}")
        for key, door in self.doors.items():
            if not isinstance(door, Door):
                raise FormatError(f"doors[{key!r}] is not a Door")
            if key != door.id:
                raise FormatError(f"door keyed {key!r} has id {door.id!r}")
            if key in self.rooms:
                raise FormatError(f"id {key!r} names both a room and a door")
            for r in door.rooms:
                if r not in self.rooms:
                    raise FormatError(f"door {key} joins unknown room {r!r}")
        for e in self.edges:
            for end in (e.source, e.target):
                if end not in self.rooms and end not in self.doors:
                    raise FormatError(f"edge {e.source}->{e.target} names unknown node {end!r}")
            if e.room not in self.rooms:
                raise FormatError(f"edge {e.source}->{e.target} names unknown room {e.room!r}")
        # Object ids name RDF resources and answers across the whole map, so
        # they must be unique map-wide and distinct from node ids.
        seen: dict[str, str] = {}
        for room in self.rooms.values():
            for o in room.scene_graph.objects:
                if o.id in self.rooms or o.id in self.doors:
                    raise FormatError(f"object id {o.id!r} in room {room.id} is also a node id")
                if o.id in seen:
                    raise FormatError(f"object id {o.id!r} appears in rooms {seen[o.id]} and {room.id}")
                seen[o.id] = room.id

    def node(self, node_id: str) -> Node:
        """Return the room or door with this id; raise :class:`UnknownNodeError` if absent."""
        if node_id in self.rooms:
            return self.rooms[node_id]
        if node_id in self.doors:
            return self.doors[node_id]
        raise UnknownNodeError(f"no node {node_id!r} in the map (rooms: {', '.join(sorted(self.rooms))})")

    def node_ids(self) -> Iterator[str]:
        """Room ids, then door ids, in insertion order."""
        yield from self.rooms
        yield from self.doors

    def doors_of(self, room_id: str) -> tuple[Door, ...]:
        """The doors that join ``room_id`` to another room, in id order of the map."""
        self.node(room_id)
        return tuple(d for d in self.doors.values() if room_id in d.rooms)


@dataclass(frozen=True, slots=True)
class Route:
    """A route over the topological map: node ids from source to target and the edges between them."""

    nodes: tuple[str, ...]
    edges: tuple[Edge, ...]
    distance: float
    text: str
