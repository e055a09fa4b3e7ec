"""The one place-name resolver: its rules, and the same table of place words through all four of its users.

routes (``topology.routes.route``), the API (``KnowledgeMap.room_id`` / ``.route``), the command line
(``tsm-kg route``) and questions (``tsm-ask``) must agree on every word of :data:`PLACE_WORDS`, on
the demo house, because they all go through ``tsm_kg.topology.names``.
"""

from __future__ import annotations

import json

import pytest

from tsm_kg.errors import UnknownNodeError
from tsm_kg.model import Room, TopoMap
from tsm_kg.resources import package_file
from tsm_kg.topology.names import PlaceNames, edit_budget, key, typo_match

ASK, NONE = "ask which", "none"

# (words, here, what they name on the demo house: a node id, ASK for several, NONE for nothing)
PLACE_WORDS = [
    ("room_8", None, "room_8"),
    ("bedroom_2", None, "room_8"),
    ("Bedroom 2", None, "room_8"),
    ("bedroom two", None, "room_8"),
    ("BEDROOM-2", None, "room_8"),
    ("bedroom2", None, "room_8"),
    ("the second bedroom", None, "room_8"),
    ("bedroom number 2", None, "room_8"),
    ("the last bedroom", None, "room_8"),
    ("the first living room", None, "room_3"),
    ("2nd living room", None, "room_7"),
    ("the other bedroom", "room_6", "room_8"),
    ("the other living room", "room_7", "room_3"),
    ("kitchen", None, "room_1"),
    ("the kitchen", None, "room_1"),
    ("kitchn", None, "room_1"),
    ("livng room 2", None, "room_7"),
    ("dinning room", None, "room_2"),
    ("the garden", None, "room_5"),
    ("outside", None, "room_5"),
    ("hallway", None, "room_4"),
    ("here", "room_4", "room_4"),
    ("door_3", None, "door_3"),
    ("Door 3", None, "door_3"),
    ("lounge", None, ASK),
    ("bedroom", None, ASK),
    ("the other bedroom", "room_1", ASK),
    ("bathroom", None, NONE),
    ("upstairs", None, NONE),
    ("bedroom 3", None, NONE),
    ("the third bedroom", None, NONE),
    ("zorblax", None, NONE),
]
IDS = [f"{w}|{h}" for w, h, _ in PLACE_WORDS]


@pytest.fixture(scope="module")
def demo():
    from tsm_kg.io import tsmjson

    return tsmjson.read(package_file("demo_tsm.json"))


@pytest.fixture(scope="module")
def demo_km(demo):
    from tsm_kg.api import KnowledgeMap

    return KnowledgeMap(demo)


@pytest.mark.parametrize(("words", "here", "node"), PLACE_WORDS, ids=IDS)
def test_resolver(demo, words, here, node):
    m = PlaceNames(demo).resolve(words, here)
    if node == ASK:
        assert m.status == "ambiguous" and len(m.candidates) > 1
    elif node == NONE:
        assert m.status in ("absent", "unknown")
    else:
        assert (m.status, m.node) == ("found", node)


@pytest.mark.parametrize(("words", "here", "node"), PLACE_WORDS, ids=IDS)
def test_routes_and_api(demo, demo_km, words, here, node):
    from tsm_kg.topology.routes import resolve_node, route

    if node in (ASK, NONE):
        with pytest.raises(UnknownNodeError, match=repr(words).replace("(", r"\(")):
            resolve_node(demo, words, here=here)
        with pytest.raises(UnknownNodeError):
            demo_km.route("room_1", words, here=here)
        return
    assert resolve_node(demo, words, here=here) == node
    if here is None:
        assert route(demo, "room_1", words).nodes[-1] == node
    assert demo_km.route("room_1", words, here=here).nodes[-1] == node
    if node.startswith("room"):
        assert demo_km.room_id(words, here=here) == node


@pytest.mark.parametrize(("words", "here", "node"), [p for p in PLACE_WORDS if p[1] is None], ids=[
    i for i, p in zip(IDS, PLACE_WORDS) if p[1] is None])
def test_command_line_route(tmp_path, capsys, words, node, here):
    from tsm_kg.cli import main

    rc = main(["route", str(package_file("demo_tsm.json")), "room_1", words, "--json"])
    out, err = capsys.readouterr()
    if node in (ASK, NONE):
        assert rc == 2 and out == "" and err.startswith("tsm-kg: error: ") and err.count("\n") == 1
    else:
        assert rc == 0 and json.loads(out)["nodes"][-1] == node


@pytest.mark.parametrize(("words", "here", "node"), PLACE_WORDS, ids=IDS)
def test_questions(demo_km, words, here, node):
    start = "room_1" if here is None else here
    a = demo_km.ask(f"how do I get to {words} from {start}", here=here) if words != "here" else None
    if a is None:
        return
    if node == ASK:
        assert (a.intent, a.results) == ("route", None) and a.answer.endswith("?")
    elif node == NONE:
        assert a.results is None and ("There is no" in a.answer or "I do not know a place" in a.answer)
    else:
        assert a.intent == "route" and a.results["nodes"][-1] == node


def test_typo_rules():
    names = {"kitchen": "k", "kitchen 1": "k", "bedroom 1": "b1", "bedroom 2": "b2", "bed": "bed", "hall": "h"}
    assert typo_match("kitchn", names) == ("kitchen", "k", 1)
    assert typo_match("ktichen", names) == ("kitchen", "k", 1)  # a swap is one edit
    assert typo_match("kichn", names) is None  # two edits in a short name
    assert typo_match("bedroom 3", names) is None  # digits are never edited
    assert typo_match("bedrom 2", names) == ("bedroom 2", "b2", 1)
    assert typo_match("bad", names) is None  # three letters take no edit
    # one edit from two different names is no typo of either
    assert typo_match("hale", {"hall": "h", "hole": "x"}) is None
    assert typo_match("hale", {"hall": "h", "halls": "h"}) == ("hall", "h", 1)
    assert [edit_budget(w) for w in ("tv", "sofa", "kitchen", "bookshelf")] == [0, 1, 1, 2]


def test_ordinals_follow_label_numbers_not_ids():
    rooms = {"r9": Room("r9", "bedroom_2", (0.0, 0.0)), "r1": Room("r1", "bedroom_1", (1.0, 0.0)),
             "r5": Room("r5", "bedroom_10", (2.0, 0.0))}
    names = PlaceNames(TopoMap(rooms, {}))
    assert [names.resolve(w).node for w in ("first bedroom", "second bedroom", "third bedroom", "last bedroom")] == [
        "r1", "r9", "r5", "r5"]
    assert names.resolve("fourth bedroom").reason == "there are 3 bedrooms"


def test_messages_name_the_words_and_the_rooms(demo):
    names = PlaceNames(demo)
    with pytest.raises(UnknownNodeError, match=r"^current room 'bedroom' is ambiguous: it may be bedroom_1 \(room_6\) "
                                              r"or bedroom_2 \(room_8\)$"):
        names.require("bedroom", role="current room")
    with pytest.raises(UnknownNodeError, match=r"^no room or door named 'bedroom 3': there are 2 bedrooms \(known rooms: "
                                              r"bedroom_1, bedroom_2, corridor_1, "):
        names.require("bedroom 3")
    with pytest.raises(UnknownNodeError, match=r"^'door_2' is a door, not a room$"):
        names.require("door_2", rooms_only=True)
    assert key("Living-Room_Two") == "living room 2"
