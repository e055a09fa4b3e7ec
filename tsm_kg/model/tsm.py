"""The whole map: a topological map whose rooms carry scene graphs."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from tsm_kg.errors import FormatError, UnknownNodeError
from tsm_kg.model.topo import Door, Edge, Room, TopoMap


@dataclass(frozen=True, slots=True)
class TSM:
    """A Topological Scene Map: the topological map whose rooms carry scene graphs.

    ``name`` identifies the map (a building) across files and stores: its RDF
    named graph derives from it. ``map`` is the ROS map YAML the topology was
    built on, as a path relative to the ``tsm.json`` file (or ``None``).
    """

    topo: TopoMap
    name: str = "tsm"
    map: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.topo, TopoMap):
            raise FormatError("TSM.topo is not a TopoMap")
        if not isinstance(self.name, str) or not self.name:
            raise FormatError(f"map name {self.name!r} is not a non-empty string")

    @property
    def rooms(self) -> Mapping[str, Room]:
        return self.topo.rooms

    @property
    def doors(self) -> Mapping[str, Door]:
        return self.topo.doors

    @property
    def edges(self) -> tuple[Edge, ...]:
        return self.topo.edges

    def room_of_object(self, object_id: str) -> Room:
        """Return the room whose scene graph holds ``object_id``."""
        for room in self.topo.rooms.values():
            if any(o.id == object_id for o in room.scene_graph.objects):
                return room
        raise UnknownNodeError(f"no object {object_id!r} in any room")
