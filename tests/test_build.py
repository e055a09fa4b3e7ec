"""``tsm-kg build`` end to end on the small rendered house: both modes, report counters, outputs, atomicity."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from tsm_kg.build import REPORT_KEYS, build
from tsm_kg.cli import main
from tsm_kg.errors import ConfigError, SequenceError
from tsm_kg.io import tsmjson
from tsm_kg.sim.explore import read_explore_truth


def labels_of(house) -> dict[str, list[str]]:
    return {r.id: sorted(f.label for f in house.furniture_in(r.id)) for r in house.rooms}


def near_piece(house, obj, room_id: str) -> bool:
    """Whether the object lies within 0.3 m (in x, y) of the box of a piece of its label in that room."""
    for f in house.furniture_in(room_id):
        if f.label != obj.label:
            continue
        fp = f.footprint
        dx = max(fp.x0 - obj.position[0], obj.position[0] - fp.x1, 0.0)
        dy = max(fp.y0 - obj.position[1], obj.position[1] - fp.y1, 0.0)
        if math.hypot(dx, dy) <= 0.3:
            return True
    return False


@pytest.fixture(scope="module")
def rooms_build(small_inputs, tmp_path_factory, kit):
    out = tmp_path_factory.mktemp("builds") / "rooms_out"
    return build(small_inputs / "rooms.yaml", out, jobs=2, quiet=True, word_similarity=kit.words)


@pytest.fixture(scope="module")
def explore_build(small_inputs, tmp_path_factory, kit):
    out = tmp_path_factory.mktemp("builds") / "explore_out"
    return build(small_inputs / "explore.yaml", out, jobs=1, quiet=True, word_similarity=kit.words)


def test_per_room_build_report_and_outputs(rooms_build, small_inputs):
    r = rooms_build
    names = sorted(p.name for p in r.out_dir.iterdir())
    assert names == ["appearance.json", "index.html", "map.png", "report.json", "scene_graphs", "thumbnails", "tsm.json",
                     "tsm.ttl"]
    assert sorted(p.stem for p in (r.out_dir / "scene_graphs").glob("*.png")) == sorted(r.tsm.rooms)
    objects = {o.id for room in r.tsm.rooms.values() for o in room.scene_graph.objects}
    assert len(objects) == 6 and {p.stem for p in (r.out_dir / "thumbnails").glob("*.png")} == objects
    page = (r.out_dir / "index.html").read_text(encoding="utf-8")
    assert all(room.label in page for room in r.tsm.rooms.values())
    assert "Frames kept per room" in page and '"kge_kept"' in page
    report = json.loads((r.out_dir / "report.json").read_text())
    assert report == r.report
    assert list(report["stages"]) == ["config", "topology", "perception", "rooms", "labels", "write"]
    assert "split" not in report and report["warnings"] == [] and report["objects_outside"] == 0
    assert sorted(report["rooms"]) == ["room_1", "room_2", "room_3"]
    counters = list(report["rooms"].values())
    assert [list(c)[: len(REPORT_KEYS)] for c in counters] == [list(REPORT_KEYS)] * 3  # FORMATS.md 6 order
    assert [(c["frames"], c["no_pose"], c["frame"]) for c in counters] == [(16, 2, "map")] * 3  # align.txt: map frame
    assert not any("frame_ranges" in c for c in counters)
    assert all(c["keyframes"] >= 1 and 2 <= c["objects"] <= c["objects_before_merge"] for c in counters)
    assert all(c["abir_kept"] + c["blurry"] == 14 and c["kge_kept"] == c["keyframes"] + c["anchor_frames"]
               for c in counters)  # fmt: skip
    assert all(c["sdr_kept"] == c["detections_kept"] > c["objects"] for c in counters)
    assert [c["objects_moved_out"] for c in counters] == [{}] * 3 and [c["regions_tested"] for c in counters] == [True] * 3


def test_per_room_build_objects_in_the_map_frame(rooms_build, kit):
    house = kit.small_house()
    tsm = rooms_build.tsm
    assert [r.label for r in tsm.rooms.values()] == ["kitchen_1", "living_room_1", "bedroom_1"]
    assert [r.frame for r in tsm.rooms.values()] == ["map"] * 3
    assert {rid: sorted(o.label for o in room.scene_graph.objects) for rid, room in tsm.rooms.items()} == labels_of(house)
    far = [(rid, o.id) for rid, room in tsm.rooms.items() for o in room.scene_graph.objects if not near_piece(house, o, rid)]
    assert far == []


def test_outputs_read_back(rooms_build):
    import pyoxigraph

    out = rooms_build.out_dir
    assert tsmjson.read(out / "tsm.json") == rooms_build.tsm
    store = pyoxigraph.Store()
    store.load(path=str(out / "tsm.ttl"), format=pyoxigraph.RdfFormat.TURTLE)
    assert len(store) > 50
    assert (out / rooms_build.tsm.map).resolve().name == "map.yaml" and (out / rooms_build.tsm.map).is_file()


def test_exploration_build_frame_ranges_match_the_truth(explore_build, small_inputs, kit):
    SETTINGS = kit.SETTINGS
    r = explore_build
    truth = read_explore_truth(small_inputs / "explore")
    assert truth.tour == ("room_1", "room_2", "room_3") and truth.doors == ("door_1", "door_2")
    assert sorted(r.report["rooms"]) == ["room_1", "room_2", "room_3"]
    assigned: dict[int, str] = {}
    counts = []
    for room_id, counters in r.report["rooms"].items():
        ranges = counters["frame_ranges"]
        frames = [i for a, b in ranges for i in range(a, b + 1)]
        counts.append((counters["frames"], len(frames), all(a <= b for a, b in ranges)))
        assigned.update({i: room_id for i in frames})
    assert all(n == m > 0 and ok for n, m, ok in counts)  # the slice reads exactly its frames
    assert sum(m for _, m, _ in counts) == len(assigned)  # no frame in two rooms
    assert sorted(assigned) == list(range(truth.n_frames))  # door frames kept by their side
    right = sum(assigned[i] == room for i, room in enumerate(truth.frame_rooms))
    assert right / truth.n_frames >= 0.97
    split = r.report["split"]
    assert split["d_threshold"] == pytest.approx(math.sqrt(0.4**2 + (SETTINGS.log_interval * SETTINGS.speed / 2) ** 2))
    through = [(c["door"], c["from"], c["to"]) for c in split["crossings"]]
    # lingering in door_1 steps across its line and back; the turn-back in door_2 crosses nothing
    assert through.count(("door_1", "room_1", "room_2")) == through.count(("door_1", "room_2", "room_1")) + 1 >= 2
    assert through[-1] == ("door_2", "room_2", "room_3") and through.count(("door_2", "room_2", "room_3")) == 1
    assert list(r.report["stages"]) == ["config", "topology", "split", "perception", "rooms", "labels", "write"]


def test_exploration_build_files_objects_seen_through_doors_under_their_rooms(explore_build, kit):
    """The video of each room also shows the next room's furniture through the open door (see tests/sim)."""
    house = kit.small_house()
    tsm = explore_build.tsm
    assert [r.frame for r in tsm.rooms.values()] == ["map"] * 3
    assert {rid: sorted({o.label for o in room.scene_graph.objects}) for rid, room in tsm.rooms.items()} == \
        {rid: sorted(set(labels)) for rid, labels in labels_of(house).items()}  # fmt: skip
    far = [(rid, o.id) for rid, room in tsm.rooms.items() for o in room.scene_graph.objects if not near_piece(house, o, rid)]
    assert far == []
    moved = {rid: c["objects_moved_out"] for rid, c in explore_build.report["rooms"].items()}
    assert sum(sum(m.values()) for m in moved.values()) >= 1  # something seen through a door went to its room


def test_abir_that_rejects_most_frames_warns_and_reports(small_inputs, tmp_path, kit, capsys):
    cfg = tmp_path / "strict.yaml"
    cfg.write_text((small_inputs / "rooms.yaml").read_text().replace("topology.yaml", str(small_inputs / "topology.yaml"))
                   .replace("scans/", str(small_inputs / "scans") + "/")
                   + "perception:\n  abir_mode: paper\n  abir_offset: 100000.0\n")  # fmt: skip
    r = build(cfg, tmp_path / "out", jobs=1, quiet=True, word_similarity=kit.words)
    assert len(r.warnings) == 3 and r.warnings == r.report["warnings"]
    assert r.warnings[0].startswith("room room_1: ABIR (paper) rejected 14 of 14 frames as blurry (100%)")
    assert r.report["rooms"]["room_1"]["abir_warning"] == r.warnings[0]
    assert main(["build", str(cfg), "-o", str(tmp_path / "cli"), "--quiet", "--jobs", "1"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and all(line.startswith("tsm-kg: warning: room room_") for line in err)


def _tree(folder):
    """Every file under ``folder`` by relative path, with its bytes."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_failed_build_keeps_the_old_out(small_inputs, tmp_path, kit):
    words = kit.words
    out = tmp_path / "out"
    build(small_inputs / "rooms.yaml", out, jobs=1, quiet=True, word_similarity=words)
    before = _tree(out)
    broken = tmp_path / "broken"
    (broken / "color").mkdir(parents=True)  # no intrinsics: the reader fails when room_2's turn comes
    cfg = tmp_path / "broken.yaml"
    cfg.write_text((small_inputs / "rooms.yaml").read_text()
                   .replace("topology.yaml", str(small_inputs / "topology.yaml"))
                   .replace("scans/room_1", str(small_inputs / "scans/room_1"))
                   .replace("scans/room_2", str(broken))
                   .replace("scans/room_3", str(small_inputs / "scans/room_3")))  # fmt: skip
    for jobs in (1, 2):
        with pytest.raises(SequenceError, match=r"broken/intrinsic/intrinsic_color.txt: file not found"):
            build(cfg, out, jobs=jobs, quiet=True, word_similarity=words)
        assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken", "broken.yaml", "out"]  # no temporary folders


def test_build_failing_while_writing_keeps_the_old_out(small_inputs, tmp_path, kit, monkeypatch):
    out = tmp_path / "out"
    build(small_inputs / "rooms.yaml", out, jobs=1, quiet=True, word_similarity=kit.words)
    before = _tree(out)

    def broken_serialize(*args, **kwargs):
        raise OSError("disk full")

    # tsm.json is already in the new folder when the Turtle fails: none of it may reach OUT
    monkeypatch.setattr("tsm_kg.io.rdf.emit.serialize", broken_serialize)
    with pytest.raises(OSError, match="disk full"):
        build(small_inputs / "rooms.yaml", out, jobs=1, quiet=True, word_similarity=kit.words)
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_config_naming_a_room_the_topology_lacks(small_inputs, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(f"topology: {small_inputs / 'topology.yaml'}\nrooms:\n  room_9: {small_inputs / 'scans/room_1'}\n"
                   "detector: scannet-labels\n")  # fmt: skip
    with pytest.raises(ConfigError, match=r"c.yaml: key 'rooms.room_9': the topology .* has no room 'room_9' "
                                          r"\(rooms: room_1, room_2, room_3\)"):  # fmt: skip
        build(cfg, tmp_path / "out", quiet=True)
    bad = tmp_path / "d.yaml"
    bad.write_text(cfg.read_text().replace("room_9", "room_1").replace("scannet-labels", "yolo"))
    with pytest.raises(ConfigError, match=r"d.yaml: key 'detector': unknown detector 'yolo'"):
        build(bad, tmp_path / "out", quiet=True)
    bad.write_text(cfg.read_text().replace("room_9", "room_1") + "perception:\n  gate: fast\n")
    with pytest.raises(ConfigError, match=r"d.yaml: key 'perception': perception gate must be float"):
        build(bad, tmp_path / "out", quiet=True)
    with pytest.raises(ConfigError, match=r"jobs must be a whole number >= 1, got 0"):
        build(cfg, tmp_path / "out", jobs=0, quiet=True)
    assert not (tmp_path / "out").exists()


def test_unnamed_rooms_are_labelled_from_their_objects(small_inputs, tmp_path, kit):
    words = kit.words
    topo = tmp_path / "topology.yaml"
    text = (small_inputs / "topology.yaml").read_text()
    for room_id, label in (("room_1", "kitchen_1"), ("room_2", "living_room_1"), ("room_3", "bedroom_1")):
        text = text.replace(f"label: {label}", f"label: {room_id}")
    topo.write_text(text.replace("map: map.yaml", f"map: {small_inputs / 'map.yaml'}"))
    cfg = tmp_path / "auto.yaml"
    cfg.write_text(f"topology: topology.yaml\nrooms:\n  room_3: {small_inputs / 'scans/room_3'}\n"
                   f"  room_2: {small_inputs / 'scans/room_2'}\ndetector: scannet-labels\n")  # fmt: skip
    r = build(cfg, tmp_path / "out", jobs=1, quiet=True, word_similarity=words)
    rooms = r.tsm.rooms
    assert (rooms["room_3"].label, rooms["room_2"].label) == ("bedroom_1", "living_room_1")
    assert all(0 < rooms[k].label_confidence <= 1 for k in ("room_2", "room_3"))
    assert rooms["room_1"].label == "room_1"  # no sequence: no evidence, the placeholder stays
    assert any("room room_3 labelled bedroom_1" in n for n in r.notes)
    assert any("room room_1 has no sequence" in n for n in r.notes)


def test_cli_build(small_inputs, tmp_path, monkeypatch, capsys, kit):
    import numpy as np

    from tsm_kg import textmodel
    from tsm_kg.perception import global_graph

    class FakeModel:  # stands in for the sentence model: one fixed random vector per text
        calls: list[list[str]] = []

        def encode(self, texts, convert_to_numpy=True):
            self.calls.append(list(texts))
            return np.stack([np.random.default_rng(sum(map(ord, t))).normal(size=8) for t in texts])

    fake = FakeModel()
    monkeypatch.setattr(textmodel, "sentence_model", lambda: fake)
    monkeypatch.setattr(global_graph, "_SHARED", None)
    out = tmp_path / "cli_out"
    assert main(["build", str(small_inputs / "rooms.yaml"), "-o", str(out), "--jobs", "1", "--quiet"]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert json.loads((out / "report.json").read_text())["rooms"]["room_3"]["frames"] == 16
    # every label of the sequences' labels.tsv embedded once, in one batch, none of the ignored ones
    assert len(fake.calls) == 1 and {"bed", "sofa", "table", "tv"} <= set(fake.calls[0])
    assert "wall" not in fake.calls[0]
    assert main(["build", str(tmp_path / "none.yaml"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tsm-kg: error: ") and "none.yaml: build configuration not found" in err
    assert err.count("\n") == 1
    assert main(["build", str(small_inputs / "rooms.yaml"), "-o", str(out), "--jobs", "0"]) == 2
    assert capsys.readouterr().err == "tsm-kg: error: argument --jobs: expected a whole number >= 1, got '0'\n"
    shutil.rmtree(out)


def test_label_table_and_known_labels(small_inputs, tmp_path):
    from tsm_kg.build import LabelTable, RoomJob, _known_labels

    table = LabelTable({("chair", "sofa"): 0.5})
    assert (table("sofa", "chair"), table("chair", "sofa"), table("bed", "bed")) == (0.5, 0.5, 1.0)
    (tmp_path / "classes.txt").write_text("chair\nsofa\n\n")
    jobs = [RoomJob("room_1", str(small_inputs / "scans/room_3"), None, 30.0, False, "scannet-labels", {}, {}),
            RoomJob("room_2", str(tmp_path), None, 30.0, False, "torch-rcnn",
                    {"classes": str(tmp_path / "classes.txt")}, {})]  # fmt: skip
    labels = _known_labels(jobs)
    assert {"bed", "nightstand", "wall", "chair", "sofa"} <= set(labels) and labels == sorted(set(labels))


def test_build_killed_while_writing_keeps_the_old_out(small_inputs, tmp_path, kit):
    """SIGKILL in the middle of writing the new folder: OUT is still the old build, whole."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    build(small_inputs / "rooms.yaml", out, jobs=1, quiet=True, word_similarity=kit.words)
    before = _tree(out)
    flag = tmp_path / "writing"
    child = f"""
import pathlib, time
import tsm_kg.viz.html as html

def hang(tsm, out_dir, report=None):
    # tsm.json, tsm.ttl and the pictures are already in the temporary folder
    pathlib.Path({str(flag)!r}).write_text(str(out_dir))
    time.sleep(600)

html.write_html = hang
from tsm_kg.build import build
build({str(small_inputs / "rooms.yaml")!r}, {str(out)!r}, jobs=1, quiet=True,
      word_similarity=lambda a, b: 1.0 if a == b else 0.0)
"""
    proc = subprocess.Popen([sys.executable, "-c", child])
    try:
        deadline = time.monotonic() + 300
        while not flag.exists():
            assert proc.poll() is None, "the build ended before it reached the write stage"
            assert time.monotonic() < deadline, "the build did not reach the write stage"
            time.sleep(0.1)
        partial = Path(flag.read_text())
        assert (partial / "tsm.json").is_file() and partial != out
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert _tree(out) == before
