"""Build configurations (FORMATS.md 5) and exploration logs (FORMATS.md 3): reading and every error."""

from __future__ import annotations

from pathlib import Path

import pytest

from tsm_kg.errors import ConfigError, SequenceError
from tsm_kg.io import config, explog


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    (tmp_path / "topology.yaml").write_text("map: map.yaml\n")
    for sub in ("scans/a", "scans/b", "explore/video"):
        (tmp_path / sub).mkdir(parents=True)
    (tmp_path / "explore" / "log.csv").write_text("t,x,y\n0,1,1\n")
    (tmp_path / "model.pt").write_bytes(b"")
    (tmp_path / "classes.txt").write_text("chair\n")
    return tmp_path


def write(tree: Path, text: str, name: str = "build.yaml") -> Path:
    p = tree / name
    p.write_text(text)
    return p


ROOMS = "topology: topology.yaml\nrooms:\n  room_1: scans/a\n  room_2: scans/b\ndetector: scannet-labels\n"
EXPLORE = ("topology: topology.yaml\nexploration:\n  video: explore/video\n  log: explore/log.csv\n"
           "  robot_speed: 0.2\n  log_interval: 2\ndetector: scannet-labels\n")  # fmt: skip


def test_rooms_mode_paths_relative_to_the_config_not_the_cwd(tree, monkeypatch, tmp_path_factory):
    monkeypatch.chdir(tmp_path_factory.mktemp("elsewhere"))
    cfg = config.read(write(tree, ROOMS))
    assert cfg.mode == "rooms" and cfg.exploration is None
    assert cfg.topology == tree / "topology.yaml"
    assert dict(cfg.rooms) == {"room_1": tree / "scans/a", "room_2": tree / "scans/b"}
    assert (cfg.detector.name, dict(cfg.detector.options), cfg.name, cfg.robot_radius) == ("scannet-labels", {}, "tsm", 0.0)


def test_exploration_mode(tree):
    cfg = config.read(write(tree, EXPLORE + "name: house_1\nperception:\n  same_node_threshold: 0.6\n"))
    ex = cfg.exploration
    assert cfg.mode == "exploration" and cfg.rooms is None
    assert (ex.video, ex.log, ex.robot_speed, ex.log_interval, ex.fps) == (
        tree / "explore/video", tree / "explore/log.csv", 0.2, 2.0, 30.0)
    assert cfg.perception == {"same_node_threshold": 0.6} and cfg.name == "house_1"


def test_detector_mapping_resolves_weight_paths(tree):
    text = ROOMS.replace("detector: scannet-labels", "detector:\n  name: torch-rcnn\n  weights: model.pt\n"
                         "  classes: classes.txt\n  top_k: 3")  # fmt: skip
    det = config.read(write(tree, text)).detector
    assert det.name == "torch-rcnn"
    assert det.options == {"weights": str(tree / "model.pt"), "classes": str(tree / "classes.txt"), "top_k": 3}


@pytest.mark.parametrize(
    "text, message",
    [
        ("- a\n- b\n", r"build.yaml: expected a mapping of keys at the top level, got a list"),
        ("topology: [unclosed\n", r"build.yaml: not valid YAML"),
        (ROOMS + "colour: red\n", r"build.yaml: unknown key\(s\) colour; known: topology, rooms"),
        (ROOMS.replace("topology: topology.yaml\n", ""), r"missing key 'topology'"),
        (ROOMS.replace("topology.yaml", "nowhere.yaml"), r"key 'topology': file 'nowhere.yaml' not found"),
        (ROOMS + EXPLORE.split("detector")[0].replace("topology: topology.yaml\n", ""),
         r"give exactly one of 'rooms' \(per-room sequences\) and 'exploration' \(one video\), not both"),
        ("topology: topology.yaml\ndetector: scannet-labels\n", r"not neither"),
        (ROOMS.replace("room_1:", "1room:"), r"key 'rooms': room id '1room' is not a valid id"),
        (ROOMS.replace("scans/b", "scans/c"), r"key 'rooms.room_2': folder 'scans/c' not found"),
        ("topology: topology.yaml\nrooms: [scans/a]\ndetector: scannet-labels\n", r"'rooms' must map room ids"),
        (EXPLORE.replace("  log_interval: 2\n", ""), r"missing key 'exploration.log_interval'"),
        (EXPLORE.replace("  log_interval: 2\n", "  log_interval: 2\n  speed: 1\n"),
         r"unknown key\(s\) exploration.speed; known: video, log"),
        (EXPLORE.replace("robot_speed: 0.2", "robot_speed: 0"), r"key 'exploration.robot_speed' must be a number > 0, got 0"),
        (EXPLORE.replace("robot_speed: 0.2", "robot_speed: fast"), r"robot_speed' must be a number > 0, got 'fast'"),
        (EXPLORE.replace("log.csv", "log2.csv"), r"key 'exploration.log': file 'explore/log2.csv' not found"),
        (EXPLORE.replace("video: explore/video", "video: 12"), r"key 'exploration.video' must be a path"),
        (ROOMS.replace("detector: scannet-labels\n", ""), r"missing key 'detector'"),
        (ROOMS.replace("detector: scannet-labels", "detector: [a]"), r"'detector' must be a backend name or a mapping"),
        (ROOMS.replace("detector: scannet-labels", "detector:\n  weights: model.pt"), r"missing key 'detector.name'"),
        (ROOMS.replace("detector: scannet-labels", "detector:\n  name: torch-rcnn\n  weights: w.pt"),
         r"key 'detector.weights': file 'w.pt' not found"),
        (ROOMS + "perception: 3\n", r"'perception' must be a mapping of parameters, got int 3"),
        (ROOMS + "name: 2nd house\n", r"key 'name': name '2nd house' is not a valid id"),
        (ROOMS + "robot_radius: -1\n", r"key 'robot_radius' must be a number >= 0, got -1"),
    ],
)
def test_config_errors_name_file_and_key(tree, text, message):
    with pytest.raises(ConfigError, match=message):
        config.read(write(tree, text))


def test_missing_config_file(tmp_path):
    with pytest.raises(ConfigError, match=r"none.yaml: build configuration not found"):
        config.read(tmp_path / "none.yaml")


# --------------------------------------------------------------------------- exploration log


def test_log_round_trip_with_and_without_yaw(tmp_path):
    p = tmp_path / "log.csv"
    for log in (explog.ExplorationLog((0.0, 2.0, 4.0), (1.0, 1.25, 1.5), (0.5, 0.5, 0.75), (0.0, 0.1, -3.0)),
                explog.ExplorationLog((0.5,), (1.0,), (2.0,))):  # fmt: skip
        explog.write(log, p)
        assert explog.read(p) == log


def test_log_columns_in_any_order_with_blank_lines(tmp_path):
    p = tmp_path / "log.csv"
    p.write_text(" y , t ,x\n\n1.5, 0, 2\n1.6, 2.0, 2.1\n\n")
    log = explog.read(p)
    assert (log.t, log.x, log.y, log.yaw) == ((0.0, 2.0), (2.0, 2.1), (1.5, 1.6), None)
    assert log.positions() == [(2.0, 1.5), (2.1, 1.6)]


@pytest.mark.parametrize(
    "text, message",
    [
        ("", r"log.csv: empty file, expected a header 't,x,y'"),
        ("t,x\n0,1\n", r"log.csv: line 1: header \['t', 'x'\] lacks column 'y'"),
        ("t,x,y,z\n0,1,2,3\n", r"line 1: header .* has unknown column\(s\) \['z'\]"),
        ("t,x,y,x\n0,1,2,3\n", r"has a repeated column"),
        ("t,x,y\n", r"no rows after the header"),
        ("t,x,y\n0,1,2\n1,1\n", r"log.csv: line 3: 2 cells, the header has 3"),
        ("t,x,y\n0,1,2\n\n1,1,oops\n", r"log.csv: line 4, column y: 'oops' is not a number"),
        ("t,x,y\n0,nan,2\n", r"line 2, column x: 'nan' is not finite"),
        ("t,x,y\n0,1,2\n2,1,2\n2,1,2\n", r"line 4, column t: 2.0 does not follow 2.0 \(timestamps must increase\)"),
    ],
)
def test_log_errors_name_file_line_and_column(tmp_path, text, message):
    p = tmp_path / "log.csv"
    p.write_text(text)
    with pytest.raises(SequenceError, match=message):
        explog.read(p)


def test_missing_log(tmp_path):
    with pytest.raises(SequenceError, match=r"nolog.csv: exploration log not found"):
        explog.read(tmp_path / "nolog.csv")


def test_relative_prior_resolves_against_the_config_folder(tree, monkeypatch, tmp_path_factory):
    from tsm_kg.build import _perception_mapping

    monkeypatch.chdir(tmp_path_factory.mktemp("elsewhere"))
    cfg = config.read(write(tree, ROOMS + "perception:\n  prior: priors/mine.json\n  same_node_threshold: 0.6\n"))
    mapping = _perception_mapping(cfg)
    assert mapping["prior"] == str(tree / "priors" / "mine.json")
    assert mapping["same_node_threshold"] == 0.6
    absolute = config.read(write(tree, ROOMS + f"perception:\n  prior: {tree / 'p.json'}\n", "abs.yaml"))
    assert _perception_mapping(absolute)["prior"] == str(tree / "p.json")


@pytest.mark.parametrize(("text", "message"), [
    ("topology: topology.yaml\nrooms: {}\ndetector: scannet-labels\n",
     r"'rooms' must map room ids to sequence folders \(room_1: scans/room_1\), got an empty mapping \{\}"),
    ("topology: topology.yaml\nrooms: [scans/a]\ndetector: scannet-labels\n",
     r"'rooms' must map room ids to sequence folders .*, got a list of 1 item\(s\)"),
    (ROOMS + "robot_radius: 1.0e+300\n", r"key 'robot_radius' must be at most 1000, got 1e\+300"),
    (EXPLORE.replace("robot_speed: 0.2", "robot_speed: 1.0e+300"), r"exploration.robot_speed' must be at most 1000"),
])
def test_messages_say_what_was_expected(tree, text, message):
    with pytest.raises(ConfigError, match=message):
        config.read(write(tree, text))


def test_a_fifo_in_place_of_a_file_is_named(tree):
    import os

    os.mkfifo(tree / "fifo.yaml")
    text = ROOMS.replace("topology.yaml", "fifo.yaml")
    with pytest.raises(ConfigError, match=r"key 'topology': file 'fifo.yaml' is not a regular file"):
        config.read(write(tree, text))
    with pytest.raises(ConfigError, match=r"fifo.yaml: cannot read build configuration: a FIFO, not a regular file"):
        config.read(tree / "fifo.yaml")


@pytest.mark.parametrize(("text", "message"), [
    ("t,x,y\n0,1,1.0e300\n", r"line 2, column y: '1.0e300' is beyond the limit of 1e\+09 m"),
    ("t,x,y\n0,1,\x002\n", r"line 2, column y: '\\x002' is not a number"),
    ("t,x,y\n0,1," + "9" * 200_000 + "\n", r"line 2: not valid CSV: field larger than field limit"),
])
def test_log_bounds(tmp_path, text, message):
    p = tmp_path / "log.csv"
    p.write_text(text)
    with pytest.raises(SequenceError, match=message):
        explog.read(p)
