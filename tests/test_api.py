"""tsm_kg.api: load() of every path kind, KnowledgeMap helpers returning model objects, errors."""

from __future__ import annotations

import subprocess
import sys

import pytest

import tsm_kg
from tsm_kg.api import KnowledgeMap, load
from tsm_kg.errors import FormatError, UnknownNodeError
from tsm_kg.io import tsmjson
from tsm_kg.io.rdf.emit import serialize


@pytest.fixture
def km(flat):
    return KnowledgeMap(flat)


def test_load_every_kind_of_path(flat, tmp_path):
    build = tmp_path / "build"
    build.mkdir()
    (build / "tsm.ttl").write_bytes(serialize(flat, "ttl"))
    assert load(build).tsm == flat  # a folder with only tsm.ttl
    tsmjson.write(flat, build / "tsm.json")
    km = load(build)
    assert km.tsm == flat and km.source == build / "tsm.json"  # tsm.json preferred
    assert load(build / "tsm.ttl").tsm == flat
    assert tsm_kg.load(build / "tsm.json").tsm == flat
    (tmp_path / "m.trig").write_bytes(serialize(flat, "trig"))
    assert load(tmp_path / "m.trig").tsm == flat


def test_load_errors(tmp_path):
    with pytest.raises(FormatError, match=r"nope: no such file or folder"):
        load(tmp_path / "nope")
    with pytest.raises(FormatError, match=r"folder holds neither tsm.json nor tsm.ttl"):
        load(tmp_path)
    (tmp_path / "map.yaml").write_text("x: 1\n")
    with pytest.raises(FormatError, match=r"map.yaml: not a TSM file"):
        load(tmp_path / "map.yaml")
    (tmp_path / "tsm.ttl").write_text("not turtle")
    with pytest.raises(FormatError, match=r"tsm.ttl: not valid ttl"):
        load(tmp_path / "tsm.ttl")


def test_store_is_built_only_for_queries():
    """A route needs no RDF store; the first object query builds it (seen from the modules a process loads)."""
    code = (
        "import sys; from tsm_kg.api import load; from tsm_kg.resources import package_file; "
        "km = load(package_file('demo_tsm.json')); km.route('kitchen', 'bedroom 2'); "
        "print('tsm_kg.kg.store' in sys.modules, 'pyoxigraph' in sys.modules); km.objects_in('kitchen_1'); "
        "print('tsm_kg.kg.store' in sys.modules, 'pyoxigraph' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False", "True", "True"]


def test_objects_in_and_on(km, flat):
    sg = flat.rooms["room_1"].scene_graph
    assert km.objects_in("kitchen_1") == [sg.object(i) for i in ("obj_5", "obj_4", "obj_3", "obj_2", "obj_1", "obj_6")]
    assert km.objects_in(flat.rooms["room_3"]) == list(flat.rooms["room_3"].scene_graph.objects)
    assert km.objects_on("obj_1") == [sg.object("obj_2"), sg.object("obj_6")]
    assert km.objects_on(sg.object("obj_2")) == []


def test_rooms_with_and_adjacent(km, flat):
    assert km.rooms_with("lamp") == [flat.rooms["room_3"], flat.rooms["room_2"]]
    assert km.rooms_with("unicorn") == []
    assert km.adjacent("corridor_1") == [flat.rooms["room_3"], flat.rooms["room_1"]]


def test_sparql_gives_python_values(km):
    assert km.sparql("where", label="lamp") == [
        {"object": "obj_10", "room": "room_3", "roomLabel": "bedroom_1"},
        {"object": "obj_8", "room": "room_2", "roomLabel": "corridor_1"},
    ]
    assert km.sparql("count_objects", label="table", room="kitchen_1") == [{"count": 1}]
    assert km.sparql("exists", label="bed") is True
    rows = km.sparql("navigation_edges")
    assert rows[0]["source"] == "room_1" and rows[0]["distance"] == 1.6213203435596424
    assert rows[0]["behavior"].value == "https://w3id.org/tsm-kg/ontology#LeaveRoom"


def test_unknown_arguments(km):
    with pytest.raises(UnknownNodeError, match=r"^no room or door named 'attic_1' \(known rooms: bedroom_1, corridor_1, "
                                              r"kitchen_1\)"):
        km.objects_in("attic_1")
    with pytest.raises(UnknownNodeError, match=r"no object 'obj_99' in map 'flat_7'"):
        km.objects_on("obj_99")
    with pytest.raises(UnknownNodeError, match=r"^'door_1' is a door, not a room$"):
        km.adjacent("door_1")


def test_rooms_by_place_words(km, flat):
    # the one resolver of tsm_kg.topology.names: loose labels, number words, categories, typos
    assert km.room_id("Bedroom one") == km.room_id("the bedroom") == km.room_id("bedrom") == "room_3"
    assert km.objects_in("kitchn") == km.objects_in("kitchen_1")
    with pytest.raises(UnknownNodeError, match=r"^'here' needs the current room"):
        km.room_id("here")
    assert km.room_id("here", here="room_2") == "room_2"


def test_api_import_stays_light():
    """Loading a tsm.json and building the KnowledgeMap imports neither rdflib nor pyoxigraph."""
    code = (
        "import sys, tsm_kg.api as a; from tsm_kg.model import *; "
        "km = a.KnowledgeMap(TSM(TopoMap({'r': Room('r', 'hall_1', (0.0, 0.0))}, {}))); "
        "print('rdflib' in sys.modules, 'pyoxigraph' in sys.modules, 'tsm_kg.kg.store' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False", "False"]


def test_route_delegates_to_topology_routes(km):
    r = km.route("kitchen_1", "room_3")
    assert r.nodes == ("room_1", "door_1", "door_2", "room_3")
    assert r.distance == pytest.approx(1.6213203435596424 + 3.1 + 2.0)
    assert [e.behavior.value for e in r.edges] == ["LR", "CR", "ER"]
    with pytest.raises(UnknownNodeError, match=r"^no room or door named 'attic'"):
        km.route("attic", "room_3")
    assert km.route("kitchn", "bedroom one").nodes == ("room_1", "door_1", "door_2", "room_3")


def test_ask_answers_with_one_answerer_per_map(km, flat):
    from tsm_kg.qa.answer import Answerer

    a = km.ask("where is the cup?", here="corridor")
    assert a.to_dict() == Answerer(km).ask("where is the cup?", here="room_2").to_dict()
    assert (a.intent, a.results) == ("where", [{"room": "room_1", "label": "kitchen_1"}])
    assert km.answerer() is km.answerer()
    other = KnowledgeMap(flat)
    assert other.answerer() is not km.answerer()
