"""tsm_kg.evaluate on a hand-made truth / TSM pair with figures worked out by hand, and the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tsm_kg.cli import main
from tsm_kg.errors import FormatError
from tsm_kg.evaluate import evaluate, evaluate_dir, match_objects, summary_lines
from tsm_kg.io import tsmjson
from tsm_kg.model import TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, TopoMap

TRUTH = {
    "rooms": {
        "r1": {"label": "kitchen_1", "position": [2.0, 2.0], "rects": [[0, 0, 4, 4]]},
        "r2": {"label": "bedroom_1", "position": [6.0, 2.0], "rects": [[4, 0, 8, 4]]},
    },
    "doors": {"d1": {"a": [4, 1.5], "b": [4, 2.5], "position": [4.0, 2.0], "rooms": ["r1", "r2"]}},
    "edges": [
        {"source": "r1", "target": "d1", "behavior": "LR", "room": "r1"},
        {"source": "d1", "target": "r1", "behavior": "ER", "room": "r1"},
        {"source": "r2", "target": "d1", "behavior": "LR", "room": "r2"},
        {"source": "d1", "target": "r2", "behavior": "ER", "room": "r2"},
    ],
    "routes": [
        {"source": "r1", "target": "r2", "nodes": ["r1", "d1", "r2"], "text": "leave kitchen_1, enter bedroom_1"},
        {"source": "r2", "target": "r1", "nodes": ["r2", "d1", "r1"], "text": "leave bedroom_1, enter kitchen_1"},
    ],
    "objects": [
        {"id": "table_1", "label": "table", "room": "r1", "center": [1.0, 1.0, 0.4]},
        {"id": "cup_1", "label": "cup", "room": "r1", "center": [1.0, 1.0, 0.8]},
        {"id": "cup_2", "label": "cup", "room": "r1", "center": [3.0, 3.0, 0.8]},
        {"id": "bed_1", "label": "bed", "room": "r2", "center": [6.0, 2.0, 0.3]},
    ],
    "relations": [
        {"subject": "cup_1", "predicate": "on", "object": "table_1"},
        {"subject": "cup_2", "predicate": "next_to", "object": "table_1"},
    ],
    "frame_rooms": ["r1", "r1", "r1", None, "r2", "r2"],
}

REPORT = {"rooms": {"room_a": {"frame_ranges": [[0, 2]]}, "room_b": {"frame_ranges": [[3, 4]]}}}


def built() -> TSM:
    o = lambda i, lbl, *p: SceneObject(i, lbl, p)  # noqa: E731
    room_a = Room("room_a", "kitchen_1", (1.5, 2.1), SceneGraph(
        (o("t", "table", 1.1, 1.0, 0.4), o("c", "cup", 1.0, 1.2, 0.8), o("c2", "cup", 1.2, 1.2, 0.8),
         o("x", "cup", 3.4, 3.0, 0.8)),
        (Relation("c", "on", "t"), Relation("c2", "on", "t"), Relation("x", "next_to", "t"), Relation("c", "near", "t"))))
    room_b = Room("room_b", "room_2", (6.0, 2.1), SceneGraph((o("bed", "bed", 6.0, 2.6, 0.3),)), label_confidence=0.0)
    door = Door("dd", (4.0, 2.1), (4.0, 1.6), (4.0, 2.6), ("room_a", "room_b"))
    edges = (Edge("room_a", "dd", Behavior.LR, 2.5, "room_a"), Edge("dd", "room_a", Behavior.ER, 2.5, "room_a"),
             Edge("room_b", "dd", Behavior.LR, 3.0, "room_b"), Edge("dd", "room_b", Behavior.CR, 3.0, "room_b"))
    return TSM(TopoMap({"room_a": room_a, "room_b": room_b}, {"dd": door}, edges))


def test_figures_worked_by_hand() -> None:
    s = evaluate(built(), TRUTH, report=REPORT)
    assert s["rooms"]["map"] == {"room_a": "r1", "room_b": "r2"}
    assert (s["labels"]["right"], s["labels"]["accuracy"], s["labels"]["automatic"]) == (1, 0.5, 1)
    assert s["labels"]["wrong"] == {"room_b": ["room_2", "bedroom_1"]}
    o = s["objects"]
    # t-table_1 (0.1 m), c-cup_1 (0.2 m), x-cup_2 (0.4 m); c2 is a second cup_1; the bed is 0.6 m off.
    assert o["map"] == {"c": "cup_1", "t": "table_1", "x": "cup_2"}
    assert (o["built"], o["true"], o["matched"], o["precision"], o["recall"]) == (5, 4, 3, 0.6, 0.75)
    assert (o["duplicates"], o["duplicate_ids"], o["false"], o["missed"]) == (1, ["c2"], ["bed"], ["bed_1"])
    assert o["mean_centre_error"] == pytest.approx(0.7 / 3, abs=1e-6)
    assert o["per_label"]["cup"] == {"built": 3, "true": 2, "matched": 2}
    rel = s["relations"]
    assert rel["per_predicate"]["on"] == {"built": 2, "true": 1, "right": 1, "found": 1, "precision": 0.5, "recall": 1.0}
    assert rel["per_predicate"]["next_to"] == {"built": 1, "true": 1, "right": 1, "found": 1, "precision": 1.0, "recall": 1.0}
    assert rel["unscored"] == {"near": 1}
    d = s["doors"]
    assert (d["matched"], d["rooms_right"], d["map"]) == (1, 1, {"dd": "d1"})
    e = s["edges"]
    assert (e["right"], e["precision"], e["recall"], e["behaviour_accuracy"]) == (3, 0.75, 0.75, 0.75)
    assert e["distance_mae"] is None
    # 2.5 m over the 2.5 m from room_a to dd, 3.0 m over the 2.0 m from room_b.
    assert e["distance_to_straight_line"] == {"edges": 4, "min": 1.0, "mean": 1.25, "max": 1.5}
    r = s["routes"]
    # No ER edge enters room_b, so r1 -> r2 has no route; r2 -> r1 is exact but reads "leave room_2".
    assert (r["true"], r["exact"], r["exactness"], r["text_exact"]) == (2, 1, 0.5, 0)
    assert r["wrong"][0]["source"] == "r1" and "no route" in r["wrong"][0]["error"]
    assert s["split"] == {"frames": 6, "scored": 5, "right": 4, "unassigned": 1, "accuracy": 0.8}
    text = "\n".join(summary_lines(s))
    assert "objects: precision 0.600 recall 0.750" in text
    assert "split: 4/5 frames right (0.800), 1 unassigned" in text


def test_hungarian_beats_greedy() -> None:
    # Greedy by distance takes a-x (0.25) and leaves b 1.15 m from y; the assignment matches both.
    m = match_objects([("a", "cup", (0, 0, 0)), ("b", "cup", (0.7, 0, 0))], [("x", "cup", (0.25, 0, 0)), ("y", "cup", (-0.45, 0, 0))])
    assert m == {"a": "y", "b": "x"}
    assert match_objects([("a", "cup", (0, 0, 0))], [("x", "mug", (0, 0, 0))]) == {}


def test_sequence_frame_rooms_need_an_align() -> None:
    t = built()
    rooms = dict(t.rooms)
    rooms["room_b"] = Room("room_b", "bedroom_1", (6.0, 2.1), SceneGraph((SceneObject("bed", "bed", (0.0, 0.0, 0.3)),)),
                           frame="sequence")
    seq = TSM(TopoMap(rooms, dict(t.doors), t.edges))
    s = evaluate(seq, TRUTH)
    assert s["objects"]["skipped"] == {"rooms": ["room_b"], "built_objects": 1, "true_objects": 1}
    assert (s["objects"]["built"], s["objects"]["true"]) == (4, 3)
    truth = json.loads(json.dumps(TRUTH))
    truth["rooms"]["room_b"] = {"label": "bedroom_1", "position": [6.5, 2.5],
                                "align": [[1, 0, 0, 6.0], [0, 1, 0, 2.0], [0, 0, 1, 0], [0, 0, 0, 1]]}
    truth["rooms"]["r2"]["rects"] = [[4, 0, 8, 4]]
    s = evaluate(seq, truth)
    assert s["objects"]["map"]["bed"] == "bed_1"
    assert s["objects"]["skipped"]["rooms"] == []


def test_no_report_no_split_and_minimal_truth() -> None:
    s = evaluate(built(), {"rooms": TRUTH["rooms"]})
    assert s["split"] is None and s["edges"] is None and s["routes"] is None
    assert s["objects"]["true"] == 0 and s["objects"]["recall"] is None


def write_build(tmp: Path) -> tuple[Path, Path]:
    out = tmp / "out"
    out.mkdir()
    tsmjson.write(built(), out / "tsm.json")
    (out / "report.json").write_text(json.dumps(REPORT))
    truth = tmp / "truth.json"
    truth.write_text(json.dumps(TRUTH))
    return out, truth


def test_cli_text_and_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, truth = write_build(tmp_path)
    assert main(["evaluate", str(out), "--truth", str(truth)]) == 0
    text = capsys.readouterr().out
    assert "routes: 1/2 exact, 0 with the exact text" in text
    assert "relation on: precision 0.500 recall 1.000" in text
    assert main(["evaluate", str(out / "tsm.json"), "--truth", str(truth), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["split"]["accuracy"] == 0.8  # report.json beside tsm.json is read
    assert data["objects"]["precision"] == 0.6


def test_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, truth = write_build(tmp_path)
    with pytest.raises(FormatError, match="no such truth file"):
        evaluate_dir(out, tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(FormatError, match="bad.json: not valid JSON"):
        evaluate_dir(out, bad)
    bad.write_text("[1, 2]")
    with pytest.raises(FormatError, match="a 'rooms' object"):
        evaluate_dir(out, bad)
    bad.write_text(json.dumps({"rooms": {"r1": {"label": "kitchen_1"}}}))
    with pytest.raises(FormatError, match="rooms.r1: needs a 'position'"):
        evaluate_dir(out, bad)
    (out / "report.json").write_text("{")
    with pytest.raises(FormatError, match="report.json: not valid JSON"):
        evaluate_dir(out, truth)
    assert main(["evaluate", str(out), "--truth", str(tmp_path / "missing.json")]) == 2
    assert "report.json: not valid JSON" in capsys.readouterr().err
    assert main(["evaluate", str(out), "--truth", str(truth), "--radius", "-1"]) == 2
    assert capsys.readouterr().err == ("tsm-kg: error: argument --radius: expected a finite number > 0 (metres), "
                                       "got '-1'\n")


def test_demo_ground_truth_scores_perfectly() -> None:
    from tsm_kg.sim.demo import demo_dir

    s = evaluate_dir(demo_dir(), demo_dir() / "truth.json")
    assert (s["objects"]["precision"], s["objects"]["recall"], s["objects"]["duplicates"]) == (1.0, 1.0, 0)
    assert s["relations"]["per_predicate"]["on"]["recall"] == 1.0
    assert s["routes"]["exact"] == s["routes"]["true"] == 56
    assert s["doors"]["rooms_accuracy"] == 1.0 and s["edges"]["behaviour_accuracy"] == 1.0


def test_frames_file_gives_the_split(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, _ = write_build(tmp_path)
    truth = tmp_path / "nofr.json"
    truth.write_text(json.dumps({k: v for k, v in TRUTH.items() if k != "frame_rooms"}))
    assert evaluate_dir(out, truth)["split"] is None
    frames = tmp_path / "exploration_truth.json"
    frames.write_text(json.dumps({"fps": 5, "frame_rooms": ["r1", "r2", "r2", "r2", "r2", "r2"]}))
    # frames 0-2 -> room_a (r1), 3-4 -> room_b (r2), 5 unassigned: right are 0, 3, 4.
    assert evaluate_dir(out, truth, frames=frames)["split"] == {
        "frames": 6, "scored": 6, "right": 3, "unassigned": 1, "accuracy": 0.5}
    assert main(["evaluate", str(out), "--truth", str(truth), "--frames", str(frames)]) == 0
    assert "split: 3/6 frames right (0.500), 1 unassigned" in capsys.readouterr().out
    frames.write_text(json.dumps({"frames": []}))
    with pytest.raises(FormatError, match="'frame_rooms' list"):
        evaluate_dir(out, truth, frames=frames)
    with pytest.raises(FormatError, match="no such frames file"):
        evaluate_dir(out, truth, frames=tmp_path / "nope.json")


def test_per_room_table_found_missed_extra_duplicates_wrong_room():
    from tsm_kg.evaluate import per_room_lines, room_precision
    from tsm_kg.model import TSM, Room, SceneGraph, SceneObject, TopoMap

    def obj(oid, label, x, y):
        return SceneObject(oid, label, (x, y, 0.5))

    truth = {
        "rooms": {"r1": {"label": "kitchen_1", "position": [1.0, 1.0], "rects": [[0, 0, 3, 3]]},
                  "r2": {"label": "bedroom_1", "position": [4.0, 1.0], "rects": [[3, 0, 6, 3]]}},
        "objects": [{"id": "table_1", "label": "table", "room": "r1", "center": [1.0, 1.0, 0.5]},
                    {"id": "cup_1", "label": "cup", "room": "r1", "center": [2.0, 2.0, 0.5]},
                    {"id": "bed_1", "label": "bed", "room": "r2", "center": [4.5, 1.5, 0.5]},
                    {"id": "lamp_1", "label": "lamp", "room": "r2", "center": [5.5, 0.5, 0.5]}],
    }  # fmt: skip
    kitchen = SceneGraph((obj("a", "table", 1.1, 1.0), obj("b", "table", 1.0, 1.2), obj("c", "bed", 4.4, 1.5),
                          obj("d", "sofa", 0.5, 2.5)))  # fmt: skip
    bedroom = SceneGraph((obj("e", "lamp", 5.5, 0.6),))
    built = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 1.0), kitchen),
                         "room_2": Room("room_2", "bedroom_1", (4.0, 1.0), bedroom)}, {}))  # fmt: skip
    per_room = evaluate(built, truth)["objects"]["per_room"]
    assert per_room["room_1"] == {
        "true_room": "r1", "built": 4, "true": 2, "found": 1, "missed": ["cup"], "extra": ["sofa"],
        "duplicates": ["table"], "wrong_room": [["bed", "r2"]], "found_elsewhere": [], "precision": 0.25, "recall": 0.5,
    }  # fmt: skip
    assert per_room["room_2"]["found"] == 1 and per_room["room_2"]["found_elsewhere"] == [["bed", "room_1"]]
    assert per_room["room_2"]["missed"] == [] and per_room["room_2"]["recall"] == 0.5
    assert room_precision(per_room) == 0.4  # 2 of the 5 built objects are in their own room
    lines = per_room_lines(per_room)
    assert lines[0] == "objects per room (in the right room: precision 0.400):"
    assert lines[2].split()[:8] == ["room_1", "r1", "4", "1", "1", "1", "1", "1"]
    assert "missed: cup; extra: sofa; twice: table; wrong room: bed (of r2)" in lines[2]
    assert "filed elsewhere: bed (in room_1)" in lines[3]
