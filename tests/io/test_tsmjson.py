"""Data model and tsm.json: round trips and every error path of the reader."""

from __future__ import annotations

import json

import pytest

from tsm_kg.errors import FormatError, UnknownNodeError
from tsm_kg.io import tsmjson
from tsm_kg.model import (
    TSM,
    Behavior,
    Door,
    Edge,
    Relation,
    Room,
    SceneGraph,
    SceneObject,
    TopoMap,
    category_of,
)


def small_tsm() -> TSM:
    table = SceneObject("obj_1", "table", (1.0, 2.0, 0.4), (0.1, 0.2, 0.05), (("table", 0.9), ("desk", 0.1)), 420)
    cup = SceneObject("obj_2", "cup", (1.1, 2.0, 0.8), (0.01, 0.01, 0.02), (("cup", 0.7),), 35)
    sg = SceneGraph((table, cup), (Relation("obj_2", "on", "obj_1", 0.83),))
    rooms = {
        "room_1": Room("room_1", "kitchen_1", (1.5, 2.0), sg),
        "room_2": Room("room_2", "corridor_1", (5.0, 2.0), frame="sequence", label_confidence=0.61),
    }
    door = Door("door_1", (3.0, 1.6), (3.0, 1.2), (3.0, 2.0), ("room_1", "room_2"), {"door_1A_1": (3.0, 1.2)})
    edges = (
        Edge("room_1", "door_1", Behavior.LR, 1.6213203435596424, "room_1"),
        Edge("door_1", "room_2", Behavior.ER, 2.0615528128088303, "room_2"),
    )
    return TSM(TopoMap(rooms, {"door_1": door}, edges), name="flat_7", map="map.yaml")


def test_round_trip_file(tmp_path):
    tsm = small_tsm()
    path = tmp_path / "tsm.json"
    tsmjson.write(tsm, path)
    assert tsmjson.read(path) == tsm
    assert not list(tmp_path.glob(".*tmp"))


def test_format_keys_follow_formats_md():
    data = tsmjson.to_dict(small_tsm())
    room = data["nodes"]["room_1"]
    assert room["type"] == "room" and room["position"] == [1.5, 2.0]
    assert room["scene_graph"]["objects"][0] == {
        "id": "obj_1", "label": "table", "position": [1.0, 2.0, 0.4], "sigma": [0.1, 0.2, 0.05],
        "labels": [["table", 0.9], ["desk", 0.1]], "points": 420,
    }
    assert data["nodes"]["door_1"]["points"] == {"door_1A_1": [3.0, 1.2]}
    assert data["edges"][0] == {"source": "room_1", "target": "door_1", "behavior": "LR",
                                "distance": 1.6213203435596424, "room": "room_1"}


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d["nodes"]["room_1"].pop("position"), r"nodes\.room_1\.position: missing field"),
        (lambda d: d["nodes"]["room_1"].__setitem__("label", 3), r"nodes\.room_1\.label: expected a string"),
        (lambda d: d["nodes"]["door_1"].__setitem__("rooms", ["room_1"]), r"nodes\.door_1\.rooms: expected two"),
        (lambda d: d["nodes"]["door_1"]["points"].__setitem__("door_1A_1", [1]), r"door_1A_1: expected 2 numbers"),
        (lambda d: d["edges"][0].__setitem__("behavior", "XX"), r"edges\[0\]\.behavior: expected ER, LR or CR"),
        (lambda d: d["edges"][1].pop("distance"), r"edges\[1\]\.distance: missing field"),
        (lambda d: d["nodes"]["room_1"]["scene_graph"]["objects"][1].__setitem__("points", 1.5),
         r"objects\[1\]\.points: expected an integer"),
        (lambda d: d["nodes"]["room_1"].__setitem__("type", "hall"), r"nodes\.room_1\.type: expected 'room' or 'door'"),
        (lambda d: d["edges"][0].__setitem__("target", "door_9"), r"unknown node 'door_9'"),
        (lambda d: d["nodes"]["room_1"]["scene_graph"]["relations"][0].__setitem__("object", "obj_9"),
         r"unknown object 'obj_9'"),
        (lambda d: d.pop("nodes"), r"nodes: missing field"),
    ],
)
def test_reader_names_field_and_node(tmp_path, mutate, match):
    data = tsmjson.to_dict(small_tsm())
    mutate(data)
    path = tmp_path / "tsm.json"
    path.write_text(json.dumps(data))
    with pytest.raises(FormatError, match=match):
        tsmjson.read(path)


def test_unreadable_and_invalid_json(tmp_path):
    with pytest.raises(FormatError, match="cannot read"):
        tsmjson.read(tmp_path / "absent.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{nodes: ")
    with pytest.raises(FormatError, match="bad.json: not valid JSON"):
        tsmjson.read(bad)


def test_model_checks():
    tsm = small_tsm()
    assert tsm.topo.node("door_1").rooms == ("room_1", "room_2")
    assert [d.id for d in tsm.topo.doors_of("room_2")] == ["door_1"]
    assert tsm.room_of_object("obj_2").id == "room_1"
    with pytest.raises(UnknownNodeError, match="room_9"):
        tsm.topo.node("room_9")
    with pytest.raises(FormatError, match="not a valid id"):
        Room("9room", "x_1", (0.0, 0.0))
    assert category_of("living_room_2") == "living_room"
    assert category_of("outdoor") == "outdoor"
    assert Behavior.CR.verb == "cross"


def test_coordinates_beyond_1e9_name_the_field(tmp_path):
    data = tsmjson.to_dict(small_tsm())
    data["nodes"]["room_2"]["position"] = [1e308, 0.0]
    path = tmp_path / "tsm.json"
    path.write_text(json.dumps(data))
    with pytest.raises(FormatError, match=r"tsm.json: nodes\.room_2\.position\[0\]: 1e\+308 is beyond the limit of 1e\+09"):
        tsmjson.read(path)


def test_deep_nesting_and_nan_are_one_error(tmp_path):
    path = tmp_path / "tsm.json"
    path.write_text('{"nodes": ' + "[" * 50_000 + "]" * 50_000 + ', "edges": []}')
    with pytest.raises(FormatError, match=r"tsm.json: JSON nested deeper than 100 levels$"):
        tsmjson.read(path)
    data = tsmjson.to_dict(small_tsm())
    path.write_text(json.dumps(data).replace('"distance": 1.6213203435596424', '"distance": NaN', 1))
    with pytest.raises(FormatError, match=r"tsm.json: not valid JSON: NaN is not a JSON number"):
        tsmjson.read(path)


def test_empty_objects_say_what_was_expected():
    with pytest.raises(FormatError, match=r"tsm.json: nodes\.room_1: expected an object, got an empty list \[\]"):
        tsmjson.from_dict({"nodes": {"room_1": []}, "edges": []})


# --------------------------------------------------------------------------- FORMATS.md 10: a map that lives


def test_living_map_round_trips_exactly(living_flat, flat, tmp_path):
    path = tmp_path / "tsm.json"
    tsmjson.write(living_flat, path)
    back = tsmjson.read(path)
    assert back == living_flat
    cup = back.rooms["room_1"].scene_graph.object("obj_2")
    assert cup.status.value == "moved" and cup.sightings[0].room == "room_3"
    assert cup.last_seen == 1734386400.0 + 0.1 + 0.2  # repr precision: the float comes back bit for bit
    # a map without time fields writes exactly as before: no new key anywhere
    assert "status" not in tsmjson.dumps(flat) and "sighting" not in tsmjson.dumps(flat)


def test_living_object_keys_follow_formats_10(living_flat):
    data = tsmjson.to_dict(living_flat)
    objects = {o["id"]: o for n in data["nodes"].values() if n["type"] == "room" for o in n["scene_graph"]["objects"]}
    assert list(objects["obj_2"]) == ["id", "label", "position", "sigma", "labels", "points", "status", "first_seen",
                                      "last_seen", "sightings"]
    assert objects["obj_2"]["sightings"] == [
        {"time": 1734300000.0, "room": "room_3", "position": [5.2, 6.1, 0.62]},
        {"time": 1734386400.0 + 0.1 + 0.2, "room": "room_1", "position": [1.1, 2.0, 0.8]},
    ]
    assert objects["obj_10"]["status"] == "absent" and objects["obj_11"]["first_seen"] == 1734300000.0 - 3600.0
    assert list(objects["obj_1"]) == ["id", "label", "position", "sigma", "labels", "points"]


def _cup(data):
    return data["nodes"]["room_1"]["scene_graph"]["objects"][1]


@pytest.mark.parametrize(("mutate", "match"), [
    (lambda o: o.__setitem__("status", "lost"), r"objects\[1\]: object obj_2 status 'lost' is not one of"),
    (lambda o: o.__setitem__("status", 1), r"objects\[1\]\.status: expected a string"),
    (lambda o: o.__setitem__("first_seen", "monday"), r"objects\[1\]\.first_seen: expected a number"),
    (lambda o: (o.pop("last_seen"), o.pop("sightings")), r"objects\[1\]: object obj_2 has only one of first_seen and last_seen"),
    (lambda o: o.__setitem__("sightings", {}), r"objects\[1\]\.sightings: expected a list"),
    (lambda o: o["sightings"][1].pop("room"), r"objects\[1\]\.sightings\[1\]\.room: missing field"),
    (lambda o: o["sightings"][0].__setitem__("position", [1, 2]), r"sightings\[0\]\.position: expected 3 numbers"),
    (lambda o: o["sightings"][0].__setitem__("time", -3), r"sightings\[0\]: sighting time -3.0 is not a time"),
    (lambda o: o["sightings"].reverse(), r"objects\[1\]: object obj_2 sightings are not in time order"),
])
def test_living_reader_names_field(tmp_path, living_flat, mutate, match):
    data = tsmjson.to_dict(living_flat)
    mutate(_cup(data))
    path = tmp_path / "tsm.json"
    path.write_text(json.dumps(data))
    with pytest.raises(FormatError, match=match):
        tsmjson.read(path)
