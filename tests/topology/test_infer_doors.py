"""tsm_kg.topology.infer_doors: Hydra-style scene graphs built with spark_dsg here, doors found by hand-checked rules.

The graph is the small house of the shared fixtures (three 3 x 3 m rooms in a row, doors at x = 3 and
x = 6) as Hydra would give it: rooms (one unlabelled), a lattice of places per room with their clearances,
places joined across the first door directly and across the second through a place that belongs to no
room, and objects hung under a place, under a room, and under nothing. No tsm metadata anywhere.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import spark_dsg as dsg  # the dsg extra (make install)

from tsm_kg.io.dsg import read_dsg
from tsm_kg.topology.infer_doors import tsm_from_dsg



def hydra_graph(path) -> str:
    g = dsg.DynamicSceneGraph()
    S = dsg.NodeSymbol
    for k, (x, label) in enumerate(((1.5, 0), (4.5, None), (7.5, 1))):
        r = dsg.RoomNodeAttributes()
        r.position = np.array([x, 1.5, 1.2])
        if label is not None:
            r.semantic_label = label
        assert g.add_node(4, S("R", k), r)
    g.set_labelspace(dsg.Labelspace({0: "kitchen", 1: "bedroom"}), 4, 0)
    n = 0
    lattice = {}
    for k, x0 in enumerate((0.0, 3.0, 6.0)):
        for i in range(3):
            for j in range(3):
                p = dsg.PlaceNodeAttributes()
                x, y = x0 + 0.75 * (i + 1), 0.75 * (j + 1)
                p.position = np.array([x, y, 0.5])
                near_door = (i == 2 and k < 2) or (i == 0 and k > 0)
                p.distance = 0.45 if near_door and j == 1 else 0.7
                lattice[(k, i, j)] = S("p", n)
                assert g.add_node(3, S("p", n), p)
                assert g.insert_edge(S("R", k), S("p", n))
                n += 1
    for (k, i, j), s in lattice.items():
        for di, dj in ((1, 0), (0, 1)):
            t = lattice.get((k, i + di, j + dj))
            if t is not None:
                assert g.insert_edge(s, t)
    assert g.insert_edge(lattice[(0, 2, 1)], lattice[(1, 0, 1)])  # across the first door
    door = dsg.PlaceNodeAttributes()
    door.position = np.array([6.0, 1.55, 0.5])
    door.distance = 0.45
    assert g.add_node(3, S("p", 99), door)  # a place in the second doorway, in no room
    assert g.insert_edge(S("p", 99), lattice[(1, 2, 1)]) and g.insert_edge(S("p", 99), lattice[(2, 0, 1)])
    for k, (label, pos, dims, parent) in enumerate((
        (0, (1.0, 2.4, 0.375), (1.0, 0.6, 0.75), lattice[(0, 0, 2)]),
        (1, (4.5, 0.5, 0.425), (1.6, 0.7, 0.85), S("R", 1)),
        (2, (8.0, 2.0, 0.275), (1.2, 1.6, 0.55), None),
    )):  # fmt: skip
        o = dsg.ObjectNodeAttributes()
        o.semantic_label = label
        o.position = np.array(pos)
        o.bounding_box = dsg.BoundingBox(np.array(dims, np.float32), np.array(pos, np.float32))
        assert g.add_node(2, S("O", k), o)
        if parent is not None:
            assert g.insert_edge(parent, S("O", k))
    g.set_labelspace(dsg.Labelspace({0: "table", 1: "sofa", 2: "bed"}), 2, 0)
    g.save(str(path))
    return str(path)


def test_doors_from_the_places_adjacency(tmp_path):
    tsm, report = tsm_from_dsg(read_dsg(hydra_graph(tmp_path / "hydra.json")))
    assert report == {"doors_from": "places", "rooms": 3, "doors": 2, "objects": 3, "relations": 0,
                      "objects_placed_by_position": 1, "relations_dropped": 0}  # fmt: skip
    assert [(r.id, r.label, r.position) for r in tsm.rooms.values()] == [
        ("room_0", "kitchen_1", (1.5, 1.5)), ("room_1", "room_1", (4.5, 1.5)), ("room_2", "bedroom_1", (7.5, 1.5))]
    d1, d2 = tsm.doors["door_1"], tsm.doors["door_2"]
    # first door: the midpoint of the crossing edge (2.25, 1.5)-(3.75, 1.5); half-width 0.45 across it
    assert (d1.rooms, d1.position, d1.a, d1.b) == (("room_0", "room_1"), (3.0, 1.5), (3.0, 1.05), (3.0, 1.95))
    assert (d2.rooms, d2.position) == (("room_1", "room_2"), (6.0, 1.55))
    assert d2.a == pytest.approx((6.0, 1.1)) and d2.b == pytest.approx((6.0, 2.0))
    assert sorted(d1.points) == ["door_1A_1", "door_1B_1"]  # 0.45 m each way, b = 0.4: one point a side
    dist = {(e.source, e.target, e.room): e.distance for e in tsm.edges}
    step = math.hypot(0.75, 0.05)
    # room node -> its place (0) -> along the lattice -> the door's place -> the door
    assert dist[("room_0", "door_1", "room_0")] == pytest.approx(1.5)
    assert dist[("room_1", "door_2", "room_1")] == pytest.approx(0.75 + step)
    assert dist[("door_1", "door_2", "room_1")] == pytest.approx(0.75 * 3 + step)
    assert len(tsm.edges) == 2 * 4 + 2  # LR and ER per room and door, CR both ways across room_1
    where = {o.label: (rid, o.position) for rid, r in tsm.rooms.items() for o in r.scene_graph.objects}
    assert where == {"table": ("room_0", (1.0, 2.4, 0.375)), "sofa": ("room_1", (4.5, 0.5, 0.425)),
                     "bed": ("room_2", (8.0, 2.0, 0.275))}  # fmt: skip
    bed = next(o for o in tsm.rooms["room_2"].scene_graph.objects if o.label == "bed")
    assert bed.sigma == pytest.approx((1.2 / math.sqrt(12), 1.6 / math.sqrt(12), 0.55 / math.sqrt(12)), rel=1e-6)


def test_doors_from_the_map_and_the_room_regions(tmp_path, kit):
    from tsm_kg.sim.house import rasterise

    grid = rasterise(kit.small_house())
    tsm, report = tsm_from_dsg(read_dsg(hydra_graph(tmp_path / "hydra.json")), grid, map_ref="map.yaml")
    assert report["doors_from"] == "map" and tsm.map == "map.yaml"
    pairs = sorted(d.rooms for d in tsm.doors.values())
    assert [tuple(sorted(p)) for p in pairs] == [("room_0", "room_1"), ("room_1", "room_2")]
    truth = {("room_0", "room_1"): ((3.0, 1.0), (3.0, 1.9)), ("room_1", "room_2"): ((6.0, 1.1), (6.0, 2.0))}
    for d in tsm.doors.values():
        a, b = truth[tuple(sorted(d.rooms))]
        # the segmentation puts the jambs on the wall faces of the opening: within a cell or two of the truth
        assert abs(d.position[0] - a[0]) <= 0.1 and abs(d.position[1] - (a[1] + b[1]) / 2) <= 0.1
        assert abs(math.dist(d.a, d.b) - math.dist(a, b)) <= 0.1
    # grid path lengths between the nodes' cells: never shorter than the straight line by more than a cell
    lr = [e for e in tsm.edges if e.behavior.value == "LR"]
    assert len(lr) == 4
    for e in lr:
        assert e.distance >= math.dist(tsm.rooms[e.source].position, tsm.doors[e.target].position) - grid.resolution
    assert {o.label: rid for rid, r in tsm.rooms.items() for o in r.scene_graph.objects} == {
        "table": "room_0", "sofa": "room_1", "bed": "room_2"}  # fmt: skip


def test_routes_rdf_and_questions_work_on_it(tmp_path):
    from tsm_kg.api import KnowledgeMap
    from tsm_kg.io.rdf.emit import serialize
    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.topology.routes import route

    tsm, _ = tsm_from_dsg(read_dsg(hydra_graph(tmp_path / "hydra.json")))
    r = route(tsm, "kitchen_1", "bedroom_1")
    assert r.nodes == ("room_0", "door_1", "door_2", "room_2")
    (tmp_path / "tsm.ttl").write_bytes(serialize(tsm, "ttl"))
    again = read_tsm(tmp_path / "tsm.ttl")
    assert sorted(again.rooms) == sorted(tsm.rooms) and sorted(again.doors) == sorted(tsm.doors)
    answer = KnowledgeMap(tsm).ask("where is the bed?")
    assert answer.intent == "where" and [x["room"] for x in answer.results] == ["room_2"]
    assert KnowledgeMap(tsm).ask("how do I get from the kitchen to the bedroom?").results["nodes"] == list(r.nodes)
