"""tsm_kg.io.dsg: TSM -> Spark-DSG file -> TSM, exactly with the tsm metadata, and what Hydra's tools see."""

from __future__ import annotations

import json
import math

import pytest
import spark_dsg  # the dsg extra (make install)

from tsm_kg.errors import DsgError
from tsm_kg.io import tsmjson
from tsm_kg.io.dsg import BOX_PER_SIGMA, read_dsg, write_dsg
from tsm_kg.topology.infer_doors import tsm_from_dsg



@pytest.mark.parametrize("which", ["flat", "tsm"])  # the shared fixtures: three rooms in a row, five rooms
@pytest.mark.parametrize("suffix", [".json", ".sparkdsg"])
def test_round_trip_is_exact_with_the_metadata(which, suffix, tmp_path, request):
    tsm = request.getfixturevalue(which)
    path = write_dsg(tsm, tmp_path / f"graph{suffix}")
    back, report = tsm_from_dsg(read_dsg(path), map_ref=tsm.map)
    assert report["doors_from"] == "metadata"
    assert tsmjson.dumps(back) == tsmjson.dumps(tsm)
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left


def test_what_spark_dsg_itself_reads(tmp_path, flat):
    tsm = flat
    g = spark_dsg.DynamicSceneGraph.load(str(write_dsg(tsm, tmp_path / "g.json")))
    assert (g.get_layer(2).num_nodes(), g.get_layer(3).num_nodes(), g.get_layer(4).num_nodes(),
            g.get_layer(5).num_nodes()) == (11, 5, 3, 1)  # fmt: skip
    rooms = {n.attributes.name: n for n in g.get_layer(4).nodes}
    space = g.get_labelspace(4, 0)
    assert {name: space.get_category(n.attributes.semantic_label) for name, n in rooms.items()} == {
        "room_1": "kitchen", "room_2": "corridor", "room_3": "bedroom"}  # fmt: skip
    objects = {n.attributes.name: n.attributes for n in g.get_layer(2).nodes}
    cup = objects["obj_2"]
    assert g.get_labelspace(2, 0).get_category(cup.semantic_label) == "cup"
    assert list(cup.position) == [1.1, 2.0, 0.8]
    assert list(cup.bounding_box.dimensions) == pytest.approx([0.01 * BOX_PER_SIGMA, 0.01 * BOX_PER_SIGMA,
                                                                0.02 * BOX_PER_SIGMA], rel=1e-6)  # fmt: skip
    places = {n.attributes.name: n for n in g.get_layer(3).nodes}
    assert places["door_1"].attributes.distance == pytest.approx(0.4)  # half the 0.8 m opening
    assert not places["door_1"].has_parent() and places["room_2"].has_parent()
    # the cup hangs under the kitchen's place, the kitchen under the building
    cup_node = g.get_node(next(n.id for n in g.get_layer(2).nodes if n.attributes.name == "obj_2"))
    assert str(spark_dsg.NodeSymbol(cup_node.get_parent())) == str(places["room_1"].id)
    assert rooms["room_1"].has_parent()
    assert g.get_layer(3).num_edges() == 5  # room_1-door_1, door_1-room_2, room_2-door_2, door_2-room_3, door_1-door_2


@pytest.mark.parametrize("which", ["flat", "tsm"])
def test_without_the_metadata_rooms_objects_labels_and_positions_survive(which, tmp_path, request):
    """Read as Hydra's tools would (ignoring tsm metadata): doors come back from the places' adjacency."""
    tsm = request.getfixturevalue(which)
    back, report = tsm_from_dsg(read_dsg(write_dsg(tsm, tmp_path / "g.json")), use_metadata=False)
    assert report["doors_from"] == "places"
    assert [(r.id, r.label, r.position) for r in back.rooms.values()] == [
        (r.id, r.label, r.position) for r in tsm.rooms.values()]  # fmt: skip
    for rid, room in tsm.rooms.items():
        got = {o.id: o for o in back.rooms[rid].scene_graph.objects}
        assert sorted(got) == sorted(o.id for o in room.scene_graph.objects)
        for o in room.scene_graph.objects:
            assert (got[o.id].label, got[o.id].position) == (o.label, o.position)
            assert got[o.id].sigma == pytest.approx(o.sigma, rel=1e-6)  # through float32 box sides
    # each door place is a door again, at the same position, joining the same rooms
    assert sorted((d.position, d.rooms) for d in back.doors.values()) == sorted(
        (d.position, tuple(sorted(d.rooms))) for d in tsm.doors.values())  # fmt: skip
    for d in back.doors.values():  # each door as wide as before: twice its place's free radius
        width = next(math.dist(o.a, o.b) for o in tsm.doors.values() if o.position == d.position)
        assert math.dist(d.a, d.b) == pytest.approx(width)


def test_errors_name_the_file(tmp_path, flat):
    with pytest.raises(DsgError, match=r"nothing\.json: scene graph file not found"):
        read_dsg(tmp_path / "nothing.json")
    (tmp_path / "g.txt").write_text("{}")
    with pytest.raises(DsgError, match=r"g\.txt: a scene graph file ends in \.json, \.sparkdsg, \.bson"):
        read_dsg(tmp_path / "g.txt")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(DsgError, match=r"bad\.json: cannot be read as a Spark-DSG scene graph"):
        read_dsg(tmp_path / "bad.json")
    with pytest.raises(DsgError, match=r"out\.yaml: a scene graph file ends in"):
        write_dsg(flat, tmp_path / "out.yaml")
    empty = spark_dsg.DynamicSceneGraph()
    empty.save(str(tmp_path / "empty.json"))
    with pytest.raises(DsgError, match=r"empty\.json: the scene graph has no rooms"):
        tsm_from_dsg(read_dsg(tmp_path / "empty.json"))
    assert json.loads((tmp_path / "empty.json").read_text())["nodes"] == []
