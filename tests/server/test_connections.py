"""Connections are bounded: no thread per connection, a cap, and idle, read and write deadlines."""

from __future__ import annotations

import contextlib
import resource
import socket
import threading
import time
from pathlib import Path

import pyoxigraph as ox

from tsm_kg.server import make_server

ASK = b"GET /sparql?query=ASK%7B%7D&format=csv HTTP/1.1\r\nHost: x\r\n\r\n"


def threads_of_this_process() -> int:
    return len(list(Path("/proc/self/task").iterdir()))


@contextlib.contextmanager
def running(**kwargs):
    with make_server(ox.Store(), port=0, workers=1, **kwargs) as server:
        server.start()
        yield server


def read_until_closed(sock: socket.socket, limit_s: float = 10.0) -> bytes:
    sock.settimeout(limit_s)
    out = b""
    with contextlib.suppress(ConnectionResetError):
        while chunk := sock.recv(65536):
            out += chunk
    return out


def answer_of(sock: socket.socket) -> bytes:
    """One whole answer on a keep-alive connection (head and Content-Length body)."""
    sock.settimeout(10)
    data = b""
    while b"\r\n\r\n" not in data:
        data += sock.recv(65536)
    head, _, body = data.partition(b"\r\n\r\n")
    length = int(next(line.split(b":")[1] for line in head.split(b"\r\n") if line.lower().startswith(b"content-length")))
    while len(body) < length:
        body += sock.recv(65536)
    return head + b"\r\n\r\n" + body


def test_a_thousand_half_open_connections_cost_no_thread(tmp_path):
    # A slowloris client opens many connections and sends each a piece of a request line.
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    count = 1000
    if soft < count + 200:
        resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, count + 200), hard))
        count = min(count, resource.getrlimit(resource.RLIMIT_NOFILE)[0] - 200)
    assert count >= 500, "the descriptor limit of this machine is too low for the test"
    with running(max_connections=count + 10, read_timeout_s=30.0) as server:
        before = threads_of_this_process()
        socks = []
        try:
            for _ in range(count):
                s = socket.create_connection(server.server_address[:2], timeout=10)
                s.sendall(b"GET /sparql?query=")
                socks.append(s)
            time.sleep(0.5)
            assert threads_of_this_process() == before
            assert len(server._connections) >= count  # noqa: SLF001 - every one is really held open
            # The server still answers at once.
            with socket.create_connection(server.server_address[:2], timeout=10) as s:
                s.sendall(ASK)
                assert answer_of(s).endswith(b"\r\n\r\ntrue")
        finally:
            for s in socks:
                s.close()


def test_past_the_cap_a_connection_gets_503_and_a_freed_slot_is_served():
    with running(max_connections=3) as server:
        held = [socket.create_connection(server.server_address[:2], timeout=10) for _ in range(3)]
        time.sleep(0.2)
        with socket.create_connection(server.server_address[:2], timeout=10) as extra:
            answer = read_until_closed(extra)
        assert answer.startswith(b"HTTP/1.1 503 ") and b"too many open connections (the limit is 3)" in answer
        held.pop().close()
        time.sleep(0.2)
        with socket.create_connection(server.server_address[:2], timeout=10) as s:
            s.sendall(ASK)
            assert answer_of(s).endswith(b"true")
        for s in held:
            s.close()


def test_a_request_that_does_not_arrive_whole_in_time_gets_408():
    with running(read_timeout_s=0.5) as server:
        for piece in (b"GET /sparql?query=ASK", b"POST /sparql HTTP/1.1\r\nHost: x\r\nContent-Length: 10\r\n\r\nASK"):
            with socket.create_connection(server.server_address[:2], timeout=10) as s:
                s.sendall(piece)
                answer = read_until_closed(s)
            assert answer.startswith(b"HTTP/1.1 408 ") and b"did not arrive whole within 0.5 s" in answer
        # Sending a byte now and then does not keep a request alive: the deadline runs from its first byte.
        with socket.create_connection(server.server_address[:2], timeout=10) as s:
            start = time.monotonic()
            with contextlib.suppress(OSError):
                for byte in b"GET /sparql?query=ASK":
                    s.sendall(bytes([byte]))
                    time.sleep(0.1)
            assert read_until_closed(s).startswith(b"HTTP/1.1 408 ")
            assert time.monotonic() - start < 5


def test_idle_connections_are_closed_and_busy_ones_are_not():
    with running(idle_timeout_s=0.5) as server:
        with socket.create_connection(server.server_address[:2], timeout=10) as s:
            assert read_until_closed(s) == b""  # never sent anything
        with socket.create_connection(server.server_address[:2], timeout=10) as s:
            for _ in range(3):  # keep-alive requests within the idle limit share the connection
                s.sendall(ASK)
                assert answer_of(s).endswith(b"true")
                time.sleep(0.2)
            assert read_until_closed(s) == b""  # then idle past it: closed


def test_pipelined_requests_are_answered_in_order():
    with running() as server, socket.create_connection(server.server_address[:2], timeout=10) as s:
        no = b"GET /sparql?query=ASK%7B%3Cx:a%3E%20%3Fp%20%3Fo%7D&format=csv HTTP/1.1\r\nHost: x\r\n\r\n"
        s.sendall(ASK + no + ASK + b"GET /nowhere HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        data = read_until_closed(s)
    answers = [a for a in data.split(b"HTTP/1.1 ")[1:]]
    assert [a[:3] for a in answers] == [b"200", b"200", b"200", b"404"]
    assert [a.rsplit(b"\r\n\r\n", 1)[1] for a in answers[:3]] == [b"true", b"false", b"true"]


def test_a_client_that_never_reads_is_cut_off():
    # A CONSTRUCT answer far larger than the socket buffers, to a client that reads nothing.
    store = ox.Store()
    store.extend(ox.Quad(ox.NamedNode(f"http://ex/s{i}"), ox.NamedNode("http://ex/p"), ox.Literal("x" * 500))
                 for i in range(20000))
    with make_server(store, port=0, workers=1, write_timeout_s=0.5) as server:
        server.start()
        s = socket.create_connection(server.server_address[:2], timeout=10)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        s.sendall(b"GET /sparql?query=CONSTRUCT%20WHERE%7B%3Fs%20%3Fp%20%3Fo%7D HTTP/1.1\r\nHost: x\r\n"
                  b"Accept: application/n-triples\r\n\r\n")
        deadline = time.monotonic() + 20
        while server._connections and time.monotonic() < deadline:  # noqa: SLF001
            time.sleep(0.1)
        assert not server._connections  # noqa: SLF001 - the server dropped it
        s.close()


def test_the_event_loop_is_the_only_thread_the_server_adds():
    before = threads_of_this_process()
    with running() as server:
        with socket.create_connection(server.server_address[:2], timeout=10) as s:
            s.sendall(ASK)
            answer_of(s)
        assert threads_of_this_process() == before + 1  # server.start()'s thread
        assert [t.name for t in threading.enumerate()].count("tsm-kg-server") == 1
