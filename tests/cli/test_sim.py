"""``tsm-kg sim`` and ``tsm-kg mrpt2map``."""

from __future__ import annotations

import gzip
import json
import struct

from tsm_kg.cli import main


def test_sim_writes_the_house(tmp_path, capsys):
    assert main(["sim", str(tmp_path / "h"), "--layout", "office"]) == 0
    out = capsys.readouterr().out
    assert "truth: " in out
    truth = json.loads((tmp_path / "h" / "truth.json").read_text())
    assert truth["name"] == "office_floor" and len(truth["rooms"]) == 10


def test_sim_bad_noise_is_one_line_exit_2(tmp_path, capsys):
    assert main(["sim", str(tmp_path / "h"), "--noise", "2"]) == 2
    err = capsys.readouterr().err
    assert err == "tsm-kg: error: argument --noise: expected a finite number >= 0 and <= 1, got '2'\n"
    assert not (tmp_path / "h").exists()


def test_mrpt2map(tmp_path, capsys):
    name = b"COccupancyGridMap2D"
    data = bytes([0x80 | len(name)]) + name + bytes([3, 8]) + struct.pack("<II5f", 2, 1, 0.0, 1.0, 0.0, 0.5, 0.5) + bytes([127, 0x80])
    (tmp_path / "m.gridmap.gz").write_bytes(gzip.compress(data))
    assert main(["mrpt2map", str(tmp_path / "m.gridmap.gz"), "-o", str(tmp_path / "map.yaml")]) == 0
    assert "2x1 cells at 0.5 m" in capsys.readouterr().out
    assert (tmp_path / "map.pgm").read_bytes().endswith(bytes([254, 0]))
    assert main(["mrpt2map", str(tmp_path / "none.gz"), "-o", str(tmp_path / "x.yaml")]) == 2
    assert "none.gz: cannot read" in capsys.readouterr().err
