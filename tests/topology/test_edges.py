"""topology/edges: LR, ER and CR edges of a hand-made grid, with exact grid distances and named failures.

The grid (1 m cells, 5 rows x 11 columns, ``#`` wall, ``.`` free)::

    row 0   . . . # . . . # . . .
    row 1   . . . # . . . d2. . .        door_2: the opening at (1, 7)
    row 2   . R1. d1. R2. # . . .        door_1: the opening at (2, 3)
    row 3   . . . # . . . # . R3.
    row 4   . . . # . . . # . . .
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tsm_kg.errors import NoRouteError
from tsm_kg.model import Behavior, Door, Edge, Room
from tsm_kg.model.annotation import Annotation, DoorSpec, RoomSpec
from tsm_kg.model.grid import FREE, OCCUPIED, OccupancyGrid
from tsm_kg.topology.distances import traversable
from tsm_kg.topology.doors import close_doors, infer_rooms, make_door
from tsm_kg.topology.edges import build_edges, room_edges


def _grid() -> OccupancyGrid:
    state = np.full((5, 11), FREE, dtype=np.int8)
    state[:, 3] = OCCUPIED
    state[:, 7] = OCCUPIED
    state[2, 3] = FREE  # door_1's opening
    state[1, 7] = FREE  # door_2's opening
    return OccupancyGrid(state, 1.0)


def _annotation() -> Annotation:
    # cell (r, c) has its centre at x = c + 0.5, y = 5 - r - 0.5
    rooms = (RoomSpec("room_1", "kitchen_1", (1.5, 2.5)), RoomSpec("room_2", "corridor_1", (5.5, 2.5)),
             RoomSpec("room_3", "bedroom_1", (9.5, 1.5)))
    doors = (DoorSpec("door_1", (3.5, 2.0), (3.5, 3.0)), DoorSpec("door_2", (7.5, 3.0), (7.5, 4.0)))
    return Annotation("map.yaml", rooms, doors, 0.4)


def _edges(mask_edit=None) -> tuple[Edge, ...]:
    grid, ann = _grid(), _annotation()
    regions = close_doors(grid, ann)
    joins = infer_rooms(grid, ann, regions)
    rooms = {r.id: Room(r.id, r.label, r.position) for r in ann.rooms}
    doors = {d.id: make_door(d, joins[d.id], ann.door_point_spacing) for d in ann.doors}
    mask = traversable(grid)
    if mask_edit is not None:
        mask_edit(mask)
    return build_edges(grid, regions, rooms, doors, mask)


def test_edges_behaviours_and_exact_distances() -> None:
    got = {(e.behavior.value, e.source, e.target, e.room): e.distance for e in _edges()}
    want = {
        ("LR", "room_1", "door_1", "room_1"): 2.0,
        ("ER", "door_1", "room_1", "room_1"): 2.0,
        ("LR", "room_2", "door_1", "room_2"): 2.0,
        ("ER", "door_1", "room_2", "room_2"): 2.0,
        ("LR", "room_2", "door_2", "room_2"): 1 + math.sqrt(2),  # one diagonal step, one straight
        ("ER", "door_2", "room_2", "room_2"): 1 + math.sqrt(2),
        ("CR", "door_1", "door_2", "room_2"): 3 + math.sqrt(2),
        ("CR", "door_2", "door_1", "room_2"): 3 + math.sqrt(2),
        ("LR", "room_3", "door_2", "room_3"): 2 * math.sqrt(2),
        ("ER", "door_2", "room_3", "room_3"): 2 * math.sqrt(2),
    }
    assert got.keys() == want.keys()
    for key, distance in want.items():
        assert got[key] == pytest.approx(distance, rel=1e-12), key


def test_edges_come_room_by_room_in_map_order() -> None:
    assert [e.room for e in _edges()] == ["room_1"] * 2 + ["room_2"] * 6 + ["room_3"] * 2


def test_a_blocked_door_cell_names_the_door() -> None:
    def block(mask: np.ndarray) -> None:
        mask[2, 3] = False

    with pytest.raises(NoRouteError, match=r"no path from room_1 to door_1 inside room room_1 \(kitchen_1\): "
                                           r"door_1 lies on an obstacle or unknown cell"):
        _edges(block)


def test_room_edges_from_a_table_and_an_infinite_entry() -> None:
    room = Room("room_1", "hall_1", (0.0, 0.0))
    d1 = Door("door_1", (1.0, 0.0), (1.0, -0.5), (1.0, 0.5), ("room_1", "room_2"))
    d2 = Door("door_2", (0.0, 2.0), (-0.5, 2.0), (0.5, 2.0), ("room_1", "room_3"))
    table = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 2.5], [2.0, 2.5, 0.0]])
    assert room_edges(room, [d1, d2], table) == [
        Edge("room_1", "door_1", Behavior.LR, 1.0, "room_1"), Edge("door_1", "room_1", Behavior.ER, 1.0, "room_1"),
        Edge("room_1", "door_2", Behavior.LR, 2.0, "room_1"), Edge("door_2", "room_1", Behavior.ER, 2.0, "room_1"),
        Edge("door_1", "door_2", Behavior.CR, 2.5, "room_1"), Edge("door_2", "door_1", Behavior.CR, 2.5, "room_1"),
    ]
    table[1, 2] = np.inf
    with pytest.raises(NoRouteError, match=r"no path from door_1 to door_2 inside room room_1 \(hall_1\)"):
        room_edges(room, [d1, d2], table)
    assert room_edges(room, [], np.zeros((1, 1))) == []
