"""Ground truth of a synthetic house: expected edges, routes, scene graphs and ``truth.json``.

Everything here follows from the floor plan alone, never from the
algorithms under test, so it can judge them:

* edges follow the paper's behaviour rules (III-A-1): for every door ``d``
  of room ``r`` an LR edge ``r -> d`` and an ER edge ``d -> r``; for every
  two doors of one room a CR edge each way;
* routes exist only where the rooms and doors form a tree, so that the
  route between two rooms is unique whatever the edge lengths;
* scene graphs come from the furniture boxes: ``on`` from the support data,
  ``next_to`` between pieces that stand on the same thing (the floor or
  one piece) with footprints at most ``NEXT_TO_GAP`` apart.

Examples
--------
>>> from tsm_kg.sim.layouts import demo_house
>>> r = next(r for r in expected_routes(demo_house()) if r["source"] == "room_3" and r["target"] == "room_8")
>>> r["nodes"]
['room_3', 'door_3', 'door_5', 'door_7', 'room_8']
>>> r["text"]
'leave living_room_1, cross corridor_1, cross living_room_2, enter bedroom_2'
"""

from __future__ import annotations

import math
from collections import deque
from itertools import combinations
from typing import Any

from tsm_kg.model import Relation, SceneGraph, SceneObject
from tsm_kg.sim.house import Furniture, House
from tsm_kg.io.truth import DoorRecord

#: Version of the ``truth.json`` layout (docs/sim.md).
TRUTH_FORMAT_VERSION = 1

#: Largest gap in metres between two footprints for a ``next_to`` relation.
NEXT_TO_GAP = 0.5

#: Depth points per square metre of visible box surface, for ``SceneObject.points``.
POINTS_PER_M2 = 2000


def expected_edges(house: House) -> list[dict[str, str]]:
    """The navigation edges the paper's rules give, without distances.

    Order: per room in house order, its LR/ER edges per door in door order,
    then its CR edges for each ordered pair of its doors.
    """
    edges: list[dict[str, str]] = []
    for room in house.rooms:
        doors = house.doors_of(room.id)
        for d in doors:
            edges.append({"source": room.id, "target": d.id, "behavior": "LR", "room": room.id})
            edges.append({"source": d.id, "target": room.id, "behavior": "ER", "room": room.id})
        for d1, d2 in combinations(doors, 2):
            edges.append({"source": d1.id, "target": d2.id, "behavior": "CR", "room": room.id})
            edges.append({"source": d2.id, "target": d1.id, "behavior": "CR", "room": room.id})
    return edges


def is_tree(house: House) -> bool:
    """Whether the rooms joined by doors form a tree (connected, ``rooms - 1`` doors)."""
    if len(house.doors) != len(house.rooms) - 1:
        return False
    return len(_room_parents(house, house.rooms[0].id)) == len(house.rooms)


def _room_parents(house: House, source: str) -> dict[str, tuple[str, str] | None]:
    """Breadth-first search over rooms: room -> (previous room, door) on the way from ``source``."""
    parents: dict[str, tuple[str, str] | None] = {source: None}
    queue = deque([source])
    while queue:
        here = queue.popleft()
        for d in house.doors_of(here):
            there = d.rooms[1] if d.rooms[0] == here else d.rooms[0]
            if there not in parents:
                parents[there] = (here, d.id)
                queue.append(there)
    return parents


def route_text(house: House, rooms: list[str]) -> str:
    """The human route text of a route through ``rooms`` (paper IV-B).

    "leave" the first room, "cross" every room in between, "enter" the last.
    """
    label = {r.id: r.label for r in house.rooms}
    words = [f"leave {label[rooms[0]]}"]
    words += [f"cross {label[r]}" for r in rooms[1:-1]]
    words.append(f"enter {label[rooms[-1]]}")
    return ", ".join(words)


def expected_routes(house: House) -> list[dict[str, Any]]:
    """Every route between two distinct rooms, when the house is a tree (else ``[]``).

    Each route: ``source``, ``target``, ``nodes`` (room, doors..., room) and
    ``text``; ordered by source then target in house order.
    """
    if not is_tree(house):
        return []
    routes = []
    for src in house.rooms:
        parents = _room_parents(house, src.id)
        for dst in house.rooms:
            if dst.id == src.id:
                continue
            rooms, doors = [dst.id], []
            step = parents[dst.id]
            while step is not None:
                prev, door = step
                rooms.append(prev)
                doors.append(door)
                step = parents[prev]
            rooms.reverse()
            doors.reverse()
            routes.append({
                "source": src.id,
                "target": dst.id,
                "nodes": [src.id, *doors, dst.id],
                "text": route_text(house, rooms),
            })
    return routes


# --------------------------------------------------------------------------- scene graphs


def support_relations(house: House) -> list[tuple[str, str, str]]:
    """``(subject, "on", support)`` for every piece that stands on another, in furniture order."""
    return [(f.id, "on", f.on) for f in house.furniture if f.on is not None]


def next_to_relations(house: House, max_gap: float = NEXT_TO_GAP) -> list[tuple[str, str, str]]:
    """``next_to`` both ways between pieces of one room on the same support, footprints <= ``max_gap`` apart."""
    out = []
    for a, b in combinations(house.furniture, 2):
        if a.room == b.room and a.on == b.on and a.footprint.gap(b.footprint) <= max_gap:
            out.append((a.id, "next_to", b.id))
            out.append((b.id, "next_to", a.id))
    return out


def _sigma(f: Furniture) -> tuple[float, float, float]:
    # The standard deviation of a uniform distribution over the box's extent.
    return tuple(round(s / math.sqrt(12), 6) for s in f.size)  # type: ignore[return-value]


def _points(f: Furniture) -> int:
    sx, sy, sz = f.size
    visible = sx * sy + 2 * sz * (sx + sy)  # top and four sides; the bottom is hidden
    return max(50, int(round(POINTS_PER_M2 * visible)))


def scene_graphs(house: House) -> dict[str, SceneGraph]:
    """Ground-truth scene graph per room: one object per piece, ``on`` and ``next_to`` relations.

    Objects: ``position`` = box centre (map frame), ``sigma`` = size / sqrt(12)
    per axis, ``labels`` = ``[(label, 1.0)]``, ``points`` = 2000 per m^2 of
    visible surface (at least 50), a plausible depth-point count.
    """
    relations = support_relations(house) + next_to_relations(house)
    room_of = {f.id: f.room for f in house.furniture}
    graphs = {}
    for room in house.rooms:
        objects = tuple(
            SceneObject(f.id, f.label, f.centre, _sigma(f), ((f.label, 1.0),), _points(f))
            for f in house.furniture_in(room.id)
        )
        rels = tuple(Relation(s, p, o, 1.0) for s, p, o in relations if room_of[s] == room.id)
        graphs[room.id] = SceneGraph(objects, rels)
    return graphs


# --------------------------------------------------------------------------- truth.json


def true_doors(house: House) -> list[DoorRecord]:
    """The house's doors for :func:`~tsm_kg.topology.evaluate_segmentation.evaluate_segmentation`.

    Rooms are given as label ids of :func:`tsm_kg.sim.house.room_labels` (house order, from 1).
    """
    index = {r.id: k for k, r in enumerate(house.rooms, start=1)}
    return [DoorRecord(d.a, d.b, (index[d.rooms[0]], index[d.rooms[1]])) for d in house.doors]


def truth_dict(house: House) -> dict[str, Any]:
    """The ground truth of ``house`` as the JSON-ready dict of ``truth.json`` (docs/sim.md)."""
    return {
        "format": "tsm-kg-sim-truth",
        "version": TRUTH_FORMAT_VERSION,
        "name": house.name,
        "resolution": house.resolution,
        "wall_height": house.wall_height,
        "interior_wall": house.interior_wall,
        "exterior_wall": house.exterior_wall,
        "rooms": {
            r.id: {
                "label": r.label,
                "position": list(r.position),
                "rects": [x.as_list() for x in r.rects],
                "area": round(r.area, 6),
                "doors": [d.id for d in house.doors_of(r.id)],
            }
            for r in house.rooms
        },
        "doors": {
            d.id: {"a": list(d.a), "b": list(d.b), "position": [round(v, 6) for v in d.position], "width": round(d.width, 6), "rooms": list(d.rooms)}
            for d in house.doors
        },
        "edges": expected_edges(house),
        "routes": expected_routes(house),
        "objects": [
            {"id": f.id, "label": f.label, "room": f.room, "center": list(f.centre), "size": list(f.size), "yaw": f.yaw, "on": f.on}
            for f in house.furniture
        ],
        "relations": [{"subject": s, "predicate": p, "object": o} for s, p, o in support_relations(house) + next_to_relations(house)],
    }
