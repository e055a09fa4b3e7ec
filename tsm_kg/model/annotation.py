"""Input records of a topology annotation (FORMATS.md section 2), before the topology is built.

They are what :mod:`tsm_kg.io.annotation` reads and what the automatic
segmentation proposes; the built map is :class:`~tsm_kg.model.topo.TopoMap`.
"""

from __future__ import annotations

from dataclasses import dataclass

from tsm_kg.errors import FormatError
from tsm_kg.model._common import Point2, check_id, check_point


@dataclass(frozen=True, slots=True)
class RoomSpec:
    """A room as a topology annotation gives it."""

    id: str
    label: str
    position: Point2

    def __post_init__(self) -> None:
        check_id(self.id, "room id")
        object.__setattr__(self, "position", check_point(self.position, 2, f"room {self.id} position"))


@dataclass(frozen=True, slots=True)
class DoorSpec:
    """A door as a topology annotation gives it: its jambs, and its rooms if stated."""

    id: str
    a: Point2
    b: Point2
    rooms: tuple[str, str] | None = None

    def __post_init__(self) -> None:
        check_id(self.id, "door id")
        object.__setattr__(self, "a", check_point(self.a, 2, f"door {self.id} a"))
        object.__setattr__(self, "b", check_point(self.b, 2, f"door {self.id} b"))
        if self.rooms is not None:
            rooms = tuple(self.rooms)
            if len(rooms) != 2:
                raise FormatError(f"door {self.id} rooms {list(rooms)} must name two rooms")
            object.__setattr__(self, "rooms", rooms)


@dataclass(frozen=True, slots=True)
class Annotation:
    """A topology annotation: the map it refers to, its rooms and doors.

    ``map`` is the ROS map YAML path as written in the file (relative to the
    annotation file); ``door_point_spacing`` is *b* of paper III-A-1 step 4.
    """

    map: str
    rooms: tuple[RoomSpec, ...]
    doors: tuple[DoorSpec, ...]
    door_point_spacing: float = 0.4

    def __post_init__(self) -> None:
        object.__setattr__(self, "rooms", tuple(self.rooms))
        object.__setattr__(self, "doors", tuple(self.doors))
