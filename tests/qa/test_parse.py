"""The question grammar: >= 150 phrasings with their intent and slots, normalisation, and failure modes."""

from __future__ import annotations

import logging

import pytest

from tsm_kg.qa.parse import INTENTS, Intent, normalise, parse, parser

# The phrasings of every intent, with their slots, are the phrase bank (tsm_kg/data/qa_bank.jsonl),
# asked one by one in tests/qa/test_bank.py. Here: the grammar itself, normalisation, failure modes.


@pytest.mark.parametrize(
    ("question", "intent", "slots"),
    [
        ("what's the best way from the kitchen to bedroom 2", "route", {"source": "kitchen", "target": "bedroom 2"}),
        ("I'm in dining_room_1, how do I get to bedroom_1?", "route", {"source": "dining_room_1", "target": "bedroom_1"}),
        ("how far do I have to walk from the kitchen to the garden", "distance", {"source": "kitchen", "target": "garden"}),
        ("how long is the walk from room_1 to room_2", "distance", {"source": "room_1", "target": "room_2"}),
        ("what have we got on the desk in bedroom_2", "objects_on", {"object": "desk", "room": "bedroom_2"}),
        ("what rooms have plants in them", "rooms_with", {"object": "plants"}),
        ("in which rooms are there chairs", "rooms_with", {"object": "chairs"}),
        ("how is the TV related to the TV stand", "relation", {"subject": "tv", "object": "tv stand"}),
        ("what's the book sitting on in bedroom 2", "relation", {"subject": "book", "predicate": "on", "room": "bedroom 2"}),
        ("what bedrooms are there", "list_rooms", {"category": "bedrooms"}),
        ("where could I cook", "where", {"purpose": "cook"}),
        ("which rooms have somewhere to hang clothes", "rooms_with", {"purpose": "hang clothes"}),
        ("is there anything to sit on in the kitchen", "exists", {"purpose": "sit", "room": "kitchen"}),
        ("how many guests can sit at the dining table", "count", {"purpose": "sit", "object": "dining table"}),
        ("take me somewhere to eat", "route", {"purpose": "eat"}),
        ("how do I get outside", "route", {"target": "outside"}),
        ("I'm hungry, how do I get to where the fridge is", "unknown", {}),  # the fallback takes the feeling off
    ],
)
def test_widened_grammar(question, intent, slots):
    got = parse(question)
    assert (got.name, got.slots(), got.via) == (intent, slots, "grammar")


def test_grammar_has_no_lalr_conflicts(caplog):
    """lark resolves shift/reduce conflicts silently as shifts; a conflict would make phrasings unreachable."""
    from lark import Lark, logger

    from tsm_kg.resources import read_text

    old = logger.level
    logger.setLevel(logging.DEBUG)
    try:
        with caplog.at_level(logging.DEBUG, logger="lark"):
            Lark(read_text("grammar", "question.lark"), parser="lalr", lexer="contextual", debug=True)
    finally:
        logger.setLevel(old)
    assert not [r for r in caplog.records if "conflict" in r.getMessage().lower()]


def test_intent_rejects_unknown_names():
    with pytest.raises(ValueError, match="unknown intent 'teleport'"):
        Intent("teleport")


def test_unknown_says_where_understanding_stopped():
    got = parse("where is the tv from the kitchen")
    assert got.reason == "I understood 'where is tv' but not what follows: 'from kitchen'"
    got = parse("what is the meaning of life")
    assert got.reason == "the question 'what is meaning of life' stops before it says what it asks"
    assert parse("how do I get to").reason == "the question 'how do i get to' stops before it says what it asks"
    assert parse("make me a sandwich").reason.startswith("the question 'make me sandwich' does not start")
    assert parse("").reason == "the question is empty"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("What's on the TABLE?", "what is on table"),
        ("Where’s the fridge?", "where is fridge"),
        ("I'm in the kitchen", "i am in kitchen"),
        ("Isn't it", "is it"),
        ("can't", "can not"),
        ("the kitchen's sink", "kitchen sink"),
        ("Café table", "cafe table"),
        ("living-room_2", "living room_2"),
        ("please, please tell me about the kitchen thanks", "tell me about kitchen"),
        ("can you tell me where the tv is", "where tv is"),
        ("what is in this room", "what is in here"),
        ("what is there here", "what is there in here"),
        ("how far is it from where I am to the kitchen", "how far is it from here to kitchen"),
        ("{ } \" ' ; -- #", ""),
    ],
)
def test_normalise(text, expected):
    assert normalise(text) == expected


def test_parser_is_built_once():
    assert parser() is parser()


def test_long_phrases_parse_into_slots():
    words = " ".join(["big"] * 300)
    got = parse(f"where is the {words} lamp")
    assert got.name == "where" and got.object == f"{words} lamp"
