"""Change-detection scoring: exact figures on a hand-made updated map, a re-created node, and the truth file's errors."""

from __future__ import annotations

import json

import pytest

from tsm_kg.errors import FormatError
from tsm_kg.evaluate_changes import check_changes, evaluate_changes, read_changes, summary_lines
from tsm_kg.model import TSM, Room, SceneGraph, SceneObject, Sighting, TopoMap

DAY = 86400.0


def place(room, x):
    return {"room": room, "center": [x, 1.0, 0.5]}


TRUTH = {"offset": DAY, "objects": [
    {"id": "chair_1", "label": "chair", "status": "stayed", "before": place("r1", 1.0), "after": place("r1", 1.0)},
    {"id": "cup_1", "label": "cup", "status": "moved", "before": place("r1", 2.0), "after": place("r2", 6.0)},
    {"id": "box_1", "label": "box", "status": "removed", "before": place("r1", 3.0), "after": None},
    {"id": "bag_1", "label": "bag", "status": "added", "before": None, "after": place("r2", 7.0)},
    {"id": "lamp_1", "label": "lamp", "status": "stayed", "before": place("r2", 8.0), "after": place("r2", 8.0)},
]}


def seen(oid, label, *places, status="present"):
    sightings = tuple(Sighting(t, room, (x, 1.0, 0.5)) for t, room, x in places)
    return SceneObject(oid, label, sightings[-1].position if status != "absent" else (places[-1][2], 1.0, 0.5),
                       status=status, sightings=sightings)


def updated():
    r1 = (seen("o1", "chair", (0, "r1", 1.0), (DAY, "r1", 1.05)),
          seen("o3", "box", (0, "r1", 3.0), status="absent"))
    r2 = (seen("o2", "cup", (0, "r1", 2.0), (DAY, "r2", 6.1), status="moved"),
          seen("o4", "bag", (DAY, "r2", 7.0)),
          seen("o5", "lamp", (0, "r2", 8.0), (DAY, "r2", 8.0)),
          seen("o6", "lamp", (DAY, "r2", 8.2)))  # the lamp's node made again
    return TSM(TopoMap({"r1": Room("r1", "kitchen_1", (1.0, 1.0), SceneGraph(r1)),
                        "r2": Room("r2", "hall_1", (7.0, 1.0), SceneGraph(r2))}, {}))


def test_exact_scores_and_a_recreated_node():
    s = evaluate_changes(updated(), TRUTH)
    assert {k: (v["right"], v["predicted"], v["true"]) for k, v in s["per_status"].items()} == {
        "kept": (2, 2, 2), "moved": (1, 1, 1), "new": (1, 2, 1), "absent": (1, 1, 1)}
    assert s["per_status"]["new"]["precision"] == 0.5 and s["per_status"]["new"]["recall"] == 1.0
    assert s["recreated"] == 1 and s["recreated_objects"] == ["o6"]
    assert s["made_again"] == 1 and s["made_again_objects"] == ["o6"]  # o5 is the lamp's node the map had
    assert s["confusion"]["new"] == {"added": 1, "stayed": 1}
    assert summary_lines(s)[2] == "changes new: precision 0.500 recall 1.000 (1 right of 2 predicted, 1 true)"


def test_a_piece_the_first_build_missed_is_new_but_not_made_again():
    from dataclasses import replace

    tsm = updated()
    r2 = tsm.rooms["r2"]
    objects = tuple(o for o in r2.scene_graph.objects if o.id != "o5")  # the first build never found the lamp
    tsm = replace(tsm, topo=replace(tsm.topo, rooms={**tsm.rooms, "r2": replace(r2, scene_graph=SceneGraph(objects))}))
    s = evaluate_changes(tsm, TRUTH)
    assert (s["recreated"], s["made_again"]) == (1, 0)
    assert summary_lines(s)[-1] == ("changes: 1 new node(s) for objects that stayed, 0 of them made again beside a node "
                                    "the map had (the others: pieces the first build never found)")


def test_a_move_to_the_wrong_place_is_not_right():
    tsm = updated()
    cup = tsm.rooms["r2"].scene_graph.object("o2")
    far = cup.__class__(cup.id, cup.label, (9.0, 1.0, 0.5), status="moved",
                        sightings=(cup.sightings[0], Sighting(DAY, "r2", (9.0, 1.0, 0.5))))
    objects = tuple(far if o.id == "o2" else o for o in tsm.rooms["r2"].scene_graph.objects)
    from dataclasses import replace

    tsm = replace(tsm, topo=replace(tsm.topo, rooms={**tsm.rooms, "r2": replace(tsm.rooms["r2"], scene_graph=SceneGraph(objects))}))
    assert evaluate_changes(tsm, TRUTH)["per_status"]["moved"]["right"] == 0


@pytest.mark.parametrize("data, match", [
    ([], "expected an object with an 'objects' list"),
    ({"objects": []}, "'offset' .* is not a number"),
    ({"offset": 1, "objects": [{"id": "a", "label": "cup", "status": "gone"}]}, r"objects\[0\]: status 'gone'"),
    ({"offset": 1, "objects": [{"id": "a", "label": "cup", "status": "moved", "before": place("r", 1)}]},
     r"objects\[0\]\.after: needs a 'room' and a 'center'"),
    ({"offset": 1, "objects": [{"label": "cup", "status": "stayed"}]}, r"objects\[0\]: needs an 'id' and a 'label'"),
])
def test_truth_errors(data, match):
    with pytest.raises(FormatError, match=match):
        check_changes(data)


def test_read_changes(tmp_path):
    path = tmp_path / "changes.json"
    path.write_text(json.dumps(TRUTH))
    assert read_changes(path)["offset"] == DAY
    with pytest.raises(FormatError, match="no such changes file"):
        read_changes(tmp_path / "none.json")
    path.write_text("{")
    with pytest.raises(FormatError, match="not a JSON file"):
        read_changes(path)
