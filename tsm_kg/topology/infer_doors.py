"""A TSM from a Spark-DSG scene graph: Hydra's rooms, objects and places, and the doors Hydra does not have.

:func:`tsm_from_dsg` turns the records of :func:`tsm_kg.io.dsg.read_dsg`
into a :class:`~tsm_kg.model.TSM`. Rooms and objects come from their
layers; the doors and the navigation edges come from one of three sources,
in this order:

1. **the graph's own tsm metadata** (a file :func:`tsm_kg.io.dsg.write_dsg`
   wrote): doors, edges, ids and labels are restored exactly;
2. **a map** (``grid``): the free space is segmented into regions
   (:func:`tsm_kg.topology.segment.segment`), each region is given to the
   DSG room that has the most of its room node and places in it, and every
   opening between regions of two different rooms is a door; the doors then
   go through the ordinary build (doors closed in the grid, their rooms
   checked, point groups, LR/ER/CR edges with grid distances), exactly as an
   annotated topology does;
3. **adjacency through places** (no map): where a place of one room is
   joined to a place of another, or a place that belongs to no room joins
   places of two rooms, the rooms meet; meeting points of the same two rooms
   closer than ``merge_distance`` are one door, at their mean. Its jambs lie
   across the line from one room's side to the other's, half the door's
   clearance each way (the smaller ``distance`` of the places involved,
   which is Hydra's free radius; ``default_half_width`` where that is 0,
   always between ``min_half_width`` and ``max_half_width``). Edge distances
   run through the places graph: room node to its nearest place, along the
   room's places (and the door's places) by straight place-to-place steps,
   to the door; where the places do not connect, the straight line.

Objects belong to the room they hang under (directly, or through a place);
one that hangs under no room goes to the room whose region (with a map) or
nearest place holds its position. Unnamed rooms are labelled ``room_<k>``;
rooms Hydra labelled get ``<category>_<n>``, numbered per category.

Examples
--------
Two rooms whose places touch across x = 2:

>>> from tsm_kg.io.dsg import DsgGraph, DsgPlace, DsgRoom
>>> rooms = (DsgRoom("R(0)", "", "kitchen", (1.0, 1.0, 0.0)), DsgRoom("R(1)", "", None, (3.0, 1.0, 0.0)))
>>> places = (DsgPlace("p(0)", "", (1.0, 1.0, 0.0), 1.0, "R(0)"), DsgPlace("p(1)", "", (1.6, 1.0, 0.0), 0.4, "R(0)"),
...           DsgPlace("p(2)", "", (2.4, 1.0, 0.0), 0.5, "R(1)"), DsgPlace("p(3)", "", (3.0, 1.0, 0.0), 1.0, "R(1)"))
>>> edges = tuple((a, b, 0.0, {}) for a, b in (("p(0)", "p(1)"), ("p(1)", "p(2)"), ("p(2)", "p(3)")))
>>> tsm, report = tsm_from_dsg(DsgGraph("g.json", rooms, places, (), edges, (), "flat"))
>>> [(r.id, r.label) for r in tsm.rooms.values()], report["doors_from"]
([('room_0', 'kitchen_1'), ('room_1', 'room_1')], 'places')
>>> d = tsm.doors["door_1"]
>>> d.position, d.a, d.b, d.rooms
((2.0, 1.0), (2.0, 0.6), (2.0, 1.4), ('room_0', 'room_1'))
>>> [(e.source, e.target, e.behavior.value, round(e.distance, 3)) for e in tsm.edges][:2]
[('room_0', 'door_1', 'LR', 1.0), ('door_1', 'room_0', 'ER', 1.0)]
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import DsgError, FormatError
from tsm_kg.io.dsg import BOX_PER_SIGMA, DsgGraph, DsgObject
from tsm_kg.model import (
    TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, TopoMap, check_id,
)  # fmt: skip
from tsm_kg.model.annotation import Annotation, DoorSpec, RoomSpec
from tsm_kg.model.grid import FREE, OccupancyGrid

__all__ = ["InferParams", "tsm_from_dsg", "import_dsg", "doors_from_places", "doors_from_map"]

_SYMBOL = re.compile(r"[A-Za-z]+\((\d+)\)\Z")


@dataclass(frozen=True)
class InferParams:
    """Settings of the door inference (metres)."""

    merge_distance: float = 1.0  #: meeting points of two rooms closer than this are one door
    default_half_width: float = 0.45  #: half a door where the places give no clearance
    min_half_width: float = 0.3
    max_half_width: float = 1.0
    door_point_spacing: float = 0.4  #: b of paper III-A-1 step 4, for the doors' point groups


# --------------------------------------------------------------------------- rooms and objects


def _index(symbol: str, fallback: int) -> int:
    m = _SYMBOL.match(symbol)
    return int(m.group(1)) if m else fallback


def _valid(name: Any) -> bool:
    try:
        check_id(name)
    except FormatError:
        return False
    return True


def _room_table(g: DsgGraph, use_metadata: bool) -> dict[str, tuple[str, str, tuple[float, float], dict]]:
    """Room symbol -> (id, label, position, metadata)."""
    out: dict[str, tuple[str, str, tuple[float, float], dict]] = {}
    taken: set[str] = set()
    per_category: dict[str, int] = {}
    for k, r in enumerate(g.rooms):
        meta = dict(r.meta) if use_metadata else {}
        rid = meta.get("id") if _valid(meta.get("id")) else None
        if rid is None and _valid(r.name) and r.name not in taken:
            rid = r.name
        if rid is None or rid in taken:
            n = _index(r.symbol, k)
            rid = f"room_{n}"
            while rid in taken:
                n += 1
                rid = f"room_{n}"
        taken.add(rid)
        if isinstance(meta.get("label"), str):
            label = meta["label"]
        elif r.category:
            cat = re.sub(r"[^a-z0-9]+", "_", r.category.lower()).strip("_") or "room"
            per_category[cat] = per_category.get(cat, 0) + 1
            label = f"{cat}_{per_category[cat]}"
        else:
            label = f"room_{_index(r.symbol, k)}"
        out[r.symbol] = (rid, label, (float(r.position[0]), float(r.position[1])), meta)
    return out


def _object(o: DsgObject, oid: str, use_metadata: bool) -> SceneObject:
    meta = dict(o.meta) if use_metadata else {}
    label = meta.get("label") if isinstance(meta.get("label"), str) and meta.get("label") else o.label
    if "sigma" in meta:
        sigma = tuple(float(v) for v in meta["sigma"])
    elif o.box is not None:
        sigma = tuple(max(0.0, float(v)) / BOX_PER_SIGMA for v in o.box)
    else:
        sigma = (0.0, 0.0, 0.0)
    labels = tuple((str(a), float(b)) for a, b in meta["labels"]) if "labels" in meta else ((label, 1.0),)
    points = int(meta["points"]) if isinstance(meta.get("points"), int) else 0
    try:
        return SceneObject(oid, label, o.position, sigma, labels, points)
    except FormatError as exc:
        raise DsgError(f"object {o.symbol}: {exc}") from None


# --------------------------------------------------------------------------- doors from places


@dataclass
class _Meeting:
    """Where two rooms meet: a position, the crossing direction (first room to second), anchors, clearance."""

    position: np.ndarray
    direction: np.ndarray
    anchors: dict[str, set[str]]  # room symbol -> its places on the door
    clearance: float


def _place_graph(g: DsgGraph):
    import networkx as nx

    G = nx.Graph()
    xy = {p.symbol: np.asarray(p.position[:2], dtype=np.float64) for p in g.places}
    for s in xy:
        G.add_node(s)
    for a, b, *_ in g.place_edges:
        if a in xy and b in xy and a != b:
            G.add_edge(a, b, weight=float(np.linalg.norm(xy[a] - xy[b])))
    return G, xy


def doors_from_places(g: DsgGraph, params: InferParams | None = None) -> list[tuple[str, str, _Meeting]]:
    """Doors where the rooms' places meet: ``(room symbol, room symbol, meeting)``, one per door.

    See the module docstring (source 3).
    """
    p = params or InferParams()
    G, xy = _place_graph(g)
    room_of = {pl.symbol: pl.room for pl in g.places}
    clearance = {pl.symbol: pl.distance for pl in g.places}
    found: list[tuple[str, str, _Meeting]] = []

    def add(ra: str, rb: str, where: np.ndarray, direction: np.ndarray, anchors: dict[str, set[str]], c: float):
        if (ra, rb) > (rb, ra):
            ra, rb, direction = rb, ra, -direction
        for a, b, m in found:
            if (a, b) == (ra, rb) and np.linalg.norm(m.position - where) < p.merge_distance:
                n = sum(len(v) for v in m.anchors.values())
                m.position = (m.position * n + where) / (n + 1)
                m.direction = m.direction + direction
                for room, places in anchors.items():
                    m.anchors.setdefault(room, set()).update(places)
                m.clearance = min(m.clearance, c)
                return
        found.append((ra, rb, _Meeting(where, direction, anchors, c)))

    for a, b in sorted(G.edges()):
        ra, rb = room_of.get(a), room_of.get(b)
        if ra is None or rb is None or ra == rb:
            continue
        d = xy[b] - xy[a]
        norm = float(np.linalg.norm(d))
        if norm == 0:
            continue
        add(ra, rb, (xy[a] + xy[b]) / 2, d / norm, {ra: {a}, rb: {b}}, min(clearance[a], clearance[b]))
    for s in sorted(G.nodes()):
        if room_of.get(s) is not None:
            continue
        sides: dict[str, list[str]] = {}
        for t in G.neighbors(s):
            if room_of.get(t) is not None:
                sides.setdefault(room_of[t], []).append(t)
        rooms = sorted(sides)
        for i, ra in enumerate(rooms):
            for rb in rooms[i + 1:]:
                d = np.mean([xy[t] for t in sides[rb]], axis=0) - np.mean([xy[t] for t in sides[ra]], axis=0)
                norm = float(np.linalg.norm(d))
                d = d / norm if norm > 0 else np.array([1.0, 0.0])
                add(ra, rb, xy[s].copy(), d, {ra: {s}, rb: {s}}, clearance[s])
    return found


def _jambs(m: _Meeting, p: InferParams) -> tuple[tuple[float, float], tuple[float, float]]:
    d = m.direction / (np.linalg.norm(m.direction) or 1.0)
    half = m.clearance if m.clearance > 0 else p.default_half_width
    half = min(max(half, p.min_half_width), p.max_half_width)
    normal = np.array([-d[1], d[0]])
    a, b = m.position - half * normal, m.position + half * normal
    return (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))


def _places_edges(g: DsgGraph, rooms: Mapping[str, Room], room_symbol: Mapping[str, str], doors: Mapping[str, Door],
                  anchors: Mapping[str, Mapping[str, set[str]]]) -> list[Edge]:  # fmt: skip
    """LR/ER/CR edges with distances through each room's places (the straight line where they do not connect)."""
    import networkx as nx

    G, xy = _place_graph(g)
    room_of = {pl.symbol: pl.room for pl in g.places}
    edges: list[Edge] = []
    for rid, room in rooms.items():
        sym = room_symbol[rid]
        own = {s for s, r in room_of.items() if r == sym}
        room_doors = [d for d in doors.values() if rid in d.rooms]
        keep = set(own)
        for d in room_doors:
            keep |= anchors[d.id].get(sym, set())
        H = nx.Graph(G.subgraph(keep))
        pos = np.asarray(room.position)
        if own:
            nearest = min(sorted(own), key=lambda s: float(np.linalg.norm(xy[s] - pos)))
            H.add_edge(("node", rid), nearest, weight=float(np.linalg.norm(xy[nearest] - pos)))
        for d in room_doors:
            for s in anchors[d.id].get(sym, set()):
                H.add_edge(("node", d.id), s, weight=float(np.linalg.norm(xy[s] - np.asarray(d.position))))
        ids = [rid] + [d.id for d in room_doors]
        where = {rid: pos, **{d.id: np.asarray(d.position) for d in room_doors}}

        def length(a: str, b: str) -> float:
            try:
                return float(nx.dijkstra_path_length(H, ("node", a), ("node", b)))
            except (nx.NetworkXNoPath, nx.NodeNotFound):
                return float(np.linalg.norm(where[a] - where[b]))

        for d in room_doors:
            dist = length(rid, d.id)
            edges.append(Edge(rid, d.id, Behavior.LR, dist, rid))
            edges.append(Edge(d.id, rid, Behavior.ER, dist, rid))
        for a in ids[1:]:
            for b in ids[1:]:
                if a != b:
                    edges.append(Edge(a, b, Behavior.CR, length(a, b), rid))
    return edges


# --------------------------------------------------------------------------- doors from a map


def doors_from_map(
    grid: OccupancyGrid,
    rooms: Sequence[tuple[str, tuple[float, float], Sequence[tuple[float, float]]]],
) -> tuple[list[RoomSpec], list[DoorSpec]]:
    """Rooms placed on the map and the doors between them, from the segmentation of ``grid``.

    Parameters
    ----------
    grid : OccupancyGrid
    rooms : sequence of (room id, position, points)
        Each room's node position and its places' positions (x, y), which vote
        for the segmentation region they lie in.

    Returns
    -------
    rooms : list of RoomSpec
        Each room at its own position where that is a free cell of a region
        it owns, else at the deepest cell of its largest region.
    doors : list of DoorSpec
        One per opening between regions of two different rooms, ``rooms`` set.

    Raises
    ------
    DsgError
        A room owns no region of the map (none of its points lies in free space).
    """
    from tsm_kg.topology.segment import segment

    seg = segment(grid)
    labels = seg.labels
    votes: dict[int, dict[int, int]] = {}
    for k, (_, pos, points) in enumerate(rooms):
        for x, y in [pos, *points]:
            r, c = grid.world2cell(x, y)
            if grid.contains(int(r), int(c)) and labels[r, c] > 0:
                votes.setdefault(int(labels[r, c]), {}).setdefault(k, 0)
                votes[int(labels[r, c])][k] += 1
    owner = {region: max(sorted(v), key=lambda k: v[k]) for region, v in votes.items()}
    specs: list[RoomSpec] = []
    for k, (rid, pos, _) in enumerate(rooms):
        owned = [region for region, who in owner.items() if who == k]
        if not owned:
            raise DsgError(f"room {rid} lies in no free region of the map {grid.source or ''}: neither its position "
                           f"{pos} nor its places fall in the segmented free space")  # fmt: skip
        r, c = grid.world2cell(*pos)
        inside = grid.contains(int(r), int(c)) and grid.state[r, c] == FREE and int(labels[r, c]) in owned
        if not inside:
            largest = max(owned, key=lambda region: int((labels == region).sum()))
            pos = seg.positions[largest - 1]
        specs.append(RoomSpec(rid, "", (float(pos[0]), float(pos[1]))))
    doors: list[DoorSpec] = []
    for o in seg.openings:
        a, b = owner.get(o.regions[0]), owner.get(o.regions[1])
        if a is None or b is None or a == b:
            continue
        doors.append(DoorSpec(f"door_{len(doors) + 1}", o.a, o.b, (rooms[a][0], rooms[b][0])))
    return specs, doors


def _map_topology(grid: OccupancyGrid, rooms: dict[str, Room], specs: list[RoomSpec], doors: list[DoorSpec],
                  map_ref: str, spacing: float) -> TopoMap:  # fmt: skip
    from tsm_kg.topology.distances import traversable
    from tsm_kg.topology.doors import close_doors, infer_rooms, make_door
    from tsm_kg.topology.edges import build_edges

    ann = Annotation(map=map_ref, rooms=tuple(specs), doors=tuple(doors), door_point_spacing=spacing)
    regions = close_doors(grid, ann, grid.source)
    door_rooms = infer_rooms(grid, ann, regions, grid.source)
    placed = {s.id: Room(s.id, rooms[s.id].label, s.position, rooms[s.id].scene_graph, rooms[s.id].frame,
                         rooms[s.id].label_confidence) for s in specs}  # fmt: skip
    built = {d.id: make_door(d, door_rooms[d.id], spacing) for d in doors}
    edges = build_edges(grid, regions, placed, built, traversable(grid, 0.0))
    return TopoMap(placed, built, edges)


# --------------------------------------------------------------------------- the whole graph


def tsm_from_dsg(
    g: DsgGraph,
    grid: OccupancyGrid | None = None,
    *,
    map_ref: str | None = None,
    use_metadata: bool = True,
    params: InferParams | None = None,
) -> tuple[TSM, dict[str, Any]]:
    """A TSM from a scene graph's records, and a report of how its doors were found.

    Parameters
    ----------
    g : DsgGraph
        From :func:`tsm_kg.io.dsg.read_dsg`.
    grid : OccupancyGrid, optional
        The map the graph was built in (its frame is the graph's world frame).
    map_ref : str, optional
        The TSM's ``map`` entry (the map YAML relative to where ``tsm.json`` goes).
    use_metadata : bool
        Restore what tsm metadata the graph carries (False: infer everything,
        as for a graph Hydra wrote).
    params : InferParams, optional

    Returns
    -------
    tsm : TSM
    report : dict
        ``doors_from`` (``metadata``, ``map`` or ``places``), counts of rooms,
        doors, objects and relations, ``objects_placed_by_position`` and
        ``relations_dropped`` (relations between objects of two rooms).

    Raises
    ------
    DsgError
        The graph has no rooms, or its rooms cannot be placed on the map.
    AnnotationError
        With a map: the inferred doors do not separate the rooms (two rooms
        in one region once the doors are closed).
    """
    p = params or InferParams()
    if not g.rooms:
        raise DsgError(f"{g.source}: the scene graph has no rooms (layer 4): nothing to build a TSM from")
    table = _room_table(g, use_metadata)
    room_id = {sym: v[0] for sym, v in table.items()}
    symbol_of_room = {v[0]: sym for sym, v in table.items()}
    place_room = {pl.symbol: pl.room for pl in g.places}
    place_xy = {pl.symbol: pl.position[:2] for pl in g.places}

    # objects, by the room they hang under
    node_ids = set(room_id.values())
    taken: set[str] = set()
    by_room: dict[str, list[SceneObject]] = {rid: [] for rid in room_id.values()}
    object_id: dict[str, str] = {}
    unplaced: list[DsgObject] = []
    for k, o in enumerate(g.objects):
        meta = o.meta if use_metadata else {}
        oid = meta.get("id") if _valid(meta.get("id")) else (o.name if _valid(o.name) else None)
        if oid is None or oid in taken or oid in node_ids:
            n = _index(o.symbol, k)
            oid = f"obj_{n}"
            while oid in taken or oid in node_ids:
                n += 1
                oid = f"obj_{n}"
        taken.add(oid)
        object_id[o.symbol] = oid
        up = o.parent
        room_sym = up if up in room_id else place_room.get(up) if up is not None else None
        if room_sym is None:
            unplaced.append(o)
        else:
            by_room[room_id[room_sym]].append(_object(o, oid, use_metadata))

    def nearest_room(x: float, y: float) -> str:
        owned = [(s, r) for s, r in place_room.items() if r is not None]
        if owned:
            s, r = min(owned, key=lambda sr: math.dist(place_xy[sr[0]], (x, y)))
            return room_id[r]
        return min(table.values(), key=lambda v: math.dist(v[2], (x, y)))[0]

    # doors and edges
    rooms_plain = {v[0]: Room(v[0], v[1], v[2], frame=v[3].get("frame", "map"),
                              label_confidence=v[3].get("label_confidence")) for v in table.values()}  # fmt: skip
    door_places = [pl for pl in g.places if use_metadata and pl.meta.get("kind") == "door"]
    report: dict[str, Any] = {}
    if door_places and all(v[3] for v in table.values()):
        report["doors_from"] = "metadata"
        doors = {}
        for pl in door_places:
            m = pl.meta
            try:
                doors[m["id"]] = Door(m["id"], pl.position[:2], tuple(m["a"]), tuple(m["b"]), tuple(m["rooms"]),
                                      {str(q[0]): (float(q[1]), float(q[2])) for q in m.get("points", [])})  # fmt: skip
            except (KeyError, TypeError, ValueError, FormatError) as exc:
                raise DsgError(f"{g.source}: door place {pl.symbol} has broken tsm metadata ({exc})") from None
        stored = sorted((e for *_, meta in g.place_edges for e in meta.get("edges", [])),
                        key=lambda e: e.get("order", 0))  # fmt: skip
        try:
            edges = [Edge(e["source"], e["target"], e["behavior"], float(e["distance"]), e["room"]) for e in stored]
        except (KeyError, TypeError, ValueError, FormatError) as exc:
            raise DsgError(f"{g.source}: a place edge has broken tsm metadata ({exc})") from None
        rooms = rooms_plain
        topo_rooms, topo_doors, topo_edges = rooms, doors, edges
    elif grid is not None:
        report["doors_from"] = "map"
        points = {sym: [tuple(place_xy[s]) for s, r in place_room.items() if r == sym] for sym in table}
        specs, door_specs = doors_from_map(grid, [(v[0], v[2], points[sym]) for sym, v in table.items()])
        topo = _map_topology(grid, rooms_plain, specs, door_specs, map_ref or "", p.door_point_spacing)
        topo_rooms, topo_doors, topo_edges = dict(topo.rooms), dict(topo.doors), list(topo.edges)
    else:
        report["doors_from"] = "places"
        meetings = doors_from_places(g, p)
        doors = {}
        anchors: dict[str, dict[str, set[str]]] = {}
        from tsm_kg.topology.doors import make_door

        for k, (ra, rb, m) in enumerate(meetings, start=1):
            a, b = _jambs(m, p)
            did = f"door_{k}"
            while did in node_ids or did in taken:
                did = f"door_{k}_{len(doors)}"
            doors[did] = make_door(DoorSpec(did, a, b), (room_id[ra], room_id[rb]), p.door_point_spacing)
            anchors[did] = m.anchors
        topo_rooms, topo_doors = rooms_plain, doors
        topo_edges = _places_edges(g, rooms_plain, symbol_of_room, doors, anchors)

    placed_by_position = len(unplaced)
    locate = _region_locator(grid, topo_rooms, topo_doors) if grid is not None and unplaced else None
    for o in unplaced:
        x, y = o.position[0], o.position[1]
        rid = locate(x, y) if locate is not None else None
        by_room[rid or nearest_room(x, y)].append(_object(o, object_id[o.symbol], use_metadata))

    # relations, within one room
    dropped = 0
    relations: dict[str, list[Relation]] = {rid: [] for rid in by_room}
    where = {obj.id: rid for rid, objs in by_room.items() for obj in objs}
    stored = [rel for *_, meta in g.object_edges for rel in meta.get("relations", [])] if use_metadata else []
    for rel in sorted(stored, key=lambda r: r.get("order", 0)):
        subj, obj = rel.get("subject"), rel.get("object")
        if subj not in where or where.get(subj) != where.get(obj):
            dropped += 1
            continue
        try:
            relations[where[subj]].append(Relation(subj, rel["predicate"], obj, float(rel.get("score", 1.0))))
        except (KeyError, TypeError, ValueError, FormatError) as exc:
            raise DsgError(f"{g.source}: relation {subj} - {obj} has broken tsm metadata ({exc})") from None
    final_rooms = {}
    for rid, room in topo_rooms.items():
        graph = SceneGraph(tuple(by_room[rid]), tuple(relations[rid]))
        final_rooms[rid] = Room(rid, room.label, room.position, graph, room.frame, room.label_confidence)
    name = g.meta.get("name") if use_metadata and _valid(g.meta.get("name")) else (g.name if _valid(g.name) else "dsg")
    try:
        tsm = TSM(TopoMap(final_rooms, topo_doors, tuple(topo_edges)), name=name, map=map_ref)
    except FormatError as exc:
        raise DsgError(f"{g.source}: {exc}") from None
    report.update(rooms=len(final_rooms), doors=len(topo_doors), objects=sum(len(v) for v in by_room.values()),
                  relations=sum(len(v) for v in relations.values()), objects_placed_by_position=placed_by_position,
                  relations_dropped=dropped)  # fmt: skip
    return tsm, report


def _region_locator(grid: OccupancyGrid, rooms: Mapping[str, Room], doors: Mapping[str, Door]):
    """A function ``(x, y) -> room id or None``: the room whose region (doors closed) is nearest the point.

    Objects stand on furniture, which a laser map shows as obstacle: a point
    off the free space takes the region of the nearest free cell.
    """
    from scipy import ndimage

    from tsm_kg.topology.doors import close_doors

    ann = Annotation(map="", rooms=tuple(RoomSpec(r.id, r.label, r.position) for r in rooms.values()),
                     doors=tuple(DoorSpec(d.id, d.a, d.b, d.rooms) for d in doors.values()))  # fmt: skip
    regions = close_doors(grid, ann, grid.source)
    owner = {region: rid for rid, region in regions.room_region.items()}
    _, (near_r, near_c) = ndimage.distance_transform_edt(regions.labels == 0, return_indices=True)

    def locate(x: float, y: float) -> str | None:
        r, c = (int(v) for v in grid.world2cell(x, y))
        if not grid.contains(r, c):
            return None
        return owner.get(int(regions.labels[near_r[r, c], near_c[r, c]]))

    return locate


def import_dsg(
    graph: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    map_yaml: str | os.PathLike[str] | None = None,
    use_metadata: bool = True,
    params: InferParams | None = None,
) -> tuple[TSM, dict[str, Any]]:
    """Read a Spark-DSG file into a TSM and write ``out_dir`` as a build folder would hold it.

    ``out_dir`` receives ``tsm.json``, ``tsm.ttl`` and ``import.json`` (the
    report of :func:`tsm_from_dsg` and the source files), replaced as a whole
    and only on success. The TSM's ``map`` is ``map_yaml`` relative to
    ``out_dir``. Raises as :func:`~tsm_kg.io.dsg.read_dsg`, :func:`tsm_from_dsg`
    and :func:`~tsm_kg.io.rosmap.load_map`.
    """
    import json

    from tsm_kg.io import tsmjson
    from tsm_kg.io.atomic import atomic_dir
    from tsm_kg.io.dsg import read_dsg
    from tsm_kg.io.rdf.emit import serialize
    from tsm_kg.io.rosmap import load_map

    out = Path(out_dir)
    grid = load_map(map_yaml) if map_yaml is not None else None
    map_ref = None
    if map_yaml is not None:
        map_ref = Path(os.path.relpath(Path(map_yaml).absolute(), out.absolute())).as_posix()
    tsm, report = tsm_from_dsg(read_dsg(graph), grid, map_ref=map_ref, use_metadata=use_metadata, params=params)
    report = {"graph": str(graph), "map": None if map_yaml is None else str(map_yaml), **report}
    with atomic_dir(out) as tmp:
        (tmp / "tsm.json").write_text(tsmjson.dumps(tsm), encoding="utf-8")
        (tmp / "tsm.ttl").write_bytes(serialize(tsm, "ttl"))
        (tmp / "import.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    return tsm, report
