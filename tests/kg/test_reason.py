"""Reasoning rules: each rule's inference by hand, the fixpoint, and the same inferences from HermiT."""

from __future__ import annotations

import os

import pytest
from pyoxigraph import Literal, NamedNode, Triple

from tsm_kg.errors import QueryError, TsmError
from tsm_kg.kg import hermit as hermit_mod
from tsm_kg.kg import reason
from tsm_kg.io.rdf.vocab import NS, RDF_TYPE, TSM

D = "https://w3id.org/tsm-kg/data/fx/"


def n(name):
    return NamedNode(D + name)


def fixture_triples():
    """kitchen -door- hall. In the kitchen: a table; a cup on it (its room NOT asserted, so only the
    on-chain places it); a chair next to the table; a lamp above the table. In the hall: a box, an apple
    in the box (room not asserted), a rug behind the box, a plant near the rug."""
    t = Triple
    out = [
        t(n("kitchen"), RDF_TYPE, TSM.Room), t(n("kitchen"), TSM.category, Literal("kitchen")),
        t(n("hall"), RDF_TYPE, TSM.Room), t(n("hall"), TSM.category, Literal("hall")),
        t(n("door"), RDF_TYPE, TSM.Door), t(n("door"), TSM.firstRoom, n("kitchen")), t(n("door"), TSM.secondRoom, n("hall")),
        t(n("table"), TSM.locatedIn, n("kitchen")),
        t(n("cup"), TSM.on, n("table")),
        t(n("chair"), TSM.nextTo, n("table")), t(n("chair"), TSM.locatedIn, n("kitchen")),
        t(n("lamp"), TSM.above, n("table")), t(n("lamp"), TSM.locatedIn, n("kitchen")),
        t(n("box"), TSM.locatedIn, n("hall")),
        t(n("apple"), TSM["in"], n("box")),
        t(n("rug"), TSM.behind, n("box")), t(n("rug"), TSM.locatedIn, n("hall")),
        t(n("plant"), TSM.near, n("rug")), t(n("plant"), TSM.locatedIn, n("hall")),
    ]
    for obj in ("table", "cup", "chair", "lamp", "box", "apple", "rug", "plant"):
        out.append(t(n(obj), RDF_TYPE, TSM.SceneObject))
    return out


def short(triples):
    def s(term):
        v = term.value
        return v[len(D):] if v.startswith(D) else v[len(NS):]

    return {(s(t.subject), s(t.predicate), s(t.object)) for t in triples}


def run(*names):
    inferred, counts, rounds = reason.infer_triples(fixture_triples(), names or None)
    return short(inferred), counts, rounds


# --------------------------------------------------------------------------- each rule by hand


def test_rule_in_located():
    got, counts, _ = run("in_located")
    assert got == {("apple", "locatedIn", "box")}
    assert counts == {"in_located": 1}


def test_rule_on_chain():
    got, _, _ = run("on_chain")
    assert got == {("cup", "locatedIn", "kitchen")}


def test_rule_transitive_located_in_needs_in_first():
    assert run("transitive_located_in")[0] == set()
    got, counts, rounds = run("in_located", "transitive_located_in")
    assert got == {("apple", "locatedIn", "box"), ("apple", "locatedIn", "hall")}
    assert counts == {"in_located": 1, "transitive_located_in": 1}
    assert rounds == 2  # the second round adds nothing: the fixpoint


def test_rule_inverse_contains():
    got, _, _ = run("inverse_contains")
    assert got == {
        ("kitchen", "contains", "table"), ("kitchen", "contains", "chair"), ("kitchen", "contains", "lamp"),
        ("hall", "contains", "box"), ("hall", "contains", "rug"), ("hall", "contains", "plant"),
    }


def test_rule_symmetric():
    got, _, _ = run("symmetric")
    assert got == {("table", "nextTo", "chair"), ("rug", "near", "plant")}


def test_rule_inverse_relations():
    got, _, _ = run("inverse_relations")
    assert got == {("table", "below", "lamp"), ("box", "inFrontOf", "rug")}


def test_rule_related_to():
    got, _, _ = run("related_to")
    assert got == {
        ("cup", "relatedTo", "table"), ("chair", "relatedTo", "table"), ("lamp", "relatedTo", "table"),
        ("apple", "relatedTo", "box"), ("rug", "relatedTo", "box"), ("plant", "relatedTo", "rug"),
    }


def test_rule_door_adjacency():
    got, _, _ = run("door_adjacency")
    assert got == {
        ("door", "connects", "kitchen"), ("door", "connects", "hall"),
        ("kitchen", "connectedBy", "door"), ("hall", "connectedBy", "door"),
        ("kitchen", "isFirstRoomOf", "door"),
        ("kitchen", "adjacentTo", "hall"), ("hall", "adjacentTo", "kitchen"),
    }


def test_all_rules_to_fixpoint():
    got, counts, rounds = run()
    assert {("cup", "locatedIn", "kitchen"), ("kitchen", "contains", "cup"), ("apple", "locatedIn", "hall"),
            ("hall", "contains", "apple"), ("table", "relatedTo", "lamp"), ("box", "relatedTo", "rug")} <= got
    assert sum(counts.values()) == len(got)
    assert rounds >= 2
    again, _, _ = reason.infer_triples(fixture_triples() + [Triple(*(NamedNode(D + x) if i != 1 else NamedNode(NS + x)
                                                                     for i, x in enumerate(t))) for t in got])
    assert again == []  # a fixpoint: nothing more follows


def test_infer_on_a_tsm_puts_quads_in_the_inferred_graph(flat):
    inf = reason.infer(flat)
    assert {q.graph_name.value for q in inf.quads} == {"https://w3id.org/tsm-kg/graph/flat_7/inferred"}
    got = {(q.subject.value.rsplit("/", 1)[1], q.predicate.value[len(NS):], q.object.value.rsplit("/", 1)[1])
           for q in inf.quads if q.predicate.value.startswith(NS)}
    assert ("obj_5", "locatedIn", "obj_4") in got and ("room_2", "adjacentTo", "room_3") in got
    assert inf.total == len(inf.quads)


def test_unknown_rule_and_bad_rule(tmp_path, monkeypatch):
    with pytest.raises(QueryError, match=r"unknown rule 'transitivity'; rules: in_located, on_chain"):
        reason.rule("transitivity")
    bad = reason.Rule("broken", tmp_path / "99_broken.ru", "INSERT { ?a ?b ?c } WERE { }")
    monkeypatch.setattr(reason, "rule", lambda name: bad)
    with pytest.raises(QueryError, match=r"rule broken \(.*99_broken.ru\): error at"):
        reason.infer_triples(fixture_triples(), ["broken"])


# --------------------------------------------------------------------------- HermiT agrees

COMPARED = ("locatedIn", "contains", "nextTo", "near", "adjacentTo", "above", "below", "behind", "inFrontOf",
            "relatedTo", "connects", "connectedBy", "isFirstRoomOf")


def need_java():
    if hermit_mod.java_available():
        return
    if os.environ.get("CI") == "true":
        pytest.fail("Java is required for the HermiT tests under CI")
    pytest.skip("Java is not installed (HermiT needs it)")


@pytest.fixture(scope="module")
def hermit():
    need_java()
    return hermit_mod.check(fixture_triples(), properties=COMPARED)


def test_hermit_ontology_classifies_as_intended(hermit):
    assert hermit.unsatisfiable == []
    sup = hermit.superclasses
    bot = "https://w3id.org/bot#"
    assert {NS + "Room", NS + "Node", bot + "Space", bot + "Zone"} <= set(sup[NS + "Kitchen"])
    assert set(sup[NS + "Door"]) == {NS + "Node", bot + "Element"}
    assert set(sup[NS + "Map"]) == {bot + "Building", bot + "Zone"}
    assert {NS + "Observation", "http://www.w3.org/ns/sosa/Observation"} <= set(sup[NS + "LabelHypothesis"])
    assert NS + "Room" not in sup[NS + "Door"] and NS + "Kitchen" not in sup[NS + "Bedroom"]


def test_hermit_consistent_and_classifies(hermit):
    assert hermit.consistent
    assert NS + "Kitchen" in hermit.inferred_classes[D + "kitchen"]  # from tsm:category "kitchen" alone
    assert NS + "Kitchen" not in hermit.inferred_classes[D + "hall"]
    assert {NS + "Room", NS + "Node", "https://w3id.org/bot#Space"} <= set(hermit.inferred_classes[D + "hall"])
    assert "https://w3id.org/bot#Element" in hermit.inferred_classes[D + "door"]
    assert "http://www.w3.org/ns/sosa/FeatureOfInterest" in hermit.inferred_classes[D + "cup"]


@pytest.mark.parametrize("prop", COMPARED)
def test_each_rule_inference_matches_hermit(hermit, prop):
    """For every compared property, asserted + rule-inferred values == HermiT's entailed values."""
    asserted = short(fixture_triples())
    inferred, _, _ = run()
    ours = {(s, o) for s, p, o in asserted | inferred if p == prop}
    theirs = {
        (s[len(D):], o[len(D):])
        for s, per in hermit.property_values.items() for p, objs in per.items() if p == prop for o in objs
    }
    assert ours == theirs
    assert ours  # every compared property has values in the fixture, so the comparison means something


def test_hermit_reports_inconsistency():
    need_java()
    clash = [Triple(n("kitchen"), RDF_TYPE, TSM.Door)]  # Room and Door are disjoint
    report = hermit_mod.check(fixture_triples(), extra=clash)
    assert report.consistent is False
    assert report.message


def test_check_needs_java(monkeypatch):
    monkeypatch.setattr(hermit_mod, "java_available", lambda: False)
    with pytest.raises(TsmError, match=r"HermiT needs Java"):
        hermit_mod.check(fixture_triples())


# --------------------------------------------------------------------------- the fixpoint's bookkeeping


def naive_fixpoint(triples, chosen):
    """The plain loop: every rule every round, inferred = the store minus the asserted triples."""
    from pyoxigraph import Quad, Store

    store = Store()
    store.extend(Quad(t.subject, t.predicate, t.object) for t in triples)
    known = {q.triple for q in store}
    counts = {r.name: 0 for r in chosen}
    rounds = 0
    while True:
        rounds += 1
        before = len(store)
        for r in chosen:
            size = len(store)
            store.update(r.text)
            counts[r.name] += len(store) - size
        if len(store) == before:
            break
    return {q.triple for q in store} - known, counts, rounds


@pytest.mark.parametrize("names", [None, ("in_located", "transitive_located_in"), ("transitive_located_in", "on_chain", "in_located"),
                                   ("inverse_contains", "on_chain", "transitive_located_in", "in_located")])
def test_skipping_unchanged_operations_changes_nothing(names):
    # a chain that needs several rounds: pear in bowl on tray on shelf, shelf in the kitchen
    extra = [Triple(n("pear"), TSM["in"], n("bowl")), Triple(n("bowl"), TSM.on, n("tray")),
             Triple(n("tray"), TSM.on, n("shelf")), Triple(n("shelf"), TSM.locatedIn, n("kitchen")),
             Triple(n("kitchen"), TSM.contains, n("stool"))]
    triples = fixture_triples() + extra
    chosen = reason._chosen(names)
    want = naive_fixpoint(triples, chosen)
    got, counts, rounds = reason.infer_triples(triples, names)
    assert (set(got), counts, rounds) == want
    assert len(got) == len(set(got)) == sum(counts.values())
    assert rounds >= 2


def test_operations_of_the_shipped_rules_are_understood():
    ops = {r.name: reason._operations(r) for r in reason.rules()}
    local = lambda preds: sorted(p.rsplit("#", 1)[1] for p in preds)  # noqa: E731
    assert [(local(o.reads), local(o.writes)) for o in ops["on_chain"]] == [(["locatedIn", "on"], ["locatedIn"])]
    assert [(local(o.reads), local(o.writes)) for o in ops["inverse_contains"]] == [
        (["locatedIn"], ["contains"]), (["contains"], ["locatedIn"])]
    assert len(ops["symmetric"]) == 3 and len(ops["related_to"][0].reads) == 10
    assert all(o.reads is not None and o.writes is not None for group in ops.values() for o in group)


@pytest.mark.parametrize("text", [
    "PREFIX tsm: <https://w3id.org/tsm-kg/ontology#>\nINSERT { ?a tsm:relatedTo ?b } WHERE { ?a ?p ?b }",
    "PREFIX tsm: <https://w3id.org/tsm-kg/ontology#>\nINSERT { ?a ?p ?b } WHERE { ?a tsm:on ?b BIND(tsm:near AS ?p) }",
    "PREFIX tsm: <https://w3id.org/tsm-kg/ontology#>\nINSERT { ?a tsm:near ?b } WHERE { ?a ^tsm:on ?b }",
    "PREFIX tsm: <https://w3id.org/tsm-kg/ontology#>\nDELETE { ?a tsm:on ?b } WHERE { ?a tsm:on ?b }",
])
def test_a_rule_that_is_not_a_plain_insert_runs_every_round(text, tmp_path):
    r = reason.Rule("odd", tmp_path / "99_odd.ru", text)
    ops = reason._operations(r)
    assert len(ops) == 1 and ops[0].text == text and (ops[0].reads is None or ops[0].writes is None)


def test_hermit_finds_a_living_map_consistent(living_flat):
    need_java()
    report = hermit_mod.check(living_flat)
    assert report.consistent, report.message
    sighting = "https://w3id.org/tsm-kg/data/flat_7/obj_2/sighting/1"
    assert {"http://www.w3.org/ns/sosa/Observation", "http://www.w3.org/ns/prov#Entity", NS + "Sighting"} <= \
        set(report.inferred_classes[sighting])
