"""vocab.py against ontology/tsm.ttl in both directions; every term documented; no rdflib on import."""

from __future__ import annotations

import subprocess
import sys

import pytest
from pyoxigraph import NamedNode, Store, parse

from tsm_kg.io.rdf import vocab
from tsm_kg.io.rdf.vocab import NS, TSM
from tsm_kg.resources import data_file

OWL = "http://www.w3.org/2002/07/owl#"
RDFS = "http://www.w3.org/2000/01/rdf-schema#"
RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"
KINDS = {
    "Class": vocab.CLASSES,
    "ObjectProperty": vocab.OBJECT_PROPERTIES,
    "DatatypeProperty": vocab.DATATYPE_PROPERTIES,
    "NamedIndividual": vocab.INDIVIDUALS,
}


@pytest.fixture(scope="module")
def onto():
    store = Store()
    store.extend(parse(path=str(data_file("ontology", "tsm.ttl"))))
    return store


def _defined(onto, kind):
    return {
        q.subject.value[len(NS):]
        for q in onto.quads_for_pattern(None, NamedNode(RDF_TYPE), NamedNode(OWL + kind))
        if isinstance(q.subject, NamedNode) and q.subject.value.startswith(NS)
    }


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_vocab_matches_ontology_both_ways(onto, kind):
    assert _defined(onto, kind) == set(KINDS[kind])


def test_no_term_used_in_namespace_without_definition(onto):
    used = set()
    for q in onto:
        for term in (q.subject, q.predicate, q.object):
            if isinstance(term, NamedNode) and term.value.startswith(NS):
                used.add(term.value[len(NS):])
    assert used == set(vocab.TERMS)


def test_every_term_has_label_and_comment(onto):
    for term in TSM:
        for prop in ("label", "comment"):
            got = list(onto.quads_for_pattern(term, NamedNode(RDFS + prop), None))
            assert got, f"{term.value} has no rdfs:{prop}"


def test_closed_namespace():
    assert TSM.locatedIn.value == NS + "locatedIn"
    assert TSM.in_ == TSM["in"]
    assert "Room" in TSM and TSM.Room in TSM and "Rooom" not in TSM
    assert TSM.local(NS + "nextTo") == "nextTo"
    with pytest.raises(AttributeError, match=r"tsm:locatedin is not a term of the TSM ontology"):
        TSM.locatedin
    with pytest.raises(KeyError, match=r"tsm:inside is not a term"):
        TSM["inside"]
    with pytest.raises(KeyError, match=r"is not a term of the TSM ontology"):
        TSM.local("http://example.org/x")


def test_rdflib_flavour_is_closed_too():
    ns = vocab.rdflib_namespace()
    assert str(ns.adjacentTo) == NS + "adjacentTo"
    with pytest.raises(AttributeError):
        ns.adjacentto


def test_lookup_tables_name_real_terms():
    for local in list(vocab.PREDICATES.values()) + list(vocab.ROOM_CLASSES.values()) + list(vocab.BEHAVIORS.values()):
        assert local in vocab.TERMS
    assert vocab.property_for("On top of") == TSM.on
    assert vocab.property_for("nextTo") == TSM.nextTo
    assert vocab.property_for("hanging from") is None
    assert vocab.room_class("hallway") is None


def test_relation_properties_are_the_subproperties_of_related_to(onto):
    subs = {
        q.subject.value[len(NS):]
        for q in onto.quads_for_pattern(None, NamedNode(RDFS + "subPropertyOf"), TSM.relatedTo)
    }
    assert subs | {"relatedTo"} == set(vocab.RELATION_PROPERTIES)


def test_import_does_not_load_rdflib():
    code = "import sys, tsm_kg.io.rdf.vocab, tsm_kg.io.rdf.emit, tsm_kg.kg.store, tsm_kg.io.rdf.parse; print('rdflib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
