"""One stderr line, exit 2, nothing written: bad option values, bad output paths, --force, umask modes.

Each case runs the command in this process (``main`` returns the exit status); a few run the real
executables, to see exactly what a shell user sees.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tsm_kg.cli import main
from tsm_kg.cli.ask import main as ask_main

DATA = Path(__file__).parents[1] / "data" / "topology"
BIN = Path(sys.executable).parent


@pytest.fixture()
def hub(tmp_path: Path) -> Path:
    for name in ("hub.yaml", "hub.pgm", "hub_topology.yaml"):
        shutil.copy(DATA / name, tmp_path / name)
    (tmp_path / "build").mkdir()
    assert main(["topology", str(tmp_path / "hub_topology.yaml"), "-o", str(tmp_path / "build" / "tsm.json"), "--quiet"]) == 0
    return tmp_path


def _one_line(capsys: pytest.CaptureFixture[str], prog: str = "tsm-kg") -> str:
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and captured.err.endswith("\n"), captured.err
    assert lines[0].startswith(f"{prog}: error: ") and "Traceback" not in captured.err
    return lines[0][len(f"{prog}: error: "):]


@pytest.mark.parametrize(("args", "message"), [
    (["build", "c.yaml", "-o", "out", "--jobs", "x"], "argument --jobs: expected a whole number >= 1, got 'x'"),
    (["build", "c.yaml", "-o", "out", "--jobs", "1.5"], "argument --jobs: expected a whole number >= 1, got '1.5'"),
    (["build"], "the following arguments are required: CONFIG, -o/--out"),
    (["no-such-command"], "argument COMMAND: invalid choice: 'no-such-command' (choose from"),
    (["topology", "t.yaml", "-o", "t.json", "--robot-radius", "nan"],
     "argument --robot-radius: expected a finite number >= 0 and <= 1000 (metres), got 'nan'"),
    (["plot", "tsm.json", "-o", "m.png", "--bogus"], "unrecognized arguments: --bogus"),
    (["sim", "out", "--seed", "-1"], "argument --seed: expected a whole number >= 0, got '-1'"),
    (["sim", "out", "--layout", "castle"], "argument --layout: invalid choice 'castle' (demo, office or seg:NAME)"),
    (["mrpt2map", "g.gz", "-o", "m.yaml", "--free-thresh", "2"],
     "argument --free-thresh: expected a finite number >= 0 and <= 1, got '2'"),
    (["evaluate", "out", "--truth", "t.json", "--radius", "0"],
     "argument --radius: expected a finite number > 0 (metres), got '0'"),
    (["demo", "--jobs", "0"], "argument --jobs: expected a whole number >= 1, got '0'"),
    (["demo", "--update", "--mode", "auto"], "demo --update needs --mode exploration or rooms"),
    (["priors", "--vg", "vg", "-o", "p.json", "--min-count", "1e3"],
     "argument --min-count: expected a whole number >= 1, got '1e3'"),
    (["sgg", "train", "d", "--out", "c.pt", "--lr", "-0.1"], "argument --lr: expected a finite number > 0, got '-0.1'"),
    (["export", "tsm.json"], "one of the arguments -o/--output --oxigraph is required"),
    (["export", "tsm.json", "-o", "x", "--format", "xml"], "argument --format: invalid choice: 'xml'"),
])
def test_bad_options_are_one_line_and_exit_2(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str], args: list[str], message: str) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    assert _one_line(capsys).startswith(message)
    assert list(tmp_path.iterdir()) == []


def test_tsm_ask_bad_option_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert ask_main(["--bogus", "list rooms"]) == 2
    assert _one_line(capsys, "tsm-ask") == "unrecognized arguments: --bogus"


def test_help_still_prints_usage_and_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["build", "--help"]) == 0
    assert capsys.readouterr().out.startswith("usage: tsm-kg build")


# --------------------------------------------------------------------------- output paths


def test_file_outputs_where_a_folder_or_device_stands(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (hub / "taken").mkdir()
    cases = [
        (["topology", str(hub / "hub_topology.yaml"), "-o", str(hub / "taken")], "taken: is a folder, and a file is to be written there"),
        (["plot", str(hub / "build"), "-o", str(hub / "taken")], "taken: is a folder, and a file is to be written there"),
        (["export", str(hub / "build"), "-o", str(hub / "taken")], "taken: is a folder, and a file is to be written there"),
        (["mrpt2map", str(hub / "none.gz"), "-o", str(hub / "taken")], "taken: is a folder, and a file is to be written there"),
        (["topology", str(hub / "hub_topology.yaml"), "-o", "/dev/null"], "/dev/null: is a device, not a place for a file"),
        (["plot", str(hub / "build"), "-o", "/proc/x/map.png"], "/proc/x/map.png: cannot write in /proc: "),
        (["topology", str(hub / "hub_topology.yaml"), "-o", str(hub / "hub.pgm" / "t.json")], "hub.pgm is not a folder"),
    ]
    before = sorted(p.name for p in hub.iterdir())
    for args, message in cases:
        assert main(args) == 2, args
        assert message in _one_line(capsys), args
    assert sorted(p.name for p in hub.iterdir()) == before and list((hub / "taken").iterdir()) == []


def test_build_checks_its_output_before_reading_anything(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the configuration does not even exist: the output is what is named, so it was checked first
    assert main(["build", str(tmp_path / "missing.yaml"), "-o", "/proc/x"]) == 2
    assert _one_line(capsys).startswith("/proc/x: cannot write in /proc: ")
    (tmp_path / "out").write_text("a file, not a build")
    assert main(["build", str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "out")]) == 2
    assert _one_line(capsys) == f"{tmp_path / 'out'}: a file is there and a folder is to be written (use --force to replace it)"
    (tmp_path / "papers").mkdir()
    (tmp_path / "papers" / "draft.tex").write_text("x")
    assert main(["build", str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "papers")]) == 2
    assert "papers: the folder holds other files (none of tsm.json, tsm.ttl, report.json)" in _one_line(capsys)
    assert main(["build", str(tmp_path / "missing.yaml"), "-o", str(tmp_path / "out"), "--force"]) == 2
    assert _one_line(capsys) == f"{tmp_path / 'missing.yaml'}: build configuration not found"
    assert (tmp_path / "out").read_text() == "a file, not a build"


def test_sim_folder_force_and_replacement(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "house"
    out.write_text("a file")
    assert main(["sim", str(out)]) == 2
    assert "house: a file is there and a folder is to be written (use --force to replace it)" in _one_line(capsys)
    assert main(["sim", str(out), "--force"]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ["map.pgm", "map.yaml", "topology.yaml", "topology_rooms.yaml", "truth.json"]
    (out / "scratch.txt").write_text("x")
    assert main(["sim", str(out), "--layout", "office"]) == 0  # an earlier house folder is replaced whole
    capsys.readouterr()
    assert "scratch.txt" not in {p.name for p in out.iterdir()}
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("x")
    assert main(["sim", str(tmp_path / "mine")]) == 2
    assert "the folder holds other files" in _one_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["house", "mine"]


def test_export_oxigraph_onto_a_file_needs_force(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (hub / "store").write_text("x")
    assert main(["export", str(hub / "build"), "--oxigraph", str(hub / "store")]) == 2
    assert "store: exists and is not a folder (use --force to replace it)" in _one_line(capsys)
    assert main(["export", str(hub / "build"), "--oxigraph", str(hub / "store"), "--force", "--quiet"]) == 0
    assert (hub / "store" / "CURRENT").is_file()


def test_outputs_follow_the_umask(hub: Path, capsys: pytest.CaptureFixture[str]) -> None:
    old = os.umask(0o027)
    try:
        assert main(["sim", str(hub / "house")]) == 0
        assert main(["topology", str(hub / "hub_topology.yaml"), "-o", str(hub / "t.json"), "--quiet"]) == 0
    finally:
        os.umask(old)
    capsys.readouterr()
    assert oct((hub / "house").stat().st_mode & 0o777) == "0o750"
    assert {oct(p.stat().st_mode & 0o777) for p in (hub / "house").iterdir()} == {"0o640"}
    assert oct((hub / "t.json").stat().st_mode & 0o777) == "0o640"


def test_real_executable_prints_one_line_and_no_warnings(tmp_path: Path) -> None:
    exe = BIN / "tsm-kg"
    proc = subprocess.run([str(exe), "sim", str(tmp_path / "h"), "--noise", "x"], capture_output=True, text=True, timeout=120)
    assert (proc.returncode, proc.stdout) == (2, "")
    assert proc.stderr == "tsm-kg: error: argument --noise: expected a finite number >= 0 and <= 1, got 'x'\n"
    assert list(tmp_path.iterdir()) == []
