"""tsm-kg topology / route / plot."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tsm_kg.cli import main
from tsm_kg.io import tsmjson

DATA = Path(__file__).parents[1] / "data" / "topology"
REPO = Path(__file__).parents[2]


@pytest.fixture()
def hub(tmp_path: Path) -> Path:
    """A copy of the hub map and annotation in a temporary folder."""
    for name in ("hub.yaml", "hub.pgm", "hub_topology.yaml"):
        shutil.copy(DATA / name, tmp_path / name)
    return tmp_path


def test_topology_writes_tsm_json(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = hub / "build" / "tsm.json"
    assert main(["topology", str(hub / "hub_topology.yaml"), "-o", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out == f"wrote {out}: 4 rooms, 4 doors, 28 edges\n"
    tsm = tsmjson.read(out)
    assert tsm.map == "../hub.yaml"
    assert len(tsm.edges) == 28


def test_route_text_and_json(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    build = hub / "build"
    main(["topology", str(hub / "hub_topology.yaml"), "-o", str(build / "tsm.json"), "--quiet"])
    capsys.readouterr()
    assert main(["route", str(build), "kitchen_1", "Bedroom 1"]) == 0
    assert capsys.readouterr().out == (
        "room_a -> door_1 -> door_3 -> door_4 -> room_d\n"
        "distance: 2.79 m\n"
        "leave kitchen_1, cross living_room_1, cross corridor_1, enter bedroom_1\n"
    )
    assert main(["route", str(build / "tsm.json"), "room_a", "room_a", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"nodes": ["room_a"], "distance": 0.0, "text": "already at kitchen_1"}
    assert main(["route", str(build), "door_2", "room_d", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["nodes"] == ["door_2", "door_4", "room_d"]
    assert got["text"] == "cross corridor_1, enter bedroom_1"


def test_route_errors_are_one_line(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    build = hub / "build"
    main(["topology", str(hub / "hub_topology.yaml"), "-o", str(build / "tsm.json"), "--quiet"])
    capsys.readouterr()
    assert main(["route", str(build), "garage", "room_a"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tsm-kg: error: no room or door named 'garage' (known rooms: bedroom_1,")
    assert err.count("\n") == 1
    assert main(["route", str(hub / "nothing"), "room_a", "room_b"]) == 2
    assert "nothing: no such file or folder" in capsys.readouterr().err
    assert main(["route", str(hub), "room_a", "room_b"]) == 2
    assert "folder holds neither tsm.json nor tsm.ttl" in capsys.readouterr().err


def test_plot_writes_a_png(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    build = hub / "build"
    main(["topology", str(hub / "hub_topology.yaml"), "-o", str(build / "tsm.json"), "--quiet"])
    assert main(["plot", str(build), "-o", str(hub / "map.png")]) == 0
    assert (hub / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    with Image.open(hub / "map.png") as img:
        assert img.size[0] >= 800


def test_plot_without_map_field_is_an_error(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    build = hub / "build"
    main(["topology", str(hub / "hub_topology.yaml"), "-o", str(build / "tsm.json"), "--quiet"])
    data = json.loads((build / "tsm.json").read_text())
    del data["map"]
    (build / "tsm.json").write_text(json.dumps(data))
    capsys.readouterr()
    assert main(["plot", str(build / "tsm.json"), "-o", str(hub / "map.png")]) == 2
    assert "no 'map' field" in capsys.readouterr().err
    assert not (hub / "map.png").exists()


def test_topology_argument_errors(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["topology", "-o", str(hub / "t.json")]) == 2
    assert capsys.readouterr().err == "tsm-kg: error: give either TOPOLOGY.yaml or --auto MAP.yaml\n"
    assert main(["topology", str(hub / "hub_topology.yaml"), "-o", str(hub / "t.json"), "--robot-radius", "-1"]) == 2
    assert capsys.readouterr().err == ("tsm-kg: error: argument --robot-radius: expected a finite number >= 0 and "
                                       "<= 1000 (metres), got '-1'\n")
    assert not (hub / "t.json").exists()


def test_robot_radius_option(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = hub / "t.json"
    assert main(["topology", str(hub / "hub_topology.yaml"), "-o", str(out), "--quiet", "--robot-radius", "0.2"]) == 2
    assert "within the robot radius (0.2 m)" in capsys.readouterr().err
    assert not out.exists()


def test_real_executable_error_exit_one_line_no_traceback_no_file(tmp_path: Path) -> None:
    exe = Path(sys.executable).parent / "tsm-kg"
    if not exe.exists():
        exe = REPO / ".venv" / "bin" / "tsm-kg"
    text = (DATA / "row_topology.yaml").read_text().replace("map: row.yaml", f"map: {DATA / 'row.yaml'}")
    text = text.replace("[2.85, 0.85]", "[2.05, 0.95]")  # room_3 on a wall cell
    (tmp_path / "t.yaml").write_text(text)
    out = tmp_path / "tsm.json"
    proc = subprocess.run([str(exe), "topology", str(tmp_path / "t.yaml"), "-o", str(out), "--quiet"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert lines[0].startswith("tsm-kg: error: ") and "room room_3 (bedroom_1) position [2.05, 0.95] is on an occupied cell" in lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == [tmp_path / "t.yaml"]


def test_route_reads_a_turtle_map_like_ask(tmp_path, capsys):
    # one reader for every command: tsm-kg route takes tsm.ttl as tsm-ask does
    from tsm_kg.io.rdf.emit import serialize
    from tsm_kg.io.tsmfile import read_tsm
    from tsm_kg.topology.build import build_topomap

    tsm = build_topomap(DATA / "row_topology.yaml")
    (tmp_path / "tsm.ttl").write_bytes(serialize(tsm, "ttl"))
    assert read_tsm(tmp_path / "tsm.ttl") == tsm
    assert main(["route", str(tmp_path / "tsm.ttl"), "room_1", "room_3"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "room_1 -> door_1 -> door_2 -> room_3"
