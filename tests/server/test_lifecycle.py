"""Processes: workers die with the server, /ask has the time limit and keeps its answerer, options are checked."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

from tsm_kg.server import make_server

HERE = Path(__file__).resolve().parent


def descendants(pid: int) -> set[int]:
    out: set[int] = set()
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return out
    for child in map(int, children):
        out |= {child} | descendants(child)
    return out


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def small_map():
    from tsm_kg.model import TSM, Room, SceneGraph, SceneObject, TopoMap

    bed = SceneObject("obj_1", "bed", (1.0, 1.0, 0.3))
    return TSM(TopoMap({"room_1": Room("room_1", "bedroom_1", (1.0, 1.0), SceneGraph((bed,)))}, {}), name="one")


def test_a_killed_server_leaves_no_process(tmp_path):
    from tsm_kg.io import tsmjson

    tsmjson.write(small_map(), tmp_path / "tsm.json")
    exe = Path(sys.executable).with_name("tsm-kg")
    proc = subprocess.Popen([str(exe), "serve", str(tmp_path), "--port", "0", "--workers", "3"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, TSM_KG_EMBEDDINGS="0"))
    try:
        assert proc.stdout.readline().startswith("serving ")
        helpers = descendants(proc.pid)
        assert len(helpers) == 5  # the zygote, three query workers and the answerer
    finally:
        proc.kill()
        proc.communicate(timeout=10)
    deadline = time.monotonic() + 5
    while any(alive(p) for p in helpers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert [p for p in helpers if alive(p)] == []


@pytest.mark.parametrize(("option", "value", "message"), [
    ("--port", "70000", "--port must be a whole number from 0 to 65535, not '70000'"),
    ("--port", "-1", "--port must be a whole number from 0 to 65535, not '-1'"),
    ("--port", "http", "--port must be a whole number from 0 to 65535, not 'http'"),
    ("--workers", "100000", "--workers must be a whole number from 1 to 64, not '100000'"),
    ("--workers", "0", "--workers must be a whole number from 1 to 64, not '0'"),
    ("--memory", "0", "--memory must be a number from 16 to 4194304, not '0'"),
    ("--timeout", "nan", "--timeout must be a number from 0.001 to 86400, not 'nan'"),
    ("--max-connections", "0", "--max-connections must be a whole number from 1 to 1048576, not '0'"),
    ("--max-results", "1e3", "--max-results must be a whole number from 1 to 2147483647, not '1e3'"),
])
def test_bad_options_are_one_line_and_exit_2(tmp_path, capsys, option, value, message):
    from tsm_kg.cli import main

    assert main(["serve", str(tmp_path), option, value]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == f"tsm-kg: error: {message}\n"


def test_the_cli_bound_on_workers_is_the_librarys():
    from tsm_kg.cli import server as cli
    from tsm_kg.server import MAX_WORKERS

    assert cli._MAX_WORKERS == MAX_WORKERS  # noqa: SLF001


class _Answer:
    def __init__(self, data: dict) -> None:
        self.data = data

    def to_dict(self) -> dict:
        return self.data


# Set in the test before the server forks its answerer, so the answerer runs it; the
# list lives in the answerer's memory, which shows whether one process answers every question.
_ASKED: list[str] = []


def _scripted_ask(self, question, here=None):
    _ASKED.append(question)
    if question.startswith("wait"):
        time.sleep(30)
    return _Answer({"question": question, "asked_here": len(_ASKED), "pid": os.getpid()})


def ask(server, question: str):
    url = server.url + "/ask?" + urllib.parse.urlencode({"q": question})
    try:
        with urllib.request.urlopen(url, timeout=30) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode()


@contextlib.contextmanager
def km_server(monkeypatch, **kwargs):
    from tsm_kg.api import KnowledgeMap

    monkeypatch.setattr(KnowledgeMap, "ask", _scripted_ask)
    with make_server(KnowledgeMap(small_map()), port=0, workers=1, **kwargs) as server:
        server.start()
        yield server


def test_ask_keeps_one_answerer_and_stops_a_question_at_the_time_limit(monkeypatch):
    with km_server(monkeypatch, timeout_s=1.0) as server:
        status, first = ask(server, "one")
        status2, second = ask(server, "two")
        assert (status, status2) == (200, 200)
        # One process, its state kept across requests.
        assert (first["asked_here"], second["asked_here"]) == (1, 2) and first["pid"] == second["pid"]
        started = time.monotonic()
        status, body = ask(server, "wait for ever")
        assert status == 503 and body == "question stopped: it ran past the time limit of 1 s\n"
        assert time.monotonic() - started < 10
        status, third = ask(server, "three")
        assert status == 200 and third["asked_here"] == 1 and third["pid"] != first["pid"]  # a fresh answerer
        # The stopped answerer was sent SIGKILL; on a loaded machine it may take a moment to go.
        deadline = time.monotonic() + 10
        while alive(first["pid"]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(first["pid"])


def test_a_question_past_the_limit_while_the_model_loads_keeps_the_answerer(monkeypatch):
    from tsm_kg.server import workers

    monkeypatch.setattr(workers, "_preload_model", lambda: time.sleep(3))
    with km_server(monkeypatch, timeout_s=0.5, preload_model=True) as server:
        pid = server.answerer.worker_pids
        status, body = ask(server, "wait while loading")
        assert status == 503 and "still loading its sentence model" in body
        assert server.answerer.worker_pids == pid  # kept: killing it would only restart the load
        deadline = time.monotonic() + 60
        while not server.answerer.ready and time.monotonic() < deadline:
            time.sleep(0.1)
        assert server.answerer.ready
        # It is still busy with the late question (which sleeps on): the next one waits its turn and
        # gets 503 at the limit, the answerer untouched.
        status, body = ask(server, "one")
        assert status == 503 and "no question answerer became free within the time limit of 0.5 s" in body
        assert server.answerer.worker_pids == pid


def test_a_fork_that_fails_for_want_of_resources_is_retried(caplog):
    # The zygote is given no free descriptor, so its next fork fails (EMFILE); the server keeps
    # asking every second and is whole again once the zygote may open descriptors again.
    import pyoxigraph as ox
    import resource
    import signal

    caplog.set_level("ERROR", logger="tsm_kg.server")
    with make_server(ox.Store(), port=0, workers=1, timeout_s=1.0) as server:
        url = server.start() + "/sparql?query=ASK%7B%7D&format=csv"
        limits = resource.prlimit(server.zygote.pid, resource.RLIMIT_NOFILE)
        resource.prlimit(server.zygote.pid, resource.RLIMIT_NOFILE, (4, limits[1]))
        os.kill(server.pool.worker_pids[0], signal.SIGKILL)
        time.sleep(1.5)
        assert server.pool.worker_pids == ()
        with pytest.raises(urllib.error.HTTPError) as caught:
            urllib.request.urlopen(url, timeout=30)
        assert caught.value.code == 503 and b"no query worker became free" in caught.value.read()
        resource.prlimit(server.zygote.pid, resource.RLIMIT_NOFILE, limits)
        deadline = time.monotonic() + 10
        while not server.pool.worker_pids and time.monotonic() < deadline:
            time.sleep(0.1)
        with urllib.request.urlopen(url, timeout=30) as response:
            assert response.read() == b"true"
    messages = [r.getMessage() for r in caplog.records]
    assert "cannot start a worker process now (Too many open files); trying again in a second" in messages
    assert not [r for r in caplog.records if r.exc_info]
