"""End-to-end answers on the hand-made house of conftest.py: exact nodes, distances, object sets and counts."""

from __future__ import annotations

import json

import pytest

from tsm_kg.errors import UnknownNodeError
from tsm_kg.qa.answer import Answer, Answerer, ask


def objects(answer):
    return sorted(r["object"] for r in answer.results)


def rooms(answer):
    return [r["room"] for r in answer.results]


# Routes worked out by hand from the edge lengths in conftest.py.
@pytest.mark.parametrize(
    ("question", "here", "nodes", "distance", "text"),
    [
        ("how do I get to bedroom 2 from the kitchen", None, ["room_1", "door_1", "door_3", "room_4"], 9.5,
         "leave kitchen_1, cross corridor_1, enter bedroom_2 (9.5 m)."),
        ("take me to the living room", "kitchen_1", ["room_1", "door_5", "room_5"], 4.0,
         "leave kitchen_1, enter living_room_1 (4.0 m)."),
        ("directions from room_3 to room_5", None, ["room_3", "door_2", "door_4", "room_5"], 7.5,
         "leave bedroom_1, cross corridor_1, enter living_room_1 (7.5 m)."),
        # an object as destination: the fridge is in the kitchen
        ("take me to the fridge", "room_3", ["room_3", "door_2", "door_1", "room_1"], 6.5,
         "leave bedroom_1, cross corridor_1, enter kitchen_1 (6.5 m)."),
        # two rooms hold a cup: the kitchen is 9.5 m away, the living room 10.5 m
        ("how can I reach a cup from bedroom 2", None, ["room_4", "door_3", "door_1", "room_1"], 9.5,
         "leave bedroom_2, cross corridor_1, enter kitchen_1 (9.5 m)."),
        ("how do i get to the kitchen", "kitchen", ["room_1"], 0.0, "You are already in kitchen_1 (room_1)."),
    ],
)
def test_route(km, question, here, nodes, distance, text):
    a = ask(km, question, here=here)
    assert a.intent == "route"
    assert a.results == {"nodes": nodes, "distance": distance}
    assert a.answer == text
    assert a.sparql is None


def test_distance(km):
    a = ask(km, "how far is living room 1 from bedroom_1")
    assert a.intent == "distance"
    assert a.results == {"nodes": ["room_3", "door_2", "door_4", "room_5"], "distance": 7.5}
    assert a.answer == (
        "living_room_1 is 7.5 m from bedroom_1 along the route: leave bedroom_1, cross corridor_1, enter living_room_1."
    )
    b = ask(km, "distance between the kitchen and bedroom two")
    assert b.results == {"nodes": ["room_1", "door_1", "door_3", "room_4"], "distance": 9.5}


def test_route_needs_a_start(km):
    a = ask(km, "how do I get to bedroom_2")
    assert (a.intent, a.results) == ("route", None)
    assert "I do not know where you are" in a.answer


def test_ambiguous_category_asks_which(km):
    a = ask(km, "how do I get to the bedroom", here="room_1")
    assert (a.intent, a.results) == ("route", None)
    assert a.answer == "Which bedroom do you mean: bedroom_1 (room_3) or bedroom_2 (room_4)?"


def test_a_kind_of_place_the_map_lacks_keeps_the_intent(km):
    a = ask(km, "how do I get to the garage", here="room_1")
    assert (a.intent, a.results, a.sparql, a.answer) == ("route", None, None, "There is no garage in this map.")
    b = ask(km, "list the bathrooms")
    assert (b.intent, b.results, b.answer) == ("list_rooms", [], "There is no bathroom in this map.")


def test_unknown_place(km):
    a = ask(km, "how do I get to the zorblax", here="room_1")
    assert (a.intent, a.results, a.sparql) == ("unknown", None, None)
    assert a.answer.startswith("I do not know a place called 'zorblax'.")
    assert "kitchen_1, corridor_1, bedroom_1, bedroom_2, living_room_1" in a.answer


def test_no_route_between_unconnected_rooms():
    from tsm_kg.api import KnowledgeMap
    from tsm_kg.model import TSM, Room, TopoMap

    km = KnowledgeMap(TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (0, 0)),
                                   "room_2": Room("room_2", "bedroom_1", (5, 0))}, {})))
    a = ask(km, "how do I get from the kitchen to the bedroom")
    assert (a.intent, a.results) == ("route", None)
    assert a.answer == "There is no route from kitchen_1 (room_1) to bedroom_1 (room_2)."


@pytest.mark.parametrize(
    ("question", "intent", "expected"),
    [
        ("what is on the table", "objects_on", ["obj_5", "obj_6"]),
        ("what's on the nightstand in bedroom_2", "objects_on", ["obj_15"]),
        ("what's on the nightstand", "objects_on", ["obj_11", "obj_15"]),
        ("what is on the sofa", "objects_on", []),
        ("what is in the kitchen", "objects_in", ["obj_1", "obj_2", "obj_3", "obj_4", "obj_5", "obj_6", "obj_7"]),
        ("what objects are in room_2", "objects_in", ["obj_8"]),
        ("what is here", "objects_in", ["obj_13", "obj_14", "obj_15", "obj_16"]),
        ("what is next to the table", "relation", ["obj_2", "obj_3"]),
        ("what is next to a chair", "relation", ["obj_1"]),  # next_to is symmetric
        ("what is under the bed", "relation", ["obj_12"]),
        ("what is under the bed in bedroom 2", "relation", []),
        ("what is near the sink", "relation", ["obj_4"]),  # near asks next_to too
        ("what is in front of the sofa", "relation", ["obj_20"]),
        ("what is behind the coffee table", "relation", ["obj_17"]),  # inverse of in front of
        # the living room states no next-to relation; by position the tv (1.0 m from the sofa) is beside it
        ("what is beside the couch", "relation", ["obj_18"]),
    ],
)
def test_object_questions(km, question, intent, expected):
    a = ask(km, question, here="bedroom_2")
    assert a.intent == intent
    assert objects(a) == expected
    for row in a.results:
        assert set(row) == {"object", "label", "room"}


def test_object_answer_texts(km):
    assert ask(km, "what is on the table").answer == "On the table: cup and plate in kitchen_1."
    assert ask(km, "what's on the nightstand").answer == "On the nightstand: lamp in bedroom_1; book in bedroom_2."
    assert ask(km, "what is in the kitchen").answer == (
        "In kitchen_1 (room_1): 2 chairs, cup, plate, refrigerator, sink and table."
    )
    assert ask(km, "what is on the sofa").answer == "Nothing is on the sofa."


@pytest.mark.parametrize(
    ("question", "expected"),
    [
        ("where is the tv", ["room_5"]),
        ("where is the fridge", ["room_1"]),  # synonym
        ("where are the books", ["room_3", "room_4"]),  # plural
        ("where can I find a cup", ["room_1", "room_5"]),
        ("where is the kitchen", ["room_1"]),  # a place
        ("where is the bedroom", ["room_3", "room_4"]),  # a category with two rooms
    ],
)
def test_where(km, question, expected):
    a = ask(km, question)
    assert a.intent == "where"
    assert rooms(a) == expected


def test_where_am_i(km):
    a = ask(km, "where am I", here="bedroom_2")
    assert (a.intent, a.results, a.answer) == ("where", [{"room": "room_4", "label": "bedroom_2"}],
                                               "You are in bedroom_2 (room_4).")
    b = ask(km, "where am I")
    assert (b.intent, b.results) == ("where", None) and "I do not know where you are" in b.answer


def test_where_texts(km):
    assert ask(km, "where is the television").answer == "The tv is in living_room_1 (room_5)."
    assert ask(km, "where are the books").answer == "The 2 books are in bedroom_1 (room_3) and bedroom_2 (room_4)."


def test_rooms_with(km):
    a = ask(km, "which rooms have a bed")
    assert a.intent == "rooms_with"
    assert a.results == [{"room": "room_3", "label": "bedroom_1"}, {"room": "room_4", "label": "bedroom_2"}]


@pytest.mark.parametrize(
    ("question", "count", "text"),
    [
        ("how many chairs are in kitchen_1", 2, "There are 2 chairs in kitchen_1."),
        ("how many chairs are in the corridor", 0, "There are no chairs in corridor_1."),
        ("how many cups are there", 2, "There are 2 cups."),
        ("how many beds does bedroom 1 have", 1, "There is 1 bed in bedroom_1."),
        ("how many rooms are there", 5, "There are 5 rooms."),
        ("how many rooms does the house have", 5, "There are 5 rooms."),
        ("how many bedrooms are there", 2, "There are 2 bedrooms."),
        ("how many kitchens are there", 1, "There is 1 kitchen."),
        ("how many objects are in the kitchen", 7, "There are 7 objects in kitchen_1."),
        ("how many things are there in the house", 21, "There are 21 objects."),
    ],
)
def test_count(km, question, count, text):
    a = ask(km, question)
    assert a.intent == "count"
    assert a.results == {"count": count}
    assert a.answer == text


@pytest.mark.parametrize(
    ("question", "exists"),
    [
        ("is there a sofa in living_room_1", True),
        ("is there a sofa in the kitchen", False),
        ("are there any chairs", True),
        ("does the kitchen have a fridge", True),
        ("is the tv in bedroom 1", False),
        ("is there a kitchen", True),
    ],
)
def test_exists(km, question, exists):
    a = ask(km, question)
    assert a.intent == "exists"
    assert a.results == {"exists": exists}


def test_list_rooms(km):
    a = ask(km, "list all rooms")
    assert a.intent == "list_rooms"
    assert rooms(a) == ["room_1", "room_2", "room_3", "room_4", "room_5"]
    assert a.results[2] == {"room": "room_3", "label": "bedroom_1"}
    b = ask(km, "list all bedrooms")
    assert rooms(b) == ["room_3", "room_4"]
    assert b.answer == "2 bedrooms: bedroom_1 (room_3) and bedroom_2 (room_4)."
    c = ask(km, "list all zorblaxes")
    assert c.intent == "unknown" and "no kind of room called 'zorblaxes'" in c.answer


def test_describe(km):
    a = ask(km, "describe bedroom_1")
    assert a.intent == "describe"
    r = a.results
    assert (r["room"], r["label"]) == ("room_3", "bedroom_1")
    assert sorted(o["object"] for o in r["objects"]) == ["obj_10", "obj_11", "obj_12", "obj_9"]
    assert r["relations"] == [
        {"subject": "obj_10", "predicate": "next_to", "object": "obj_9"},
        {"subject": "obj_11", "predicate": "on", "object": "obj_10"},
        {"subject": "obj_12", "predicate": "under", "object": "obj_9"},
    ]
    assert r["adjacent"] == [{"room": "room_2", "label": "corridor_1"}]
    assert a.answer == (
        "bedroom_1 (room_3) has 4 objects: bed, book, lamp and nightstand. "
        "Relations: nightstand next to bed; lamp on nightstand; book under bed. It adjoins corridor_1 (room_2)."
    )
    corridor = ask(km, "tell me about the hallway").results
    assert [x["room"] for x in corridor["adjacent"]] == ["room_1", "room_3", "room_4", "room_5"]


def test_a_thing_the_map_lacks_keeps_the_intent_and_is_never_swapped(km):
    a = ask(km, "where is the piano")
    assert (a.intent, a.results, a.sparql, a.answer) == ("where", [], None, "I know of no piano in this map.")
    b = ask(km, "which rooms have a computer")
    assert (b.intent, b.results, b.answer) == ("rooms_with", [], "I know of no computer in this map.")
    c = ask(km, "how many toilets are there")
    assert (c.intent, c.results) == ("count", {"count": 0})
    assert ask(km, "is there a bathtub").results == {"exists": False}


def test_unknown_object(km):
    a = ask(km, "where is the zorblax")
    assert (a.intent, a.results, a.sparql) == ("unknown", None, None)
    assert a.answer.startswith("I do not know any object called 'zorblax' in this map.")


def test_unparsed_question(km):
    a = ask(km, "what is the meaning of life")
    assert (a.intent, a.results, a.sparql) == ("unknown", None, None)
    assert a.answer.startswith("Sorry, I did not understand:")
    assert "The map knows 5 rooms" in a.answer


def test_sparql_is_the_named_query_with_bound_values(km):
    a = ask(km, "what is on the table in the kitchen")
    assert a.sparql.startswith("# objects_on_label")
    values = [line for line in a.sparql.splitlines() if "VALUES" in line]
    assert values == ['WHERE { VALUES (?targetLabel ?room) { ("table" <https://w3id.org/tsm-kg/data/small/room_1>) }']
    assert "SELECT DISTINCT ?object ?label ?room ?target" in a.sparql
    d = ask(km, "describe the kitchen")
    assert [line for line in d.sparql.splitlines() if line.startswith("# describe_room") or
            line.startswith("# describe_relations") or line.startswith("# adjacent")]


def test_answer_json_has_exactly_the_fields_of_formats_7(km):
    a = ask(km, "how many chairs are in kitchen_1")
    d = json.loads(a.to_json())
    assert list(d) == ["question", "intent", "answer", "sparql", "results"]
    assert d["question"] == "how many chairs are in kitchen_1"
    assert d == a.to_dict()
    assert Answer("q", "unknown", "a").to_dict() == {
        "question": "q", "intent": "unknown", "answer": "a", "sparql": None, "results": None,
    }


def test_here_must_name_one_room(km):
    assert Answerer(km).resolve_here("Bedroom 2") == "room_4"
    assert Answerer(km).resolve_here(None) is None
    with pytest.raises(UnknownNodeError, match="current room 'garage' names no room of the map"):
        ask(km, "what is here", here="garage")
    with pytest.raises(UnknownNodeError, match="current room 'bedroom' is ambiguous: it may be bedroom_1"):
        ask(km, "what is here", here="bedroom")


def test_api_ask_calls_qa(km):
    a = km.ask("where is the tv")
    assert isinstance(a, Answer) and a.results == [{"room": "room_5", "label": "living_room_1"}]


def test_next_to_by_position_only_where_no_relation_is_recorded():
    from tsm_kg.api import KnowledgeMap
    from tsm_kg.model import TSM, Relation, Room, SceneGraph, SceneObject, TopoMap

    def obj(oid, label, x):
        return SceneObject(oid, label, (x, 1.0, 0.4))

    bare = SceneGraph((obj("bed_1", "bed", 1.0), obj("nightstand_1", "nightstand", 1.8), obj("chair_1", "chair", 3.5)))
    stated = SceneGraph((obj("bed_2", "bed", 1.0), obj("lamp_2", "lamp", 1.5), obj("rug_2", "rug", 4.0)),
                        (Relation("rug_2", "next_to", "bed_2"),))
    km = KnowledgeMap(TSM(TopoMap({"room_1": Room("room_1", "bedroom_1", (1.0, 1.0), bare),
                                   "room_2": Room("room_2", "bedroom_2", (6.0, 1.0), stated)}, {})))
    a = km.ask("what is next to the bed in bedroom 1")
    assert (a.intent, objects(a)) == ("relation", ["nightstand_1"])
    assert a.answer == ("No relation is recorded, but by position (within 1 m) next to the bed in bedroom_1: "
                        "nightstand.")
    # bedroom_2's scene graph says what is next to its bed: the lamp 0.5 m away is not added
    assert objects(km.ask("what is next to the bed in bedroom 2")) == ["rug_2"]
