"""The change questions of a map that lives (issue 16, FORMATS.md 7 and 10): grammar, times, answers, held back.

The map is ``make_living_flat`` (tests/conftest.py): the cup moved from bedroom_1 to kitchen_1, a lamp is
new in corridor_1, the bedroom's lamp is gone, all found by the recording at T2 (2024-12-16 22:00:00.3 UTC);
the first recording was at T1, a day before.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import pytest

from tsm_kg.errors import QuestionError
from tsm_kg.qa import when
from tsm_kg.qa.parse import normalise, parse

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from conftest import T1, T2, make_flat, make_living_flat  # noqa: E402

HELD_BACK = Path(__file__).resolve().parents[1] / "data" / "changes_heldback.jsonl"
EMPTY = {"moved": [], "added": [], "removed": []}
CUP_MOVE = {"object": "obj_2", "label": "cup", "from_room": "room_3", "to_room": "room_1",
            "from": [5.2, 6.1, 0.62], "to": [1.1, 2.0, 0.8]}
NEW_LAMP = {"object": "obj_8", "label": "lamp", "room": "room_2", "position": [5.0, 2.5, 0.9]}
GONE_LAMP = {"object": "obj_10", "label": "lamp", "room": "room_3", "position": [4.0, 6.0, 0.5]}


@pytest.fixture(scope="module")
def living_km():
    from tsm_kg.api import KnowledgeMap

    return KnowledgeMap(make_living_flat())


# --------------------------------------------------------------------------- the grammar


def test_the_grammar_has_no_conflict_resolved_silently():
    """LALR resolves a shift/reduce conflict as a shift and only logs it: a rule would then never match."""
    from lark import Lark, logger

    from tsm_kg.resources import data_file

    records: list[str] = []

    class Keep(logging.Handler):
        def emit(self, record):
            records.append(record.getMessage())

    handler, level = Keep(), logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)
    try:
        Lark(data_file("grammar", "question.lark").read_text(encoding="utf-8"), parser="lalr", lexer="contextual",
             debug=True, maybe_placeholders=False)
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
    assert [r for r in records if "conflict" in r.lower()] == []


@pytest.mark.parametrize("question, intent, slots", [
    ("What changed in the kitchen?", "changes", {"room": "kitchen"}),
    ("what's gone from the living room since last week", "changes",
     {"room": "living room", "change": "removed", "since": "last week"}),
    ("Has the sofa moved since 2024-12-16T09:30:00Z?", "changes",
     {"object": "sofa", "change": "moved", "since": "2024_12_16t09_30_00z"}),
    ("anything new in bedroom_2 in the past 3 days", "changes", {"room": "bedroom_2", "change": "added",
                                                                  "since": "last 3 days"}),
    ("When did you last see the TV?", "last_seen", {"object": "tv"}),
    ("where was the tv stand last seen", "last_seen", {"object": "tv stand"}),
    # the questions of the other intents keep their meaning beside the new rules
    ("what is on the table", "objects_on", {"object": "table"}),
    ("what is the book on", "relation", {"subject": "book", "predicate": "on"}),
    ("where is the cup", "where", {"object": "cup"}),
    ("what does the kitchen have", "objects_in", {"room": "kitchen"}),
])
def test_change_questions_parse(question, intent, slots):
    got = parse(question)
    assert (got.name, got.slots()) == (intent, slots)


def test_an_iso_date_stays_one_word():
    assert normalise("since 2024-12-16 09:30") == "since 2024_12_16t09_30"
    assert normalise("since 2024-12-16T09:30:00.25Z!") == "since 2024_12_16t09_30_00z"


# --------------------------------------------------------------------------- times


@pytest.mark.parametrize("words, expected", [
    ("yesterday", 1734220800.0),                 # 2024-12-15 00:00 UTC
    ("today", 1734307200.0),
    ("last week", T2 - 7 * 86400),
    ("last 3 days", T2 - 3 * 86400),
    ("last two hours", T2 - 7200),
    ("couple of days ago", T2 - 2 * 86400),
    ("monday", 1734307200.0),                    # 2024-12-16 was a Monday
    ("sunday", 1734220800.0),
    ("2024_12_16", 1734307200.0),
    ("2024_12_16t09_30_00z", 1734341400.0),
    ("16 december 2024", 1734307200.0),
    ("dec 15th", 1734220800.0),                  # the latest recording's year
    ("last visit", None),
])
def test_since(words, expected):
    assert when.since(words, T2) == expected


@pytest.mark.parametrize("words", ["purple", "2024_13_40", "last blue moons", "31 february 2024"])
def test_since_rejects_what_is_no_time(words):
    with pytest.raises(QuestionError, match="time|no date"):
        when.since(words, T2)


# --------------------------------------------------------------------------- answers


@pytest.mark.parametrize("question, results", [
    ("what changed in the kitchen", {**EMPTY, "moved": [CUP_MOVE]}),
    ("what changed in bedroom 1", {**EMPTY, "moved": [CUP_MOVE], "removed": [GONE_LAMP]}),
    ("what is new in the corridor", {**EMPTY, "added": [NEW_LAMP]}),
    ("what's gone from the bedroom", {**EMPTY, "removed": [GONE_LAMP]}),
    ("what's gone from the kitchen", EMPTY),
    ("has the cup moved", {**EMPTY, "moved": [CUP_MOVE]}),
    ("has the bed moved", EMPTY),
    ("what moved since yesterday", {**EMPTY, "moved": [CUP_MOVE]}),
    ("what changed since 2024-12-16", {"moved": [CUP_MOVE], "added": [NEW_LAMP], "removed": [GONE_LAMP]}),
    ("what moved since 2024-12-17", EMPTY),
    ("what moved since the last visit", {**EMPTY, "moved": [CUP_MOVE]}),
])
def test_change_answers(living_km, check_sparql, question, results):
    a = living_km.ask(question)
    assert (a.intent, a.results) == ("changes", results)
    check_sparql(living_km, a.sparql)


def test_change_answers_say_what_and_when(living_km):
    assert living_km.ask("what's gone from the bedroom").answer == (
        "At the latest recording (2024-12-16 22:00 UTC) in bedroom_1: the lamp (obj_10) is gone from bedroom_1.")
    assert living_km.ask("has the cup moved").answer == (
        "Yes: the cup (obj_2) moved from bedroom_1 to kitchen_1 (5.8 m), since the first recording "
        "(2024-12-15 21:00 UTC).")
    assert living_km.ask("has the bed moved").answer.startswith("No, I have seen no bed move since")


@pytest.mark.parametrize("question, results, words", [
    ("where did you last see the cup", {"object": "obj_2", "room": "room_1", "time": T2}, "moved there"),
    ("when did you last see the picture", {"object": "obj_11", "room": "room_3", "time": T1}, "2024-12-15 22:00"),
    # the latest of two lamps; the other is named too, with its empty place
    ("where was the lamp last seen", {"object": "obj_8", "room": "room_2", "time": T2}, "obj_10 in bedroom_1"),
    ("when did you last see the table", {"object": "obj_7", "room": "room_2", "time": T2}, "2024-12-16 22:00"),
])
def test_last_seen_answers(living_km, check_sparql, question, results, words):
    a = living_km.ask(question)
    assert (a.intent, a.results) == ("last_seen", results)
    assert words in a.answer
    check_sparql(living_km, a.sparql)


def test_a_map_never_updated_has_no_history():
    from tsm_kg.api import KnowledgeMap

    km = KnowledgeMap(make_flat())
    a = km.ask("what changed in the kitchen")
    assert (a.intent, a.results) == ("changes", EMPTY)
    assert "never updated" in a.answer
    seen = km.ask("where did you last see the cup")
    assert seen.results == {"object": "obj_2", "room": "room_1", "time": None}
    assert "keeps no times" in seen.answer


def test_what_the_map_lacks_and_what_is_no_time(living_km):
    a = living_km.ask("has the piano moved")
    assert (a.intent, a.results) == ("changes", EMPTY) and "piano" in a.answer
    assert living_km.ask("where did you last see the piano").results is None
    bad = living_km.ask("what moved since purple")
    assert (bad.intent, bad.results) == ("unknown", None) and "'purple'" in bad.answer
    assert living_km.ask("what changed in the garage").results == EMPTY


def test_json_answers_follow_formats_7(living_km):
    line = json.loads(living_km.ask("what is new in the corridor").to_json())
    assert list(line) == ["question", "intent", "answer", "sparql", "results"]
    assert list(line["results"]) == ["moved", "added", "removed"]
    assert list(line["results"]["added"][0]) == ["object", "label", "room", "position"]


# --------------------------------------------------------------------------- held back


def right(item, answer) -> bool:
    """The held-back item's expectation: the intent, and the ids of each change list or the last sighting."""
    if answer.intent != item["intent"]:
        return False
    e, r = item["expect"], answer.results
    if item["intent"] == "last_seen":
        return isinstance(r, dict) and [r.get("object"), r.get("room")] == e["last_seen"]
    if not isinstance(r, dict) or set(r) != {"moved", "added", "removed"}:
        return False
    return all({x["object"] for x in r[k]} == set(e.get(k, [])) for k in ("moved", "added", "removed"))


def test_right_checks_what_it_should():
    class A:
        def __init__(self, intent, results):
            self.intent, self.results = intent, results

    item = {"intent": "changes", "expect": {"moved": ["obj_2"]}}
    assert right(item, A("changes", {**EMPTY, "moved": [CUP_MOVE]}))
    assert not right(item, A("changes", {**EMPTY, "moved": [CUP_MOVE], "added": [NEW_LAMP]}))
    assert not right(item, A("changes", EMPTY))
    assert not right(item, A("where", {**EMPTY, "moved": [CUP_MOVE]}))
    assert right({"intent": "last_seen", "expect": {"last_seen": ["obj_2", "room_1"]}},
                 A("last_seen", {"object": "obj_2", "room": "room_1", "time": T2}))


def test_held_back_change_questions(living_km):
    """Written before the change rules of the grammar and never tuned against; the figure is printed."""
    items = [json.loads(line) for line in HELD_BACK.read_text(encoding="utf-8").splitlines() if line.strip()]
    wrong = [item["q"] for item in items if not right(item, living_km.ask(item["q"]))]
    print(f"\nheld-back change questions: {len(items) - len(wrong)}/{len(items)} right; wrong: {wrong}")
    assert len(items) >= 25
    assert (len(items) - len(wrong)) / len(items) >= HELD_BACK_TARGET


#: The first run read all 26 right; one rule was then taken out ("where did I leave my cup" is the qa area's
#: where question, in its own held-back set), so 25 of 26 are; the target leaves room for one more miss.
HELD_BACK_TARGET = 0.9


def test_the_bank_keeps_clear_of_the_held_back_change_questions():
    from tsm_kg.qa import bank

    held = {normalise(json.loads(line)["q"]) for line in HELD_BACK.read_text(encoding="utf-8").splitlines()}
    assert [e.question for e in bank.load() if normalise(e.question) in held] == []
