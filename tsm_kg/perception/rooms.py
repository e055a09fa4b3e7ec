"""Every object in the room that contains it: the rooms' free-space regions, and objects moved to their room.

A camera in one room sees into the next through an open door, so a room's
recording holds objects of its neighbours. The topology already knows each
room's place on the map: door-to-room inference closes every door segment
and floods the free space from each room position
(:func:`tsm_kg.topology.doors.close_doors`), so each room owns one region
bounded by walls and door segments. :class:`RoomRegions` turns those
regions into a lookup ``(x, y) -> room``:

- a free cell of a room's region belongs to that room, and so does every
  cell enclosed by the region (furniture that a laser mapped as an island);
- an occupied cell or a door-segment cell within ``margin`` metres of a
  room's cells belongs to the nearest room (furniture against a wall, an
  object standing in a doorway);
- unknown cells, cells beyond the margin and points off the map belong to no
  room: an object seen through a window, outside the house.

:func:`assign_objects` then tests each object of each room (its reported
position, in the map frame) and moves it to the room that contains it,
where it joins the node it is the same as by the same gates and same-node
test (eqs. 22-28) or becomes a new node; objects in no room are dropped.
A room that received objects then folds its rival nodes (one place read
under two labels, from two recordings) as a room's own build does.
Each room's scene graph is then composed again. Rooms whose positions are
in their recording's own frame (no ``align.txt``) cannot be tested and are
left as they are.

Examples
--------
>>> from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
>>> state = np.full((5, 10), OCCUPIED, np.int8); state[:, 9] = UNKNOWN   # two rooms, walls, unknown beyond
>>> state[1:4, 1:4] = FREE; state[1:4, 5:8] = FREE; state[2, 2] = OCCUPIED   # a piece of furniture in room_1
>>> labels = np.where(state == FREE, np.where(np.arange(10) < 4, 1, 2), 0)
>>> regions = RoomRegions.from_labels(OccupancyGrid(state, 1.0), labels, {"room_1": 1, "room_2": 2})
>>> [regions.room_at(x, 2.5) for x in (2.5, 6.5, 8.5, 9.5, 20.0)]
['room_1', 'room_2', 'room_2', None, None]
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from tsm_kg.model import CoordinateFrame
from tsm_kg.model.grid import OCCUPIED, UNKNOWN, OccupancyGrid

__all__ = ["RoomRegions", "assign_objects"]


class RoomRegions:
    """Which room holds a map position (see the module notes).

    Build it with :meth:`from_annotation` (a map and its topology
    annotation) or :meth:`from_labels` (a region label image and the
    region of each room).
    """

    def __init__(self, grid: OccupancyGrid, owner: np.ndarray, rooms: tuple[str, ...]) -> None:
        self.grid = grid
        self.owner = owner  # per cell: 1 + index into rooms, 0 for none
        self.rooms = rooms

    @classmethod
    def from_labels(cls, grid: OccupancyGrid, labels: np.ndarray, room_region: Mapping[str, int], *,
                    margin: float = 1.0) -> RoomRegions:  # fmt: skip
        """From a region label per cell and each room's region number."""
        from scipy import ndimage

        rooms = tuple(sorted(room_region))
        owner = np.zeros(labels.shape, np.int32)
        for k, room in enumerate(rooms, start=1):
            owner[ndimage.binary_fill_holes(labels == room_region[room]) & (owner == 0)] = k
        unassigned = owner == 0
        if unassigned.any() and owner.any():
            dist, (rr, cc) = ndimage.distance_transform_edt(unassigned, return_indices=True)
            near = unassigned & (grid.state != UNKNOWN) & (dist * grid.resolution <= margin)
            # a door segment's free cells and occupied cells may go to the nearest room; unknown ones never
            near &= (grid.state == OCCUPIED) | (labels == 0)
            owner[near] = owner[rr[near], cc[near]]
        return cls(grid, owner, rooms)

    @classmethod
    def from_annotation(cls, grid: OccupancyGrid, annotation: Any, source: str = "", *,
                        margin: float = 1.0) -> RoomRegions:  # fmt: skip
        """From a map and its topology annotation, by the regions of door-to-room inference."""
        from tsm_kg.topology.doors import close_doors

        regions = close_doors(grid, annotation, source)
        return cls.from_labels(grid, regions.labels, dict(regions.room_region), margin=margin)

    def room_at(self, x: float, y: float) -> str | None:
        """The room holding map position ``(x, y)``, or None."""
        r, c = (int(v) for v in self.grid.world2cell(x, y))
        if not self.grid.contains(r, c):
            return None
        k = int(self.owner[r, c])
        return self.rooms[k - 1] if k else None


def assign_objects(results: Mapping[str, Any], regions: RoomRegions, *, make_graph: Any = None) -> dict[str, Any]:
    """Move every object to the room that holds it; drop those that no room holds.

    Parameters
    ----------
    results : mapping of room id to RoomResult
        The rooms' :class:`~tsm_kg.perception.pipeline.RoomResult` s.
    regions : RoomRegions
    make_graph : callable, optional
        ``room_id -> RoomResult`` for a room that had no recording of its own
        but holds objects seen from another (default: an empty result with
        the first room's parameters).

    Returns
    -------
    dict of room id to RoomResult
        The rooms again (and any room that received objects), their graphs
        composed anew. Each report gains ``objects_moved_out`` (target room
        -> count), ``objects_moved_in`` and ``objects_outside``; rooms in the
        sequence frame are left out of the test (``regions_tested`` false).
    """
    from tsm_kg.perception.pipeline import RoomGraphBuilder, compose

    out = dict(results)
    moves: list[tuple[str, int, str | None]] = []
    for room_id in sorted(results):
        res = results[room_id]
        if res.report.frame != CoordinateFrame.MAP:
            continue
        for key in sorted(res.nodes.nodes):
            c = res.nodes.nodes[key].centre
            target = regions.room_at(float(c[0]), float(c[1]))
            if target != room_id:
                moves.append((room_id, key, target))
    moved_out: dict[str, Counter] = {r: Counter() for r in out}
    moved_in: Counter = Counter()
    outside: Counter = Counter()
    for source, key, target in moves:
        node = out[source].nodes.nodes[key]
        out[source].nodes.drop(key)
        if target is None:
            outside[source] += 1
            continue
        if target not in out:
            first = next(iter(results.values()))
            out[target] = make_graph(target) if make_graph is not None else \
                RoomGraphBuilder(first.params, room_id=target, seq2out=np.eye(4),
                                 word_similarity=first.nodes.word_similarity).finish()  # fmt: skip
            moved_out.setdefault(target, Counter())
        out[target].nodes.absorb(node)
        moved_out[source][target] += 1
        moved_in[target] += 1
    for room_id, res in out.items():
        folded = 0
        if moved_in[room_id]:
            # what two recordings read of one place under two labels (a plant here, a vase through the door)
            # are rivals as within one recording; each passed the support test in its own room
            folded = res.nodes.resolve_overlaps(res.params.rival_overlap, res.params.rival_area_ratio)
        graph, ids = compose(res.nodes, res.learned, res.params, room_id,
                             floor=0.0 if res.report.frame == CoordinateFrame.MAP else None)
        res.graph, res.ids = graph, ids
        res.report = replace(res.report, objects=len(graph.objects), relations=len(graph.relations),
                             rivals_folded=res.report.rivals_folded + folded)
        res.regions = {
            "regions_tested": res.report.frame == CoordinateFrame.MAP,
            "objects_moved_out": dict(sorted(moved_out.get(room_id, Counter()).items())),
            "objects_moved_in": int(moved_in[room_id]),
            "objects_outside": int(outside[room_id]),
        }
    return out
