"""The model package: frozen records, read-only mappings, the frame enum and validated relations."""

from __future__ import annotations

import pickle

import pytest

from tsm_kg.errors import FormatError
from tsm_kg.model import (
    TSM,
    Behavior,
    CoordinateFrame,
    Door,
    Edge,
    FrozenMap,
    Relation,
    Room,
    SceneGraph,
    SceneObject,
    TopoMap,
)


def small() -> TSM:
    cup = SceneObject("cup_1", "cup", (1, 2, 0.8), labels=(("cup", 0.9), ("mug", 0.1)), points=10)
    table = SceneObject("table_1", "table", (1.0, 2.0, 0.4))
    sg = SceneGraph((cup, table), (Relation("cup_1", "on", "table_1", 0.75),))
    rooms = {"room_1": Room("room_1", "kitchen_1", (1.0, 2.0), sg), "room_2": Room("room_2", "hall_1", (4.0, 2.0))}
    door = Door("door_1", (3.0, 2.0), (3.0, 1.5), (3.0, 2.5), ("room_1", "room_2"), {"door_1A_1": (2.8, 2.0)})
    edges = (Edge("room_1", "door_1", "LR", 2.0, "room_1"), Edge("door_1", "room_2", Behavior.ER, 1.0, "room_2"))
    return TSM(TopoMap(rooms, {"door_1": door}, edges), "flat")


def test_mappings_are_read_only_and_compare_like_dicts():
    tsm = small()
    assert isinstance(tsm.rooms, FrozenMap) and isinstance(tsm.doors["door_1"].points, FrozenMap)
    with pytest.raises(TypeError):
        tsm.rooms["room_3"] = tsm.rooms["room_1"]  # type: ignore[index]
    with pytest.raises(TypeError):
        tsm.doors["door_1"].points["x"] = (0.0, 0.0)  # type: ignore[index]
    with pytest.raises(AttributeError):
        tsm.rooms._data = {}  # type: ignore[attr-defined]
    assert tsm.doors["door_1"].points == {"door_1A_1": (2.8, 2.0)}
    assert list(tsm.rooms) == ["room_1", "room_2"]


def test_a_dict_given_is_copied_so_later_changes_do_not_reach_the_map():
    rooms = {"room_1": Room("room_1", "kitchen_1", (1.0, 2.0))}
    topo = TopoMap(rooms, {})
    rooms["room_9"] = Room("room_9", "x_1", (0.0, 0.0))
    assert list(topo.rooms) == ["room_1"]


def test_records_pickle_and_stay_equal():
    tsm = small()
    again = pickle.loads(pickle.dumps(tsm))
    assert again == tsm and isinstance(again.rooms, FrozenMap)


def test_coordinates_are_stored_as_floats():
    cup = small().rooms["room_1"].scene_graph.objects[0]
    assert cup.position == (1.0, 2.0, 0.8) and all(type(v) is float for v in cup.position)


def test_frame_is_an_enum_and_strings_are_accepted():
    room = Room("room_1", "kitchen_1", (0.0, 0.0), frame="sequence")
    assert room.frame is CoordinateFrame.SEQUENCE and room.frame == "sequence"
    assert Room("room_1", "kitchen_1", (0.0, 0.0)).frame is CoordinateFrame.MAP
    with pytest.raises(FormatError, match="frame 'world'"):
        Room("room_1", "kitchen_1", (0.0, 0.0), frame="world")


@pytest.mark.parametrize("kwargs, match", [
    ({"predicate": "whatever!!"}, "predicate"),
    ({"predicate": "On"}, "predicate"),
    ({"predicate": "in  front"}, "predicate"),
    ({"score": 7.0}, "score 7.0"),
    ({"score": float("nan")}, "score nan"),
    ({"score": True}, "score True"),
    ({"subject": "1x"}, "relation subject"),
])
def test_relations_are_validated(kwargs, match):
    args = {"subject": "a", "predicate": "on", "object": "b", "score": 0.5} | kwargs
    with pytest.raises(FormatError, match=match):
        Relation(**args)


def test_visual_genome_predicates_with_spaces_are_names():
    assert Relation("a", "in front of", "b").predicate == "in front of"


@pytest.mark.parametrize("make, match", [
    (lambda: SceneObject("o", "cup", (0.0, 0.0)), "expected 3"),
    (lambda: SceneObject("o", "cup", (0.0, 0.0, float("inf"))), "non-finite"),
    (lambda: SceneObject("o", "cup", (0.0, 0.0, 0.0), sigma=(-1.0, 0.0, 0.0)), "negative"),
    (lambda: SceneObject("o", "", (0.0, 0.0, 0.0)), "label"),
    (lambda: SceneObject("o", "cup", (0.0, 0.0, 0.0), points=-1), "points"),
    (lambda: Room("r", "kitchen_1", (0.0, 0.0), label_confidence=2.0), "label_confidence"),
    (lambda: Edge("a", "b", "XX", 1.0, "a"), "behavior 'XX'"),
    (lambda: Edge("a", "b", "ER", -1.0, "a"), "distance"),
    (lambda: Door("d", (0.0, 0.0), (0.0, 0.0), (1.0, 1.0), ("r", "r")), "two distinct rooms"),
    (lambda: TopoMap({"r": Room("s", "x_1", (0.0, 0.0))}, {}), "keyed 'r'"),
])
def test_bad_records_name_the_field(make, match):
    with pytest.raises(FormatError, match=match):
        make()
