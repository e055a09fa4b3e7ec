"""The synthetic house: plan, grid, furniture and the files it writes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import ndimage

from tsm_kg.errors import FormatError
from tsm_kg.sim.house import (
    Furniture,
    House,
    HouseDoor,
    HouseRoom,
    Rect,
    free_rects,
    rasterise,
    room_labels,
)
from tsm_kg.sim.layouts import demo_house, office_floor
from tsm_kg.sim.truth import expected_edges, expected_routes, is_tree, next_to_relations, scene_graphs
from tsm_kg.sim.write import write_house
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN

TABLE_1 = {
    "room_1": "kitchen_1",
    "room_2": "dining_room_1",
    "room_3": "living_room_1",
    "room_4": "corridor_1",
    "room_5": "outdoor_1",
    "room_6": "bedroom_1",
    "room_7": "living_room_2",
    "room_8": "bedroom_2",
}


@pytest.fixture(scope="module")
def house() -> House:
    return demo_house()


@pytest.fixture(scope="module")
def grid(house):
    return rasterise(house)


def test_table_1_labels_and_counts(house):
    assert {r.id: r.label for r in house.rooms} == TABLE_1
    assert [d.id for d in house.doors] == [f"door_{i}" for i in range(1, 8)]


def test_paper_doors_join_the_paper_rooms(house):
    rooms = {d.id: set(d.rooms) for d in house.doors}
    assert rooms["door_3"] == {"room_3", "room_4"}
    assert rooms["door_5"] == {"room_4", "room_7"}
    assert rooms["door_7"] == {"room_7", "room_8"}
    assert max(len(house.doors_of(r.id)) for r in house.rooms) >= 3
    assert len(house.doors_of("room_4")) == 4  # the corridor joins four rooms


def test_grid_geometry(house, grid):
    # 17 x 9.5 m plus a 1 m margin each side at 0.05 m.
    assert grid.state.shape == (230, 380)
    assert grid.origin == (-1.0, -1.0)
    assert grid.resolution == 0.05
    assert grid.state[0, 0] == UNKNOWN
    r, c = grid.world2cell(2.0, 2.0)
    assert grid.state[r, c] == FREE
    # The interior wall between kitchen and dining room at x = 4 is two cells thick.
    r, c = grid.world2cell(4.0, 3.5)
    assert grid.state[r, c - 2] == FREE and grid.state[r, c - 1] == OCCUPIED
    assert grid.state[r, c] == OCCUPIED and grid.state[r, c + 1] == FREE
    # door_1's opening (y 1.4 .. 2.6 on x = 4) is free through the wall.
    for y in (1.45, 2.0, 2.55):
        r, c = grid.world2cell(4.0, y)
        assert grid.state[r, c - 1] == FREE and grid.state[r, c] == FREE
    r, c = grid.world2cell(4.0, 1.35)
    assert grid.state[r, c] == OCCUPIED


def test_every_room_reachable_from_every_other(house, grid):
    comp, _ = ndimage.label(grid.state == FREE)
    ids = {int(comp[grid.world2cell(*r.position)]) for r in house.rooms}
    assert len(ids) == 1 and 0 not in ids


def test_room_labels_cover_rooms(house, grid):
    labels = room_labels(house, grid)
    for i, room in enumerate(house.rooms, start=1):
        assert labels[grid.world2cell(*room.position)] == i
        # Area within one cell-wide strip of the room's nominal area.
        cells = int((labels == i).sum()) * grid.resolution**2
        assert room.area * 0.9 < cells <= room.area
    assert not (labels > 0)[grid.state != FREE].any()


def test_l_shaped_room_is_one_open_space():
    house = office_floor()
    grid = rasterise(house)
    labels = room_labels(house, grid)
    comp, n = ndimage.label(labels == 1)  # room_1, the L-shaped corridor
    assert n == 1


def test_furniture_inside_its_room_clear_of_walls_and_doors(house):
    for f in house.furniture:
        room = house.room(f.room)
        assert any(r.contains_rect(f.footprint, 0.01) for r in free_rects(house, room)), f.id
        assert f.top < house.wall_height
    for d in house.doors:
        # Keep a 0.7 m deep passage free on both sides of every door.
        (x0, y0), (x1, y1) = sorted([d.a, d.b])
        zone = Rect(x0 - 0.7, y0, x1 + 0.7, y1) if d.vertical else Rect(x0, y0 - 0.7, x1, y1 + 0.7)
        for f in house.furniture:
            assert not zone.overlaps(f.footprint), (d.id, f.id)


def test_floor_furniture_does_not_overlap(house):
    floor = [f for f in house.furniture if f.on is None]
    for i, a in enumerate(floor):
        for b in floor[i + 1 :]:
            assert not a.footprint.overlaps(b.footprint), (a.id, b.id)


def test_on_objects_rest_on_their_support(house):
    stacked = [f for f in house.furniture if f.on is not None]
    assert {f.label for f in stacked} >= {"cup", "tv", "lamp", "book", "sink"}
    for f in stacked:
        s = house.piece(f.on)
        assert f.bottom == pytest.approx(s.top), f.id
        assert s.footprint.contains_rect(f.footprint), f.id
        assert f.room == s.room


def test_room_categories_have_their_furniture(house):
    def labels(room_id: str) -> set[str]:
        return {f.label for f in house.furniture_in(room_id)}

    assert {"refrigerator", "sink", "oven", "counter"} <= labels("room_1")
    assert {"table", "chair"} <= labels("room_2")
    assert sum(f.label == "chair" for f in house.furniture_in("room_2")) == 6
    assert {"sofa", "tv", "coffee_table"} <= labels("room_3")
    assert {"bed", "nightstand", "wardrobe"} <= labels("room_6")
    assert {"bed", "nightstand"} <= labels("room_8")


def test_expected_edges_follow_behaviour_rules():
    h = House(
        "t",
        (HouseRoom("room_1", "a_1", (Rect(0, 0, 2, 2),), (1, 1)), HouseRoom("room_2", "b_1", (Rect(2, 0, 4, 2),), (3, 1)),
         HouseRoom("room_3", "c_1", (Rect(4, 0, 6, 2),), (5, 1))),
        (HouseDoor("door_1", (2, 0.5), (2, 1.5), ("room_1", "room_2")), HouseDoor("door_2", (4, 0.5), (4, 1.5), ("room_2", "room_3"))),
    )
    got = {(e["source"], e["target"], e["behavior"], e["room"]) for e in expected_edges(h)}
    assert got == {
        ("room_1", "door_1", "LR", "room_1"), ("door_1", "room_1", "ER", "room_1"),
        ("room_2", "door_1", "LR", "room_2"), ("door_1", "room_2", "ER", "room_2"),
        ("room_2", "door_2", "LR", "room_2"), ("door_2", "room_2", "ER", "room_2"),
        ("door_1", "door_2", "CR", "room_2"), ("door_2", "door_1", "CR", "room_2"),
        ("room_3", "door_2", "LR", "room_3"), ("door_2", "room_3", "ER", "room_3"),
    }  # fmt: skip
    route = next(r for r in expected_routes(h) if (r["source"], r["target"]) == ("room_3", "room_1"))
    assert route["nodes"] == ["room_3", "door_2", "door_1", "room_1"]
    assert route["text"] == "leave c_1, cross b_1, enter a_1"


def test_routes_only_for_trees(house):
    assert is_tree(house)
    assert len(expected_routes(house)) == 8 * 7
    assert not is_tree(office_floor())
    assert expected_routes(office_floor()) == []


def test_scene_graphs_from_furniture(house):
    graphs = scene_graphs(house)
    assert sum(len(g.objects) for g in graphs.values()) == len(house.furniture)
    kitchen = graphs["room_1"]
    sink = kitchen.object("sink_1")
    assert sink.position == (1.5, 0.4, 1.0)
    assert sink.labels == (("sink", 1.0),)
    assert sink.sigma == pytest.approx((0.6 / 12**0.5, 0.45 / 12**0.5, 0.2 / 12**0.5), abs=1e-6)
    rels = {(r.subject, r.predicate, r.object) for r in kitchen.relations}
    assert ("sink_1", "on", "counter_1") in rels
    assert ("refrigerator_1", "next_to", "kitchen_cabinet_1") in rels
    assert ("kitchen_cabinet_1", "next_to", "refrigerator_1") in rels
    # The oven is 1.15 m from the refrigerator: not next to it.
    assert ("oven_1", "next_to", "refrigerator_1") not in rels
    dining = {(r.subject, r.predicate, r.object) for r in graphs["room_2"].relations}
    assert {(f"chair_{i}", "next_to", "table_1") for i in range(1, 7)} <= dining


def test_next_to_needs_same_support():
    h = demo_house()
    pairs = set(next_to_relations(h))
    assert ("cup_2", "next_to", "bowl_1") in pairs  # both on table_1
    assert ("cup_2", "next_to", "chair_1") not in pairs  # one on the table, one on the floor


def test_write_house_is_deterministic(tmp_path, house):
    a = write_house(house, tmp_path / "a")
    b = write_house(house, tmp_path / "b")
    for role in a:
        assert a[role].read_bytes() == b[role].read_bytes(), role
    n1 = write_house(house, tmp_path / "n1", noise=0.01, seed=7)
    n2 = write_house(house, tmp_path / "n2", noise=0.01, seed=7)
    n3 = write_house(house, tmp_path / "n3", noise=0.01, seed=8)
    assert n1["image"].read_bytes() == n2["image"].read_bytes()
    assert n1["image"].read_bytes() != n3["image"].read_bytes()
    assert n1["image"].read_bytes() != a["image"].read_bytes()


def test_written_files_read_back(tmp_path, house):
    from tsm_kg.io import annotation, rosmap

    paths = write_house(house, tmp_path)
    grid = rosmap.load_map(paths["map"])
    assert np.array_equal(grid.state, rasterise(house).state)
    assert grid.origin == pytest.approx((-1.0, -1.0))
    plain = annotation.read(paths["topology"])
    assert [r.label for r in plain.rooms] == list(TABLE_1.values())
    assert all(d.rooms is None for d in plain.doors)
    given = annotation.read(paths["topology_rooms"])
    assert {d.id: d.rooms for d in given.doors} == {d.id: d.rooms for d in house.doors}
    truth = json.loads(paths["truth"].read_text())
    assert truth["format"] == "tsm-kg-sim-truth"
    assert truth["doors"]["door_3"]["rooms"] == ["room_3", "room_4"]
    assert truth["rooms"]["room_5"]["rects"] == [[13.0, 0.0, 17.0, 9.5]]
    assert {"subject": "tv_1", "predicate": "on", "object": "tv_stand_1"} in truth["relations"]
    assert len(truth["objects"]) == len(house.furniture)


def test_plan_errors_name_values():
    with pytest.raises(FormatError, match=r"rectangle \[2.0, 0.0, 1.0, 1.0\]"):
        Rect(2, 0, 1, 1)
    with pytest.raises(FormatError, match="room room_1 position"):
        HouseRoom("room_1", "a_1", (Rect(0, 0, 1, 1),), (5, 5))
    with pytest.raises(FormatError, match="door door_1 jambs"):
        HouseDoor("door_1", (0, 0), (1, 1), ("room_1", "room_2"))
    with pytest.raises(FormatError, match="door door_1 must join two distinct rooms"):
        HouseDoor("door_1", (0, 0), (0, 1), ("room_1", "room_1"))
    room = HouseRoom("room_1", "a_1", (Rect(0, 0, 1, 1),), (0.5, 0.5))
    with pytest.raises(FormatError, match="door door_1 joins unknown room 'room_9'"):
        House("h", (room,), (HouseDoor("door_1", (0, 0), (0, 1), ("room_1", "room_9")),))
    with pytest.raises(FormatError, match="furniture cup_1 stands on unknown furniture 'table_9'"):
        House("h", (room,), (), (Furniture("cup_1", "cup", "room_1", (0.5, 0.5, 0.05), (0.1, 0.1, 0.1), "table_9"),))
    with pytest.raises(FormatError, match="furniture bed_1 size"):
        Furniture("bed_1", "bed", "room_1", (0, 0, 0), (1, 0, 1))
