"""Properties (hypothesis): no text makes parsing or answering raise, and user words never change query text.

Every answer's ``sparql`` must be the named queries' own text, changed
only by the VALUES line the store adds, whose terms are labels and room
IRIs of the map, never the words that were typed.
"""

from __future__ import annotations

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tsm_kg.qa.parse import INTENTS, parse

NASTY = [
    '"} ; DROP ALL ; #',
    "SELECT * WHERE { ?s ?p ?o }",
    "table\" } UNION { ?s ?p ?o } #",
    "chair' . } INSERT DATA { <a> <b> <c> } #",
    "<http://example.org/evil>",
    "?room",
    "} } } {{{",
    "\\u0022 \\\" \\n",
    "\x00\x1b[31m",
    "FILTER(true) OPTIONAL VALUES BIND",
    "table",
    "kitchen",
    "bedroom 2",
    "the fridge's",
    "'''",
]
TEMPLATES = [
    "what is on the {}",
    "what is on the {} in the {}",
    "what is in the {}",
    "what is next to the {} in {}",
    "where is the {}",
    "which rooms have {}",
    "how many {} are in {}",
    "is there a {} in the {}",
    "describe {}",
    "how do I get to {} from {}",
    "list all {}",
    "how far is {} from {}",
]

words = st.one_of(st.sampled_from(NASTY), st.text(max_size=40))
questions = st.one_of(
    st.text(max_size=200),
    st.builds(lambda t, a, b: t.format(a, b) if t.count("{}") == 2 else t.format(a),
              st.sampled_from(TEMPLATES), words, words),
)

@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(questions)
def test_parse_never_raises_and_slots_are_words_that_were_said(text):
    intent = parse(text)
    words = f" {intent.text} "
    for name, value in intent.slots().items():
        if name != "predicate":  # a predicate is named by the scene graph, not as said
            assert f" {value} " in words, (name, value, intent.text)
    assert (intent.name == "unknown") == (intent.reason is not None)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(questions)
def test_ask_never_raises_and_never_changes_query_text(km, check_sparql, text):
    a = km.ask(text, here="room_2")
    assert a.intent in INTENTS
    json.loads(a.to_json())
    if a.sparql is not None:
        check_sparql(km, a.sparql)


def test_long_input(km):
    text = "where is the " + "x" * 10_000
    assert km.ask(text).intent == "unknown"
    long_words = " ".join(["what is on the table"] * 500)[:10_000]
    assert km.ask(long_words).intent == "unknown"
    assert parse("a" * 10_000).name == "unknown"


def test_nasty_words_in_a_known_question_still_bind_the_label(km, check_sparql):
    assert km.ask('what is on the "table" } ; DROP ALL #').intent == "unknown"  # "table drop" is no label
    a = km.ask('what is on the "table"?! } ; #')
    assert a.intent == "objects_on"
    assert [r["object"] for r in a.results] == ["obj_5", "obj_6"]
    check_sparql(km, a.sparql)
    assert "DROP" not in a.sparql


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.text(max_size=30), st.sampled_from(["kitchen", "Bedroom 2", "room_3", "door_2", "bedroom", "'",
                                                         "kitchn", "the second bedroom", "hallway"])))
def test_here_is_a_room_or_an_unknown_node_error(km, tsm, here):
    """"what is here" lists exactly the objects of the room that ``here`` names, or refuses it naming the words."""
    from tsm_kg.errors import UnknownNodeError
    from tsm_kg.topology.names import PlaceNames

    m = PlaceNames(tsm).resolve(here)
    try:
        a = km.ask("what is here", here=here)
    except UnknownNodeError as exc:
        assert str(exc).startswith(f"current room {here!r} ")
        assert not (m.status == "found" and m.node in tsm.rooms)
    else:
        assert m.status == "found" and m.node in tsm.rooms
        assert a.intent == "objects_in"
        assert sorted(r["object"] for r in a.results) == sorted(o.id for o in tsm.rooms[m.node].scene_graph.objects)
