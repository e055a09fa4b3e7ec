"""The affordance table: every purpose word reaches a real answer on the demo house, without the sentence model."""

from __future__ import annotations

import pytest

from tsm_kg.qa.purpose import AFFORDANCES, by_name, match, stem
from tsm_kg.resources import package_file
from tsm_kg.topology.names import key

# Words of the table that are no verb, asked as a person would.
NOUN_QUESTIONS = {"books": "where do we keep the books", "hungry": "I'm hungry, where should I go",
                  "seat": "where can I find a seat"}
WORDS = [(a.purpose, w) for a in AFFORDANCES for w in a.words]


@pytest.fixture(scope="module")
def demo_km():
    from tsm_kg.api import load

    return load(package_file("demo_tsm.json"))


def serving(tsm, a):
    """The rooms of the map that serve the affordance, from the model itself (the oracle)."""
    rooms = {r.id for r in tsm.rooms.values() for o in r.scene_graph.objects
             if key(o.label) in a.labels and (not a.within or key(r.category) in a.within)}
    rooms |= {r.id for r in tsm.rooms.values() if key(r.category) in a.rooms}
    return rooms


@pytest.mark.parametrize(("purpose", "word"), WORDS, ids=[f"{p}:{w}" for p, w in WORDS])
def test_every_purpose_word_reaches_a_real_answer(demo_km, purpose, word):
    question = NOUN_QUESTIONS.get(word, f"where can I {word}")
    a = demo_km.ask(question)
    want = serving(demo_km.tsm, by_name(purpose))
    assert want, f"the demo house serves no {purpose}"
    assert a.intent == "where"
    assert {r["room"] for r in a.results} == want
    assert f"To {purpose}: " in a.answer


def test_the_table_of_the_issue():
    table = {a.purpose: (a.labels, a.rooms, a.within) for a in AFFORDANCES}
    assert table["sleep"] == (("bed",), (), ())
    assert table["cook"] == (("oven", "stove"), ("kitchen",), ())
    assert table["sit"][0] == ("chair", "sofa", "armchair", "bench", "stool")
    assert table["wash dishes"][0] == ("sink",) and table["hang clothes"][0] == ("wardrobe",)
    assert table["read"][0] == ("shelf", "bookshelf") and table["work"][0] == ("desk",)
    assert table["eat"] == (("table",), (), ("dining room", "kitchen"))
    assert table["watch tv"][0] == ("tv",) and by_name("watch tv").also == ("sofa",)


def test_matching_by_words():
    assert match("wash the dishes").purpose == "wash dishes"
    assert match("do the dishes").purpose == "wash dishes"
    assert match("watch some television").purpose == "watch tv"
    assert match("hang up my clothes").purpose == "hang clothes"
    assert match("hang my coat") is None  # "hang clothes" needs both words
    assert match("fly a kite") is None
    assert [stem(w) for w in ("sitting", "cooked", "sleeps", "dishes", "ate")] == ["sit", "cook", "sleep", "dish", "eat"]


def test_purpose_questions_keep_their_intents(demo_km):
    seats = demo_km.ask("how many people can sit at the dining table")
    assert (seats.intent, seats.results) == ("count", {"count": 6})
    assert seats.answer == ("I took 'dining table' as the table in dining_room_1. "
                            "6 people can sit at the table in dining_room_1: 6 chairs.")
    outside = demo_km.ask("how many people can sit at the table outside")
    assert outside.results == {"count": 2}  # the two chairs beside it; the bench stands apart
    assert demo_km.ask("is there somewhere to sit in the corridor").results == {"exists": False}
    assert demo_km.ask("is there anywhere to sit in the garden").results == {"exists": True}
    rooms = demo_km.ask("which rooms have somewhere to hang clothes")
    assert (rooms.intent, [r["room"] for r in rooms.results]) == ("rooms_with", ["room_6"])
    route = demo_km.ask("take me somewhere to eat", here="bedroom 2")
    assert (route.intent, route.results["nodes"][-1]) == ("route", "room_2")  # a table in the dining room
    cook = demo_km.ask("where could I cook")
    assert [r["room"] for r in cook.results] == ["room_1"]
    assert cook.answer == "To cook: the oven in kitchen_1 (room_1)."


def test_the_same_questions_on_another_house(km):
    """The hand-made house of conftest.py: other rooms, other labels, other relations."""
    sleep = km.ask("where can I sleep")
    assert sorted(r["room"] for r in sleep.results) == ["room_3", "room_4"]
    seats = km.ask("how many people can sit at the kitchn table")
    assert (seats.intent, seats.results) == ("count", {"count": 2})  # the two chairs next to obj_1
    assert sorted(r["object"] for r in km.ask("what is on the kitchen table").results) == ["obj_5", "obj_6"]
    assert [r["room"] for r in km.ask("which rooms have somewhere to hang clothes").results] == ["room_4"]
    tv = km.ask("where can I watch tv")
    assert [r["room"] for r in tv.results] == ["room_5"]
    assert tv.answer == "To watch tv: the tv and the sofa in living_room_1 (room_5)."
    assert km.ask("is there somewhere to cook").results == {"exists": True}  # the kitchen itself serves cooking
    assert km.ask("how do i get to the other bedroom", here="bedroom_1").results["nodes"][-1] == "room_4"
