"""Automatic room labels: evidence table, numbering, confidence, kept labels, round trips, the demo house."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tsm_kg.io import tsmjson
from tsm_kg.model import TSM, Door, Room, SceneGraph, SceneObject, TopoMap
from tsm_kg.perception.roomlabel import is_placeholder, label_rooms, normalise, ringed_tables, room_evidence
from tsm_kg.model.grid import FREE, OCCUPIED, OccupancyGrid


def obj(oid: str, label: str, x: float = 0.0, y: float = 0.0, sigma: float = 0.1) -> SceneObject:
    return SceneObject(oid, label, (x, y, 0.4), (sigma, sigma, sigma))


def room(rid: str, label: str, *objects: SceneObject, pos=(0.0, 0.0)) -> Room:
    return Room(rid, label, pos, SceneGraph(tuple(objects)))


def tsm_of(*rooms: Room, doors: dict | None = None) -> TSM:
    return TSM(TopoMap({r.id: r for r in rooms}, doors or {}))


def no_model(word: str):
    raise AssertionError(f"the embedding matcher was asked about {word!r}")


def test_bedroom_score_and_confidence() -> None:
    # bed 3 + nightstand 1.5 + both 1.5 = 6; pillow adds 0.5 -> 6.5; confidence 6.5 / (6.5 + 1).
    t = tsm_of(room("room_1", "room_1", obj("bed_1", "bed"), obj("nightstand_1", "Night Stand"), obj("pillow_1", "pillow")))
    out = label_rooms(t, similar=no_model).rooms["room_1"]
    assert out.label == "bedroom_1"
    assert out.label_confidence == round(6.5 / 7.5, 6)


def test_numbering_in_room_id_order_skips_kept_numbers() -> None:
    bed = lambda i: obj(f"bed_{i}", "bed")  # noqa: E731
    t = tsm_of(
        room("room_10", "room_10", bed(10)),
        room("room_2", "room_2", bed(2)),
        room("room_1", "bedroom_1", obj("sofa_1", "sofa")),  # a person named it: kept despite the sofa
        room("room_3", "", obj("toilet_1", "toilet")),
    )
    out = label_rooms(t, similar=no_model).rooms
    assert out["room_1"].label == "bedroom_1" and out["room_1"].label_confidence is None
    assert out["room_2"].label == "bedroom_2"  # natural order: room_2 before room_10
    assert out["room_10"].label == "bedroom_3"
    assert out["room_3"].label == "bathroom_1"
    assert out["room_3"].label_confidence == round(4 / 5, 6)


def test_keep_predicate_decides_which_rooms_are_relabelled() -> None:
    t = tsm_of(room("room_1", "kitchen_7", obj("bed_1", "bed")), room("room_2", "room_2", obj("bed_2", "bed")))
    out = label_rooms(t, keep=lambda r: False, similar=no_model).rooms
    assert [out[k].label for k in ("room_1", "room_2")] == ["bedroom_1", "bedroom_2"]
    out = label_rooms(t, keep=lambda r: True, similar=no_model).rooms
    assert [out[k].label for k in ("room_1", "room_2")] == ["kitchen_7", "room_2"]


def test_room_without_evidence_keeps_its_label_with_zero_confidence() -> None:
    t = tsm_of(room("room_4", "room_4", obj("cup_1", "cup"), obj("lamp_1", "lamp")))
    out = label_rooms(t, similar=no_model).rooms["room_4"]
    assert (out.label, out.label_confidence) == ("room_4", 0.0)


def ring(n: int, radius: float, spread: float) -> list[SceneObject]:
    """A table at the origin and ``n`` chairs at ``radius`` over ``spread`` radians."""
    chairs = [obj(f"chair_{k}", "chair", radius * math.cos(spread * k / max(n - 1, 1)), radius * math.sin(spread * k / max(n - 1, 1)))
              for k in range(n)]
    return [obj("table_1", "table", sigma=0.3), *chairs]


def test_ringed_tables() -> None:
    assert ringed_tables(ring(4, 1.0, 1.5 * math.pi)) == 1
    assert ringed_tables(ring(2, 1.0, math.pi)) == 0  # too few chairs
    assert ringed_tables(ring(4, 1.0, 0.3)) == 0  # all on one side: a row, not a ring
    assert ringed_tables(ring(4, 3.0, 1.5 * math.pi)) == 0  # too far: 3 m > 0.52 + 1.0
    t = tsm_of(room("room_1", "room_1", *ring(4, 1.0, 1.5 * math.pi)))
    out = label_rooms(t, similar=no_model).rooms["room_1"]
    assert (out.label, out.label_confidence) == ("dining_room_1", 0.8)


def test_unknown_labels_go_through_the_matcher_weighted_by_similarity() -> None:
    asked = []

    def similar(word: str):
        asked.append(word)
        return ("sofa", 0.8) if word == "big_couchy_thing" else None

    t = tsm_of(room("room_1", "room_1", obj("a_1", "big couchy thing"), obj("b_1", "cup"), obj("c_1", "gizmo")))
    out = label_rooms(t, similar=similar).rooms["room_1"]
    assert asked == ["big_couchy_thing", "gizmo"]  # cup is a known neutral word
    assert out.label == "living_room_1"
    assert out.label_confidence == round(2.0 / 3.0, 6)  # sofa 2.5 * 0.8 = 2


def test_corridor_from_doors_without_grid() -> None:
    rooms = [room("room_1", "room_1", obj("plant_1", "plant"))] + [room(f"room_{k}", f"bedroom_{k}") for k in (2, 3, 4)]
    doors = {f"door_{k}": Door(f"door_{k}", (k, 0.0), (k, -0.5), (k, 0.5), ("room_1", f"room_{k}")) for k in (2, 3, 4)}
    out = label_rooms(tsm_of(*rooms, doors=doors), similar=no_model).rooms["room_1"]
    # hub 2 vs outdoor's plant 0.75: 2 / (2.75 + 1)
    assert (out.label, out.label_confidence) == ("corridor_1", round(2 / 3.75, 6))


def test_corridor_from_grid_shape() -> None:
    # Two rooms: a 6 m x 1 m hall and a 3 m x 3 m room below it, joined by a 1 m door.
    res = 0.1
    state = np.full((50, 70), OCCUPIED, dtype=np.int8)
    state[1:11, 1:61] = FREE     # hall: rows 1-10 (y 3.9-4.9), x 0.1-6.1
    state[12:42, 1:31] = FREE    # room: y 0.8-3.8
    state[11, 10:20] = FREE      # the door opening at x 1.0-2.0, y 3.8-3.9
    grid = OccupancyGrid(state, res)
    hall = room("room_1", "room_1", obj("plant_1", "plant"), pos=(3.0, 4.4))
    other = room("room_2", "room_2", obj("bed_1", "bed"), pos=(1.5, 2.0))
    door = Door("door_1", (1.5, 3.85), (0.95, 3.85), (2.05, 3.85), ("room_1", "room_2"))
    t = tsm_of(hall, other, doors={"door_1": door})
    out = label_rooms(t, grid=grid, similar=no_model).rooms
    # long and narrow 3 + few objects 1 = 4 vs plant 0.75: 4 / 5.75
    assert (out["room_1"].label, out["room_1"].label_confidence) == ("corridor_1", round(4 / 5.75, 6))
    assert out["room_2"].label == "bedroom_1"
    ev = room_evidence(hall, shape=(6.0, 1.0))
    assert ev.scores["corridor"] == 4.0


def test_helpers() -> None:
    assert normalise(" Fridge ") == "refrigerator"
    assert normalise("kitchen-cabinet") == "kitchen_cabinet"
    assert is_placeholder("room_12") and not is_placeholder("room_a")


def test_confidence_round_trips_through_json_and_rdf() -> None:
    from tsm_kg.io.rdf import emit, parse

    t = label_rooms(tsm_of(room("room_1", "room_1", obj("toilet_1", "toilet"))), similar=no_model)
    assert tsmjson.loads(tsmjson.dumps(t)).rooms["room_1"].label_confidence == 0.8
    back = parse.loads(emit.serialize(t, "ttl"), "ttl")
    assert back.rooms["room_1"].label_confidence == 0.8
    assert back.rooms["room_1"].label == "bathroom_1"


def test_demo_house_all_rooms_right_from_ground_truth_graphs() -> None:
    from tsm_kg.io.rosmap import load_map
    from tsm_kg.sim.demo import demo_dir, load_embedded_demo

    truth = load_embedded_demo()
    blank = TSM(TopoMap({k: replace(r, label=k) for k, r in truth.rooms.items()}, dict(truth.doors), truth.edges))
    grid = load_map(demo_dir() / "map.yaml")
    for g in (grid, None):
        out = label_rooms(blank, grid=g, similar=no_model)
        assert {k: r.label for k, r in out.rooms.items()} == {k: r.label for k, r in truth.rooms.items()}
        assert all(0.5 < r.label_confidence < 0.9 for r in out.rooms.values())
