"""tsm-ask through real processes: exit codes, --json lines, stdin and the interactive prompt, cold imports."""

from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tsm_kg.cli.ask import history_path, main, questions_of

PY = sys.executable
TSM_ASK = Path(PY).with_name("tsm-ask")
FIELDS = ["question", "intent", "answer", "sparql", "results"]


def run(*args, stdin="", env=None):
    e = dict(os.environ, TSM_KG_EMBEDDINGS="0", **(env or {}))
    cmd = [str(TSM_ASK)] if TSM_ASK.exists() else [PY, "-c", "import sys; from tsm_kg.cli import ask_main; sys.exit(ask_main())"]
    return subprocess.run(cmd + list(args), input=stdin, capture_output=True, text=True, env=e, timeout=120)


def test_json_lines_one_per_question_in_order(tsm_path):
    p = run("--tsm", str(tsm_path), "--here", "kitchen_1", "--json",
            "how do I get to bedroom 2", "what is on the table", "what is the meaning of life")
    assert p.returncode == 0, p.stderr
    lines = [json.loads(line) for line in p.stdout.splitlines()]
    assert [d["intent"] for d in lines] == ["route", "objects_on", "unknown"]
    assert all(list(d) == FIELDS for d in lines)
    assert lines[0]["results"] == {"nodes": ["room_1", "door_1", "door_3", "room_4"], "distance": 9.5}
    assert lines[0]["answer"] == "leave kitchen_1, cross corridor_1, enter bedroom_2 (9.5 m)."
    assert lines[0]["sparql"] is None
    assert [r["object"] for r in lines[1]["results"]] == ["obj_5", "obj_6"]
    assert lines[1]["sparql"].startswith("# objects_on_label")


def test_unquoted_words_are_one_question(tsm_path, capsys):
    assert main(["--tsm", str(tsm_path), "describe", "kitchen_1"]) == 0
    assert capsys.readouterr().out.startswith("kitchen_1 (room_1) has 7 objects:")
    assert questions_of(["how", "far", "is", "it"]) == ["how far is it"]
    assert questions_of([]) == []
    assert questions_of([""]) == [""]  # a blank question is answered, not read from stdin


def test_text_output_with_sparql(tsm_path, capsys):
    assert main(["--tsm", str(tsm_path), "--sparql", "where is the sofa"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "The sofa is in living_room_1 (room_5)."
    assert out[1] == "# where: the rooms where objects with a given label are."
    assert 'WHERE { VALUES (?label) { ("sofa") }' in out


def test_questions_from_stdin(tsm_path, capsys, monkeypatch):
    import io

    monkeypatch.setattr(sys, "stdin", io.StringIO("list rooms\n\n   \nhow many chairs are there\n"))
    assert main(["--tsm", str(tsm_path), "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [d["intent"] for d in lines] == ["list_rooms", "count"]
    assert lines[1]["results"] == {"count": 2}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tsm", "/nonexistent/tsm.json", "list rooms"], "tsm-ask: error: /nonexistent/tsm.json: no such file or folder"),
        (["--here", "garage", "list rooms"], "tsm-ask: error: current room 'garage' names no room of the map"),
    ],
)
def test_bad_options_exit_2_with_one_line(tsm_path, args, message):
    if "--tsm" not in args:
        args = ["--tsm", str(tsm_path), *args]
    p = run(*args)
    assert p.returncode == 2
    assert p.stdout == ""
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(message)
    assert "Traceback" not in p.stderr


def test_bad_file_exits_2(tmp_path):
    bad = tmp_path / "tsm.json"
    bad.write_text("{not json", encoding="utf-8")
    p = run("--tsm", str(bad), "list rooms")
    assert p.returncode == 2 and len(p.stderr.splitlines()) == 1 and "not valid JSON" in p.stderr


def test_main_in_process(tsm_path, capsys):
    assert main(["--tsm", str(tsm_path), "--json", "is there a sofa in living room 1"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["results"] == {"exists": True}
    assert main(["--tsm", str(tsm_path), "--here", "bedroom", "list rooms"]) == 2
    assert "ambiguous" in capsys.readouterr().err


HEAVY = ("torch", "sentence_transformers", "rdflib", "cv2", "matplotlib", "scipy", "onnxruntime", "tokenizers")


def test_route_on_the_demo_house_imports_nothing_heavy():
    """Without --tsm: the embedded demo house and the paper's route room_3 -> room_8 (section IV-B)."""
    code = (
        "import sys\n"
        "from tsm_kg.cli.ask import main\n"
        "rc = main(['--json', '--here', 'living_room_1', 'how do I get to bedroom 2'])\n"
        f"print(rc, sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    p = subprocess.run([PY, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    answer, imports = p.stdout.splitlines()
    assert imports == "0 []"
    d = json.loads(answer)
    assert d["results"]["nodes"] == ["room_3", "door_3", "door_5", "door_7", "room_8"]
    assert d["answer"].startswith("leave living_room_1, cross corridor_1, cross living_room_2, enter bedroom_2 (")


def test_interactive_prompt_keeps_history(tsm_path, tmp_path):
    import pty

    master, slave = pty.openpty()
    env = dict(os.environ, TSM_KG_EMBEDDINGS="0", HOME=str(tmp_path), XDG_STATE_HOME=str(tmp_path / "state"),
               TERM="dumb")
    proc = subprocess.Popen(
        [PY, "-c", "import sys; from tsm_kg.cli import ask_main; sys.exit(ask_main())", "--tsm", str(tsm_path)],
        stdin=slave, stdout=slave, stderr=slave, env=env, close_fds=True,
    )
    os.close(slave)
    out = b""

    def read_until(marker: bytes, timeout: float = 60.0) -> None:
        nonlocal out
        end = time.monotonic() + timeout
        while marker not in out and time.monotonic() < end:
            ready, _, _ = select.select([master], [], [], 0.5)
            if ready:
                try:
                    out += os.read(master, 4096)
                except OSError:
                    return

    try:
        read_until(b"tsm> ")
        os.write(master, b"how many rooms are there\n")
        read_until(b"There are 5 rooms.")
        os.write(master, b"quit\n")
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    assert b"There are 5 rooms." in out
    hist = tmp_path / "state" / "tsm-kg" / "ask_history"
    assert "how many rooms are there" in hist.read_text()


def test_history_path_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    assert history_path() == tmp_path / "tsm-kg" / "ask_history"
    monkeypatch.delenv("XDG_STATE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert history_path() == tmp_path / ".local" / "state" / "tsm-kg" / "ask_history"


def test_turtle_map_and_build_folder(tmp_path, tsm, capsys):
    """--tsm also takes a tsm.ttl, and a build folder holding one."""
    from tsm_kg.io.rdf.emit import serialize

    folder = tmp_path / "build"
    folder.mkdir()
    (folder / "tsm.ttl").write_bytes(serialize(tsm, "ttl"))
    for path in (folder / "tsm.ttl", folder):
        assert main(["--tsm", str(path), "--json", "--here", "kitchen_1",
                     "how do I get to bedroom 2", "what is on the table"]) == 0
        route, on = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
        assert route["results"] == {"nodes": ["room_1", "door_1", "door_3", "room_4"], "distance": 9.5}
        assert [r["object"] for r in on["results"]] == ["obj_5", "obj_6"]
