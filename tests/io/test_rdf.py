"""TSM -> RDF -> TSM: loss-free round trips in every format, stable IRIs, and the reader's errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from pyoxigraph import Literal, NamedNode, Quad, RdfFormat, Triple, parse as ox_parse

from tsm_kg.errors import FormatError
from tsm_kg.io.rdf import emit, iris, parse
from tsm_kg.io.rdf.vocab import RDF_TYPE, TSM, XSD_DOUBLE
from tsm_kg.model import TSM as TsmModel
from tsm_kg.model import Relation, Room, SceneGraph, SceneObject, TopoMap

FORMATS = ["ttl", "nt", "jsonld", "trig", "nq"]


@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_every_format(flat, fmt):
    data = emit.serialize(flat, fmt)
    back = parse.loads(data, fmt)
    assert back == flat
    # Order is part of the TSM (tsm.json lists objects, relations, edges, door points in order).
    assert list(back.rooms) == list(flat.rooms)
    assert list(back.doors["door_1"].points) == list(flat.doors["door_1"].points)
    assert back.rooms["room_1"].scene_graph.objects[0].position[2] == 0.1 + 0.2


@pytest.mark.parametrize("fmt", ["trig", "jsonld", "nq"])
def test_round_trip_with_inferred_graph_present(flat, fmt):
    from tsm_kg.kg.export import render

    data, _ = render([flat], fmt, inferred=True)
    assert b"/inferred" in data
    assert parse.loads(data, fmt) == flat


def test_round_trip_through_file(flat, tmp_path):
    path = tmp_path / "tsm.ttl"
    path.write_bytes(emit.serialize(flat, "ttl"))
    assert parse.read(path) == flat


def test_round_trip_minimal_and_unlabelled(tmp_path):
    tsm = TsmModel(TopoMap({"r": Room("r", "hall", (0.0, -0.0))}, {}), name="x y/ß")
    assert parse.loads(emit.serialize(tsm, "nt"), "nt") == tsm


def test_duplicate_relations_and_edges_keep_distinct_iris():
    a, b = SceneObject("a", "cup", (0.0, 0.0, 0.0)), SceneObject("b", "table", (0.0, 0.0, 0.0))
    sg = SceneGraph((a, b), (Relation("a", "on", "b", 0.5), Relation("a", "on", "b", 0.7)))
    tsm = TsmModel(TopoMap({"r": Room("r", "kitchen_1", (0.0, 0.0), sg)}, {}))
    back = parse.loads(emit.serialize(tsm, "ttl"), "ttl")
    assert back == tsm
    rels = {q.subject.value for q in emit.emit(tsm) if q.object == TSM.Relation}
    assert rels == {"https://w3id.org/tsm-kg/data/tsm/a/rel/on/b", "https://w3id.org/tsm-kg/data/tsm/a/rel/on/b/2"}


def test_every_field_is_in_the_rdf(flat):
    triples = {(q.subject, q.predicate, q.object) for q in emit.emit(flat)}
    d = "https://w3id.org/tsm-kg/data/flat_7/"
    n = NamedNode

    def dbl(x):
        return emit.double(x)

    expected = {
        (n(d + "room_1"), RDF_TYPE, TSM.Kitchen),
        (n(d + "room_2"), RDF_TYPE, TSM.Corridor),
        (n(d + "room_2"), TSM.labelConfidence, dbl(0.61)),
        (n(d + "room_2"), TSM.frame, Literal("sequence")),
        (n(d + "obj_1"), TSM.z, dbl(0.30000000000000004)),
        (n(d + "obj_1"), TSM.sigmaY, dbl(0.2)),
        (n(d + "obj_1"), TSM.pointCount, Literal(420)),
        (n(d + "obj_2/label/3"), TSM.label, Literal("bowl")),
        (n(d + "obj_2/label/3"), TSM.rank, Literal(3)),
        (n(d + "obj_2"), TSM.on, n(d + "obj_1")),
        (n(d + "obj_10"), TSM.relatedTo, n(d + "obj_9")),
        (n(d + "obj_10/rel/leaning%20against/obj_9"), TSM.predicateName, Literal("leaning against")),
        (n(d + "obj_10/rel/leaning%20against/obj_9"), TSM.score, dbl(0.4)),
        (n(d + "door_1"), TSM.firstRoom, n(d + "room_1")),
        (n(d + "door_1/jamb/b"), TSM.y, dbl(2.0)),
        (n(d + "door_1/point/door%201%2F%CE%A9"), TSM.pointLabel, Literal("door 1/Ω")),
        (n(d + "edge/door_1/CR/door_2/room_2"), TSM.behavior, TSM.CrossRoom),
        (n(d + "edge/door_1/CR/door_2/room_2"), TSM.distance, dbl(3.1)),
        (n("https://w3id.org/tsm-kg/data/flat_7"), TSM.mapFile, Literal("map.yaml")),
    }
    assert expected <= triples
    assert emit.double(2.0) == Literal("2", datatype=XSD_DOUBLE)  # the store's canonical form
    # the unknown predicate has no property of its own, only the generic one
    assert not any(p.value.endswith("leaning") for _, p, _ in triples)


def test_all_quads_in_the_map_graph(flat):
    graphs = {q.graph_name for q in emit.emit(flat)}
    assert graphs == {NamedNode("https://w3id.org/tsm-kg/graph/flat_7")}


def test_iris_are_stable_across_processes(flat):
    """A fresh interpreter emits byte-identical N-Triples (no blank nodes, no hash order)."""
    code = (
        "import sys; sys.path.insert(0, %r); from conftest import make_flat; "
        "from tsm_kg.io.rdf.emit import serialize; sys.stdout.buffer.write(serialize(make_flat(), 'nt'))"
    ) % str(Path(__file__).parents[1])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, check=True, env={"PYTHONHASHSEED": "7"}).stdout
    assert out == emit.serialize(flat, "nt")
    assert b"_:" not in out


def test_jsonld_is_json_with_the_graph(flat):
    doc = json.loads(emit.serialize(flat, "jsonld"))
    assert doc[0]["@id"] == "https://w3id.org/tsm-kg/graph/flat_7"


def test_turtle_uses_prefixes(flat):
    text = emit.serialize(flat, "ttl").decode()
    assert "@prefix tsm: <https://w3id.org/tsm-kg/ontology#> ." in text
    assert "map:room_1 a tsm:Room" in text


def test_unknown_format():
    with pytest.raises(FormatError, match=r"unknown RDF format 'rdfxml'; expected one of ttl, nt"):
        emit.format_of("rdfxml")
    assert emit.format_of("Turtle") == "ttl"


# --------------------------------------------------------------------------- reader errors


def _triples(tsm):
    return [q.triple for q in emit.emit(tsm)]


def _without(triples, predicate, subject_suffix=""):
    return [t for t in triples if not (t.predicate == predicate and t.subject.value.endswith(subject_suffix))]


def test_error_missing_property(flat):
    triples = _without(_triples(flat), TSM.x, "/room_2")
    with pytest.raises(FormatError, match=r"<https://w3id.org/tsm-kg/data/flat_7/room_2>: missing tsm:x"):
        parse.from_triples(triples)


def test_error_duplicate_value(flat):
    room = NamedNode("https://w3id.org/tsm-kg/data/flat_7/room_1")
    triples = _triples(flat) + [Triple(room, TSM.label, Literal("kitchen_2"))]
    with pytest.raises(FormatError, match=r"room_1>: tsm:label has 2 values"):
        parse.from_triples(triples)


def test_error_wrong_literal_type(flat):
    obj = NamedNode("https://w3id.org/tsm-kg/data/flat_7/obj_1")
    triples = _without(_triples(flat), TSM.pointCount, "/obj_1") + [Triple(obj, TSM.pointCount, Literal("many"))]
    with pytest.raises(FormatError, match=r"obj_1>: tsm:pointCount must be an xsd:integer"):
        parse.from_triples(triples)


def test_error_bad_behaviour(flat):
    edge = NamedNode("https://w3id.org/tsm-kg/data/flat_7/edge/door_1/CR/door_2/room_2")
    triples = _without(_triples(flat), TSM.behavior, "door_1/CR/door_2/room_2") + [Triple(edge, TSM.behavior, TSM.Room)]
    with pytest.raises(FormatError, match=r"tsm:behavior <https://w3id.org/tsm-kg/ontology#Room> is not"):
        parse.from_triples(triples)


def test_error_object_without_room(flat):
    triples = _without(_triples(flat), TSM.locatedIn, "/obj_3")
    with pytest.raises(FormatError, match=r"obj_3>: tsm:locatedIn must name exactly one room of map 'flat_7', names 0"):
        parse.from_triples(triples)


def test_error_foreign_iri(flat):
    m = NamedNode("https://w3id.org/tsm-kg/data/flat_7")
    triples = _triples(flat) + [Triple(m, TSM.hasRoom, NamedNode("http://example.org/room_9"))]
    with pytest.raises(FormatError, match=r"<http://example.org/room_9> is not a node IRI of map 'flat_7'"):
        parse.from_triples(triples)


def test_error_model_validation_names_resource(flat):
    door = NamedNode("https://w3id.org/tsm-kg/data/flat_7/door_2")
    triples = _without(_triples(flat), TSM.secondRoom, "/door_2")
    triples.append(Triple(door, TSM.secondRoom, NamedNode("https://w3id.org/tsm-kg/data/flat_7/room_2")))
    with pytest.raises(FormatError, match=r"door_2>: door door_2 must join two distinct rooms"):
        parse.from_triples(triples)


def test_error_no_map_and_many_maps(flat):
    with pytest.raises(FormatError, match=r"no tsm:Map in the RDF"):
        parse.from_triples([])
    other = TsmModel(flat.topo, name="flat_8")
    both = _triples(flat) + _triples(other)
    with pytest.raises(FormatError, match=r"holds 2 maps \['flat_7', 'flat_8'\]; name one"):
        parse.from_triples(both)
    assert parse.from_triples(both, name="flat_8") == other
    with pytest.raises(FormatError, match=r"no map named 'flat_9'"):
        parse.from_triples(both, name="flat_9")


def test_error_bad_syntax_and_file(tmp_path):
    with pytest.raises(FormatError, match=r"x.ttl: not valid ttl"):
        parse.loads(b"<a> <b> .", "ttl", source="x.ttl")
    with pytest.raises(FormatError, match=r"unknown RDF file extension '.owl'"):
        parse.read(tmp_path / "m.owl")
    with pytest.raises(FormatError, match=r"m.ttl: cannot read"):
        parse.read(tmp_path / "m.ttl")


def test_iri_helpers():
    assert iris.graph_iri("a b").value == "https://w3id.org/tsm-kg/graph/a%20b"
    assert iris.inferred_graph_iri("a").value == "https://w3id.org/tsm-kg/graph/a/inferred"
    assert iris.edge_iri("m", "r", "LR", "d", "r", n=2).value == "https://w3id.org/tsm-kg/data/m/edge/r/LR/d/r/2"
    with pytest.raises(FormatError, match=r"not a node IRI of map 'm'"):
        iris.id_of("https://w3id.org/tsm-kg/data/m/obj_1/label/1", "m")


def test_double_literals_are_in_the_store_canonical_form():
    """What emit writes is byte for byte what the store gives back, so triples compare exactly."""
    import math
    import random

    from pyoxigraph import Quad, Store

    rng = random.Random(3)
    values = [0.0, -0.0, 2.0, 0.1 + 0.2, 1e20, 1e-7, 5e-324, 1.7976931348623157e308, -3.25, 2.0 ** 53]
    values += [rng.uniform(-50, 50) for _ in range(300)] + [rng.lognormvariate(0, 40) for _ in range(300)]
    a = NamedNode("http://example.org/a")
    for v in values:
        assert math.isfinite(v)
        lit = emit.double(v)
        store = Store()
        store.add(Quad(a, a, lit))
        (back,) = [q.object for q in store]
        assert back == lit, (v, back.value, lit.value)
        assert float(back.value) == v and math.copysign(1, float(back.value)) == math.copysign(1, v)


def test_text_emission_escapes_every_free_text_field():
    # quotes, backslashes, newlines, tabs and non-ASCII in labels, the map name and file (predicate
    # names are checked by the model: lower-case words only)
    odd = 'a "b"\\c\nd\te é'
    with pytest.raises(FormatError, match="predicate"):
        Relation("a", 'leans "on"\n', "b", 0.5)
    a = SceneObject("a", odd, (1e-7, -0.0, 1e20), labels=((odd, 0.5), ("cup", 0.25)))
    b = SceneObject("b", "table", (0.0, 0.0, 0.0))
    sg = SceneGraph((a, b), (Relation("a", "leans on", "b", 0.5),))
    tsm = TsmModel(TopoMap({"r": Room("r", odd + "_2", (0.5, 2.0), sg)}, {}), name=odd, map=odd)
    quads = emit.emit(tsm)
    assert Quad(iris.node_iri(odd, "a"), TSM.label, Literal(odd), iris.graph_iri(odd)) in quads
    assert Quad(iris.node_iri(odd, "a"), TSM.x, Literal("0.0000001", datatype=XSD_DOUBLE), iris.graph_iri(odd)) in quads
    assert Quad(iris.node_iri(odd, "a"), TSM.y, Literal("-0", datatype=XSD_DOUBLE), iris.graph_iri(odd)) in quads
    assert [q.triple for q in quads] == emit.triples(tsm)
    assert emit.ntriples(tsm).count(b"\n") == len(quads)
    assert parse.loads(emit.serialize(tsm, "nq"), "nq") == tsm


@pytest.mark.parametrize("prop", ["hasDoor", "hasRoom", "hasEdge"])
@pytest.mark.parametrize("term", ['"x"', "_:b1", "<<( <https://w3id.org/a> <https://w3id.org/b> <https://w3id.org/c> )>>"])
def test_a_literal_blank_node_or_quoted_triple_where_an_iri_belongs_names_the_triple(flat, prop, term, tmp_path):
    text = emit.serialize(flat, "ttl").decode() + f"\n<https://w3id.org/tsm-kg/data/flat_7> tsm:{prop} {term} .\n"
    (tmp_path / "m.ttl").write_text(text)
    kind = {'"': "a literal", "_": "a blank node", "<": "a quoted triple"}[term[0]]
    with pytest.raises(FormatError, match=rf"m.ttl: triple <https://w3id.org/tsm-kg/data/flat_7> tsm:{prop} .*: "
                                          rf"the object must be an IRI, got {kind}"):
        parse.read(tmp_path / "m.ttl")


def test_a_literal_jamb_names_the_door(flat):
    door = NamedNode("https://w3id.org/tsm-kg/data/flat_7/door_1")
    triples = _without(_triples(flat), TSM.jambA, "/door_1") + [Triple(door, TSM.jambA, Literal("x"))]
    with pytest.raises(FormatError, match=r"door_1>: tsm:jambA must be an IRI, got a literal \"x\""):
        parse.from_triples(triples)


def test_rdf_file_that_is_a_fifo_does_not_block(tmp_path):
    import os

    os.mkfifo(tmp_path / "m.ttl")
    with pytest.raises(FormatError, match=r"m.ttl: cannot read ttl file: a FIFO, not a regular file"):
        parse.read(tmp_path / "m.ttl")


# --------------------------------------------------------------------------- FORMATS.md 10: a map that lives


@pytest.mark.parametrize("fmt", FORMATS)
def test_living_map_round_trips_in_every_format(living_flat, fmt):
    back = parse.loads(emit.serialize(living_flat, fmt), fmt)
    assert back == living_flat
    assert back.rooms["room_1"].scene_graph.object("obj_2").sightings == \
        living_flat.rooms["room_1"].scene_graph.object("obj_2").sightings


def test_living_fields_as_sosa_and_prov(living_flat):
    from pyoxigraph import NamedNode as N

    triples = {(q.subject, q.predicate, q.object) for q in emit.emit(living_flat)}
    d = "https://w3id.org/tsm-kg/data/flat_7/"
    sosa, prov, xsd = "http://www.w3.org/ns/sosa/", "http://www.w3.org/ns/prov#", "http://www.w3.org/2001/XMLSchema#"
    s1 = N(d + "obj_2/sighting/1")
    expected = {
        (N(d + "obj_2"), TSM.status, TSM.Moved),
        (N(d + "obj_10"), TSM.status, TSM.Absent),
        (N(d + "obj_9"), TSM.status, TSM.Present),
        (N(d + "obj_11"), TSM.firstSeen, emit.double(1734300000.0 - 3600.0)),
        (N(d + "obj_2"), TSM.lastSeen, emit.double(1734386400.0 + 0.1 + 0.2)),
        (N(d + "obj_2"), TSM.hasSighting, s1),
        (s1, RDF_TYPE, TSM.Sighting),
        (s1, N(sosa + "hasFeatureOfInterest"), N(d + "obj_2")),
        (s1, N(sosa + "resultTime"), Literal("2024-12-15T22:00:00Z", datatype=N(xsd + "dateTime"))),
        (s1, TSM.time, emit.double(1734300000.0)),
        (s1, TSM.room, N(d + "room_3")),
        (s1, TSM.z, emit.double(0.62)),
        (s1, N(prov + "wasDerivedFrom"), N(d + "recording/1734300000")),
        (N(d + "recording/1734300000"), RDF_TYPE, TSM.Recording),
        (N("https://w3id.org/tsm-kg/data/flat_7"), N(prov + "wasDerivedFrom"), N(d + "recording/1734386400.3")),
    }
    assert expected <= triples
    # an untimed object gets none of these
    assert not {(s, p) for s, p, _ in triples if s == N(d + "obj_1") and p in (TSM.status, TSM.firstSeen, TSM.hasSighting)}


def test_untimed_map_emits_no_living_term(flat):
    used = {t.value for q in emit.emit(flat) for t in (q.predicate, q.object) if isinstance(t, NamedNode)}
    assert not used & {TSM.status.value, TSM.Sighting.value, TSM.Recording.value, TSM.firstSeen.value}


def _drop(data, predicate):
    quads = [q for q in ox_parse(data, format=RdfFormat.N_QUADS) if q.predicate.value != predicate]
    return b"".join(f"{q} .\n".encode() for q in quads)


def test_living_reader_errors_name_resource(living_flat):
    data = emit.serialize(living_flat, "nq")
    with pytest.raises(FormatError, match=r"sighting/\d>: missing tsm:time"):
        parse.loads(_drop(data, TSM.time.value), "nq")
    bad = data.replace(b"ontology#Moved>", b"ontology#Lost>")
    with pytest.raises(FormatError, match="tsm:status .* is not tsm:Present, tsm:Moved or tsm:Absent"):
        parse.loads(bad, "nq")
