"""The named-query catalogue on the fixture map: every query's exact rows, bindings, errors, many maps."""

from __future__ import annotations

import pytest
from pyoxigraph import Literal, NamedNode, Store

from tsm_kg.errors import QueryError, UnknownNodeError
from tsm_kg.kg.store import TsmStore, inject_values, is_ask, named_query, python_value, query_names
from tsm_kg.io.rdf.vocab import NS, TSM
from tsm_kg.model import TSM as TsmModel
from tsm_kg.resources import data_dir

CATALOGUE = {
    "list_rooms", "count_rooms", "objects_in", "objects_on", "objects_on_label", "relation", "where",
    "rooms_with", "count_objects", "exists", "describe_room", "describe_relations", "adjacent", "labels",
    "room_labels",
}


def short(term):
    """Data IRIs -> ids, ontology IRIs -> 'tsm:x', literals -> python values."""
    if isinstance(term, NamedNode):
        v = term.value
        if v.startswith(NS):
            return "tsm:" + v[len(NS):]
        return v.rsplit("/", 1)[1]
    return python_value(term)


def rows(store, name, **bindings):
    result = store.select(name, **bindings)
    return [tuple(short(r[k]) for k in r) for r in result]


def test_catalogue_is_complete():
    assert CATALOGUE <= set(query_names())


@pytest.mark.parametrize("name", sorted(p.stem for p in data_dir("queries").glob("*.rq")))
def test_every_query_file_parses_and_documents_itself(name, flat_store):
    text = named_query(name)
    for heading in ("# Inputs:", "# Outputs:", "# Reasoning:"):
        assert heading in text, f"{name}.rq lacks {heading}"
    # Parsing: run it with no bindings on an empty store (pyoxigraph parses before evaluating).
    Store().query(text)


RULE_FILES = sorted((data_dir("queries") / "rules").glob("*.ru"))


def test_the_rule_files_are_there():
    # the parse test below is parametrised over the glob: an empty glob must fail here, not pass there
    assert [p.name for p in RULE_FILES] == [
        "01_in_located.ru", "02_on_chain.ru", "03_transitive_located_in.ru", "04_inverse_contains.ru",
        "05_symmetric.ru", "06_inverse_relations.ru", "07_related_to.ru", "08_door_adjacency.ru"]


@pytest.mark.parametrize("path", RULE_FILES, ids=lambda p: p.stem)
def test_every_rule_file_parses(path):
    Store().update(path.read_text(encoding="utf-8"))


def test_list_rooms(flat_store):
    assert rows(flat_store, "list_rooms") == [("room_3", "bedroom_1"), ("room_2", "corridor_1"), ("room_1", "kitchen_1")]


def test_count_rooms(flat_store):
    assert rows(flat_store, "count_rooms") == [(3,)]
    assert rows(flat_store, "count_rooms", category="kitchen") == [(1,)]
    assert rows(flat_store, "count_rooms", category="garage") == [(0,)]


def test_objects_in_includes_objects_on_and_in_other_objects(flat_store):
    assert rows(flat_store, "objects_in", room="room_1") == [
        ("obj_5", "apple", "room_1"), ("obj_4", "box", "room_1"), ("obj_3", "chair", "room_1"),
        ("obj_2", "cup", "room_1"), ("obj_1", "table", "room_1"), ("obj_6", "théière", "room_1"),
    ]


def test_room_by_label(flat_store):
    assert rows(flat_store, "adjacent", room="kitchen_1") == rows(flat_store, "adjacent", room="room_1")


def test_objects_on(flat_store):
    assert rows(flat_store, "objects_on", target="obj_1") == [("obj_2", "cup", "room_1"), ("obj_6", "théière", "room_1")]
    assert rows(flat_store, "objects_on", target="obj_9") == []


def test_objects_on_label(flat_store):
    assert rows(flat_store, "objects_on_label", targetLabel="table") == [
        ("obj_2", "cup", "room_1", "obj_1"), ("obj_6", "théière", "room_1", "obj_1"), ("obj_8", "lamp", "room_2", "obj_7"),
    ]
    assert rows(flat_store, "objects_on_label", targetLabel="table", room="room_2") == [("obj_8", "lamp", "room_2", "obj_7")]


def test_relation_uses_symmetry_inverses_and_the_generic_property(flat_store):
    assert rows(flat_store, "relation", predicate="next_to", targetLabel="table") == [("obj_3", "chair", "room_1", "obj_1")]
    # symmetric: the table is next to the chair although only chair next_to table was stated
    assert rows(flat_store, "relation", predicate="next to", targetLabel="chair") == [("obj_1", "table", "room_1", "obj_3")]
    assert rows(flat_store, "relation", predicate="under", targetLabel="table") == [("obj_4", "box", "room_1", "obj_1")]
    # inverse: picture above bed gives bed below picture
    assert rows(flat_store, "relation", predicate="below", targetLabel="picture") == [("obj_9", "bed", "room_3", "obj_11")]
    # relatedTo covers a predicate name without a property ("leaning against") and every named one
    assert rows(flat_store, "relation", predicate="related_to", targetLabel="bed", room="room_3") == [
        ("obj_10", "lamp", "room_3", "obj_9"), ("obj_11", "picture", "room_3", "obj_9"),
    ]
    assert rows(flat_store, "relation", predicate=TSM.on, targetLabel="table", room="room_2") == [
        ("obj_8", "lamp", "room_2", "obj_7"),
    ]


def test_where(flat_store):
    assert rows(flat_store, "where", label="lamp") == [("obj_10", "room_3", "bedroom_1"), ("obj_8", "room_2", "corridor_1")]
    assert rows(flat_store, "where", label="sofa") == []


def test_rooms_with(flat_store):
    assert rows(flat_store, "rooms_with", label="table") == [("room_2", "corridor_1"), ("room_1", "kitchen_1")]


def test_count_objects(flat_store):
    assert rows(flat_store, "count_objects", label="lamp") == [(2,)]
    assert rows(flat_store, "count_objects", label="lamp", room="room_2") == [(1,)]
    assert rows(flat_store, "count_objects", label="lamp", room="room_1") == [(0,)]


def test_exists(flat_store):
    assert flat_store.ask("exists", label="bed") is True
    assert flat_store.ask("exists", label="bed", room="room_1") is False
    assert flat_store.ask("exists", label="apple", room="room_1") is True


def test_describe_room(flat_store):
    assert rows(flat_store, "describe_room", room="room_3") == [("obj_9", "bed"), ("obj_10", "lamp"), ("obj_11", "picture")]


def test_describe_relations_as_stated(flat_store):
    assert rows(flat_store, "describe_relations", room="room_3") == [
        ("obj_10", "lamp", "leaning against", "obj_9", "bed", 0.4),
        ("obj_11", "picture", "above", "obj_9", "bed", 0.8),
    ]
    assert [r[2] for r in rows(flat_store, "describe_relations", room="room_1")] == ["on", "next_to", "under", "in", "on"]


def test_adjacent(flat_store):
    assert rows(flat_store, "adjacent", room="room_2") == [("room_3", "bedroom_1"), ("room_1", "kitchen_1")]
    assert rows(flat_store, "adjacent", room="room_1") == [("room_2", "corridor_1")]


def test_labels(flat_store):
    assert rows(flat_store, "labels") == [
        (w,) for w in ["apple", "bed", "box", "chair", "cup", "lamp", "picture", "table", "théière"]
    ]


def test_room_labels(flat_store):
    assert rows(flat_store, "room_labels") == [
        ("room_3", "bedroom_1", "bedroom"), ("room_2", "corridor_1", "corridor"), ("room_1", "kitchen_1", "kitchen"),
    ]


def test_navigation_edges(flat_store, flat):
    got = rows(flat_store, "navigation_edges")
    assert [(r[1], r[2], r[4], r[5], r[6]) for r in got] == [
        (e.source, e.target, e.behavior.value, e.distance, e.room) for e in flat.edges
    ]
    assert got[4][3] == "tsm:CrossRoom"
    assert [r[2] for r in rows(flat_store, "navigation_edges", source="door_2")] == ["door_1", "room_3", "room_2"]


def test_query_text_shows_the_bound_terms(flat_store):
    plain = flat_store.query_text("objects_in")
    assert plain == named_query("objects_in")
    bound = flat_store.query_text("objects_in", room="room_1")
    assert "VALUES (?room) { (<https://w3id.org/tsm-kg/data/flat_7/room_1>) }" in bound
    # the text that is shown is the text that runs
    direct = flat_store.select(bound)
    assert direct == flat_store.select("objects_in", room="room_1")


def test_user_words_cannot_change_the_query(flat_store):
    evil = 'table" } UNION { ?object ?p ?o } #'
    assert flat_store.select("where", label=evil) == []
    assert flat_store.ask("exists", label="x\"}\nASK {") is False


def test_inject_values_skips_braces_in_comments_strings_and_iris():
    text = '# a { comment\nPREFIX ex: <http://e/a#b>\nSELECT ?x WHERE { ?x ex:p "{" }'
    out = inject_values(text, {__import__("pyoxigraph").Variable("x"): Literal(1)})
    assert 'WHERE { VALUES (?x) { ("1"^^<http://www.w3.org/2001/XMLSchema#integer>) }' in out
    with pytest.raises(QueryError, match="no WHERE group"):
        inject_values("SELECT * ", {__import__("pyoxigraph").Variable("x"): Literal(1)})


def test_is_ask():
    assert is_ask("exists") and not is_ask("where")
    assert is_ask("# c\nPREFIX a: <http://a/>\nBASE <http://b/>\n  ASK { }")


def test_free_text_query_and_bindings_of_python_types(flat_store):
    got = flat_store.select("SELECT ?o WHERE { ?o tsm:pointCount ?n } ORDER BY ?o", n=420)
    assert [short(r["o"]) for r in got] == ["obj_1"]
    got = flat_store.select("SELECT ?o WHERE { ?o tsm:z ?z }", z=0.1 + 0.2)
    assert [short(r["o"]) for r in got] == ["obj_1"]


def test_errors(flat_store):
    with pytest.raises(QueryError, match=r"unknown query 'objects_under'; named queries: adjacent, changes, count_objects"):
        flat_store.select("objects_under")
    with pytest.raises(QueryError, match=r"query: error at 1:\d+"):
        flat_store.select("SELECT ?x WHER { }")
    with pytest.raises(UnknownNodeError, match=r"no room 'room_9' in map 'flat_7' \(rooms: room_1, room_2, room_3\)"):
        flat_store.select("objects_in", room="room_9")
    with pytest.raises(UnknownNodeError, match=r"no object 'obj_99' in map 'flat_7'"):
        flat_store.select("objects_on", target="obj_99")
    with pytest.raises(QueryError, match=r"no ontology property for predicate 'leaning against'; known: relatedTo, on"):
        flat_store.select("relation", predicate="leaning against", targetLabel="bed")
    with pytest.raises(QueryError, match=r"cannot bind \?label to \['a'\]"):
        flat_store.select("where", label=["a"])
    with pytest.raises(QueryError, match=r"select\(\) needs a SELECT query"):
        flat_store.select("exists", label="bed")
    with pytest.raises(QueryError, match=r"ask\(\) needs an ASK query"):
        flat_store.ask("labels")


def test_many_maps_in_one_store(flat):
    other = TsmModel(flat.topo, name="flat_8")
    store = TsmStore.of(flat, other)
    assert store.names == ("flat_7", "flat_8")
    assert rows(store, "count_rooms") == [(6,)]
    assert rows(store, "count_rooms", maps=["flat_8"]) == [(3,)]
    got = store.select("where", label="bed")
    assert sorted(r["object"].value for r in got) == [
        "https://w3id.org/tsm-kg/data/flat_7/obj_9", "https://w3id.org/tsm-kg/data/flat_8/obj_9",
    ]
    with pytest.raises(QueryError, match=r"\?room = 'room_1' is an id, which needs exactly one map"):
        store.select("objects_in", room="room_1")
    assert len(store.select("objects_in", room="room_1", maps=["flat_8"])) == 6
    assert store.tsm("flat_8") == other
    with pytest.raises(QueryError, match=r"the store holds 2 maps \(flat_7, flat_8\); name one"):
        store.tsm()
    store.remove("flat_8")
    assert rows(store, "count_rooms") == [(3,)]
    with pytest.raises(UnknownNodeError, match=r"no map 'flat_8' in the store \(maps: flat_7\)"):
        store.remove("flat_8")


def test_asserted_graph_stays_clean(flat, flat_store):
    from tsm_kg.io.rdf import iris
    from tsm_kg.io.rdf.emit import emit

    asserted = set(flat_store.store.quads_for_pattern(None, None, None, iris.graph_iri("flat_7")))
    fresh = Store()
    fresh.extend(emit(flat))  # the store writes literals in canonical form
    assert asserted == set(fresh)
    inferred = list(flat_store.store.quads_for_pattern(None, None, None, iris.inferred_graph_iri("flat_7")))
    assert inferred and not {q.triple for q in inferred} & {q.triple for q in asserted}


def test_replace_a_map(flat):
    store = TsmStore.of(flat)
    n = len(store)
    store.add(flat)
    assert len(store) == n


def test_on_disk_store_reopens_with_its_maps(flat, tmp_path):
    store = TsmStore(tmp_path / "db")
    store.add(flat)
    store.flush()
    del store
    again = TsmStore(tmp_path / "db")
    assert again.names == ("flat_7",)
    assert again.tsm() == flat
    assert rows(again, "adjacent", room="room_1") == [("room_2", "corridor_1")]
