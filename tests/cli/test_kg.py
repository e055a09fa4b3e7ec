"""tsm-kg export / reason: files in every format, an Oxigraph store the oxigraph CLI reads, errors."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tsm_kg.cli import kg as kg_cli
from tsm_kg.cli import run
from tsm_kg.io import tsmjson
from tsm_kg.io.rdf import parse
from tsm_kg.model import TSM, Room, SceneGraph, SceneObject, TopoMap

OXIGRAPH = Path(sys.executable).with_name("oxigraph")


def main(argv):
    parser = argparse.ArgumentParser(prog="tsm-kg")
    kg_cli.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return run(lambda: args.func(args), "tsm-kg")


@pytest.fixture
def flat_json(flat, tmp_path):
    path = tmp_path / "build" / "tsm.json"
    path.parent.mkdir()
    tsmjson.write(flat, path)
    return path


def test_registered_in_the_cli_frame():
    from tsm_kg.cli import COMMAND_MODULES

    assert "kg" in COMMAND_MODULES


@pytest.mark.parametrize("fmt", ["ttl", "nt", "jsonld", "trig", "nq"])
def test_export_file_round_trips(flat, flat_json, tmp_path, capsys, fmt):
    out = tmp_path / f"out.{fmt}"
    assert main(["export", str(flat_json.parent), "--format", fmt, "-o", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"wrote {out} ({fmt}): flat_7: ")
    assert parse.read(out) == flat
    assert not list(tmp_path.glob(".*.tmp"))


def test_export_to_stdout_with_inferred(flat_json, capsysbinary):
    assert main(["export", str(flat_json), "--format", "trig", "--inferred", "-o", "-"]) == 0
    data = capsysbinary.readouterr().out
    assert b"<https://w3id.org/tsm-kg/graph/flat_7/inferred> {" in data


def test_export_oxigraph_store_opens_in_the_oxigraph_cli(flat, flat_json, tmp_path, capsys):
    if not OXIGRAPH.exists():
        if os.environ.get("CI") == "true":
            pytest.fail("the oxigraph CLI (PyPI package oxigraph, in the kg extra) is missing under CI")
        pytest.skip("the oxigraph CLI (PyPI package oxigraph) is not installed")
    db = tmp_path / "db"
    other = TSM(flat.topo, name="flat_8")
    tsmjson.write(other, tmp_path / "other.json")
    assert main(["export", str(flat_json), str(tmp_path / "other.json"), "--oxigraph", str(db)]) == 0
    assert "flat_7: " in capsys.readouterr().out
    query = (
        "PREFIX tsm: <https://w3id.org/tsm-kg/ontology#> "
        "SELECT ?g (COUNT(DISTINCT ?o) AS ?n) WHERE { GRAPH ?g { ?o tsm:locatedIn ?r . ?r tsm:label \"kitchen_1\" } } "
        "GROUP BY ?g ORDER BY ?g"
    )
    res = subprocess.run([str(OXIGRAPH), "query", "--location", str(db), "--results-format", "csv", "-q", query],
                         capture_output=True, text=True, check=True)
    # each map: six objects asserted in the kitchen, and in the inferred graph the apple is
    # located in the box, not in the kitchen again (it is asserted there)
    assert res.stdout.splitlines() == [
        "g,n",
        "https://w3id.org/tsm-kg/graph/flat_7,6",
        "https://w3id.org/tsm-kg/graph/flat_8,6",
    ]
    # a second export replaces one map and keeps the other
    small = TSM(TopoMap({"r": Room("r", "kitchen_1", (0.0, 0.0), SceneGraph((SceneObject("o", "mug", (0, 0, 0)),)))}, {}),
                name="flat_8")
    tsmjson.write(small, tmp_path / "small.json")
    assert main(["export", str(tmp_path / "small.json"), "--oxigraph", str(db), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    res = subprocess.run([str(OXIGRAPH), "query", "--location", str(db), "--results-format", "csv", "-q", query],
                         capture_output=True, text=True, check=True)
    assert res.stdout.splitlines()[1:] == ["https://w3id.org/tsm-kg/graph/flat_7,6", "https://w3id.org/tsm-kg/graph/flat_8,1"]
    ask = "ASK { GRAPH <https://w3id.org/tsm-kg/ontology> { ?c a <http://www.w3.org/2002/07/owl#Class> } }"
    res = subprocess.run([str(OXIGRAPH), "query", "--location", str(db), "--results-format", "csv", "-q", ask],
                         capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "true"


def test_export_errors(flat_json, tmp_path, capsys):
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "x.txt").write_text("x")
    assert main(["export", str(flat_json), "--oxigraph", str(tmp_path / "junk")]) == 2
    assert "junk: folder is not empty and is not an Oxigraph store" in capsys.readouterr().err
    assert main(["export", str(flat_json), str(flat_json), "-o", str(tmp_path / "x.ttl")]) == 2
    assert "map name 'flat_7' is also the name of" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "missing.json"), "-o", str(tmp_path / "x.ttl")]) == 2
    assert "missing.json: no such file or folder" in capsys.readouterr().err
    assert not (tmp_path / "x.ttl").exists()


def test_reason_prints_counts_per_rule(flat_json, capsys):
    assert main(["reason", str(flat_json)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("map flat_7: ") and " inferred in " in out[0]
    assert any(line.split() == ["in_located", "1"] for line in out)
    assert main(["reason", str(flat_json), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["rules"]["in_located"] == 1  # obj_5 in obj_4
    assert report["rules"]["door_adjacency"] == 2 * 4 + 2 + 2 * 2  # per door 2 connects + 2 connectedBy; 2 isFirstRoomOf; 2 pairs adjacentTo
    assert report["inferred"] == sum(report["rules"].values())


def test_reason_check_with_hermit(tmp_path, capsys):
    if shutil.which("java") is None:
        if os.environ.get("CI") == "true":
            pytest.fail("Java is required for the HermiT tests under CI")
        pytest.skip("Java is not installed (HermiT needs it)")
    tiny = TSM(TopoMap({"room_1": Room("room_1", "office_2", (0.0, 0.0),
                                       SceneGraph((SceneObject("obj_1", "desk", (0.0, 0.0, 0.0)),)))}, {}), name="tiny")
    tsmjson.write(tiny, tmp_path / "tsm.json")
    assert main(["reason", str(tmp_path), "--check", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["check"]["consistent"] is True
    assert {"Office", "Room", "Node"} <= set(report["check"]["room_classes"]["room_1"])
