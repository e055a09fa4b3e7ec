"""``tsm-kg update`` end to end on the small rendered house: a second visit, scoring, composition, atomicity, errors.

The second visit is made by hand: the nightstand moves from the bedroom to the kitchen, the kitchen's table
is taken away and a box arrives in the living room; the refrigerator, sofa, tv and bed stay.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from tsm_kg.changes import diff
from tsm_kg.errors import ConfigError, UpdateError
from tsm_kg.evaluate_changes import evaluate_changes, read_changes
from tsm_kg.io import tsmjson
from tsm_kg.living import update
from tsm_kg.model import ObjectStatus
from tsm_kg.sim.changes import DAY, TrueChange, write_visit
from tsm_kg.sim.house import Furniture


def second_house(house):
    pieces = {f.id: f for f in house.furniture}
    moved = replace(pieces["nightstand_1"], room="room_1", centre=(2.3, 0.7, 0.275))
    box = Furniture("box_1", "box", "room_2", (5.3, 1.6, 0.15), (0.4, 0.3, 0.3))
    kept = [f for f in house.furniture if f.id not in ("nightstand_1", "table_1")]
    changes = [TrueChange("nightstand_1", "nightstand", "moved", ("room_3", pieces["nightstand_1"].centre),
                          ("room_1", moved.centre)),
               TrueChange("table_1", "table", "removed", ("room_1", pieces["table_1"].centre), None),
               TrueChange("box_1", "box", "added", None, ("room_2", box.centre))]
    changes += [TrueChange(f.id, f.label, "stayed", (f.room, f.centre), (f.room, f.centre)) for f in kept]
    return replace(house, furniture=tuple(kept) + (moved, box)), sorted(changes, key=lambda c: c.id)


@pytest.fixture(scope="module")
def living(small_inputs, tmp_path_factory, kit):
    from tsm_kg.build import build

    root = tmp_path_factory.mktemp("living")
    changed, changes = second_house(kit.small_house())
    write_visit(changed, changes, small_inputs / "visit2", n_frames=16, size=(96, 72), exploration=False)
    for name, rooms in (("visit2.yaml", ("room_1", "room_2", "room_3")), ("visit2_a.yaml", ("room_3",)),
                        ("visit2_b.yaml", ("room_1", "room_2"))):
        listed = "".join(f"  {r}: visit2/scans/{r}\n" for r in rooms)
        (small_inputs / name).write_text(f"name: small_house\ntopology: topology.yaml\nrooms:\n{listed}"
                                         f"detector: scannet-labels\n")
    first = build(small_inputs / "rooms.yaml", root / "v1", jobs=1, quiet=True, word_similarity=kit.words)
    run = update(first.out_dir, small_inputs / "visit2.yaml", root / "v2", jobs=1, quiet=True, word_similarity=kit.words)
    return root, first, run


def test_update_finds_each_change_and_keeps_ids(living, small_inputs):
    root, first, run = living
    kinds = {(c.kind, c.label) for c in run.changes if c.kind != "kept"}
    assert kinds == {("moved", "nightstand"), ("absent", "table"), ("new", "box")}
    assert run.counts == {"kept": 4, "moved": 1, "new": 1, "absent": 1, "not_seen": 0}
    ids_before = {o.id for r in first.tsm.rooms.values() for o in r.scene_graph.objects}
    ids_after = {o.id for r in run.tsm.rooms.values() for o in r.scene_graph.objects}
    assert ids_before < ids_after and len(ids_after - ids_before) == 1  # no node made again for what stayed
    stand = next(c for c in run.changes if c.kind == "moved")
    assert (stand.from_room, stand.to_room) == ("room_3", "room_1")
    room = run.tsm.room_of_object(stand.object)
    obj = room.scene_graph.object(stand.object)
    assert room.id == "room_1" and obj.status is ObjectStatus.MOVED
    assert [s.room for s in obj.sightings] == ["room_3", "room_1"]
    # every object carries the FORMATS.md 10 fields; times from the recordings' timestamps
    assert all(o.timed for r in run.tsm.rooms.values() for o in r.scene_graph.objects)
    assert obj.first_seen == 0.0 and obj.last_seen == DAY
    scores = evaluate_changes(run.tsm, read_changes(small_inputs / "visit2" / "changes.json"))
    assert {s: (r["precision"], r["recall"]) for s, r in scores["per_status"].items()} == {
        "kept": (1.0, 1.0), "moved": (1.0, 1.0), "new": (1.0, 1.0), "absent": (1.0, 1.0)}
    assert scores["recreated"] == 0


def test_update_writes_a_build_folder(living):
    root, first, run = living
    out = run.out_dir
    names = sorted(p.name for p in out.iterdir())
    assert names == ["appearance.json", "index.html", "map.png", "report.json", "scene_graphs", "thumbnails",
                     "tsm.json", "tsm.ttl"]
    assert tsmjson.read(out / "tsm.json") == run.tsm
    from tsm_kg.io.rdf.parse import read as read_rdf

    assert read_rdf(out / "tsm.ttl") == run.tsm
    report = json.loads((out / "report.json").read_text())
    assert list(report["stages"]) == ["read", "config", "topology", "perception", "rooms", "associate", "write"]
    assert report["update"]["counts"]["moved"] == 1 and set(report["rooms"]) == {"room_1", "room_2", "room_3"}
    assert report["rooms"]["room_1"]["time"] == DAY
    new = next(c.object for c in run.changes if c.kind == "new")
    assert (out / "thumbnails" / f"{new}.png").is_file()
    assert (out / run.tsm.map).resolve() == (first.out_dir / first.tsm.map).resolve()


def test_two_updates_compose(living, small_inputs, kit):
    root, first, joint = living
    a = update(first.out_dir, small_inputs / "visit2_a.yaml", root / "a", jobs=1, quiet=True, word_similarity=kit.words)
    assert {(c.kind, c.label) for c in a.changes if c.kind != "kept"} == {("absent", "nightstand")}
    ab = update(a.out_dir, small_inputs / "visit2_b.yaml", root / "ab", jobs=1, quiet=True, word_similarity=kit.words)
    assert {(c.kind, c.label) for c in ab.changes if c.kind != "kept"} == {("moved", "nightstand"), ("absent", "table"),
                                                                            ("new", "box")}

    def untimed(tsm):
        rooms = {rid: replace(r, scene_graph=replace(r.scene_graph, objects=tuple(
            replace(o, first_seen=0.0, last_seen=0.0, sightings=tuple(replace(s, time=0.0) for s in o.sightings))
            for o in r.scene_graph.objects))) for rid, r in r_items(tsm)}
        return replace(tsm, topo=replace(tsm.topo, rooms=rooms))

    def r_items(tsm):
        return tsm.rooms.items()

    assert untimed(ab.tsm) == untimed(joint.tsm)
    assert diff(first.tsm, ab.tsm).to_json() == diff(first.tsm, joint.tsm).to_json()


def test_failed_update_leaves_the_build_as_it_was(living, small_inputs, tmp_path, kit):
    root, first, _ = living
    out = tmp_path / "v1"
    shutil.copytree(first.out_dir, out)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    (small_inputs / "visit2_bad.yaml").write_text("name: small_house\ntopology: topology.yaml\nrooms:\n"
                                                 "  room_9: visit2/scans/room_1\ndetector: scannet-labels\n")
    with pytest.raises(ConfigError, match=r"rooms.room_9': the build .* has no room 'room_9'"):
        update(out, small_inputs / "visit2_bad.yaml", jobs=1, quiet=True, word_similarity=kit.words)
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v1"]  # no temporary folder left behind


def test_a_changed_topology_needs_the_flag(living, small_inputs, tmp_path, kit):
    root, first, _ = living
    text = (small_inputs / "topology.yaml").read_text()
    moved = text.replace("position: [1.5, 1.5]", "position: [1.0, 1.0]")
    assert moved != text
    (small_inputs / "topology_moved.yaml").write_text(moved)
    (small_inputs / "visit2_topo.yaml").write_text((small_inputs / "visit2.yaml").read_text().replace(
        "topology: topology.yaml", "topology: topology_moved.yaml"))
    with pytest.raises(UpdateError, match=r"the topology differs from the build .*room room_1 moved from "
                                          r"\(1.50, 1.50\) to \(1.00, 1.00\).*give --topology"):
        update(first.out_dir, small_inputs / "visit2_topo.yaml", tmp_path / "x", jobs=1, quiet=True,
               word_similarity=kit.words)
    assert not (tmp_path / "x").exists()
    run = update(first.out_dir, small_inputs / "visit2_topo.yaml", tmp_path / "y", jobs=1, quiet=True,
                 word_similarity=kit.words, topology=True)
    assert run.tsm.rooms["room_1"].position == (1.0, 1.0) and any("took the new topology" in n for n in run.notes)
    assert {c.kind for c in run.changes} >= {"moved", "absent", "new"}


def test_update_errors(living, tmp_path, small_inputs):
    _, first, run = living
    with pytest.raises(UpdateError, match="not a build folder"):
        update(tmp_path / "nothing", small_inputs / "visit2.yaml")
    with pytest.raises(UpdateError, match=r"--time -5.0 is not a time"):
        update(first.out_dir, small_inputs / "visit2.yaml", at=-5.0)
    # updating the second visit with the first visit's recording: it is older than the map's sightings
    with pytest.raises(UpdateError, match=r"room room_1: the recording's time 0.0 is earlier than the map's latest "
                                          r"sighting 86400.0; give its time with --time"):
        update(run.out_dir, small_inputs / "rooms.yaml", tmp_path / "z", jobs=1, quiet=True)


def test_command_line_update(living, small_inputs, tmp_path, kit, monkeypatch, capsys):
    from tsm_kg import build as build_mod
    from tsm_kg.cli import main

    # the test's word similarity instead of the sentence model's (the command line has no option for it)
    monkeypatch.setattr(build_mod, "_label_table", lambda names, ignore: build_mod.LabelTable(
        {(a, b): kit.words(a, b) for a in names for b in names if a < b}))
    _, first, _ = living
    out = tmp_path / "v1"
    shutil.copytree(first.out_dir, out)
    assert main(["update", str(out), str(small_inputs / "visit2.yaml"), "--time", "2024-12-16T09:30:00Z",
                 "--jobs", "1", "--quiet"]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    tsm = tsmjson.read(out / "tsm.json")
    stand = next(o for r in tsm.rooms.values() for o in r.scene_graph.objects if o.label == "nightstand")
    assert stand.last_seen == 1734341400.0 and stand.status is ObjectStatus.MOVED
    assert main(["diff", str(first.out_dir), str(out), "--json"]) == 0
    changes = json.loads(capsys.readouterr().out)
    assert [(m["label"], m["from_room"], m["to_room"]) for m in changes["moved"]] == [("nightstand", "room_3", "room_1")]
    assert [a["label"] for a in changes["added"]] == ["box"] and [r["label"] for r in changes["removed"]] == ["table"]
    assert main(["evaluate", str(out), "--truth", str(small_inputs / "visit2" / "truth.json"), "--changes",
                 str(small_inputs / "visit2" / "changes.json")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "changes moved: precision 1.000 recall 1.000 (1 right of 1 predicted, 1 true)" in lines
