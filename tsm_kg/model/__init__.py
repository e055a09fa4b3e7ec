"""The data model of a Topological Scene Map (TSM): plain frozen data, validated when made.

Two layers, as in the paper (and in layered scene-graph libraries such as
Spark-DSG): the *topological layer* (:mod:`~tsm_kg.model.topo`: room and door
nodes joined by navigation edges) and the *object layer*
(:mod:`~tsm_kg.model.scene`: one scene graph per room), joined in
:class:`~tsm_kg.model.tsm.TSM`. Beside them: the occupancy grid of a ROS map
(:mod:`~tsm_kg.model.grid`), the posed RGB-D frame and the named coordinate
frames (:mod:`~tsm_kg.model.frame`), and the input records of a topology
annotation (:mod:`~tsm_kg.model.annotation`).

Every other module may import this package; it imports only
:mod:`tsm_kg.errors` (and numpy, for the grid and the frame). Every record is
a frozen dataclass checked in ``__post_init__``; sequences are tuples and
mappings are read-only (:class:`FrozenMap`), so nothing can change a map past
its checks.

Coordinates are metres in the map frame (x right, y up, z up) unless a field
says otherwise. Ids match ``[A-Za-z][A-Za-z0-9_]*`` (FORMATS.md).

Examples
--------
>>> tsm = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 2.0))}, {}))
>>> tsm.rooms["room_1"].category
'kitchen'
>>> tsm.rooms["room_2"] = None
Traceback (most recent call last):
...
TypeError: 'FrozenMap' object does not support item assignment
"""

from __future__ import annotations

from tsm_kg.model._common import ID_PATTERN, FrozenMap, Point2, Point3, check_id
from tsm_kg.model.frame import CoordinateFrame
from tsm_kg.model.scene import (EMPTY_SCENE_GRAPH, PREDICATE_PATTERN, ObjectStatus, Relation, SceneGraph, SceneObject,
                                Sighting)
from tsm_kg.model.topo import Behavior, Door, Edge, Node, Room, Route, TopoMap, category_of
from tsm_kg.model.tsm import TSM

__all__ = [
    "ID_PATTERN",
    "PREDICATE_PATTERN",
    "EMPTY_SCENE_GRAPH",
    "Behavior",
    "CoordinateFrame",
    "Door",
    "Edge",
    "FrozenMap",
    "Node",
    "ObjectStatus",
    "Point2",
    "Point3",
    "Relation",
    "Room",
    "Route",
    "SceneGraph",
    "SceneObject",
    "Sighting",
    "TSM",
    "TopoMap",
    "category_of",
    "check_id",
]
