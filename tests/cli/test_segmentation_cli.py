"""tsm-kg topology --auto --plot and tsm-kg evaluate-segmentation on a small floor plan."""

from __future__ import annotations

import json

import numpy as np
from PIL import Image

from tsm_kg.cli import main
from tsm_kg.sim.floorplans import SegCase, two_room_plan, write_case


def test_auto_plot_then_evaluate(tmp_path, capsys):
    paths = write_case(SegCase("two", two_room_plan(), resolution=0.1), tmp_path / "plan")
    topo = tmp_path / "auto" / "topology.yaml"
    png = tmp_path / "seg.png"
    assert main(["topology", "--auto", str(paths["map"]), "-o", str(topo), "--plot", str(png), "--quiet"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    capsys.readouterr()
    assert main(["evaluate-segmentation", str(paths["map"]), str(topo), "--truth", str(paths["regions"]), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert (s["rooms_true"], s["rooms_matched"], s["room_f1"], s["doors_matched"]) == (2, 2, 1.0, 1)
    assert s["bormann_recall"] > 0.97 and s["bormann_precision"] > 0.97
    assert main(["evaluate-segmentation", str(paths["map"]), str(topo), "--truth", str(paths["regions"])]) == 0
    text = capsys.readouterr().out
    assert text.startswith("Bormann recall ") and "rooms: 2 of 2 true matched by 2 found" in text


def test_closed_doorway_truth_and_errors(tmp_path, capsys):
    paths = write_case(SegCase("two", two_room_plan(), resolution=0.1), tmp_path / "plan")
    topo = tmp_path / "topology.yaml"
    assert main(["topology", "--auto", str(paths["map"]), "-o", str(topo), "--quiet"]) == 0
    # The benchmark's kind of truth: white rooms, the doorway closed by a black line.
    colours = np.asarray(Image.open(paths["regions"]).convert("RGB")).astype(int)
    code = (colours[..., 0] << 16) | (colours[..., 1] << 8) | colours[..., 2]
    room = code != 0
    white = room.copy()
    white[:, 1:] &= ~(room[:, 1:] & room[:, :-1] & (code[:, 1:] != code[:, :-1]))
    Image.fromarray(np.where(white, 255, 0).astype(np.uint8)).save(tmp_path / "gt.png")
    capsys.readouterr()
    assert main(["evaluate-segmentation", str(paths["map"]), str(topo), "--truth", str(tmp_path / "gt.png"),
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert (s["rooms_matched"], s["doors_true"], s["doors_matched"]) == (2, 1, 1)
    Image.fromarray(np.zeros((3, 3), dtype=np.uint8) + 255).save(tmp_path / "small.png")
    assert main(["evaluate-segmentation", str(paths["map"]), str(topo), "--truth", str(tmp_path / "small.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tsm-kg: error: ") and "small.png: region image is 3x3 pixels" in err
    assert err.count("\n") == 1
