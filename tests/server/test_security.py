"""The endpoint never connects anywhere, refuses updates, and bounds a query's memory.

The proof of "no outbound connection" is at the socket level: a listener
on loopback records every connection it gets, queries name it in every
place a SPARQL text or the protocol can name a URL, and the listener must
get nothing. A second server, whose policy check is switched off before its
workers are forked, shows the kernel-level wall on its own: a query worker
cannot open a socket, so even a SERVICE that reaches the engine connects
nowhere.
"""

from __future__ import annotations

import contextlib
import http.client
import socket
import threading
import time
import urllib.parse
from pathlib import Path

import pyoxigraph as ox
import pytest

from tsm_kg.server import make_server

DATA = Path(__file__).resolve().parents[1] / "data" / "kg" / "two_maps.trig"


class Listener:
    """A TCP listener on loopback that records who connects and what they send."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(64)
        self.sock.settimeout(0.1)
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}/sparql"
        self.received: list[bytes] = []
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            with conn:
                conn.settimeout(1)
                try:
                    self.received.append(conn.recv(4096) or b"(connected, sent nothing)")
                except OSError:
                    self.received.append(b"(connected)")

    def close(self) -> None:
        self._stop = True
        self._thread.join(5)
        self.sock.close()


@pytest.fixture(scope="module")
def listener():
    lst = Listener()
    yield lst
    lst.close()


def load_store() -> ox.Store:
    store = ox.Store()
    store.load(path=str(DATA), format=ox.RdfFormat.TRIG)
    return store


@contextlib.contextmanager
def running(store, **kwargs):
    with make_server(store, port=0, **kwargs) as server:
        server.start()
        yield server


@pytest.fixture(scope="module")
def server():
    with running(load_store(), workers=2, timeout_s=10.0) as srv:
        yield srv


def request(server, method: str, path: str, body: bytes | None = None, headers: dict | None = None):
    conn = http.client.HTTPConnection(*server.server_address[:2], timeout=30)
    try:
        conn.request(method, path, body=body, headers=headers or {})
        response = conn.getresponse()
        return response.status, response.read()
    finally:
        conn.close()


def get(server, **params):
    return request(server, "GET", "/sparql?" + urllib.parse.urlencode(params))


def nothing_connected(listener: Listener) -> bool:
    time.sleep(0.3)  # a connection made by a query would have arrived by now
    return listener.received == []


SERVICE_CASES = {
    "service": "SELECT * WHERE {{ SERVICE <{url}> {{ ?s ?p ?o }} }}",
    "service silent": "SELECT * WHERE {{ SERVICE SILENT <{url}> {{ ?s ?p ?o }} }}",
    "lower case, in a subquery": "select * {{ {{ select * {{ service <{url}> {{ ?s ?p ?o }} }} }} }}",
    "after a prologue and a comment": "PREFIX ex: <http://ex/> # SERVICE\nASK {{ SERVICE <{url}> {{ ?s ?p ?o }} }}",
    "escaped keyword": "SELECT * WHERE {{ \\u0053ERVICE <{url}> {{ ?s ?p ?o }} }}",
}


@pytest.mark.parametrize("case", list(SERVICE_CASES))
def test_service_is_refused_and_connects_nowhere(server, listener, case):
    status, body = get(server, query=SERVICE_CASES[case].format(url=listener.url))
    assert status == 400 and body.startswith(b"SERVICE is refused: this endpoint never opens connections")
    assert nothing_connected(listener)


def test_the_word_service_in_a_literal_or_an_iri_is_no_reason_to_refuse(server, listener):
    status, body = get(server, query=f'SELECT ?x WHERE {{ BIND("SERVICE <{listener.url}>" AS ?x) }}',
                       format="csv")
    assert status == 200 and body == f'x\r\nSERVICE <{listener.url}>\r\n'.encode()
    status, body = get(server, query="ASK { <http://ex/SERVICE> ?p ?o }", format="csv")
    assert (status, body) == (200, b"false")
    assert nothing_connected(listener)


def test_load_and_updates_are_refused_and_connect_nowhere(server, listener):
    before = len(server.store)
    assert get(server, query=f"LOAD <{listener.url}>") == (403, b"this endpoint is read-only: SPARQL Update is refused\n")
    assert get(server, query=f"LOAD SILENT <{listener.url}> INTO GRAPH <http://ex/g>")[0] == 403
    assert request(server, "POST", "/sparql", f"LOAD <{listener.url}>".encode(),
                   {"Content-Type": "application/sparql-update"})[0] == 403
    assert request(server, "POST", "/sparql", urllib.parse.urlencode({"update": f"LOAD <{listener.url}>"}).encode(),
                   {"Content-Type": "application/x-www-form-urlencoded"})[0] == 403
    assert len(server.store) == before
    assert nothing_connected(listener)


def test_graph_names_are_never_fetched(server, listener):
    # FROM, FROM NAMED and the protocol's dataset parameters name graphs of the store: a graph
    # the store lacks is empty, never downloaded.
    url = listener.url
    count = "SELECT (COUNT(*) AS ?n) {} WHERE {{ {} }}"
    assert get(server, query=count.format(f"FROM <{url}>", "?s ?p ?o"), format="csv") == (200, b"n\r\n0\r\n")
    assert get(server, query=count.format(f"FROM NAMED <{url}>", "GRAPH ?g { ?s ?p ?o }"), format="csv") == \
        (200, b"n\r\n0\r\n")
    assert get(server, query=count.format("", "?s ?p ?o"), format="csv", **{"default-graph-uri": url}) == \
        (200, b"n\r\n0\r\n")
    assert get(server, query="ASK { GRAPH ?g { ?s ?p ?o } }", format="csv", **{"named-graph-uri": url}) == \
        (200, b"false")
    assert get(server, query=f"ASK {{ GRAPH <{url}> {{ ?s ?p ?o }} }}", format="csv") == (200, b"false")
    assert nothing_connected(listener)


def test_a_query_worker_cannot_open_a_socket_even_past_the_policy(listener, monkeypatch):
    # The workers are forked after the check is switched off, so they run SERVICE themselves:
    # the descriptor limit is all that stands between the query and the listener.
    from tsm_kg.server import policy

    monkeypatch.setattr(policy, "refusal", lambda text: None)
    with running(load_store(), workers=1) as srv:
        status, body = get(srv, query=f"SELECT * WHERE {{ SERVICE <{listener.url}> {{ ?s ?p ?o }} }}")
        assert status == 500 and b"Too many open files" in body
        status, body = get(srv, query=f"SELECT * WHERE {{ SERVICE SILENT <{listener.url}> {{ ?s ?p ?o }} }}",
                           format="csv")
        assert status == 200  # SILENT swallows the failure to connect
    assert nothing_connected(listener)


GREEDY = ("SELECT (GROUP_CONCAT(CONCAT(STR(?a), STR(?b), STR(?c), STR(?d), STR(?e))) AS ?x) "
          "WHERE { ?a ?p1 ?o1 . ?b ?p2 ?o2 . ?c ?p3 ?o3 . ?d ?p4 ?o4 . ?e ?p5 ?o5 }")


def test_a_query_past_the_memory_limit_gets_503_and_a_fresh_worker():
    # 51^5 rows of about 150 characters each: far past 64 MB long before the 60 s time limit.
    with running(load_store(), workers=1, memory_mb=64, timeout_s=60.0) as srv:
        before = srv.pool.worker_pids
        status, body = get(srv, query=GREEDY)
        assert status == 503 and b"needed more memory than a query worker may use (64 MB)" in body
        assert get(srv, query="ASK { ?s ?p ?o }", format="csv") == (200, b"true")
        assert srv.pool.respawned == 1 and srv.pool.worker_pids != before


def test_ambiguous_framing_is_refused_and_logs_no_traceback(server, caplog):
    cases = {
        b"Content-Length: 5\r\nContent-Length: 5\r\n": b"two Content-Length headers",
        b"Content-Length: -5\r\n": b"bad Content-Length '-5'",
        b"Content-Length: +5\r\n": b"bad Content-Length '+5'",
        b"Content-Length: 5, 5\r\n": b"bad Content-Length '5, 5'",
        b"Content-Length: 0x10\r\n": b"bad Content-Length '0x10'",
        b"Content-Length: 5\r\nTransfer-Encoding: chunked\r\n": b"both Content-Length and Transfer-Encoding",
        b"Transfer-Encoding: chunked\r\n": b"chunked request bodies are not supported",
        b"Transfer-Encoding: gzip\r\n": b"unsupported Transfer-Encoding 'gzip'",
        b"X-A: b\r\n folded: on\r\n": b"folded header lines",
        b"Bad Name: x\r\n": b"malformed header line",
        b"X-A: a\rb\r\n": b"a bare CR",
    }
    caplog.set_level("DEBUG", logger="tsm_kg.server")
    for headers, message in cases.items():
        with socket.create_connection(server.server_address[:2], timeout=10) as sock:
            sock.sendall(b"POST /sparql HTTP/1.1\r\nHost: x\r\nContent-Type: application/sparql-query\r\n" + headers
                         + b"\r\nASK {}")
            answer = b""
            while chunk := sock.recv(65536):
                answer += chunk
        status = int(answer.split(b" ", 2)[1])
        assert status in (400, 411, 501) and message in answer and b"Connection: close" in answer, headers
    assert not [r for r in caplog.records if r.exc_info or "Traceback" in r.getMessage()]
    # The server is unharmed.
    assert get(server, query="ASK {}", format="csv") == (200, b"true")


def test_request_lines_and_versions(server):
    cases = {
        b"GET /sparql?query=ASK%7B%7D HTTP/2.0\r\nHost: x\r\n\r\n": 505,
        b"GET /sparql?query=ASK%7B%7D\r\nHost: x\r\n\r\n": 400,
        b"GET  /sparql HTTP/1.1\r\nHost: x\r\n\r\n": 400,
        b"GET /sparql HTTP/1.1\r\n\r\n": 400,  # HTTP/1.1 without Host
        b"GET /sparql?query=ASK%7B%7D HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n": 400,
        b"G\x01T / HTTP/1.1\r\nHost: x\r\n\r\n": 400,
        b"GET /" + b"a" * 9000 + b" HTTP/1.1\r\nHost: x\r\n\r\n": 414,
        b"POST /sparql HTTP/1.1\r\nHost: x\r\nExpect: magic\r\nContent-Length: 1\r\n\r\nx": 417,
        b"GET /sparql?query=ASK%7B%7D HTTP/1.0\r\n\r\n": 200,  # HTTP/1.0 needs no Host
        b"\r\n\r\nGET /sparql?query=ASK%7B%7D HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n": 200,
    }
    for raw, expected in cases.items():
        with socket.create_connection(server.server_address[:2], timeout=10) as sock:
            sock.sendall(raw)
            answer = sock.recv(65536)
        assert answer.startswith(b"HTTP/1.1 %d " % expected), (raw[:60], answer[:80])
