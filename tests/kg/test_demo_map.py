"""The embedded demo map (tsm_kg/data/demo_tsm.json) through RDF and the store."""

from __future__ import annotations

import pytest

from tsm_kg.api import load
from tsm_kg.io.rdf import emit, parse
from tsm_kg.sim.demo import embedded_demo_path


@pytest.fixture(scope="module")
def demo():
    return load(embedded_demo_path())


@pytest.mark.parametrize("fmt", ["ttl", "trig", "jsonld"])
def test_demo_round_trip(demo, fmt):
    assert parse.loads(emit.serialize(demo.tsm, fmt), fmt) == demo.tsm


def test_demo_store_round_trip(demo):
    assert demo.store.tsm() == demo.tsm


def test_demo_queries_agree_with_the_model(demo):
    tsm = demo.tsm
    # every room's objects, via the store, equal the scene graph's objects
    for room in tsm.rooms.values():
        assert sorted(o.id for o in demo.objects_in(room.id)) == sorted(o.id for o in room.scene_graph.objects)
    # objects on each object: exactly the "on" relations of the scene graphs
    for room in tsm.rooms.values():
        for obj in room.scene_graph.objects:
            expected = {r.subject for r in room.scene_graph.relations if r.predicate == "on" and r.object == obj.id}
            assert {o.id for o in demo.objects_on(obj.id)} == expected
    # adjacency: exactly the door pairs
    for room_id in tsm.rooms:
        expected = {r for d in tsm.doors.values() if room_id in d.rooms for r in d.rooms if r != room_id}
        assert {r.id for r in demo.adjacent(room_id)} == expected
    labels = sorted({o.label for r in tsm.rooms.values() for o in r.scene_graph.objects})
    assert [row["label"] for row in demo.sparql("labels")] == labels
    assert demo.sparql("count_rooms") == [{"count": len(tsm.rooms)}]
