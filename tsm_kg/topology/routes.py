"""Routes over the topological map and their human text (paper III-A-1, Figure 3, and IV-B).

A route is shortest by the sum of edge distances, and it passes the rooms
between its ends by their doors: an intermediate room is crossed by a CR
edge from one of its doors to another, never entered at its room node.
Room nodes may only be the source (left by an LR edge) or the target
(entered by an ER edge); this is what door nodes are for in the paper
("the navigation route will include the door nodes of room_2 and will not
include the room_2 node").

The text reads the edges in order, ``<verb> <room label>`` each:
``leave living_room_1, cross corridor_1, cross living_room_2, enter
bedroom_2`` for the paper's route ``room_3, door_3, door_5, door_7,
room_8``.

This module imports no graph library: a topological map has tens of nodes,
so a plain Dijkstra over :class:`~tsm_kg.model.TopoMap` edges is instant
and keeps ``tsm-ask`` fast to start. :func:`to_networkx` imports networkx
when called.

Examples
--------
>>> from tsm_kg.model import Behavior, Door, Edge, Room, TopoMap
>>> rooms = {r: Room(r, lab, (0.0, 0.0)) for r, lab in
...          [("room_1", "kitchen_1"), ("room_2", "corridor_1"), ("room_3", "bedroom_1")]}
>>> doors = {"door_1": Door("door_1", (1.0, 0.0), (1.0, -0.5), (1.0, 0.5), ("room_1", "room_2")),
...          "door_2": Door("door_2", (2.0, 0.0), (2.0, -0.5), (2.0, 0.5), ("room_2", "room_3"))}
>>> edges = (Edge("room_1", "door_1", Behavior.LR, 1.0, "room_1"),
...          Edge("door_1", "door_2", Behavior.CR, 1.0, "room_2"),
...          Edge("door_2", "room_3", Behavior.ER, 0.5, "room_3"))
>>> r = route(TopoMap(rooms, doors, edges), "room_1", "bedroom 1")
>>> r.nodes, r.distance
(('room_1', 'door_1', 'door_2', 'room_3'), 2.5)
>>> r.text
'leave kitchen_1, cross corridor_1, enter bedroom_1'
"""

from __future__ import annotations

import heapq
import math
from itertools import count
from typing import TYPE_CHECKING, Any

from tsm_kg.errors import NoRouteError, UnknownNodeError
from tsm_kg.model import TSM, Behavior, Edge, Route, TopoMap
from tsm_kg.topology.names import PlaceNames

if TYPE_CHECKING:  # pragma: no cover
    import networkx as nx


def _topo(topo: TopoMap | TSM) -> TopoMap:
    return topo.topo if isinstance(topo, TSM) else topo


def to_networkx(topo: TopoMap | TSM) -> nx.MultiDiGraph:
    """The topological map as a :class:`networkx.MultiDiGraph`.

    Nodes carry ``type`` (``"room"``/``"door"``), ``position`` and, for
    rooms, ``label``; for doors ``rooms``. Each edge carries ``behavior``
    (the string ``"LR"``, ``"ER"`` or ``"CR"``), ``distance``, ``room`` and
    the :class:`~tsm_kg.model.Edge` itself as ``edge``; its key is its
    index in ``topo.edges``. A multigraph keeps the parallel CR edges of two
    doors that join the same two rooms (one per room crossed).

    Examples
    --------
    >>> from tsm_kg.model import Door, Edge, Room, TopoMap, Behavior
    >>> rooms = {"r1": Room("r1", "hall_1", (0.0, 0.0)), "r2": Room("r2", "hall_2", (2.0, 0.0))}
    >>> doors = {d: Door(d, (1.0, y), (1.0, y - 0.4), (1.0, y + 0.4), ("r1", "r2")) for d, y in [("d1", 0.0), ("d2", 2.0)]}
    >>> edges = (Edge("d1", "d2", Behavior.CR, 2.0, "r1"), Edge("d1", "d2", Behavior.CR, 2.5, "r2"))
    >>> g = to_networkx(TopoMap(rooms, doors, edges))
    >>> g.number_of_nodes(), g.number_of_edges("d1", "d2")
    (4, 2)
    >>> sorted((k, d["room"]) for k, d in g["d1"]["d2"].items())
    [(0, 'r1'), (1, 'r2')]
    """
    import networkx as nx

    t = _topo(topo)
    g = nx.MultiDiGraph()
    for room in t.rooms.values():
        g.add_node(room.id, type="room", label=room.label, position=room.position)
    for door in t.doors.values():
        g.add_node(door.id, type="door", position=door.position, rooms=door.rooms)
    for i, e in enumerate(t.edges):
        g.add_edge(e.source, e.target, key=i, behavior=e.behavior.value, distance=e.distance, room=e.room, edge=e)
    return g


def resolve_node(topo: TopoMap | TSM, word: str, here: str | None = None) -> str:
    """The node id that ``word`` names, by the one place-name resolver (:mod:`tsm_kg.topology.names`).

    An exact node id or room label first, then ids and labels written loosely
    (``"Bedroom 2"``, ``"bedroom-2"``, ``"bedroom two"``), ordinals
    (``"the second bedroom"``), a category with one room (``"kitchen"``,
    ``"garden"``) and typos (``"kitchn"``); ``here`` is the current room.

    Raises
    ------
    UnknownNodeError
        Nothing matches (the message lists the known labels), or the words
        name several nodes (the message lists them).

    Examples
    --------
    >>> from tsm_kg.model import Room, TopoMap
    >>> t = TopoMap({"room_8": Room("room_8", "bedroom_2", (0.0, 0.0))}, {})
    >>> resolve_node(t, "room_8"), resolve_node(t, "bedroom_2"), resolve_node(t, " Bedroom two ")
    ('room_8', 'room_8', 'room_8')
    """
    return PlaceNames(_topo(topo)).require(word, here=here)


def route_text(topo: TopoMap | TSM, edges: tuple[Edge, ...]) -> str:
    """The human text of a route: ``<verb> <room label>`` per edge, comma-separated."""
    t = _topo(topo)
    return ", ".join(f"{e.behavior.verb} {t.rooms[e.room].label}" for e in edges)


def _name(t: TopoMap, node_id: str) -> str:
    return t.rooms[node_id].label if node_id in t.rooms else node_id


def route(topo: TopoMap | TSM, source: str, target: str) -> Route:
    """The shortest route from ``source`` to ``target`` that enters no room node on the way.

    Parameters
    ----------
    topo : TopoMap or TSM
    source, target : str
        Node ids, room labels, or loose forms of them (see
        :func:`resolve_node`).

    Returns
    -------
    Route
        ``nodes`` from source to target, the ``edges`` taken (the shortest
        of parallel edges), their total ``distance`` in metres and the
        human ``text``. Source equal to target gives a route of one node, no
        edges, distance 0 and the text ``already at <label>``.

    Raises
    ------
    UnknownNodeError
        ``source`` or ``target`` names no node.
    NoRouteError
        No route joins them; the message names both.
    """
    t = _topo(topo)
    s = resolve_node(t, source)
    g = resolve_node(t, target)
    return RouteIndex(t).route(s, g)


class RouteIndex:
    """The edges of one map sorted once for route searches; :func:`route` is one search on a fresh index.

    Out of a room: its LR edges (taken only out of the source room); out of
    a door: CR edges and ER edges (an ER edge is taken only into the target
    room); of parallel edges the shortest. Keep one index to ask many
    routes of one map: each then costs only the nodes it explores.
    """

    def __init__(self, topo: TopoMap) -> None:
        self.topo = topo
        rooms = topo.rooms
        # (source, target) -> the shortest edge, keyed in first-seen order as route() keys them.
        best: dict[tuple[str, str], Edge] = {}
        for e in topo.edges:
            src_room, dst_room = e.source in rooms, e.target in rooms
            if src_room and e.behavior is not Behavior.LR:
                continue
            if dst_room and e.behavior is not Behavior.ER:
                continue
            if src_room and dst_room:
                continue  # room to room: no route may take it (it would leave one room node and enter another)
            k = (e.source, e.target)
            if k not in best or e.distance < best[k].distance:
                best[k] = e
        # Out of a room: its LR edges; out of a door: CR edges and the ER edges
        # (an ER edge is taken only into the target), each list in that order.
        self._leave: dict[str, list[Edge]] = {}
        self._cross: dict[str, list[Edge]] = {}
        for (src, _), e in best.items():
            (self._leave if src in rooms else self._cross).setdefault(src, []).append(e)

    def route(self, source: str, target: str) -> Route:
        """The shortest route between two node ids (the search of :func:`route`).

        Raises
        ------
        UnknownNodeError
            A node id the map does not hold.
        NoRouteError
            No route joins them; the message names both.
        """
        t = self.topo
        for node in (source, target):
            if node not in t.rooms and node not in t.doors:
                raise UnknownNodeError(f"no node {node!r} in the map")
        s, g = source, target
        if s == g:
            return Route((s,), (), 0.0, f"already at {_name(t, s)}")
        rooms = t.rooms
        dist: dict[str, float] = {s: 0.0}
        back: dict[str, Edge] = {}
        tie = count()
        heap: list[tuple[float, int, str]] = [(0.0, next(tie), s)]
        done: set[str] = set()
        while heap:
            d, _, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            if u == g:
                break
            if u in rooms:
                out = self._leave.get(u, ()) if u == s else ()
            else:
                out = self._cross.get(u, ())
            for e in out:
                if e.target in rooms and e.target != g:
                    continue
                nd = d + e.distance
                if nd < dist.get(e.target, math.inf):
                    dist[e.target] = nd
                    back[e.target] = e
                    heapq.heappush(heap, (nd, next(tie), e.target))
        if g not in done:
            raise NoRouteError(f"no route from {s} ({_name(t, s)}) to {g} ({_name(t, g)}) in the topological map")
        path: list[Edge] = []
        node = g
        while node != s:
            e = back[node]
            path.append(e)
            node = e.source
        path.reverse()
        edges = tuple(path)
        return Route((s, *(e.target for e in edges)), edges, sum(e.distance for e in edges), route_text(t, edges))


def route_dict(r: Route) -> dict[str, Any]:
    """The JSON form of a route: ``{"nodes": [...], "distance": m, "text": ...}``."""
    return {"nodes": list(r.nodes), "distance": r.distance, "text": r.text}
