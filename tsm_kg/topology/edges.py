"""Navigation edges and their behaviours (paper III-A-1): LR, ER and CR with grid distances.

For each room ``R`` and each door ``d`` of ``R`` (a door counts for both of
its rooms):

* ``LR``: ``R -> d``, leave ``R`` (``room = R``);
* ``ER``: ``d -> R``, enter ``R`` (``room = R``);
* ``CR``: ``d -> e`` for every ordered pair of distinct doors ``d, e`` of
  ``R``, cross ``R`` (``room = R``). Two doors that join the same two rooms
  get a CR pair through each room: parallel edges that differ in ``room``.

Each edge's ``distance`` is the shortest 8-connected grid path
(:mod:`tsm_kg.topology.distances`) between the cells of its two node
positions, *inside the room the edge leaves, enters or crosses*: over the
room's region (its free space once every door segment is closed, see
:mod:`tsm_kg.topology.doors`) plus the cells of the room's own door
segments. That is the path definition, not an approximation: an edge is a
behaviour in one room, so its path may not detour through another room
(a route through another room is a sequence of edges, and the route search
finds it). Searching the room's bounding box with everything outside the
room blocked is therefore exact for this definition. Within a room whose
region touches its doors, this is also the unrestricted grid distance
whenever the unrestricted shortest path stays in the room.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from tsm_kg.errors import NoRouteError
from tsm_kg.model import Behavior, Door, Edge, Room
from tsm_kg.topology.distances import path_lengths
from tsm_kg.topology.doors import Regions
from tsm_kg.model.grid import OccupancyGrid


def room_edges(room: Room, doors: Sequence[Door], table: np.ndarray) -> list[Edge]:
    """The LR, ER and CR edges of one room from its distance table.

    Parameters
    ----------
    room : Room
    doors : sequence of Door
        The room's doors, in map order.
    table : ndarray, shape (1 + len(doors), 1 + len(doors))
        Path lengths in metres; index 0 is the room node, index i + 1 is
        ``doors[i]``.

    Raises
    ------
    NoRouteError
        A pair's length is infinite; the message names both nodes.

    Examples
    --------
    >>> room = Room("room_1", "hall_1", (0.0, 0.0))
    >>> d1 = Door("door_1", (1.0, 0.0), (1.0, -0.5), (1.0, 0.5), ("room_1", "room_2"))
    >>> d2 = Door("door_2", (0.0, 2.0), (-0.5, 2.0), (0.5, 2.0), ("room_1", "room_3"))
    >>> table = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 2.5], [2.0, 2.5, 0.0]])
    >>> for e in room_edges(room, [d1, d2], table):
    ...     print(e.behavior.value, e.source, e.target, e.distance, e.room)
    LR room_1 door_1 1.0 room_1
    ER door_1 room_1 1.0 room_1
    LR room_1 door_2 2.0 room_1
    ER door_2 room_1 2.0 room_1
    CR door_1 door_2 2.5 room_1
    CR door_2 door_1 2.5 room_1
    """
    ids = [room.id] + [d.id for d in doors]

    def dist(i: int, j: int) -> float:
        value = float(table[i, j])
        if not np.isfinite(value):
            raise NoRouteError(f"no path from {ids[i]} to {ids[j]} inside room {room.id} ({room.label})")
        return value

    edges: list[Edge] = []
    for i, door in enumerate(doors, start=1):
        d = dist(0, i)
        edges.append(Edge(room.id, door.id, Behavior.LR, d, room.id))
        edges.append(Edge(door.id, room.id, Behavior.ER, d, room.id))
    for i, a in enumerate(doors, start=1):
        for j, b in enumerate(doors, start=1):
            if i != j:
                edges.append(Edge(a.id, b.id, Behavior.CR, dist(i, j), room.id))
    return edges


def build_edges(
    grid: OccupancyGrid,
    regions: Regions,
    rooms: Mapping[str, Room],
    doors: Mapping[str, Door],
    mask: np.ndarray,
    *,
    robot_radius: float = 0.0,
    progress: bool = False,
) -> tuple[Edge, ...]:
    """All edges of the map, room by room in ``rooms`` order.

    Parameters
    ----------
    grid : OccupancyGrid
    regions : Regions
        From :func:`tsm_kg.topology.doors.close_doors`.
    rooms, doors : mapping of id to Room / Door
        The nodes; ``Door.rooms`` says which rooms each door joins.
    mask : ndarray of bool, shape (H, W)
        Traversable cells (see :func:`tsm_kg.topology.distances.traversable`).
    robot_radius : float
        Only for messages.
    progress : bool
        Show a progress bar (tqdm) over rooms.

    Raises
    ------
    NoRouteError
        Two nodes of a room are not connected inside it; the message names
        both, and says when a node's own cell is blocked.
    """
    from scipy import ndimage

    boxes = ndimage.find_objects(regions.labels)
    items = list(rooms.values())
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc="edge distances", unit="room")
    edges: list[Edge] = []
    for room in items:
        room_doors = [d for d in doors.values() if room.id in d.rooms]
        if not room_doors:
            continue
        region = regions.room_region[room.id]
        box = boxes[region - 1]
        r0, r1, c0, c1 = box[0].start, box[0].stop, box[1].start, box[1].stop
        for d in room_doors:
            rr, cc = regions.door_cells[d.id]
            if rr.size:
                r0, r1 = min(r0, int(rr.min())), max(r1, int(rr.max()) + 1)
                c0, c1 = min(c0, int(cc.min())), max(c1, int(cc.max()) + 1)
        domain = regions.labels[r0:r1, c0:c1] == region
        for d in room_doors:
            rr, cc = regions.door_cells[d.id]
            domain[rr - r0, cc - c0] = True
        domain &= mask[r0:r1, c0:c1]
        cells = [regions.room_cell[room.id]]
        cells += [tuple(int(v) for v in grid.world2cell(*d.position)) for d in room_doors]
        local = [(r - r0, c - c0) for r, c in cells]
        table = path_lengths(domain, grid.resolution, local)
        try:
            edges.extend(room_edges(room, room_doors, table))
        except NoRouteError as exc:
            blocked = [
                node_id
                for node_id, (r, c) in zip([room.id] + [d.id for d in room_doors], cells)
                if not (grid.contains(r, c) and mask[r, c])
            ]
            why = ""
            if blocked:
                what = f"within the robot radius ({robot_radius:g} m) of" if robot_radius > 0 else "on"
                why = f": {', '.join(blocked)} lies {what} an obstacle or unknown cell"
            elif robot_radius > 0:
                why = f": the robot radius ({robot_radius:g} m) closes the way"
            raise NoRouteError(f"{exc}{why}") from None
    return tuple(edges)
