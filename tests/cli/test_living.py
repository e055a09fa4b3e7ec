"""tsm-kg diff (sentences and --json) and tsm-kg update's argument and error handling."""

from __future__ import annotations

import json

import pytest

from tsm_kg.cli import COMMAND_MODULES, main
from tsm_kg.io import tsmjson


@pytest.fixture
def two_builds(flat, living_flat, tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    for folder, tsm in ((old, flat), (new, living_flat)):
        folder.mkdir()
        tsmjson.write(tsm, folder / "tsm.json")
    return old, new


def test_registered():
    assert "living" in COMMAND_MODULES


def test_diff_json_follows_formats_10(two_builds, capsys):
    old, new = two_builds
    assert main(["diff", str(old), str(new), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out == {
        # the cup (obj_2) came from the bedroom before NEW's last recording, but OLD already has it on the kitchen
        # table: between these two versions it did not move
        "moved": [],
        "added": [],
        "removed": [{"object": "obj_10", "label": "lamp", "room": "room_3", "position": [4.0, 6.0, 0.5]}],
    }


def test_diff_sentences_and_a_move(two_builds, living_flat, tmp_path, capsys):
    old, new = two_builds
    from dataclasses import replace

    # the bed moves to the corridor in a third version
    rooms = dict(living_flat.rooms)
    bed = rooms["room_3"].scene_graph.object("obj_9")
    sg3 = rooms["room_3"].scene_graph
    rooms["room_3"] = replace(rooms["room_3"], scene_graph=replace(
        sg3, objects=tuple(o for o in sg3.objects if o.id != "obj_9"),
        relations=tuple(r for r in sg3.relations if "obj_9" not in (r.subject, r.object))))
    sg2 = rooms["room_2"].scene_graph
    rooms["room_2"] = replace(rooms["room_2"], scene_graph=replace(sg2, objects=sg2.objects + (
        replace(bed, position=(5.0, 2.0, 0.3)),)))
    third = tmp_path / "third"
    third.mkdir()
    tsmjson.write(replace(living_flat, topo=replace(living_flat.topo, rooms=rooms)), third / "tsm.json")
    assert main(["diff", str(new), str(third)]) == 0
    assert capsys.readouterr().out.splitlines() == ["moved: the bed (obj_9) from bedroom_1 (room_3) to corridor_1 (room_2), 4.00 m"]
    assert main(["diff", str(old), str(old)]) == 0
    assert capsys.readouterr().out == "no changes\n"
    assert main(["diff", str(old), str(new)]) == 0
    assert capsys.readouterr().out == "removed: the lamp (obj_10) from bedroom_1 (room_3) at (4.00, 6.00, 0.50)\n"


def test_diff_tolerance(two_builds, capsys):
    old, new = two_builds
    # obj_8 is at (5.0, 2.5, 0.9) in both; a tolerance of 0 still calls it in place
    assert main(["diff", str(old), str(new), "--json", "--tolerance", "0"]) == 0
    assert json.loads(capsys.readouterr().out)["moved"] == []


@pytest.mark.parametrize("argv, message", [
    (["diff", "nowhere", "nowhere"], "tsm-kg: error: nowhere: no such file or folder"),
    (["update", "nowhere", "nowhere.yaml"], "tsm-kg: error: nowhere: not a build folder"),
])
def test_errors_are_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1 and "Traceback" not in err


def test_bad_time_is_an_argument_error(capsys):
    assert main(["update", "out", "c.yaml", "--time", "tuesday"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("tsm-kg: error: argument --time: ")
    assert "expected seconds since 1970 or an ISO date, got 'tuesday'" in err


def test_diff_says_within_for_a_move_inside_one_room(flat):
    from dataclasses import replace

    from tsm_kg.changes import diff

    rooms = dict(flat.rooms)
    sg = rooms["room_2"].scene_graph
    rooms["room_2"] = replace(rooms["room_2"], scene_graph=replace(sg, objects=tuple(
        replace(o, position=(6.0, 2.5, 0.9)) if o.id == "obj_8" else o for o in sg.objects)))
    later = replace(flat, topo=replace(flat.topo, rooms=rooms))
    assert diff(flat, later).sentences(flat, later) == ["moved: the lamp (obj_8) within corridor_1 (room_2), 1.00 m"]
    assert diff(flat, later, tolerance=1.5).sentences(flat, later) == ["no changes"]
