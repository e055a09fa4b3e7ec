"""Automatic topology end to end: the CLI on the demo house's map, and MRPT's real lab map."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tsm_kg.cli import main
from tsm_kg.io import annotation, tsmjson
from tsm_kg.sim.layouts import demo_house
from tsm_kg.sim.write import write_house

LAB_MAP = Path("/usr/share/mrpt/datasets/uwb_ro-localization_demo_map.gridmap.gz")


def test_cli_auto_then_build_on_the_demo_house(tmp_path, capsys):
    house = demo_house()
    paths = write_house(house, tmp_path / "house")
    topo = tmp_path / "auto" / "topology.yaml"
    assert main(["topology", "--auto", str(paths["map"]), "-o", str(topo), "--quiet"]) == 0
    ann = annotation.read(topo)
    assert len(ann.rooms) == 8 and len(ann.doors) == 7
    out = tmp_path / "auto" / "tsm.json"
    assert main(["topology", str(topo), "-o", str(out), "--quiet"]) == 0
    tsm = tsmjson.read(out)
    # Name each automatic room after the true room holding its position.
    true_of = {}
    for room in tsm.rooms.values():
        (hit,) = [r.id for r in house.rooms if r.contains(*room.position)]
        true_of[room.id] = hit
    assert sorted(true_of.values()) == sorted(r.id for r in house.rooms)
    found = {frozenset(true_of[r] for r in d.rooms) for d in tsm.doors.values()}
    assert found == {frozenset(d.rooms) for d in house.doors}
    # Jambs on the walls at the opening's ends: within a cell of the true jambs.
    for door in ann.doors:
        (true,) = [d for d in house.doors if frozenset(d.rooms) == frozenset(true_of[r] for r in door.rooms)]
        got = sorted([door.a, door.b])
        want = sorted([true.a, true.b])
        for (gx, gy), (wx, wy) in zip(got, want):
            assert abs(gx - wx) <= 0.05 and abs(gy - wy) <= 0.05, (door.id, got, want)
    capsys.readouterr()


def _lab_map_or_skip() -> Path:
    if LAB_MAP.is_file():
        return LAB_MAP
    if os.environ.get("CI") == "true":
        pytest.fail(f"{LAB_MAP} is missing: CI must install the Debian package mrpt-common")
    pytest.skip(f"{LAB_MAP} absent: install the Debian package mrpt-common to run this test")


def test_auto_annotate_the_real_lab_map(tmp_path):
    from tsm_kg.io.mrpt import convert_mrpt
    from tsm_kg.topology.build import auto_annotation_file, build_topomap
    from tsm_kg.topology.segment import segment

    grid = convert_mrpt(_lab_map_or_skip(), tmp_path / "lab.yaml")
    assert grid.state.shape == (650, 700) and grid.resolution == 0.04 and grid.origin == (-10.0, -10.0)
    # Every room must be a sizeable share of the map's free space, no speck of laser fringe
    # (docs/topology-auto.md shows what each method makes of this map).
    seg = segment(grid)
    free = int((grid.state == 0).sum())
    assert 1 <= seg.n_rooms <= 4
    assert all((seg.labels == i).sum() > 0.02 * free for i in range(1, seg.n_rooms + 1))
    # The annotation auto_annotate proposes must build ...
    ann = auto_annotation_file(tmp_path / "lab.yaml", tmp_path / "topology.yaml")
    tsm = build_topomap(tmp_path / "topology.yaml")
    assert len(tsm.rooms) == len(ann.rooms) >= 1
    # ... and so must the sealed one, which keeps the segmentation's rooms.
    from tsm_kg.io import annotation, rosmap
    from tsm_kg.topology.segment import auto_annotate_sealed

    sealed_ann, sealed = auto_annotate_sealed(grid, "sealed.yaml")
    rosmap.write_map(sealed, tmp_path / "sealed.yaml")
    annotation.write(sealed_ann, tmp_path / "sealed_topology.yaml")
    built = build_topomap(tmp_path / "sealed_topology.yaml")
    assert len(built.rooms) == seg.n_rooms and len(built.doors) == len(seg.openings)


def test_cli_auto_seal_on_a_noisy_map_keeps_every_room(tmp_path, capsys):
    house = demo_house()
    # Salt noise of 0.5 % specks and 2.5 % wall holes; docs/topology-auto.md
    # has the figures over seeds and levels (seed 1 gets one false door).
    paths = write_house(house, tmp_path / "house", noise=0.005, seed=2)
    topo = tmp_path / "auto" / "topology.yaml"
    assert main(["topology", "--auto", str(paths["map"]), "--seal", "-o", str(topo), "--quiet"]) == 0
    ann = annotation.read(topo)
    assert ann.map == "topology.map.yaml"
    assert (tmp_path / "auto" / "topology.map.yaml").is_file()
    assert len(ann.rooms) == 8 and len(ann.doors) == 7
    out = tmp_path / "auto" / "tsm.json"
    assert main(["topology", str(topo), "-o", str(out), "--quiet"]) == 0
    assert len(tsmjson.read(out).rooms) == 8
    capsys.readouterr()
    assert main(["topology", str(topo), "--seal", "-o", str(out)]) == 2
    assert capsys.readouterr().err == "tsm-kg: error: --seal, --plot and --method apply to --auto\n"
