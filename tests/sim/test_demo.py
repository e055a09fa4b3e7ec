"""The demo house end to end: inference of door rooms, the paper's route, the embedded demo map."""

from __future__ import annotations

import json

import pytest

from tsm_kg.io import tsmjson
from tsm_kg.sim import demo
from tsm_kg.sim.layouts import demo_house
from tsm_kg.sim.truth import expected_edges
from tsm_kg.topology.build import build_topomap
from tsm_kg.topology.routes import route


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return demo.demo_dir(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def truth(folder):
    return json.loads((folder / "truth.json").read_text())


@pytest.fixture(scope="module")
def built(folder):
    return build_topomap(folder / "topology.yaml")


def test_door_inference_gives_the_true_links(built, truth):
    assert {d: set(door.rooms) for d, door in built.doors.items()} == {d: set(t["rooms"]) for d, t in truth["doors"].items()}


def test_given_rooms_agree_with_inferred(folder, built):
    given = build_topomap(folder / "topology_rooms.yaml")
    assert {d: set(x.rooms) for d, x in given.doors.items()} == {d: set(x.rooms) for d, x in built.doors.items()}


def test_edges_follow_the_truth(built, truth):
    got = {(e.source, e.target, e.behavior.value, e.room) for e in built.edges}
    assert got == {(e["source"], e["target"], e["behavior"], e["room"]) for e in truth["edges"]}
    assert all(e.distance > 0 for e in built.edges)


def test_paper_route_room_3_to_room_8(built):
    r = route(built, "room_3", "room_8")
    assert r.nodes == ("room_3", "door_3", "door_5", "door_7", "room_8")
    assert r.text == "leave living_room_1, cross corridor_1, cross living_room_2, enter bedroom_2"


def test_every_truth_route_holds(built, truth):
    assert len(truth["routes"]) == 56  # every room reaches every other
    for t in truth["routes"]:
        r = route(built, t["source"], t["target"])
        assert list(r.nodes) == t["nodes"], (t["source"], t["target"])
        assert r.text == t["text"]


def test_demo_tsm_carries_the_furniture(folder):
    tsm = demo.demo_tsm(folder.parent)
    assert tsm.name == "demo_house" and tsm.map is None
    assert {r.id: r.label for r in tsm.rooms.values()} == {r.id: r.label for r in demo_house().rooms}
    kitchen = tsm.rooms["room_1"].scene_graph
    assert {o.label for o in kitchen.objects} >= {"refrigerator", "sink", "oven", "counter"}
    rels = {(r.subject, r.predicate, r.object) for r in tsm.rooms["room_3"].scene_graph.relations}
    assert ("tv_1", "on", "tv_stand_1") in rels
    assert sum(len(r.scene_graph.objects) for r in tsm.rooms.values()) == len(demo_house().furniture)


def test_embedded_copy_equals_the_generator(folder):
    stale = "tsm_kg/data/demo_tsm.json is stale: run python -m tsm_kg.sim.demo --write-embedded"
    committed = tsmjson.to_dict(demo.load_embedded_demo())
    built = tsmjson.to_dict(demo.demo_tsm(folder.parent))
    # Edge lengths come from floating-point grid searches: equal to 1e-9 m,
    # so that a reordering of sums in the builder does not make the copy stale.
    committed_d = [e.pop("distance") for e in committed["edges"]]
    built_d = [e.pop("distance") for e in built["edges"]]
    assert committed == built, stale
    assert built_d == pytest.approx(committed_d, abs=1e-9), stale


def test_demo_dir_is_cached_and_regenerated_on_version_change(tmp_path):
    first = demo.demo_dir(tmp_path)
    stamp = first / "generator_version.txt"
    tsm_file = first / "tsm.json"
    before = tsm_file.stat().st_mtime_ns
    assert demo.demo_dir(tmp_path) == first and tsm_file.stat().st_mtime_ns == before
    stamp.write_text("0-old\n")
    (first / "truth.json").write_text("stale")
    again = demo.demo_dir(tmp_path)
    assert json.loads((again / "truth.json").read_text())["name"] == "demo_house"
    assert stamp.read_text().strip() != "0-old"
    saved = tsmjson.read(again / "tsm.json")
    assert saved.map == "map.yaml" and len(saved.doors) == 7


def test_expected_edges_count():
    # 7 doors x 2 rooms x (LR + ER) + CR pairs: corridor 4 doors -> 12, rooms with 2 doors -> 2 each (x3).
    assert len(expected_edges(demo_house())) == 28 + 12 + 6
